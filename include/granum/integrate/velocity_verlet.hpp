#pragma once
// Velocity Verlet, kick-drift-kick (Swope, Andersen, Berens & Wilson, J. Chem. Phys. 76, 637
// (1982), doi:10.1063/1.442716):
//   v ← v + Δt/2 F/m;  x ← x + Δt v;  box → t + Δt;  F ← F(x, v);  v ← v + Δt/2 F/m.
// One force evaluation per step. Globally second order in Δt for conservative forces; with a
// dashpot the force sees the half-step velocity and the scheme is first order in Δt (SPEC §1).
// The dashpot and background friction see v_{n+1/2}, so on a linear spring-dashpot contact the
// step is stable for Δt < (2/ω₀)(sqrt(1 + ζ²) − ζ) (docs/time_step.md).
//
// With a system whose calls are collective (particle_system), the box moves first (one thread),
// then the rest of the step is one parallel region: kick and drift, neighbour check, forces, kick,
// each shared out in the system's fixed particle blocks, so the step's result does not depend on
// the number of threads.

#include <algorithm>
#include <cstddef>
#include <vector>

#include "granum/detail/parallel.hpp"

namespace granum {

struct velocity_verlet {
  /// Advances p from t to t + dt; returns the stored kinetic energy after the step.
  template <class System, class Particles>
  double do_step(System& sys, Particles& p, double t, double dt) const {
    using S = typename Particles::scalar_type;
    constexpr int D = Particles::dimension;
    const S half = S(0.5 * dt);
    const std::size_t n = p.size();
    if constexpr (requires { sys.forces_collective(p); }) {
      std::vector<double> kinetic(sys.blocks_for(n).count(), 0.0);
      auto kick_drift = [&](std::size_t, std::size_t begin, std::size_t end) {
        double* x = p.positions().data()->data();
        S* v = p.velocities().data()->data();
        const S* f = p.forces().data()->data();
        const S* inverse_mass = p.inverse_masses().data();
        for (std::size_t i = begin; i < end; ++i) {
          const S h = half * inverse_mass[i];
          for (int a = 0; a < D; ++a) {
            v[i * D + a] += h * f[i * D + a];
            x[i * D + a] += dt * double(v[i * D + a]);
          }
        }
      };
      auto kick = [&](std::size_t b, std::size_t begin, std::size_t end) {
        // the arrays are fetched here: a rebuild may have reordered the particles
        S* v = p.velocities().data()->data();
        const S* f = p.forces().data()->data();
        const S* inverse_mass = p.inverse_masses().data();
        const S* mass = p.masses().data();
        double sum = 0;
        for (std::size_t i = begin; i < end; ++i) {
          const S h = half * inverse_mass[i];
          S v2 = 0;
          for (int a = 0; a < D; ++a) {
            v[i * D + a] += h * f[i * D + a];
            v2 += v[i * D + a] * v[i * D + a];
          }
          sum += double(mass[i]) * double(v2);
        }
        kinetic[b] = sum;
      };
      sys.begin_step(t + dt, p);
      detail::parallel_region(sys.threads_for(n),
                              [&] { sys.step_collective(p, kick_drift, kick); });
      sys.rethrow_if_failed();
      sys.close_step(dt);
      double sum = 0;
      for (double k : kinetic) sum += k;
      return 0.5 * sum;
    } else {
      // a system without collective calls; particles that turn (rotating_particles) are kicked
      // in ω by the torques as in v by the forces, ω ← ω + Δt/2 τ/I
      constexpr bool rotates = requires { p.angular_velocities(); };
      auto& x = p.positions();
      auto& v = p.velocities();
      auto kick = [&] {
        for (std::size_t i = 0; i < n; ++i) v[i] += (half * p.inverse_masses()[i]) * p.forces()[i];
        if constexpr (rotates) {
          auto& omega = p.angular_velocities();
          for (std::size_t i = 0; i < n; ++i)
            omega[i] += (half * p.inverse_inertias()[i]) * p.torques()[i];
        }
      };
      kick();
      for (std::size_t i = 0; i < n; ++i) x[i] += dt * v[i].template cast<double>();
      sys.advance_to(t + dt, p);
      // a system whose forces carry a history advances it by the step
      if constexpr (requires { sys.compute_forces(p, dt); }) {
        sys.compute_forces(p, dt);
      } else {
        sys.compute_forces(p);
      }
      kick();
      double kinetic = 0;
      for (std::size_t i = 0; i < n; ++i)
        kinetic += double(p.masses()[i]) * double(v[i].squaredNorm());
      sys.close_step(dt);
      if constexpr (rotates) {
        return 0.5 * kinetic + p.rotational_energy();
      } else {
        return 0.5 * kinetic;
      }
    }
  }
};

}  // namespace granum
