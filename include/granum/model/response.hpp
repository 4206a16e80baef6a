#pragma once
// Control modes: which two of (δε_v, δγ, δσ^h, δτ) a path prescribes; the other two follow from
// the 2×2 system of eq. 3 (reference: solvers_and_model.md §B5).
//
// For a loading direction s = sign(δγ), the law (parameters.hpp) is linear in u = (δε_v, δγ):
//   δσ^h = 2B δε_v + (A S_s + s β_p (σ^h_steady − σ^h)) δγ,     δτ = A δε_v + 2G S_s δγ,
// so each prescribed quantity is one linear equation in u. When δγ is prescribed s is known (the
// default isochoric pure shear δε_v = 0 and the isobaric δσ^h = 0 are of this kind). Otherwise both
// directions are tried and the one whose δγ has the assumed sign is kept; if both are consistent
// (a softening state) the caller's hint decides, and if neither is the prescribed stress increment
// is not reachable from this state (beyond the limit S = 0).

#include <cmath>
#include <string>

#include "granum/core/error.hpp"
#include "granum/model/concepts.hpp"

namespace granum::model {

enum class quantity { volumetric_strain, shear_strain, pressure, shear_stress };

inline const char* to_string(quantity q) {
  switch (q) {
    case quantity::volumetric_strain:
      return "volumetric strain eps_v";
    case quantity::shear_strain:
      return "shear strain gamma";
    case quantity::pressure:
      return "pressure sigma_h";
    case quantity::shear_stress:
      return "shear stress tau";
  }
  return "unknown quantity";
}

/// The two prescribed quantities of a path.
struct control {
  quantity first = quantity::volumetric_strain;
  quantity second = quantity::shear_strain;
  bool prescribes(quantity q) const { return first == q || second == q; }
  bool operator==(const control&) const = default;
};

/// Isochoric pure shear: δε_v = 0 and δγ given (the seed's deformation; B never enters).
inline control isochoric() {
  return {quantity::volumetric_strain, quantity::shear_strain};
}
/// Isobaric shear: δσ^h = 0 and δγ given (needs B).
inline control isobaric() {
  return {quantity::pressure, quantity::shear_strain};
}

/// The full increment of the model for one prescribed pair.
struct increment {
  double volumetric_strain = 0;
  double shear_strain = 0;
  double pressure = 0;
  double shear_stress = 0;
  double anisotropy = 0;
};

namespace detail {

inline void check_control(const control& c) {
  if (c.first == c.second) {
    throw invalid_input(concat("a control mode prescribes two different quantities, got ",
                               to_string(c.first), " twice"));
  }
}

/// Coefficients of quantity q as a linear form in (δε_v, δγ) for direction s.
inline void row_of(quantity q, const tangent& t, double s, double& a, double& b) {
  switch (q) {
    case quantity::volumetric_strain:
      a = 1, b = 0;
      return;
    case quantity::shear_strain:
      a = 0, b = 1;
      return;
    case quantity::pressure:
      a = t.bulk, b = t.anisotropy * t.stress_anisotropy + s * t.pressure_drift;
      return;
    case quantity::shear_stress:
      a = t.anisotropy, b = t.shear * t.stress_anisotropy;
      return;
  }
}

/// The increment for direction s; `solved` is false if the 2×2 system is singular.
inline increment respond_in_direction(tangent t, double s, const control& c, double first,
                                      double second, bool& solved) {
  increment out;
  solved = true;
  // An unknown B multiplies a prescribed δε_v = 0 only: it drops out.
  if (std::isnan(t.bulk) && c.prescribes(quantity::volumetric_strain) &&
      (c.first == quantity::volumetric_strain ? first : second) == 0) {
    t.bulk = 0;
  }
  double a0 = 0, b0 = 0, a1 = 0, b1 = 0;
  row_of(c.first, t, s, a0, b0);
  row_of(c.second, t, s, a1, b1);
  double dev, dgamma;
  if (c.prescribes(quantity::volumetric_strain) && c.prescribes(quantity::shear_strain)) {
    dev = c.first == quantity::volumetric_strain ? first : second;
    dgamma = c.first == quantity::shear_strain ? first : second;
  } else {
    if (std::isnan(a0) || std::isnan(a1)) {
      throw invalid_input(concat("the bulk modulus B is needed to prescribe ", to_string(c.first),
                                 " and ", to_string(c.second),
                                 " (only paths with delta eps_v = 0 can do without it)"));
    }
    const double det = a0 * b1 - a1 * b0;
    const double scale = (std::abs(a0) + std::abs(b0)) * (std::abs(a1) + std::abs(b1));
    if (!(std::abs(det) > 1e-14 * scale)) {
      solved = false;
      return out;
    }
    dev = (first * b1 - second * b0) / det;
    dgamma = (a0 * second - a1 * first) / det;
  }
  if (std::isnan(t.bulk)) {
    throw invalid_input(concat("the bulk modulus B is needed: the control mode ",
                               to_string(c.first), " and ", to_string(c.second),
                               " changes the volume"));
  }
  out.volumetric_strain = dev;
  out.shear_strain = dgamma;
  out.pressure = (dev != 0 ? t.bulk * dev : 0.0) + t.anisotropy * t.stress_anisotropy * dgamma +
                 t.pressure_drift * std::abs(dgamma);
  out.shear_stress = t.anisotropy * dev + t.shear * t.stress_anisotropy * dgamma;
  out.anisotropy = t.anisotropy_drift * std::abs(dgamma);
  return out;
}

}  // namespace detail

/// The model's increment at state x when `control.first` changes by `first` and `control.second`
/// by `second`. `direction_hint` (±1) decides between two consistent directions when δγ is not
/// prescribed. Homogeneous of degree one in (first, second) for a fixed direction, so it also
/// gives rates along a path parameter.
template <ConstitutiveModel M>
increment respond(const M& model, const state& x, const control& c, double first, double second,
                  int direction_hint = 1) {
  detail::check_control(c);
  bool solved = false;
  if (c.prescribes(quantity::shear_strain)) {
    const double dgamma = c.first == quantity::shear_strain ? first : second;
    const int s = dgamma < 0 ? -1 : 1;
    const increment out =
        detail::respond_in_direction(model.tangent(x, s), s, c, first, second, solved);
    if (!solved) {
      throw run_error(detail::concat("the control mode ", to_string(c.first), " and ",
                                     to_string(c.second), " is singular at sigma_h = ", x.pressure,
                                     ", tau = ", x.shear_stress, ", A = ", x.anisotropy));
    }
    return out;
  }
  increment candidate[2];
  bool consistent[2] = {false, false};
  for (int k = 0; k < 2; ++k) {
    const int s = k == 0 ? 1 : -1;
    candidate[k] = detail::respond_in_direction(model.tangent(x, s), s, c, first, second, solved);
    consistent[k] = solved && candidate[k].shear_strain * s >= 0;
  }
  if (consistent[0] && consistent[1]) return candidate[direction_hint < 0 ? 1 : 0];
  if (consistent[0]) return candidate[0];
  if (consistent[1]) return candidate[1];
  throw run_error(detail::concat("no shear strain increment gives the prescribed ",
                                 to_string(c.first), " and ", to_string(c.second),
                                 " increments at sigma_h = ", x.pressure,
                                 ", tau = ", x.shear_stress, " (beyond the limit stress ratio?)"));
}

}  // namespace granum::model
