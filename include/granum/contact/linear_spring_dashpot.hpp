#pragma once
// Linear spring-dashpot normal contact (the seed's law; Cundall & Strack, Géotechnique 29, 47
// (1979), doi:10.1680/geot.1979.29.1.47):
//
//   f_n = k δ + γ_n δ̇,        φ(δ) = k δ²/2,        κ = φ''(δ) = k,
//
// with δ = r_i + r_j − d the overlap and δ̇ its rate (positive while the disks approach). The
// force is not clipped at zero, so the analytic contact time and restitution of a linear damped
// oscillator hold exactly (see contact/collision.hpp).

#include "granum/contact/normal_contact.hpp"
#include "granum/core/error.hpp"

namespace granum::contact {

template <Scalar S>
struct linear_spring_dashpot {
  using scalar_type = S;
  using history_type = no_history;
  static constexpr bool is_dissipative = true;

  S normal_stiffness;  ///< k [N/m]
  S normal_damping;    ///< γ_n [N s/m]

  linear_spring_dashpot(S stiffness, S damping = S(0))
      : normal_stiffness(stiffness), normal_damping(damping) {
    require_positive("normal stiffness", stiffness);
    require_non_negative("normal damping", damping);
  }

  /// Total repulsive normal force (spring + dashpot).
  S normal_force(const normal_contact<S>& c) const noexcept {
    return normal_stiffness * c.overlap + normal_damping * c.overlap_rate;
  }
  /// Conservative part φ'(δ).
  S elastic_force(const normal_contact<S>& c) const noexcept {
    return normal_stiffness * c.overlap;
  }
  /// φ(δ) = k δ²/2.
  S energy(const normal_contact<S>& c) const noexcept {
    return S(0.5) * normal_stiffness * c.overlap * c.overlap;
  }
  /// κ = φ''(δ) = k.
  S stiffness(const normal_contact<S>&) const noexcept { return normal_stiffness; }
  /// The spring constant that bounds the stable time step (ω₀ = sqrt(k/m*)).
  S stability_stiffness() const noexcept { return normal_stiffness; }
};

}  // namespace granum::contact
