#pragma once
// Gradient descent with the quadratic-model step (the seed's first solver; Cauchy, C. R. Acad.
// Sci. 25, 536 (1847)): x ← x + α r with r = F = −∇E and
//   α = rᵀr / rᵀH r,
// the exact minimiser along r of the local quadratic model. Safeguards: where rᵀHr ≤ 0 (away
// from a minimum the −f/d terms make H indefinite) the step starts at max_move/max_k |r_k|; every
// step is capped so that no particle moves more than max_move (default 0.1 r_min); a step is
// accepted only if E decreases enough (Armijo, c₁ = 1e-4), the decrease measured by the trapezoid
// rule −½ α (F(x) + F(x + αr))·r once the energy difference is round-off; otherwise α is halved. On
// a quadratic the error falls by (κ(H) − 1)/(κ(H) + 1) per step, so this is the slow reference, not
// the fast path.

#include <cmath>
#include <limits>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/common.hpp"

namespace granum::minimize {

struct gradient_descent_parameters {
  double max_move_fraction = 0.1;  ///< largest particle move per step, in r_min
  std::size_t max_halvings = 40;   ///< step halvings before the line search gives up
};

struct gradient_descent {
  static constexpr const char* name = "gradient-descent";
  static constexpr requirement needs = requirement::hessian;
  gradient_descent_parameters parameters{};

  template <HessianLandscape L>
  minimize_result run(L& l, const convergence& c) const {
    constexpr int D = L::dimension;
    using namespace detail;
    minimize_result r = start_result(name, c);
    require_positive("gradient descent max move fraction", parameters.max_move_fraction);
    const Eigen::Index n = Eigen::Index(l.size());
    const double max_move = parameters.max_move_fraction * l.min_radius();
    field<D> step(D, n), hr(D, n);
    const energy_tracking tracking(l, true);  // its steps compare energies
    if (converged_at_start(l, c, r)) return r;
    double previous_energy = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t it = 1; it <= c.max_iterations; ++it) {
      step = l.force();
      l.hessian_vector(step, hr);
      const double rr = step.squaredNorm();  // the slope −dE/dα along r
      double alpha = capped_model_step(rr, dot(step, hr), max_move / max_norm(step));
      const double e_old = l.energy();
      r.iterations = it;
      if (!armijo_backtrack(l, step, rr, alpha, parameters.max_halvings)) {
        close_without_descent(r, l, c, previous_energy, ": no descent along the force after ",
                              parameters.max_halvings);
        return r;
      }
      if (converged_after(l, it, c, e_old, r)) return r;
      previous_energy = e_old;
    }
    close(r, l, run_status::not_converged,
          limit_message(name, r.iterations, r.residual, c.tolerance));
    return r;
  }
};

}  // namespace granum::minimize
