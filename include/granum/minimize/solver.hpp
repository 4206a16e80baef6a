#pragma once
// A minimiser chosen at run time (for programs with a --solver flag): a std::variant over the
// closed set of granum's minimisers, and minimize() over it. A solver that needs more than the
// system offers is refused with invalid_input here (the typed minimize() refuses it at compile
// time).
//
//   auto solver = granum::minimize::make_minimizer("trust-region");
//   auto result = granum::minimize::minimize(sys, p, solver, {});

#include <string>
#include <string_view>
#include <type_traits>
#include <variant>

#include "granum/core/error.hpp"
#include "granum/minimize/driver.hpp"
#include "granum/minimize/fire.hpp"
#include "granum/minimize/gradient_descent.hpp"
#include "granum/minimize/hybrid.hpp"
#include "granum/minimize/lbfgs.hpp"
#include "granum/minimize/nonlinear_cg.hpp"
#include "granum/minimize/trust_region.hpp"

namespace granum::minimize {

using any_minimizer = std::variant<fire2, fire, nonlinear_cg, trust_region, fire_newton,
                                   gradient_descent
#if GRANUM_HAS_LBFGSPP
                                   ,
                                   lbfgs
#endif
                                   >;

/// The names make_minimizer accepts, separated by '|'.
inline const char* minimizer_names() {
#if GRANUM_HAS_LBFGSPP
  return "fire|fire2|cg|trust-region|fire-newton|gradient-descent|lbfgs";
#else
  return "fire|fire2|cg|trust-region|fire-newton|gradient-descent";
#endif
}

/// A minimiser with its published defaults, by name (see minimizer_names()); the solvers with
/// Newton steps take the preconditioner of their inner CG.
inline any_minimizer make_minimizer(std::string_view name,
                                    preconditioner_kind preconditioner =
                                        trust_region_parameters{}.preconditioner) {
  if (name == "fire") return fire{};
  if (name == "fire2") return fire2{};
  if (name == "cg") return nonlinear_cg{};
  if (name == "trust-region") {
    trust_region t;
    t.parameters.preconditioner = preconditioner;
    return t;
  }
  if (name == "fire-newton") {
    fire_newton h;
    h.finish.parameters.preconditioner = preconditioner;
    return h;
  }
  if (name == "gradient-descent") return gradient_descent{};
#if GRANUM_HAS_LBFGSPP
  if (name == "lbfgs") return lbfgs{};
#else
  if (name == "lbfgs") {
    throw invalid_input(
        "lbfgs: granum was built without LBFGSpp (<LBFGS.h>; Debian liblbfgspp-dev)");
  }
#endif
  throw invalid_input(granum::detail::concat("unknown minimiser '", name, "'; expected one of ",
                                             minimizer_names()));
}

/// The parameters of a minimiser's FIRE dynamics (fire, fire2, fire-newton's FIRE phase), or
/// nullptr for a minimiser without FIRE steps.
inline fire_parameters* fire_parameters_of(any_minimizer& m) {
  return std::visit(
      [](auto& solver) -> fire_parameters* {
        using M = std::decay_t<decltype(solver)>;
        if constexpr (std::is_same_v<M, fire_newton>)
          return &solver.through.parameters;
        else if constexpr (std::is_same_v<M, fire> || std::is_same_v<M, fire2>)
          return &solver.parameters;
        else
          return nullptr;
      },
      m);
}

/// Sets the masses of a minimiser's FIRE dynamics; a minimiser without FIRE steps is left as it is.
inline void set_fire_masses(any_minimizer& m, fire_masses masses) {
  if (fire_parameters* p = fire_parameters_of(m)) p->masses = masses;
}

inline const char* name(const any_minimizer& m) {
  return std::visit([](const auto& s) { return std::decay_t<decltype(s)>::name; }, m);
}

template <ForceSystem System>
minimize_result minimize(System& sys, typename System::particles_type& p, const any_minimizer& m,
                         const convergence& criteria = {}) {
  return std::visit(
      [&](const auto& solver) -> minimize_result {
        using M = std::decay_t<decltype(solver)>;
        if constexpr (Minimizer<M, System>) {
          return minimize(sys, p, solver, criteria);
        } else {
          throw invalid_input(granum::detail::concat(
              M::name, " needs ",
              M::needs == requirement::hessian ? "Hessian-vector products" : "an energy",
              ", which this system's contact law does not provide"));
        }
      },
      m);
}

}  // namespace granum::minimize
