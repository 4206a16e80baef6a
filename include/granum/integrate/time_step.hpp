#pragma once
// Time-step checks (docs/time_step.md). granum's velocity Verlet on a linear spring-dashpot
// contact is stable for Δt < (2/ω₀)(sqrt(1 + ζ²) − ζ), ω₀ = sqrt(k/m*), ζ = γ_n/(2 sqrt(k m*)),
// of the lightest pair; granum refuses Δt at or above that limit and warns above t_c/10. A law
// that is overdamped for the lightest pair is reported.
//
// A law whose stiffness grows with the overlap (Hertz) has no limit of its own: the check
// linearises it at the largest expected overlap, the larger of
//   - the overlap of a head-on collision that stores the energy of the two most energetic
//     particles, max_i m_i v_i² (which bounds any pair's relative kinetic energy), and
//   - expected_relative_overlap of the smallest contact distance 2 r_min (static overlaps of a
//     loaded packing, which the particles alone do not tell),
// or at a largest overlap the caller names, and warns when Δt reaches the linearised limit
// there: a contact that goes deeper is unstable, and the drivers' divergence guard stops the run.
// These are pair limits: a packing's fastest collective modes are faster than one pair's
// (docs/time_step.md), which the recommended t_c/50 leaves a wide margin for.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "granum/concepts/contact_law.hpp"
#include "granum/contact/collision.hpp"
#include "granum/core/error.hpp"

namespace granum {

/// The overlap, relative to the smallest contact distance, that the check of an overlap-dependent
/// law assumes when no larger one is expected.
inline constexpr double expected_relative_overlap = 0.01;

/// The reduced mass of the two lightest particles (of the one particle with itself if alone).
template <class Particles>
double lightest_reduced_mass(const Particles& p) {
  double m1 = std::numeric_limits<double>::infinity(), m2 = m1;
  for (auto m : p.masses()) {
    if (m < m1) {
      m2 = m1;
      m1 = m;
    } else if (m < m2) {
      m2 = m;
    }
  }
  if (p.size() < 2) m2 = m1;
  return contact::reduced_mass(m1, m2);
}

namespace detail {

/// The overlap at which φ(δ) = energy, by bisection on [0, limit] (limit if φ(limit) < energy).
template <class Law>
double overlap_storing(const Law& law, double energy, double radius, double limit) {
  using S = typename Law::scalar_type;
  auto phi = [&](double delta) {
    return double(law.energy(contact::normal_contact<S>{S(delta), S(0), S(radius), S(radius)}));
  };
  if (!(phi(limit) > energy)) return limit;
  double low = 0, high = limit;
  for (int it = 0; it < 200 && high - low > 1e-12 * limit; ++it) {
    const double mid = 0.5 * (low + high);
    (phi(mid) < energy ? low : high) = mid;
  }
  return high;
}

}  // namespace detail

/// The largest overlap the check of an overlap-dependent law expects for these particles (see
/// the header): at least expected_relative_overlap of 2 r_min, more if the particles move fast
/// enough to collide deeper (capped at 2 r_min).
template <class Law, class Particles>
double expected_largest_overlap(const Law& law, const Particles& p) {
  const double contact_distance = 2.0 * double(p.min_radius());
  double energy = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    energy = std::max(energy, double(p.masses()[i]) * double(p.velocities()[i].squaredNorm()));
  double collision = 0;
  if constexpr (ConservativeContactLaw<Law>) {
    if (energy > 0)
      collision = detail::overlap_storing(law, energy, double(p.min_radius()), contact_distance);
  }
  return std::max(expected_relative_overlap * contact_distance, collision);
}

/// Throws if dt is not usable with this law and these particles; returns warnings. An
/// overlap-dependent law is linearised at largest_overlap (estimated from the particles when
/// it is not positive).
template <class Law, class Particles>
std::vector<std::string> check_time_step(const Law& law, const Particles& p, double dt,
                                         double largest_overlap = 0) {
  std::vector<std::string> warnings;
  require_positive("time step", dt);
  if constexpr (StabilityBoundedLaw<Law>) {
    const double mass = lightest_reduced_mass(p);
    const double k = double(law.stability_stiffness());
    double damping = 0;
    if constexpr (requires { law.normal_damping; }) damping = double(law.normal_damping);
    const double limit = contact::stability_limit(k, damping, mass);
    const double zeta = damping / (2 * std::sqrt(k * mass));
    if (!(dt < limit)) {
      throw invalid_input(detail::concat(
          "time step ", dt, " s is at or above the stability limit (2/ω₀)(sqrt(1 + ζ²) − ζ) = ",
          limit, " s of velocity Verlet (ω₀ = sqrt(k/m*) = ", std::sqrt(k / mass),
          " rad/s, ζ = γ_n/(2 sqrt(k m*)) = ", zeta, "; k = ", k, " N/m, γ_n = ", damping,
          " N s/m, lightest pair m* = ", mass, " kg)"));
    }
    if (contact::is_overdamped(k, damping, mass)) {
      warnings.push_back(
          detail::concat("the contact law is overdamped for the lightest pair: damping ", damping,
                         " N s/m reaches the critical value ", 2 * std::sqrt(k * mass),
                         " N s/m, so such pairs do not bounce"));
    } else {
      const double tc = contact::collision_time(k, damping, mass);
      if (dt > tc / 10) {
        warnings.push_back(detail::concat("time step ", dt, " s is above t_c/10 = ", tc / 10,
                                          " s of the lightest pair; contacts are poorly resolved"));
      }
    }
  } else if constexpr (HessianContactLaw<Law>) {
    using S = typename Law::scalar_type;
    const double mass = lightest_reduced_mass(p);
    const double overlap = largest_overlap > 0 ? largest_overlap : expected_largest_overlap(law, p);
    const double radius = double(p.min_radius());
    // the law linearised at δ: κ = φ''(δ), and the dashpot ∂f/∂δ̇ (exact for laws linear in δ̇)
    const contact::normal_contact<S> at_rest{S(overlap), S(0), S(radius), S(radius)};
    const contact::normal_contact<S> moving{S(overlap), S(1), S(radius), S(radius)};
    const double k = double(law.stiffness(at_rest));
    const double damping =
        std::max(0.0, double(law.normal_force(moving)) - double(law.normal_force(at_rest)));
    if (k > 0) {
      const double limit = contact::stability_limit(k, damping, mass);
      if (!(dt < limit)) {
        warnings.push_back(detail::concat(
            "time step ", dt, " s is at or above the stability limit ", limit,
            " s of velocity Verlet for this law linearised at the largest expected overlap ",
            overlap, " m (stiffness ", k, " N/m, lightest pair m* = ", mass,
            " kg): deeper contacts are unstable, and a run that diverges is stopped"));
      }
    }
  }
  return warnings;
}

/// The drivers' check of a system: its own where it has one (frictional_system adds the
/// tangential spring's limit), else check_time_step of its contact law.
template <class System, class Particles>
std::vector<std::string> check_system_time_step(const System& sys, const Particles& p, double dt) {
  if constexpr (requires { sys.check_time_step(p, dt); }) {
    return sys.check_time_step(p, dt);
  } else {
    return check_time_step(sys.law(), p, dt);
  }
}

}  // namespace granum
