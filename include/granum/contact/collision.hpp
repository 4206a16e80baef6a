#pragma once
// The linear damped oscillator of a two-particle contact (SPEC §1):
//   m* = m_i m_j/(m_i + m_j),  ω = sqrt(k/m* − (γ_n/(2m*))²),  t_c = π/ω,
//   r = exp(−γ_n t_c/(2m*)).
// granum's velocity Verlet, whose dashpot sees the half-step velocity, is stable on this
// oscillator for Δt < (2/ω₀)(sqrt(1 + ζ²) − ζ), ω₀ = sqrt(k/m*), ζ = γ_n/(2 sqrt(k m*))
// (docs/time_step.md derives it); granum recommends Δt = t_c/50.

#include <algorithm>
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

/// Stability limit of granum's velocity Verlet on a linear spring-dashpot contact:
///   Δt < (2/ω₀)(sqrt(1 + ζ²) − ζ) = 2/(ω₀ (sqrt(1 + ζ²) + ζ)),
/// ω₀ = sqrt(k/m*), ζ = γ_n/(2 sqrt(k m*)) (any ζ, overdamped included). The dashpot sees the
/// half-step velocity, so the step is the central-difference scheme with a lagging dashpot and has
/// its bound (docs/time_step.md); without damping it is 2/ω₀.
inline double stability_limit(double stiffness, double damping, double reduced_mass) {
  require_positive("normal stiffness", stiffness);
  require_non_negative("normal damping", damping);
  require_positive("reduced mass", reduced_mass);
  const double zeta = damping / (2.0 * std::sqrt(stiffness * reduced_mass));
  return 2.0 / (std::sqrt(stiffness / reduced_mass) * (std::sqrt(1.0 + zeta * zeta) + zeta));
}

/// The undamped limit 2/ω₀.
inline double stability_limit(double stiffness, double reduced_mass) {
  return stability_limit(stiffness, 0.0, reduced_mass);
}

/// The spectral radius of one velocity-Verlet step on the oscillator m* ẍ = −k x − γ_n ẋ: the
/// largest |λ| of the step's matrix on (x_n, v_{n−1/2}),
///   [[1 − s², Δt (1 − 2ζs)], [−s²/Δt, 1 − 2ζs]],  s = ω₀ Δt,
/// with trace 2 − s² − 2ζs and determinant 1 − 2ζs. Below one the step is stable; above, every
/// perturbation grows by this factor per step (docs/time_step.md).
inline double step_amplification(double stiffness, double damping, double reduced_mass, double dt) {
  require_positive("time step", dt);
  require_non_negative("normal damping", damping);
  const double s = std::sqrt(stiffness / reduced_mass) * dt;
  const double two_zeta_s = damping * dt / reduced_mass;
  const double trace = 2.0 - s * s - two_zeta_s, determinant = 1.0 - two_zeta_s;
  const double discriminant = trace * trace - 4.0 * determinant;
  if (discriminant < 0) return std::sqrt(determinant);  // complex pair, |λ|² = det
  const double root = std::sqrt(discriminant);
  return 0.5 * std::max(std::abs(trace + root), std::abs(trace - root));
}

/// Stability limit of a Hertz contact (hertz.hpp) at overlap δ: the law linearised there, a
/// spring κ = (3/2) k_H sqrt(δ) and a dashpot γ_H sqrt(δ), in the linear bound above. κ grows
/// with the overlap, so this is the limit for contacts that stay at or below δ.
inline double hertz_stability_limit(double hertz_stiffness, double hertz_damping,
                                    double reduced_mass, double overlap) {
  require_positive("overlap", overlap);
  require_positive("Hertz stiffness", hertz_stiffness);
  require_non_negative("Hertz damping", hertz_damping);
  const double root = std::sqrt(overlap);
  return stability_limit(1.5 * hertz_stiffness * root, hertz_damping * root, reduced_mass);
}

/// The largest overlap of an undamped head-on Hertz collision at approach speed v: the kinetic
/// energy ½ m* v² stored as (2/5) k_H δ^{5/2}, δ = (5 m* v²/(4 k_H))^{2/5}.
inline double hertz_collision_overlap(double hertz_stiffness, double reduced_mass, double speed) {
  require_positive("Hertz stiffness", hertz_stiffness);
  require_positive("reduced mass", reduced_mass);
  require_non_negative("approach speed", speed);
  return std::pow(5.0 * reduced_mass * speed * speed / (4.0 * hertz_stiffness), 0.4);
}

/// The recommended time step t_c/50 of the stiffest (lightest) pair.
inline double recommended_time_step(double stiffness, double damping, double reduced_mass) {
  return collision_time(stiffness, damping, reduced_mass) / 50.0;
}

}  // namespace granum::contact
