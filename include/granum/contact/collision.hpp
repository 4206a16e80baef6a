#pragma once
// The linear damped oscillator of a two-particle contact (SPEC §1):
//   m* = m_i m_j/(m_i + m_j),  ω = sqrt(k/m* − (γ_n/(2m*))²),  t_c = π/ω,
//   r = exp(−γ_n t_c/(2m*)).
// Velocity Verlet is stable for ω₀ Δt < 2 with ω₀ = sqrt(k/m*); granum recommends Δt = t_c/50.

#include <cmath>
#include <numbers>

#include "granum/core/error.hpp"

namespace granum::contact {

inline double reduced_mass(double mass_i, double mass_j) {
  require_positive("mass", mass_i);
  require_positive("mass", mass_j);
  return mass_i * mass_j / (mass_i + mass_j);
}

/// Whether γ_n reaches critical damping 2 sqrt(k m*) (no bounce: no contact time).
inline bool is_overdamped(double stiffness, double damping, double reduced_mass) {
  return damping >= 2.0 * std::sqrt(stiffness * reduced_mass);
}

/// Damped angular frequency ω of the contact oscillator.
inline double contact_frequency(double stiffness, double damping, double reduced_mass) {
  require_positive("normal stiffness", stiffness);
  require_non_negative("normal damping", damping);
  require_positive("reduced mass", reduced_mass);
  const double w2 = stiffness / reduced_mass - std::pow(damping / (2.0 * reduced_mass), 2);
  if (!(w2 > 0)) {
    throw invalid_input(detail::concat(
        "contact is overdamped: normal damping ", damping, " N s/m reaches the critical value ",
        2.0 * std::sqrt(stiffness * reduced_mass), " N s/m for reduced mass ", reduced_mass,
        " kg; lower the damping or raise the stiffness"));
  }
  return std::sqrt(w2);
}

/// Contact duration t_c = π/ω.
inline double collision_time(double stiffness, double damping, double reduced_mass) {
  return std::numbers::pi / contact_frequency(stiffness, damping, reduced_mass);
}

/// Normal coefficient of restitution r = exp(−γ_n t_c/(2m*)).
inline double restitution(double stiffness, double damping, double reduced_mass) {
  return std::exp(-damping * collision_time(stiffness, damping, reduced_mass) /
                  (2.0 * reduced_mass));
}

/// Stiffness and damping that give a chosen contact time and restitution for reduced mass m*
/// (the inverse of the two functions above; how the 3D defaults are derived).
struct spring_dashpot_parameters {
  double stiffness;
  double damping;
};
inline spring_dashpot_parameters parameters_from_collision(double contact_time, double restitution,
                                                           double reduced_mass) {
  require_positive("contact time", contact_time);
  require_positive("reduced mass", reduced_mass);
  if (!(restitution > 0 && restitution <= 1)) {
    throw invalid_input(detail::concat("restitution must be in (0, 1], got ", restitution));
  }
  const double damping = -2.0 * reduced_mass * std::log(restitution) / contact_time;
  const double w = std::numbers::pi / contact_time;
  const double stiffness = reduced_mass * (w * w + std::pow(damping / (2.0 * reduced_mass), 2));
  return {stiffness, damping};
}

/// Stability limit of velocity Verlet on a linear contact: Δt < 2/ω₀, ω₀ = sqrt(k/m*).
inline double stability_limit(double stiffness, double reduced_mass) {
  require_positive("normal stiffness", stiffness);
  require_positive("reduced mass", reduced_mass);
  return 2.0 / std::sqrt(stiffness / reduced_mass);
}

/// The recommended time step t_c/50 of the stiffest (lightest) pair.
inline double recommended_time_step(double stiffness, double damping, double reduced_mass) {
  return collision_time(stiffness, damping, reduced_mass) / 50.0;
}

}  // namespace granum::contact
