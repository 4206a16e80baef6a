#pragma once
// Minimizer concepts: a policy that relaxes a landscape to a minimum of its energy (SPEC §4).
//
// LandscapeMinimizer<M, L>: M minimises any Landscape L (concepts/landscape.hpp).
//   M::name                      a short name ("fire2", "trust-region", ...)
//   M::needs                     what it asks of the landscape: requirement::forces (FIRE),
//                                requirement::energy (line searches: an EnergyLandscape),
//                                requirement::hessian (Hessian-vector products: a HessianLandscape)
//   m.run(l, criteria)           minimises l in place; returns a minimize_result
//
// Minimizer<M, Sys>: M minimises the particle landscape of Sys at fixed box
// (minimize::landscape<Sys>, minimize/landscape.hpp), and Sys provides what M::needs:
// ForceSystem, EnergySystem or HessianSystem. A minimiser that needs more than a system offers is
// refused at compile time (minimize() names the missing part).

#include <concepts>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/system.hpp"
#include "granum/core/convergence.hpp"

namespace granum {

namespace minimize {
enum class requirement { forces, energy, hessian };
template <ForceSystem System>
class landscape;
}  // namespace minimize

/// Whether the system provides what a minimiser of this requirement needs.
template <class Sys, minimize::requirement R>
constexpr bool provides() {
  if constexpr (R == minimize::requirement::hessian) {
    return HessianSystem<Sys>;
  } else if constexpr (R == minimize::requirement::energy) {
    return EnergySystem<Sys>;
  } else {
    return ForceSystem<Sys>;
  }
}

template <class M, class L>
concept LandscapeMinimizer = Landscape<L> && requires(const M& m, L& l, const convergence& c) {
  { M::name } -> std::convertible_to<const char*>;
  { M::needs } -> std::convertible_to<minimize::requirement>;
  { m.run(l, c) } -> std::same_as<minimize_result>;
};

template <class M, class Sys>
concept Minimizer = ForceSystem<Sys> && requires {
  { M::needs } -> std::convertible_to<minimize::requirement>;
  requires provides<Sys, M::needs>();
} && LandscapeMinimizer<M, minimize::landscape<Sys>>;

}  // namespace granum
