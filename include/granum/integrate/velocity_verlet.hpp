#pragma once
// Velocity Verlet, kick-drift-kick (Swope, Andersen, Berens & Wilson, J. Chem. Phys. 76, 637
// (1982), doi:10.1063/1.442716):
//   v ← v + Δt/2 F/m;  x ← x + Δt v;  box → t + Δt;  F ← F(x, v);  v ← v + Δt/2 F/m.
// One force evaluation per step. Globally second order in Δt for conservative forces; with a
// dashpot the force sees the half-step velocity and the scheme is first order in Δt (SPEC §1).
// Stable on a linear contact for ω₀ Δt < 2.

#include <cstddef>

namespace granum {

struct velocity_verlet {
  template <class System>
  static int thread_count(const System& sys, std::size_t n) {
    if constexpr (requires { sys.threads_for(n); }) {
      return sys.threads_for(n);
    } else {
      return 1;
    }
  }

  /// Advances p from t to t + dt; returns the stored kinetic energy after the step.
  template <class System, class Particles>
  double do_step(System& sys, Particles& p, double t, double dt) const {
    using S = typename Particles::scalar_type;
    const S half = S(0.5 * dt);
    const std::size_t n = p.size();
    auto& x = p.positions();
    auto& v = p.velocities();
    const auto& f = p.forces();
    const auto& inverse_mass = p.inverse_masses();
    // the same static partition as the force reduction, so each thread kicks what it summed
    [[maybe_unused]] const int threads = thread_count(sys, n);
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
    for (std::size_t i = 0; i < n; ++i) {
      v[i] += (half * inverse_mass[i]) * f[i];
      x[i] += dt * v[i].template cast<double>();
    }
    sys.advance_to(t + dt, p);
    sys.compute_forces(p);
    double kinetic = 0;
    const auto& mass = p.masses();
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1) reduction(+ : kinetic)
    for (std::size_t i = 0; i < n; ++i) {
      v[i] += (half * inverse_mass[i]) * f[i];
      kinetic += double(mass[i]) * double(v[i].squaredNorm());
    }
    sys.close_step(dt);
    return 0.5 * kinetic;
  }
};

}  // namespace granum
