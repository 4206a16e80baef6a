#pragma once
// The exact Hessian H = ∇²E of a conservative system, matrix-free and assembled.
//
// Per contact c (f = φ'(δ), κ = φ''(δ), n from j to i, d the centre distance) the D×D block is
//   K_c = κ n nᵀ − (f/d)(I − n nᵀ),   H_ii += K_c, H_jj += K_c, H_ij = H_ji −= K_c
// (reference/solvers_and_model.md §A1.3). Its eigenvalues are κ along n and −f/d across it. The
// harmonic law (κ = k) makes E only C¹ across contact changes, Hertz (κ = (3/2) k_H δ^{1/2})
// makes it C². D global translations (and D per rattler) are exact zero modes.
//
// Matrix-free: landscape::hessian_vector (one pass over the contacts of the last evaluation).
// Assembled: hessian_matrix(sys, p), an Eigen sparse matrix of size DN × DN with row D·i + a
// for component a of particle i in the particles' current order, for eigenvalues or direct
// solves. linear_conjugate_gradient solves H u = b matrix-free for b orthogonal to the zero
// modes (H is positive semi-definite at a stable minimum).

#include <Eigen/Core>
#include <Eigen/Sparse>
#include <cmath>
#include <cstddef>
#include <vector>

#include "granum/concepts/system.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize {

/// K_c = κ n nᵀ − (f/d)(I − n nᵀ).
template <int D>
mat<double, D> contact_hessian_block(const vec<double, D>& normal, double stiffness, double force,
                                     double distance) {
  const mat<double, D> nn = normal * normal.transpose();
  return stiffness * nn - (force / distance) * (mat<double, D>::Identity() - nn);
}

/// The assembled Hessian at the particles' positions (rows D·i + a, current particle order).
template <HessianSystem System>
Eigen::SparseMatrix<double> hessian_matrix(const System& sys,
                                           const typename System::particles_type& p) {
  constexpr int D = System::dimension;
  std::vector<Eigen::Triplet<double>> entries;
  const Eigen::Index n = Eigen::Index(D * p.size());
  sys.for_each_contact(p, [&](const auto& c) {
    const mat<double, D> k =
        contact_hessian_block<D>(c.normal, c.stiffness, c.elastic_force, c.distance);
    const Eigen::Index i = Eigen::Index(D * c.i), j = Eigen::Index(D * c.j);
    for (int a = 0; a < D; ++a) {
      for (int b = 0; b < D; ++b) {
        entries.emplace_back(i + a, i + b, k(a, b));
        entries.emplace_back(j + a, j + b, k(a, b));
        entries.emplace_back(i + a, j + b, -k(a, b));
        entries.emplace_back(j + a, i + b, -k(a, b));
      }
    }
  });
  Eigen::SparseMatrix<double> h(n, n);
  h.setFromTriplets(entries.begin(), entries.end());
  return h;
}

/// H v at the particles' positions, v and the result in the particles' order at the call (the
/// neighbour update it starts with may reorder p afterwards). One evaluation and one product; for
/// repeated products keep a landscape and call hessian_vector.
template <HessianSystem System>
field<System::dimension> hessian_vector_product(System& sys, typename System::particles_type& p,
                                                const field<System::dimension>& v) {
  landscape<System> l(sys, p, true);
  l.evaluate();
  field<System::dimension> result;
  l.hessian_vector(v, result);
  return result;
}

struct linear_solve_result {
  std::size_t iterations = 0;
  double relative_residual = 0;  ///< |b − H u| / |b|
  bool converged = false;
};

/// Conjugate gradient (Hestenes & Stiefel, J. Res. NBS 49, 409 (1952),
/// doi:10.6028/jres.049.044) for H u = b with the matrix-free product hvp(v, out); u starts at 0.
template <int D, class Product>
linear_solve_result linear_conjugate_gradient(Product&& hvp, const field<D>& b, field<D>& u,
                                              double tolerance, std::size_t max_iterations) {
  linear_solve_result out;
  u.setZero(D, b.cols());
  const double bnorm = b.norm();
  if (bnorm == 0) {
    out.converged = true;
    return out;
  }
  field<D> r = b, d = b, hd(D, b.cols());
  double rr = r.squaredNorm();
  for (std::size_t it = 0; it < max_iterations; ++it) {
    hvp(d, hd);
    const double curvature = (d.array() * hd.array()).sum();
    if (!(curvature > 0)) break;
    const double alpha = rr / curvature;
    u += alpha * d;
    r -= alpha * hd;
    const double rr_new = r.squaredNorm();
    out.iterations = it + 1;
    if (std::sqrt(rr_new) <= tolerance * bnorm) {
      rr = rr_new;
      out.converged = true;
      break;
    }
    d = r + (rr_new / rr) * d;
    rr = rr_new;
  }
  out.relative_residual = std::sqrt(rr) / bnorm;
  return out;
}

}  // namespace granum::minimize
