#pragma once
// Time-step checks: velocity Verlet on a linear contact is stable for ω₀ Δt < 2 with
// ω₀ = sqrt(k/m*) of the lightest pair; granum refuses Δt at or above that limit and warns above
// t_c/10. A law that is overdamped for the lightest pair is reported.

#include <algorithm>
#include <string>
#include <vector>

#include "granum/concepts/contact_law.hpp"
#include "granum/contact/collision.hpp"
#include "granum/core/error.hpp"

namespace granum {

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

/// Throws if dt is not usable with this law and these particles; returns warnings.
template <class Law, class Particles>
std::vector<std::string> check_time_step(const Law& law, const Particles& p, double dt) {
  std::vector<std::string> warnings;
  require_positive("time step", dt);
  if constexpr (StabilityBoundedLaw<Law>) {
    const double mass = lightest_reduced_mass(p);
    const double k = double(law.stability_stiffness());
    const double limit = contact::stability_limit(k, mass);
    if (!(dt < limit)) {
      throw invalid_input(detail::concat("time step ", dt,
                                         " s is at or above the stability limit 2/ω₀ = ", limit,
                                         " s of velocity Verlet (ω₀ = sqrt(k/m*), k = ", k,
                                         " N/m, lightest pair m* = ", mass, " kg)"));
    }
    if constexpr (requires { law.normal_damping; }) {
      const double damping = double(law.normal_damping);
      if (contact::is_overdamped(k, damping, mass)) {
        warnings.push_back(
            detail::concat("the contact law is overdamped for the lightest pair: damping ", damping,
                           " N s/m reaches the critical value ", 2 * std::sqrt(k * mass),
                           " N s/m, so such pairs do not bounce"));
      } else {
        const double tc = contact::collision_time(k, damping, mass);
        if (dt > tc / 10) {
          warnings.push_back(
              detail::concat("time step ", dt, " s is above t_c/10 = ", tc / 10,
                             " s of the lightest pair; contacts are poorly resolved"));
        }
      }
    }
  }
  return warnings;
}

}  // namespace granum
