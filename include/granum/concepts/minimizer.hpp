#pragma once
// Minimizer concept: a policy that relaxes a system's particles to a minimum of its energy at
// fixed box (SPEC §4).
//
// Minimizer<M, Sys>:
//   M::name                      a short name ("fire2", "trust-region", ...)
//   M::needs                     what it asks of the system: requirement::forces (FIRE),
//                                requirement::energy (line searches), requirement::hessian
//                                (Hessian-vector products: Newton, quadratic-model steps)
//   m.run(landscape, criteria)   minimises the landscape of Sys; returns a minimize_result
// Sys must provide what M::needs: ForceSystem, EnergySystem or HessianSystem. A minimiser that
// needs more than a system offers is refused at compile time (minimize() names the missing part).

#include <concepts>

#include "granum/concepts/system.hpp"
#include "granum/minimize/convergence.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum {

namespace minimize {
enum class requirement { forces, energy, hessian };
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

template <class M, class Sys>
concept Minimizer = ForceSystem<Sys> &&
    requires(const M& m, minimize::landscape<Sys>& l, const minimize::convergence& c) {
  { M::name } -> std::convertible_to<const char*>;
  { M::needs } -> std::convertible_to<minimize::requirement>;
  requires provides<Sys, M::needs>();
  { m.run(l, c) } -> std::same_as<minimize::minimize_result>;
};

}  // namespace granum
