#pragma once
// Which stresses and strains the model's σ^h, τ, ε_v, γ are (reference: solvers_and_model.md §B3).
//
// The seed never defines them in components. A convention fixes three choices; all of them are
// compression positive, with logarithmic strains ε_aa = −ln(L_a/L_a0) (SPEC §3) — the model needs
// that sign: with τ and γ of opposite sign conventions G and S change sign.
//
//   σ^h = c_σ (σ_xx + σ_yy),  τ = ±c_σ (σ_yy − σ_xx)
//   ε_v = c_ε (ε_xx + ε_yy),  γ = ±c_ε (ε_yy − ε_xx)      (the same ± for τ and γ)
//
// granum's own convention (SPEC §3) is c_σ = 1/2, c_ε = 1, + (y minus x), so that the first
// half-cycle of the seed's wall law (L_x grows, y is compressed) has γ > 0 and τ > 0. It is row 1
// of the reference's table; rows 2 and 3 halve the strains or double the stresses:
//
//   | σ^h, τ              | ε_v, γ               | 2B (isotropic elastic) | 2G  |
//   | (σ_xx ± σ_yy)/2     | ε_xx ± ε_yy          | K                      | μ   | granum_convention
//   | (σ_xx ± σ_yy)/2     | (ε_xx ± ε_yy)/2      | 2K                     | 2μ  |
//   half_strain_convention | σ_xx ± σ_yy         | ε_xx ± ε_yy          | 2K                     |
//   2μ  |   sum_convention
//
// with K = λ + μ the 2D bulk modulus of Lamé constants λ, μ. Going from convention 1 to
// convention 2 with stress ratio a = c_σ2/c_σ1 and strain ratio c = c_ε2/c_ε1 maps
//   σ^h_steady, σ^h_0, τ_0 → a (·);  B, G, A_max, A_0 → (a/c)(·);  β_A, β_p → (·)/c;  s_max →
//   s_max,
// and flipping the axis order (τ, γ → −τ, −γ) maps τ_0 → −τ_0, A_0 → −A_0 and leaves the rest:
// the model's equations are invariant under these maps (tested), so a fit cannot tell conventions
// apart and the convention must be stated with the numbers.

#include <string>

#include "granum/core/error.hpp"

namespace granum::model {

namespace detail {
using granum::detail::concat;
}  // namespace detail

struct convention {
  double stress_factor = 0.5;  ///< c_σ: σ^h = c_σ (σ_xx + σ_yy)
  double strain_factor = 1.0;  ///< c_ε: γ = ±c_ε (ε_yy − ε_xx)
  bool y_minus_x = true;  ///< τ = c_σ(σ_yy − σ_xx), γ = c_ε(ε_yy − ε_xx); false: x minus y

  /// A readable statement of the definitions, for output files.
  std::string describe() const {
    const char* stress_pair = y_minus_x ? "(sigma_yy - sigma_xx)" : "(sigma_xx - sigma_yy)";
    const char* strain_pair = y_minus_x ? "(eps_yy - eps_xx)" : "(eps_xx - eps_yy)";
    return detail::concat(
        "sigma_h = ", stress_factor, " (sigma_xx + sigma_yy), tau = ", stress_factor, " ",
        stress_pair, ", eps_v = ", strain_factor, " (eps_xx + eps_yy), gamma = ", strain_factor,
        " ", strain_pair, "; compression positive, eps_aa = -ln(L_a/L_a0)");
  }
  bool operator==(const convention&) const = default;
};

/// SPEC §3: σ^h = (σ_xx+σ_yy)/2, τ = (σ_yy−σ_xx)/2, ε_v = ε_xx+ε_yy, γ = ε_yy−ε_xx.
inline convention granum_convention() {
  return {0.5, 1.0, true};
}
/// Row 2 of §B3: strains halved, ε_v = (ε_xx+ε_yy)/2, γ = (ε_yy−ε_xx)/2.
inline convention half_strain_convention() {
  return {0.5, 0.5, true};
}
/// Row 3 of §B3: stresses not halved, σ^h = σ_xx+σ_yy, τ = σ_yy−σ_xx.
inline convention sum_convention() {
  return {1.0, 1.0, true};
}

namespace detail {
inline void check_convention(const convention& c) {
  require_positive("convention stress factor", c.stress_factor);
  require_positive("convention strain factor", c.strain_factor);
}
}  // namespace detail

}  // namespace granum::model
