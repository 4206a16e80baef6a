#pragma once
// Hertzian normal contact with viscoelastic damping (Kuwabara & Kono, Jpn. J. Appl. Phys. 26,
// 1230 (1987), doi:10.1143/JJAP.26.1230; the δ^{1/2} damping of Brilliantov et al., PRE 53, 5382
// (1996), doi:10.1103/PhysRevE.53.5382):
//
//   f_n = k_H δ^{3/2} + γ_n δ^{1/2} δ̇,      φ(δ) = (2/5) k_H δ^{5/2},      κ = (3/2) k_H δ^{1/2}.
//
// k_H is a pair constant here (the O'Hern et al. 2003 form with α = 5/2); for physical spheres
// k_H = (4/3) E* sqrt(R*) (see hertz_stiffness()).

#include <cmath>

#include "granum/contact/normal_contact.hpp"
#include "granum/core/error.hpp"

namespace granum::contact {

template <Scalar S>
struct hertz {
  using scalar_type = S;
  using history_type = no_history;
  static constexpr bool is_dissipative = true;

  S normal_stiffness;  ///< k_H [N/m^{3/2}]
  S normal_damping;    ///< γ_n [N s/m^{3/2}]

  hertz(S stiffness, S damping = S(0)) : normal_stiffness(stiffness), normal_damping(damping) {
    require_positive("Hertz stiffness", stiffness);
    require_non_negative("Hertz damping", damping);
  }

  S normal_force(const normal_contact<S>& c) const noexcept {
    const S root = std::sqrt(c.overlap);
    return root * (normal_stiffness * c.overlap + normal_damping * c.overlap_rate);
  }
  S elastic_force(const normal_contact<S>& c) const noexcept {
    return normal_stiffness * c.overlap * std::sqrt(c.overlap);
  }
  S energy(const normal_contact<S>& c) const noexcept {
    return S(0.4) * normal_stiffness * c.overlap * c.overlap * std::sqrt(c.overlap);
  }
  S stiffness(const normal_contact<S>& c) const noexcept {
    return S(1.5) * normal_stiffness * std::sqrt(c.overlap);
  }
};

/// k_H = (4/3) E* sqrt(R*) for spheres of effective modulus E* and effective radius R*.
inline double hertz_stiffness(double effective_modulus, double effective_radius) {
  require_positive("effective modulus", effective_modulus);
  require_positive("effective radius", effective_radius);
  return 4.0 / 3.0 * effective_modulus * std::sqrt(effective_radius);
}

}  // namespace granum::contact
