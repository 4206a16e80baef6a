#pragma once
// Deformation protocols: box lengths as a function of time (concept DeformationProtocol).
//
// Pure-shear protocols are isochoric: in 2D L_x = L_x0 λ(t), L_y = L_y0/λ(t). In 3D the third
// axis stays fixed (plane strain) by default; third_axis::shares spreads the compensation over
// y and z (L_y = L_y0/sqrt λ, L_z = L_z0/sqrt λ). The stretch λ(t) is one of
//   one_sided_cosine   λ = 1 + g (1 − cos(π t/T_half))   the seed's wall law (SPEC §2); one cycle
//                                                        is 2 T_half, L_x ≥ L_x0 throughout
//   symmetric_sine     λ = 1 + g sin(2π t/T)             a cycle symmetric about the start
//   linear_ramp        λ = 1 + g min(t, T)/T             once (LAMMPS fix deform x scale, y volume)
// With SPEC §3's convention (γ = ε_yy − ε_xx = 2 ln λ), the one-sided cycle peaks at
// γ = 2 ln(1 + 2g) ≈ 4g and the symmetric one swings between ±2 ln(1 + g).
//
// Chosen at run time (a program's --profile flag): stretch_profile names one, any_stretch holds
// it (make_stretch), and peak_rate_factor gives T max|dγ/dt| of each.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string_view>
#include <utility>
#include <variant>

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"

namespace granum::boundary {

/// A box that keeps its lengths.
template <int D>
struct fixed_shape {
  vec<double, D> initial_lengths;
  vec<double, D> lengths(double) const { return initial_lengths; }
};

enum class third_axis { fixed, shares };

/// λ(t) of the seed's one-sided cosine wall law.
struct one_sided_cosine {
  double amplitude;    ///< g
  double half_period;  ///< T_half = N_t Δt [s]
  double stretch(double t) const {
    return 1.0 + amplitude * (1.0 - std::cos(std::numbers::pi * t / half_period));
  }
  double period() const { return 2.0 * half_period; }
};

/// λ(t) of a symmetric sine cycle.
struct symmetric_sine {
  double amplitude;  ///< g
  double cycle;      ///< T [s]
  double stretch(double t) const {
    return 1.0 + amplitude * std::sin(2.0 * std::numbers::pi * t / cycle);
  }
  double period() const { return cycle; }
};

/// λ(t) of a linear ramp, held at its end value after T.
struct linear_ramp {
  double amplitude;  ///< g: λ(T) = 1 + g
  double duration;   ///< T [s]
  double stretch(double t) const { return 1.0 + amplitude * std::clamp(t / duration, 0.0, 1.0); }
  double period() const { return duration; }
};

enum class stretch_profile { one_sided, symmetric, ramp };

/// "one-sided", "symmetric", "ramp".
inline const char* to_string(stretch_profile p) noexcept {
  switch (p) {
    case stretch_profile::one_sided:
      return "one-sided";
    case stretch_profile::symmetric:
      return "symmetric";
    case stretch_profile::ramp:
      return "ramp";
  }
  return "unknown";
}

/// The profile of a name of to_string; refuses others.
inline stretch_profile stretch_profile_named(std::string_view name) {
  for (auto p : {stretch_profile::one_sided, stretch_profile::symmetric, stretch_profile::ramp})
    if (name == to_string(p)) return p;
  throw invalid_input(detail::concat("unknown stretch profile '", name,
                                     "'; expected one-sided, symmetric or ramp"));
}

/// T max|dγ/dt| of a profile of amplitude g over its period T, with γ = 2 ln λ at small g: the
/// cosine's λ' peaks at g π/T_half = 2π g/T, the sine's at 2π g/T, the ramp's is g/T.
inline double peak_rate_factor(stretch_profile p, double g) noexcept {
  if (p == stretch_profile::ramp) return 2.0 * g;
  return 4.0 * std::numbers::pi * g;
}

/// The peak of |γ| = |2 ln λ| over a cycle: 2 ln(1 + 2g) one-sided, 2 ln(1 + g) otherwise.
inline double peak_shear_strain(stretch_profile p, double g) noexcept {
  return p == stretch_profile::one_sided ? 2 * std::log1p(2 * g) : 2 * std::log1p(g);
}

/// A stretch of a profile chosen at run time.
struct any_stretch {
  std::variant<one_sided_cosine, symmetric_sine, linear_ramp> shape;
  double stretch(double t) const {
    return std::visit([t](const auto& s) { return s.stretch(t); }, shape);
  }
  double period() const {
    return std::visit([](const auto& s) { return s.period(); }, shape);
  }
};

/// The stretch of profile p with amplitude g and one cycle (the ramp: its duration) of `cycle`.
inline any_stretch make_stretch(stretch_profile p, double g, double cycle) {
  switch (p) {
    case stretch_profile::one_sided:
      return {one_sided_cosine{g, 0.5 * cycle}};
    case stretch_profile::symmetric:
      return {symmetric_sine{g, cycle}};
    case stretch_profile::ramp:
      break;
  }
  return {linear_ramp{g, cycle}};
}

/// Isochoric pure shear of a periodic box with stretch λ(t) along x.
template <int D, class Stretch>
struct pure_shear {
  vec<double, D> initial_lengths;
  Stretch shape;
  third_axis third = third_axis::fixed;

  pure_shear(const vec<double, D>& lengths, Stretch s, third_axis t = third_axis::fixed)
      : initial_lengths(lengths), shape(std::move(s)), third(t) {
    for (int a = 0; a < D; ++a) require_positive("initial box length", lengths[a]);
    if (!(shape.period() > 0) || !std::isfinite(shape.period())) {
      throw invalid_input(
          detail::concat("protocol period must be finite and positive, got ", shape.period()));
    }
  }

  vec<double, D> lengths(double t) const {
    const double lambda = shape.stretch(t);
    vec<double, D> l = initial_lengths;
    l[0] *= lambda;
    if constexpr (D == 2) {
      l[1] /= lambda;
    } else {
      if (third == third_axis::fixed) {
        l[1] /= lambda;
      } else {
        const double root = std::sqrt(lambda);
        l[1] /= root;
        l[2] /= root;
      }
    }
    return l;
  }
  double period() const { return shape.period(); }
};

/// Isotropic compression (or expansion) at constant logarithmic rate from L0 to L1 over [0, T],
/// held at L1 afterwards: L(t) = L0 (L1/L0)^{min(t,T)/T}.
template <int D>
struct isotropic_strain {
  vec<double, D> initial_lengths;
  vec<double, D> final_lengths;
  double duration;
  vec<double, D> lengths(double t) const {
    const double s = std::clamp(t / duration, 0.0, 1.0);
    vec<double, D> l;
    for (int a = 0; a < D; ++a)
      l[a] = initial_lengths[a] * std::pow(final_lengths[a] / initial_lengths[a], s);
    return l;
  }
};

/// Any callable t -> box lengths.
template <int D, class Fn>
struct custom_protocol {
  Fn fn;
  vec<double, D> lengths(double t) const { return fn(t); }
};
template <int D, class Fn>
custom_protocol<D, Fn> make_protocol(Fn fn) {
  return {std::move(fn)};
}

}  // namespace granum::boundary
