#pragma once
// L-BFGS (Liu & Nocedal, Math. Program. 45, 503 (1989), doi:10.1007/BF01589116) through LBFGSpp
// (header-only on Eigen, MIT; Debian liblbfgspp-dev). Compiled only when <LBFGS.h> is found:
// granum::minimize::lbfgs_available says whether it was.
//
// How LBFGSpp is adapted to granular energies (its caveats, reference/solvers_and_model.md §A5):
// - variables are displacements from the start in units of ℓ = max_move (0.1 r_min by default),
//   so the first step (LBFGSpp takes a unit step along −ĝ) moves the packing by ℓ, not by 1 m;
// - LBFGSpp's own gradient test (|g| ≤ max(ε, ε_rel |x|)) is switched off; granum's criterion is
//   checked at every evaluation and ends the solve;
// - near convergence the energy change is round-off and the Armijo test of the line search fails
//   (LBFGSpp throws). The solve then restarts from the current point with the energy replaced by
//   its trapezoid estimate along the straight path from the restart point x₀,
//   Ẽ(x) = E(x₀) − ½ (F(x₀) + F(x))·(x − x₀), exact for a quadratic and free of the cancellation
//   in E(x) − E(x₀); it restarts every restart_interval iterations so that x stays near x₀.
// LBFGSpp does not report its iterations when granum's criterion ends a solve from inside the
// objective, so minimize_result::iterations counts objective evaluations for this solver.

#include <cmath>
#include <limits>
#include <stdexcept>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/common.hpp"

#if __has_include(<LBFGS.h>)
#include <LBFGS.h>
#define GRANUM_HAS_LBFGSPP 1
#else
#define GRANUM_HAS_LBFGSPP 0
#endif

namespace granum::minimize {

inline constexpr bool lbfgs_available = GRANUM_HAS_LBFGSPP;

struct lbfgs_parameters {
  int memory = 6;                      ///< m, correction pairs kept (LBFGSpp's default)
  double max_move_fraction = 0.1;      ///< ℓ in r_min
  std::size_t restart_interval = 200;  ///< iterations per solve in the trapezoid-energy mode
  std::size_t max_restarts = 10000;
};

#if GRANUM_HAS_LBFGSPP

struct lbfgs {
  static constexpr const char* name = "lbfgs";
  static constexpr requirement needs = requirement::energy;
  lbfgs_parameters parameters{};

  template <EnergyLandscape L>
  minimize_result run(L& l, const convergence& c) const {
    constexpr int D = L::dimension;
    using namespace detail;
    minimize_result r = start_result(name, c);
    const Eigen::Index n = Eigen::Index(l.size());
    const Eigen::Index size = D * n;
    const double unit = parameters.max_move_fraction * l.min_radius();
    const energy_tracking tracking(l, true);  // its steps compare energies
    if (converged_at_start(l, c, r)) return r;
    const double previous_energy = std::numeric_limits<double>::quiet_NaN();
    struct done {};  // thrown from the objective when granum's criterion holds
    field<D> delta(D, n), anchor_force(D, n);
    Eigen::VectorXd applied(size);
    double anchor_energy = 0;
    bool trapezoid = false;
    std::size_t iterations = 0;
    auto objective = [&](const Eigen::VectorXd& y, Eigen::VectorXd& gradient) -> double {
      Eigen::Map<Eigen::VectorXd>(delta.data(), size) = unit * (y - applied);
      applied = y;
      l.move(delta, 1.0);
      const double last = l.energy();
      l.evaluate();
      if (converged(l, c, last, r)) throw done{};
      if (!std::isfinite(l.max_force())) throw std::runtime_error("non-finite forces");
      const auto& f = l.force();
      gradient = -unit * Eigen::Map<const Eigen::VectorXd>(f.data(), size);
      if (!trapezoid) return l.energy();
      const double work = 0.5 * unit *
                          (Eigen::Map<const Eigen::VectorXd>(anchor_force.data(), size) +
                           Eigen::Map<const Eigen::VectorXd>(f.data(), size))
                              .dot(y);
      return anchor_energy - work;
    };
    LBFGSpp::LBFGSParam<double> param;
    param.m = parameters.memory;
    param.epsilon = 0;
    param.epsilon_rel = 0;
    param.max_linesearch = 40;
    std::size_t restarts = 0;
    std::string last_failure;
    while (iterations < c.max_iterations) {
      param.max_iterations = int(std::min<std::size_t>(
          trapezoid ? parameters.restart_interval : c.max_iterations - iterations,
          c.max_iterations - iterations));
      LBFGSpp::LBFGSSolver<double> solver(param);
      Eigen::VectorXd y = Eigen::VectorXd::Zero(size);
      applied.setZero();
      anchor_force = l.force();
      anchor_energy = l.energy();
      double fx = 0;
      try {
        iterations += std::size_t(solver.minimize(objective, y, fx));
      } catch (const done&) {
        r.iterations = l.force_evaluations();
        std::string message = std::move(r.message);
        close(r, l, run_status::converged, std::move(message));
        return r;
      } catch (const std::exception& e) {
        last_failure = e.what();
        trapezoid = true;
        ++iterations;
      }
      if (++restarts > parameters.max_restarts) break;
    }
    r.iterations = l.force_evaluations();
    converged(l, c, previous_energy, r);
    close(r, l, run_status::not_converged,
          granum::detail::concat(limit_message(name, iterations, r.residual, c.tolerance),
                                 last_failure.empty() ? "" : " (last line-search failure: ",
                                 last_failure, last_failure.empty() ? "" : ")"));
    return r;
  }
};

#endif

}  // namespace granum::minimize
