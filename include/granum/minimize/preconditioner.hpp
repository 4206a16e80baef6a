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

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstddef>
#include <string_view>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize {

enum class preconditioner_kind { none, block_jacobi };

inline const char* to_string(preconditioner_kind k) noexcept {
  return k == preconditioner_kind::none ? "none" : "block_jacobi";
}

inline preconditioner_kind preconditioner_named(std::string_view name) {
  if (name == "none") return preconditioner_kind::none;
  if (name == "block_jacobi" || name == "block-jacobi") return preconditioner_kind::block_jacobi;
  throw invalid_input(granum::detail::concat("unknown preconditioner '", name,
                                             "'; expected none or block_jacobi"));
}

/// Landscapes that give the Hessian's diagonal blocks (landscape<System> with curvature).
template <class L>
concept BlockDiagonalLandscape =
    requires(const L& l, std::vector<mat<double, L::dimension>>& blocks) {
  l.diagonal_blocks(blocks);
};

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
    for (Eigen::Index k = 0; k < r.cols(); ++k) z.col(k).noalias() = inverse_[std::size_t(k)] * r.col(k);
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
    double sum = 0;
    std::size_t counted = 0;
    Eigen::SelfAdjointEigenSolver<block_type> es;
    for (std::size_t k = 0; k < n; ++k) {
      es.computeDirect(raw_[k]);
      values_[k] = es.eigenvalues();
      vectors_[k] = es.eigenvectors();
      const double top = values_[k].maxCoeff();
      if (top > 0) {
        sum += top;
        ++counted;
      }
    }
    scale_ = counted ? sum / double(counted) : 1.0;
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

}  // namespace granum::minimize
