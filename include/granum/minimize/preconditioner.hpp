#pragma once
// Preconditioners M ≈ H for the trust region's inner CG (Steihaug–Toint in the M-norm,
// minimize/trust_region.hpp). Each is rebuilt at every outer iteration from the landscape's last
// evaluation and applied as z = M⁻¹ r; M is symmetric positive definite by construction.
//
// block_jacobi: one D×D block per particle, the diagonal block H_kk = Σ_{c ∋ k} K_c of the
// Hessian (landscape::diagonal_blocks, from the stored per-contact κ, f/d and n). H_kk is
// singular for a rattler (no contacts) and may be indefinite where the transverse terms
// −(f/d)(I − n nᵀ) of compressed contacts outweigh κ n nᵀ, so each block is decomposed,
// H_kk = V diag(λ) Vᵀ, and its eigenvalues are clamped below at floor_fraction λ̄, λ̄ the mean
// over the particles with contacts of their block's largest eigenvalue. M is scaled by 1/λ̄ (CG
// is invariant to a scalar factor of M), so that the M-norm of a displacement is in metres and
// equals its 2-norm for a particle of typical stiffness: the trust radius keeps its meaning.
//
// cholesky: M = (H + σ λ̄ I)/λ̄, the assembled Hessian of one evaluation shifted by σ = `shift`
// (the rattlers' and the box's translation modes are exact zero modes of H), factorised by a
// sparse Cholesky (Eigen's simplicial LLᵀ, AMD ordering). A factorisation costs about a thousand
// Hessian-vector products at 10 000 disks and a solve about fifty, so the factor is kept while it
// still preconditions well: it is rebuilt only when the last inner solve took more than
// `refresh_iterations` CG iterations (the Hessian has moved away from it: contacts changed, or
// an event), and the ordering is recomputed only when the contact set changed. Where H + σλ̄I
// is not positive definite (negative curvature during an event) the old factor is kept, or, with
// none yet, the shift is raised tenfold until it factorises.

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize {

enum class preconditioner_kind { none, block_jacobi, cholesky };

inline const char* to_string(preconditioner_kind k) noexcept {
  switch (k) {
    case preconditioner_kind::none:
      return "none";
    case preconditioner_kind::block_jacobi:
      return "block_jacobi";
    case preconditioner_kind::cholesky:
      return "cholesky";
  }
  return "?";
}

inline preconditioner_kind preconditioner_named(std::string_view name) {
  if (name == "none") return preconditioner_kind::none;
  if (name == "block_jacobi" || name == "block-jacobi") return preconditioner_kind::block_jacobi;
  if (name == "cholesky") return preconditioner_kind::cholesky;
  throw invalid_input(granum::detail::concat("unknown preconditioner '", name,
                                             "'; expected none, block_jacobi or cholesky"));
}

/// Landscapes that give the Hessian's diagonal blocks (landscape<System> with curvature).
template <class L>
concept BlockDiagonalLandscape = requires(const L& l,
                                          std::vector<mat<double, L::dimension>>& blocks) {
  l.diagonal_blocks(blocks);
};

namespace detail {
/// λ̄: the mean, over the blocks whose largest eigenvalue is positive (particles with contacts),
/// of that eigenvalue; 1 when there is none.
template <int D>
double mean_largest_eigenvalue(const std::vector<vec<double, D>>& values) {
  double sum = 0;
  std::size_t counted = 0;
  for (const auto& v : values) {
    const double top = v.maxCoeff();
    if (top > 0) {
      sum += top;
      ++counted;
    }
  }
  return counted ? sum / double(counted) : 1.0;
}
}  // namespace detail

template <int D>
class block_jacobi_preconditioner {
 public:
  using block_type = mat<double, D>;

  /// Eigenvalues below floor_fraction λ̄ are raised to it (rattlers, indefinite blocks).
  explicit block_jacobi_preconditioner(double floor_fraction = 0.1)
      : floor_fraction_(floor_fraction) {
    require_positive("block-Jacobi eigenvalue floor fraction", floor_fraction);
  }

  /// Rebuilds M from the landscape's last evaluation.
  template <BlockDiagonalLandscape L>
  void update(const L& l) {
    l.diagonal_blocks(raw_);
    build();
  }

  /// Builds M from given diagonal blocks (the landscape's, or any symmetric blocks).
  void update(const std::vector<block_type>& blocks) {
    raw_ = blocks;
    build();
  }

  /// z = M⁻¹ r.
  void apply(const field<D>& r, field<D>& z) const {
    z.resize(D, r.cols());
    for (Eigen::Index k = 0; k < r.cols(); ++k)
      z.col(k).noalias() = inverse_[std::size_t(k)] * r.col(k);
  }

  /// The regularised block M_k (scaled by 1/λ̄) and its inverse.
  block_type block(std::size_t k) const { return block_[k]; }
  const block_type& inverse_block(std::size_t k) const { return inverse_[k]; }
  std::size_t size() const noexcept { return inverse_.size(); }
  /// λ̄, the mean largest eigenvalue of the blocks with contacts [N/m] (1 when there are none).
  double scale() const noexcept { return scale_; }
  /// How many blocks had an eigenvalue raised to the floor.
  std::size_t regularised_blocks() const noexcept { return regularised_; }
  double floor_fraction() const noexcept { return floor_fraction_; }

 private:
  void build() {
    const std::size_t n = raw_.size();
    values_.resize(n);
    vectors_.resize(n);
    Eigen::SelfAdjointEigenSolver<block_type> es;
    for (std::size_t k = 0; k < n; ++k) {
      es.computeDirect(raw_[k]);
      values_[k] = es.eigenvalues();
      vectors_[k] = es.eigenvectors();
    }
    scale_ = detail::mean_largest_eigenvalue<D>(values_);
    const double floor = floor_fraction_;
    inverse_.resize(n);
    block_.resize(n);
    regularised_ = 0;
    for (std::size_t k = 0; k < n; ++k) {
      vec<double, D> mu = values_[k] / scale_;
      bool raised = false;
      for (int a = 0; a < D; ++a) {
        if (!(mu[a] >= floor)) {
          mu[a] = floor;
          raised = true;
        }
      }
      regularised_ += raised;
      const block_type& v = vectors_[k];
      block_[k] = v * mu.asDiagonal() * v.transpose();
      inverse_[k] = v * mu.cwiseInverse().asDiagonal() * v.transpose();
    }
  }

  double floor_fraction_;
  double scale_ = 1;
  std::size_t regularised_ = 0;
  std::vector<block_type> raw_, block_, inverse_, vectors_;
  std::vector<vec<double, D>> values_;
};

/// Landscapes that give the contacts of their last evaluation with κ, f/d and n
/// (landscape<System> with curvature).
template <class L>
concept ContactCurvatureLandscape = requires(const L& l) {
  { l.curvature().size() } -> std::convertible_to<std::size_t>;
};

template <int D>
class cholesky_preconditioner {
 public:
  /// shift: σ in λ̄; refresh_iterations: a solve longer than this rebuilds the factor.
  explicit cholesky_preconditioner(double shift = 1e-4, std::size_t refresh_iterations = 25)
      : shift_(shift), refresh_iterations_(refresh_iterations) {
    require_positive("Cholesky preconditioner shift", shift);
  }

  /// Rebuilds the factor from the landscape's last evaluation if there is none yet or the last
  /// inner solve took more than refresh_iterations CG iterations (last_iterations).
  template <ContactCurvatureLandscape L>
  void update(const L& l, std::size_t last_iterations) {
    if (active_ >= 0 && last_iterations <= refresh_iterations_) return;
    rebuild(l);
  }

  /// Rebuilds the factor from the landscape's last evaluation now.
  template <ContactCurvatureLandscape L>
  void rebuild(const L& l) {
    const auto& contacts = l.curvature();
    const std::size_t n = l.size();
    // one pass over the contacts: the lower triangle of H, and its diagonal blocks for λ̄ (as
    // block-Jacobi takes it)
    std::vector<mat<double, D>> blocks(n, mat<double, D>::Zero());
    triplets_.clear();
    triplets_.reserve(contacts.size() * (D * D + D * (D + 1)) + D * n);
    bool same_pattern = pattern_.size() == 2 * contacts.size();
    if (!same_pattern) pattern_.resize(2 * contacts.size());
    std::size_t at = 0;
    for (const auto& c : contacts) {
      const mat<double, D> k = c.block();
      blocks[c.i] += k;
      blocks[c.j] += k;
      const Eigen::Index i = Eigen::Index(D * c.i), j = Eigen::Index(D * c.j);
      for (int a = 0; a < D; ++a)
        for (int b = 0; b <= a; ++b) {
          triplets_.emplace_back(i + a, i + b, k(a, b));
          triplets_.emplace_back(j + a, j + b, k(a, b));
        }
      const Eigen::Index hi = std::max(i, j), lo = std::min(i, j);
      for (int a = 0; a < D; ++a)
        for (int b = 0; b < D; ++b) triplets_.emplace_back(hi + a, lo + b, -k(a, b));
      same_pattern = same_pattern && pattern_[at] == c.i && pattern_[at + 1] == c.j;
      pattern_[at] = c.i;
      pattern_[at + 1] = c.j;
      at += 2;
    }
    std::vector<vec<double, D>> values(n);
    Eigen::SelfAdjointEigenSolver<mat<double, D>> es;
    for (std::size_t k = 0; k < n; ++k) {
      es.computeDirect(blocks[k]);
      values[k] = es.eigenvalues();
    }
    const double scale = detail::mean_largest_eigenvalue<D>(values);
    const Eigen::Index rows = Eigen::Index(D * n);
    for (Eigen::Index r = 0; r < rows; ++r) triplets_.emplace_back(r, r, 0.0);
    matrix_.resize(rows, rows);
    matrix_.setFromTriplets(triplets_.begin(), triplets_.end());
    if (!same_pattern) ++pattern_version_;
    // factorise into the spare factor, so that a failure leaves the active one in use
    const int spare = active_ < 0 ? 0 : 1 - active_;
    if (analysed_version_[spare] != pattern_version_) {
      llt_[spare].analyzePattern(matrix_);
      analysed_version_[spare] = pattern_version_;
      ++analyses_;
    }
    double shift = shift_;
    for (int attempt = 0; attempt < 8; ++attempt, shift *= 10) {
      llt_[spare].setShift(shift * scale);
      llt_[spare].factorize(matrix_);
      ++factorisations_;
      if (llt_[spare].info() == Eigen::Success) {
        active_ = spare;
        scale_ = scale;
        used_shift_ = shift;
        return;
      }
      if (active_ >= 0) {
        ++failures_;
        return;  // H + σλ̄I indefinite here: keep the last factor
      }
    }
    throw run_error(granum::detail::concat(
        "the Cholesky preconditioner found no positive definite H + sigma lambda I up to sigma = ",
        shift / 10));
  }

  /// z = M⁻¹ r = λ̄ (H + σλ̄I)⁻¹ r.
  void apply(const field<D>& r, field<D>& z) const {
    z.resize(D, r.cols());
    Eigen::Map<const Eigen::VectorXd> rv(r.data(), r.size());
    Eigen::Map<Eigen::VectorXd> zv(z.data(), z.size());
    zv = llt_[active_].solve(rv);
    zv *= scale_;
    ++solves_;
  }

  double scale() const noexcept { return scale_; }
  double shift() const noexcept { return used_shift_; }
  std::size_t factorisations() const noexcept { return factorisations_; }
  std::size_t analyses() const noexcept { return analyses_; }
  std::size_t solves() const noexcept { return solves_; }
  /// Rebuilds that kept the old factor because H + σλ̄I was not positive definite.
  std::size_t failures() const noexcept { return failures_; }

 private:
  using llt_type =
      Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>>;
  double shift_;
  std::size_t refresh_iterations_;
  double scale_ = 1, used_shift_ = 0;
  int active_ = -1;  // the factor in use (none yet: -1)
  std::size_t pattern_version_ = 0, analysed_version_[2] = {std::size_t(-1), std::size_t(-1)};
  std::size_t factorisations_ = 0, analyses_ = 0, failures_ = 0;
  mutable std::size_t solves_ = 0;
  std::vector<Eigen::Triplet<double>> triplets_;
  std::vector<std::uint32_t> pattern_;
  Eigen::SparseMatrix<double> matrix_;
  llt_type llt_[2];
};

}  // namespace granum::minimize
