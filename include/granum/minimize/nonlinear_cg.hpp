#pragma once
// Nonlinear conjugate gradient, Polak–Ribière+ (Polak & Ribière, Rev. Fr. Inform. Rech. Oper.
// 3, 35 (1969); the "+" of Gilbert & Nocedal, SIAM J. Optim. 2, 21 (1992),
// doi:10.1137/0802003; Nocedal & Wright, Numerical Optimization, 2nd ed., §5.2):
//   d₀ = r₀,  x_{k+1} = x_k + α_k d_k,
//   β_{k+1} = max(0, r_{k+1}·(r_{k+1} − r_k) / |r_k|²),  d_{k+1} = r_{k+1} + β_{k+1} d_k,
// with r = F = −∇E. Restarts (β = 0): Powell's test |r_{k+1}·r_k| ≥ 0.1 |r_{k+1}|², and d = r
// whenever d is not a descent direction. The step along d starts from the quadratic model,
// α = r·d / dᵀH d (one Hessian-vector product; for laws without φ'' a secant on the directional
// derivative, one extra force evaluation), capped so that no particle moves more than max_move
// (0.1 r_min), then backtracks (Armijo, c₁ = 1e-4; the decrease by the trapezoid rule once
// the energy difference is round-off, as in gradient_descent). On a quadratic the error falls by
// (√κ − 1)/(√κ + 1) per step.

#include <cmath>
#include <limits>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/common.hpp"

namespace granum::minimize {

struct nonlinear_cg_parameters {
  double max_move_fraction = 0.1;  ///< largest particle move per step, in r_min
  double restart_threshold = 0.1;  ///< Powell: restart when |r_{k+1}·r_k| ≥ this |r_{k+1}|²
  std::size_t max_halvings = 40;
};

struct nonlinear_cg {
  static constexpr const char* name = "cg";
  static constexpr requirement needs = requirement::energy;
  static constexpr bool uses_curvature = true;  ///< takes the quadratic-model step when it can
  nonlinear_cg_parameters parameters{};

  template <EnergyLandscape L>
  minimize_result run(L& l, const convergence& c) const {
    constexpr int D = L::dimension;
    using namespace detail;
    minimize_result r = start_result(name, c);
    require_positive("CG max move fraction", parameters.max_move_fraction);
    const Eigen::Index n = Eigen::Index(l.size());
    const double max_move = parameters.max_move_fraction * l.min_radius();
    field<D> d(D, n), hd(D, n), previous_force(D, n);
    const energy_tracking tracking(l, true);  // its steps compare energies
    if (converged_at_start(l, c, r)) return r;
    double previous_energy = std::numeric_limits<double>::quiet_NaN();
    d = l.force();
    double last_alpha = 0;
    for (std::size_t it = 1; it <= c.max_iterations; ++it) {
      double slope = dot(l.force(), d);  // −dE/dα at α = 0
      if (!(slope > 0)) {
        d = l.force();
        slope = d.squaredNorm();
      }
      const double cap = max_move / max_norm(d);
      double alpha = cap;
      if constexpr (L::has_hessian) {
        l.hessian_vector(d, hd);
        alpha = capped_model_step(slope, dot(d, hd), cap);
      } else {
        // secant on the directional derivative between α = 0 and a probe
        const double probe = last_alpha > 0 ? std::min(last_alpha, cap) : 1e-3 * cap;
        l.trial(d, probe);
        const double slope_probe = dot(l.force(), d);
        l.reject(d, probe);
        if (slope - slope_probe > 0) alpha = std::min(probe * slope / (slope - slope_probe), cap);
      }
      const double e_old = l.energy();
      previous_force = l.force();
      r.iterations = it;
      if (!armijo_backtrack(l, d, slope, alpha, parameters.max_halvings)) {
        close_without_descent(r, l, c, previous_energy, ": the line search found no descent after ",
                              parameters.max_halvings);
        return r;
      }
      last_alpha = alpha;
      if (converged_after(l, it, c, e_old, r)) return r;
      previous_energy = e_old;
      const field<D>& f = l.force();
      const double ff = f.squaredNorm();
      const double fold = previous_force.squaredNorm();
      const double cross = dot(f, previous_force);
      double beta = std::max(0.0, (ff - cross) / fold);
      if (std::abs(cross) >= parameters.restart_threshold * ff) beta = 0;
      d = f + beta * d;
      if (!(dot(d, f) > 0)) d = f;
    }
    close(r, l, run_status::not_converged,
          limit_message(name, r.iterations, r.residual, c.tolerance));
    return r;
  }
};

}  // namespace granum::minimize
