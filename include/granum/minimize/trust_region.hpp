#pragma once
// Trust-region Newton with the Steihaug–Toint truncated conjugate gradient (the seed's solver;
// Steihaug, SIAM J. Numer. Anal. 20, 626 (1983), doi:10.1137/0720042; Toint, in Sparse Matrices
// and Their Uses (1981); Nocedal & Wright, Numerical Optimization, 2nd ed., Alg. 4.1 and 7.2).
//
// Each outer iteration minimises the model m(s) = gᵀs + ½ sᵀH s (g = ∇E = −F, H the exact
// Hessian, used only through Hessian-vector products) over |s|₂ ≤ Δ by CG from s = 0:
//   r = g, d = −r; per inner step: if dᵀHd ≤ 0 go to the boundary along d (of the two roots of
//   |s + τd| = Δ, the one of lower m); α = rᵀr/dᵀHd; if |s + αd| ≥ Δ go to the boundary
//   (τ ≥ 0); s += αd; r += αHd; stop when |r| ≤ ε; d = −r + (r_newᵀr_new / rᵀr) d.
// (The seed's slides write d_{i+1} = β d_i − r_i and test dᵀHd < 0; the update needs r_{i+1},
// and with exact zero modes the curvature test must be ≤ 0.) The forcing term is
// ε = min(0.5, sqrt(|g|/(f̄ √N))) |g|, the Nocedal–Wright choice made scale-free with the mean
// contact force f̄.
// Preconditioned (parameters.preconditioner: block_jacobi, the default, or cholesky;
// minimize/preconditioner.hpp):
// the CG above with z = M⁻¹r in place of r in the directions and rᵀz in place of rᵀr, and the
// trust region measured in the M-norm, ‖s‖_M ≤ Δ (Conn, Gould & Toint, Alg. 7.5.1); M is scaled
// so that ‖s‖_M is in metres.
// The step is judged by q = (E(x) − E(x + s)) / (−m(s)). Rules (trust_region_rules):
//   seed (default)   q ≥ 0.75: accept, Δ ← min(2Δ, Δ_max); 0.25 ≤ q < 0.75: accept;
//                    q < 0.25: reject, Δ ← min(Δ, ‖s‖)/2; Δ₀ = Δ_max.
//   nocedal_wright   q < 0.25: Δ ← min(Δ, ‖s‖)/4; q > 0.75 and ‖s‖ = Δ: Δ ← min(2Δ, Δ_max); the
//                    step is accepted when q > η = 0.125 (NW Alg. 4.1, η ∈ [0, 1/4)); Δ₀ = Δ_max/4.
// (Shrinking from ‖s‖ rather than Δ: an interior step shorter than Δ is otherwise recomputed,
// unchanged, until Δ falls below it.) A rejected step is followed by Armijo backtracking along it
// (α = 1/2, 1/4, ..., parameters.backtracks trials; Nocedal & Yuan's combination of trust region
// and line search): harmonic contacts make E only C¹, a step that closes a gap meets a stiffness
// the model has not seen, and a fraction of the step usually still lowers E; then Δ ← α ‖s‖.
// Near convergence E(x) − E(x + s) is round-off (each overlap r_i + r_j − d carries ε_mach d, so
// E carries ~ε_mach Σ_c f_c d_c) and q would be noise: the actual reduction is then measured by
// the trapezoid rule ½ (F(x) + F(x + s))·s, exact for a quadratic energy.
// Δ_max defaults to 0.5 r_min so that one step does not rewire the contact network wholesale.

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/common.hpp"
#include "granum/minimize/preconditioner.hpp"

namespace granum::minimize {

enum class trust_region_rules { seed, nocedal_wright };

enum class steihaug_exit {
  small_gradient,
  converged,
  negative_curvature,
  boundary,
  iteration_limit
};

struct steihaug_result {
  steihaug_exit exit = steihaug_exit::small_gradient;
  std::size_t iterations = 0;  ///< inner CG iterations (one Hessian-vector product each)
  double predicted = 0;        ///< m(s) = gᵀs + ½ sᵀHs (negative for a useful step)
  double step_norm = 0;        ///< |s|
};

/// Work vectors of the Steihaug–Toint CG, kept between calls so that a solve allocates nothing.
template <int D>
struct steihaug_workspace {
  field<D> residual, preconditioned, direction, h_direction, h_step;
  void resize(Eigen::Index n) {
    residual.resize(D, n);
    preconditioned.resize(D, n);
    direction.resize(D, n);
    h_direction.resize(D, n);
    h_step.resize(D, n);
  }
};

/// The identity as a preconditioner: plain Steihaug CG in the 2-norm.
struct no_preconditioner {
  template <int D>
  void apply(const field<D>& r, field<D>& z) const {
    z = r;
  }
};

/// min m(s) = gᵀs + ½ sᵀHs over ‖s‖_M ≤ radius by truncated CG preconditioned with M
/// (precondition.apply(r, z): z = M⁻¹ r, M symmetric positive definite); hvp(v, out) computes
/// out = H v. The M-norms of the iterates follow the recurrences of the preconditioned
/// Steihaug–Toint method (Conn, Gould & Toint, Trust-Region Methods (2000), Alg. 7.5.1):
///   ‖s + αd‖²_M = sMs + 2α sMd + α² dMd,   sMd ← β (sMd + α dMd),   dMd ← rᵀz + β² dMd.
/// The stopping test is on the plain residual |r|₂ ≤ tolerance; step_norm is ‖s‖_M.
template <int D, class Product, class Preconditioner>
steihaug_result steihaug(Product&& hvp, const Preconditioner& precondition, const field<D>& g,
                         double radius, double tolerance, std::size_t max_iterations, field<D>& s,
                         steihaug_workspace<D>& w) {
  using detail::dot;
  constexpr bool plain = std::is_same_v<std::decay_t<Preconditioner>, no_preconditioner>;
  steihaug_result out;
  const Eigen::Index n = g.cols();
  w.resize(n);
  s.setZero(D, n);
  w.h_step.setZero();
  w.residual = g;
  const field<D>& z = plain ? w.residual : w.preconditioned;
  if constexpr (!plain) precondition.apply(w.residual, w.preconditioned);
  w.direction = -z;
  const double rr = g.squaredNorm();
  double rz = plain ? rr : dot(w.residual, z);
  double ss = 0, sd = 0, dd = rz;  // ‖s‖²_M, sᵀMd, ‖d‖²_M
  auto finish = [&](steihaug_exit e) {
    out.exit = e;
    out.predicted = dot(g, s) + 0.5 * dot(s, w.h_step);
    out.step_norm = std::sqrt(std::max(ss, 0.0));
    return out;
  };
  if (std::sqrt(rr) <= tolerance) return finish(steihaug_exit::small_gradient);
  // τ with ‖s + τ d‖_M = radius: roots of dd τ² + 2 sd τ + ss − Δ² = 0
  auto boundary_roots = [&](double& lower, double& upper) {
    const double disc = std::sqrt(std::max(0.0, sd * sd + dd * (radius * radius - ss)));
    // numerically stable pair of roots
    const double q = sd >= 0 ? -(sd + disc) : -(sd - disc);
    const double t1 = q / dd, t2 = (ss - radius * radius) / q;
    lower = std::min(t1, t2);
    upper = std::max(t1, t2);
    if (q == 0) lower = upper = 0;
  };
  auto step_to = [&](double tau) {
    s += tau * w.direction;
    w.h_step += tau * w.h_direction;
    ss = radius * radius;
  };
  for (std::size_t j = 0; j < max_iterations; ++j) {
    hvp(w.direction, w.h_direction);
    out.iterations = j + 1;
    const double curvature = dot(w.direction, w.h_direction);
    if (!(curvature > 0)) {
      double lo, hi;
      boundary_roots(lo, hi);
      // model change along d from s: τ r·d + ½ τ² dᵀHd; take the lower root
      const double rd = dot(w.residual, w.direction);
      const double m_lo = lo * rd + 0.5 * lo * lo * curvature;
      const double m_hi = hi * rd + 0.5 * hi * hi * curvature;
      step_to(m_lo < m_hi ? lo : hi);
      return finish(steihaug_exit::negative_curvature);
    }
    const double alpha = rz / curvature;
    if (ss + 2 * alpha * sd + alpha * alpha * dd >= radius * radius) {
      double lo, hi;
      boundary_roots(lo, hi);
      step_to(hi);
      return finish(steihaug_exit::boundary);
    }
    s += alpha * w.direction;
    w.h_step += alpha * w.h_direction;
    w.residual += alpha * w.h_direction;
    ss += 2 * alpha * sd + alpha * alpha * dd;
    const double rr_new = w.residual.squaredNorm();
    if (std::sqrt(rr_new) <= tolerance) return finish(steihaug_exit::converged);
    if constexpr (!plain) precondition.apply(w.residual, w.preconditioned);
    const double rz_new = plain ? rr_new : dot(w.residual, z);
    const double beta = rz_new / rz;
    w.direction = -z + beta * w.direction;
    sd = beta * (sd + alpha * dd);
    dd = rz_new + beta * beta * dd;
    rz = rz_new;
  }
  return finish(steihaug_exit::iteration_limit);
}

/// Plain Steihaug–Toint CG (the 2-norm).
template <int D, class Product>
steihaug_result steihaug(Product&& hvp, const field<D>& g, double radius, double tolerance,
                         std::size_t max_iterations, field<D>& s, steihaug_workspace<D>& w) {
  return steihaug<D>(std::forward<Product>(hvp), no_preconditioner{}, g, radius, tolerance,
                     max_iterations, s, w);
}

struct trust_region_parameters {
  trust_region_rules rules = trust_region_rules::seed;
  double max_radius_fraction = 0.5;      ///< Δ_max in r_min
  double max_radius = 0;                 ///< Δ_max [m]; overrides the fraction if > 0
  std::size_t max_inner_iterations = 0;  ///< per subproblem; 0: D N
  /// Δ below this fraction of Δ_max ends the run as not converged.
  double min_radius_fraction = 1e-12;
  /// M of the inner CG (the trust region is then ‖s‖_M ≤ Δ); block_jacobi needs a landscape
  /// with diagonal_blocks and cholesky one with curvature() (the particle landscape gives
  /// both); other landscapes run unpreconditioned.
  preconditioner_kind preconditioner = preconditioner_kind::block_jacobi;
  /// After a rejected step, Armijo backtracking along it (α = 1/2, 1/4, ...) at most this many
  /// trials; an accepted α s is kept and Δ ← α ‖s‖. 0: reject only.
  std::size_t backtracks = 8;
  double block_floor_fraction = 0.3;  ///< block-Jacobi eigenvalue floor, in λ̄
  double cholesky_shift = 1e-4;       ///< the Cholesky preconditioner's σ, in λ̄
  /// an inner solve longer than this rebuilds the Cholesky factor
  std::size_t cholesky_refresh_iterations = 25;
};

struct trust_region {
  static constexpr const char* name = "trust-region";
  static constexpr requirement needs = requirement::hessian;
  trust_region_parameters parameters{};

  template <HessianLandscape L>
  minimize_result run(L& l, const convergence& c) const {
    constexpr int D = L::dimension;
    using namespace detail;
    minimize_result r = start_result(name, c);
    const auto& par = parameters;
    require_positive("trust region max radius fraction", par.max_radius_fraction);
    const Eigen::Index n = Eigen::Index(l.size());
    const double max_radius =
        par.max_radius > 0 ? par.max_radius : par.max_radius_fraction * l.min_radius();
    const bool seed = par.rules == trust_region_rules::seed;
    double radius = seed ? max_radius : 0.25 * max_radius;
    const std::size_t max_inner =
        par.max_inner_iterations ? par.max_inner_iterations : std::size_t(D * n);
    field<D> g(D, n), s(D, n);
    steihaug_workspace<D> work;
    auto hvp = [&](const field<D>& v, field<D>& out) { l.hessian_vector(v, out); };
    const energy_tracking tracking(l, true);  // its steps compare energies
    if (converged_at_start(l, c, r)) return r;
    bool blocks = false, factor = false;
    if constexpr (BlockDiagonalLandscape<L>)
      blocks = par.preconditioner == preconditioner_kind::block_jacobi;
    if constexpr (ContactCurvatureLandscape<L>)
      factor = par.preconditioner == preconditioner_kind::cholesky;
    block_jacobi_preconditioner<D> jacobi(par.block_floor_fraction);
    cholesky_preconditioner<D> cholesky(par.cholesky_shift, par.cholesky_refresh_iterations);
    std::size_t last_inner = 0;
    double previous_energy = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t it = 1; it <= c.max_iterations; ++it) {
      g = -l.force();
      const double gnorm = l.force_norm();
      const double reference =
          std::max(l.mean_contact_force(), std::numeric_limits<double>::min()) *
          std::sqrt(double(n));
      const double forcing = std::min(0.5, std::sqrt(gnorm / reference)) * gnorm;
      steihaug_result sub;
      if constexpr (BlockDiagonalLandscape<L>) {
        if (blocks) {
          jacobi.update(l);
          sub = steihaug<D>(hvp, jacobi, g, radius, forcing, max_inner, s, work);
        }
      }
      if constexpr (ContactCurvatureLandscape<L>) {
        if (factor) {
          cholesky.update(l, last_inner);
          sub = steihaug<D>(hvp, cholesky, g, radius, forcing, max_inner, s, work);
        }
      }
      if (!blocks && !factor) sub = steihaug<D>(hvp, g, radius, forcing, max_inner, s, work);
      last_inner = sub.iterations;

      r.iterations = it;
      const double e_old = l.energy();
      double q = 0, taken = 0;  // taken: the fraction of s accepted after a rejection
      if (sub.predicted < 0) {
        l.trial(s, 1.0);
        q = energy_change(l, s, 1.0) / sub.predicted;
        const bool accept = seed ? q >= 0.25 : q > 0.125;
        if (!accept) {
          l.reject(s, 1.0);
          double alpha = 0.5;
          if (par.backtracks > 0 && armijo_backtrack(l, s, -dot(g, s), alpha, par.backtracks - 1))
            taken = alpha;
        }
      } else {
        q = 0;  // no model decrease: the curvature information is exhausted at this radius
      }
      const bool at_boundary = sub.step_norm >= 0.999 * radius;
      if (q < 0.25) {
        // shrink from the step's own length: an interior step shorter than Δ would otherwise be
        // recomputed unchanged until Δ falls below it
        const double shrunk = (seed ? 0.5 : 0.25) * std::min(radius, sub.step_norm);
        radius = taken > 0 ? std::max(shrunk, taken * sub.step_norm) : shrunk;
      } else if (q >= 0.75 && (seed || at_boundary)) {
        radius = std::min(2 * radius, max_radius);
      }
      if (converged_after(l, it, c, previous_energy, r)) return r;
      if (l.energy() != e_old) previous_energy = e_old;
      if (radius < par.min_radius_fraction * max_radius) {
        close(r, l, run_status::not_converged,
              granum::detail::concat(name, ": the trust region collapsed to ", radius,
                                     " m with residual ", r.residual));
        return r;
      }
    }
    close(r, l, run_status::not_converged,
          limit_message(name, r.iterations, r.residual, c.tolerance));
    return r;
  }
};

}  // namespace granum::minimize
