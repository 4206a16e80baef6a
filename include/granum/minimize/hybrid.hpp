#pragma once
// FIRE through the plastic event, Newton to finish (`fire-newton`).
//
// Between contact changes the energy of a harmonic packing is quadratic and the trust region's
// Newton steps converge in a few iterations; while contacts open and close (a plastic event, or
// the force imbalance just after an affine strain step) the Hessian of the current contacts
// predicts nothing beyond them, the trust region shrinks to steps of a few nanometres and spends
// hundreds of outer iterations there. FIRE is indifferent to contact changes but converges only
// linearly. The hybrid runs FIRE until the relative residual max|F_i|/f̄ falls below `handover`,
// then the trust region to the criteria with at most `newton_iterations` outer iterations; if the
// trust region has not converged by then, FIRE resumes with a handover `retry_factor` times
// smaller, and so on; once the handover is below the criteria's tolerance FIRE finishes alone.
// iterations counts both phases' (FIRE steps and trust-region outer iterations).

#include <algorithm>
#include <cstddef>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/common.hpp"
#include "granum/minimize/fire.hpp"
#include "granum/minimize/trust_region.hpp"

namespace granum::minimize {

struct fire_newton {
  static constexpr const char* name = "fire-newton";
  static constexpr requirement needs = requirement::hessian;
  fire through{};          ///< the first phase
  trust_region finish = capped();  ///< the second
  double handover = 1e-4;  ///< max|F_i|/f̄ at which the trust region takes over
  std::size_t newton_iterations = 30;  ///< trust-region outer iterations before FIRE resumes
  double retry_factor = 1e-2;          ///< the next handover, in the last one

  /// The trust region of the second phase: inner CG capped at 500 products per subproblem (past
  /// an event the Hessian may be nearly singular and CG would run to its D N limit).
  static trust_region capped() {
    trust_region t;
    t.parameters.max_inner_iterations = 500;
    return t;
  }

  template <HessianLandscape L>
  minimize_result run(L& l, const convergence& c) const {
    using namespace detail;
    require_positive("fire-newton handover", handover);
    if (!(retry_factor > 0 && retry_factor < 1))
      throw invalid_input(granum::detail::concat(
          "fire-newton retry factor must be in (0, 1), got ", retry_factor));
    if (newton_iterations == 0)
      throw invalid_input("fire-newton needs at least one trust-region iteration per phase");
    minimize_result total = start_result(name, c);
    std::size_t used = 0;
    auto phase = [&](const auto& solver, const convergence& criteria) {
      convergence limited = criteria;
      limited.max_iterations = std::min(criteria.max_iterations, c.max_iterations - used);
      minimize_result r = solver.run(l, limited);
      used += r.iterations;
      r.solver = name;
      r.iterations = used;
      return r;
    };
    double target = handover;
    for (;;) {
      if (target <= c.tolerance || c.test != criterion::relative_force) {
        total = phase(through, c);  // FIRE alone to the criteria
        break;
      }
      const minimize_result fired = phase(through, convergence::relative(target));
      if (used >= c.max_iterations) {
        total = fired;
        break;
      }
      convergence newton = c;
      newton.max_iterations = std::min(c.max_iterations - used, newton_iterations);
      const minimize_result r = phase(finish, newton);
      total = r;
      if (r.converged() || used >= c.max_iterations) break;
      target *= retry_factor;
    }
    if (!total.converged() && used >= c.max_iterations)
      total.message = limit_message(name, used, total.residual, c.tolerance);
    return total;
  }
};

}  // namespace granum::minimize
