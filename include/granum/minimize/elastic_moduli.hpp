#pragma once
// Athermal tangent elastic moduli of a packing at a minimum of its energy, from the Hessian
// (Lutsko, J. Appl. Phys. 65, 2991 (1989), doi:10.1063/1.342716; Maloney & Lemaître, PRE 74,
// 016118 (2006), doi:10.1103/PhysRevE.74.016118): the affine (Born) response minus the
// relaxation of the non-affine displacements, which the Hessian gives.
//
// Strain variables: the diagonal log-strains e_α = ln(L_α/L_α⁰) of the box, positions following
// affinely (x_α ∝ L_α) plus a relaxation u. With E(x, e), H = ∂²E/∂x², Ξ_α = ∂²E/∂x∂e_α and
// E_αβ = ∂²E/∂e_α∂e_β at fixed reduced coordinates, relaxation along the path (∂E/∂x = 0) gives
//   d²E/de_α de_β = E_αβ − Ξ_αᵀ H⁺ Ξ_β,
// and, since V σ_ββ = −∂E/∂e_β (compression positive) and dV/de_α = V, the tangent stiffness in
// SPEC §3's strains ε_αα = −e_α is
//   C_βα = dσ_ββ/dε_αα = σ_ββ + (E_βα − Ξ_βᵀ H⁺ Ξ_α)/V.
// Per contact (f = φ'(δ), κ = φ''(δ), n, d; particle i gets +ξ, j gets −ξ):
//   E_αβ += (κ d² + f d) n_α² n_β² − 2 δ_αβ f d n_α²,
//   ξ_α  = n_α [(κ d + f) n_α n − 2 f ê_α].
// H u_α = Ξ_α is solved by conjugate gradient on the complement of the translations of the
// particles in contact: Ξ_α is orthogonal to them only up to rounding, and H is singular along
// them, so Ξ_α and every product H d are projected onto that complement (the mean over the
// particles in contact subtracted; rattlers, whose rows of H and Ξ are zero, keep them zero).
// Unprojected, the rounding residue along a translation never decays, CG piles it into u, and a
// crystal whose Ξ vanishes by symmetry (every particle an inversion centre) came out with a
// negative B.
//
// Moduli in SPEC §3/§5's convention, on the sheared pair of axes (x, y), for the model's
//   δσ^h = 2B δε_v + ...,   δτ = 2G δγ + ...   (isotropic, S = 1):
//   B = ½ dp/dε_v along isotropic compression (ε_αα = ε_v/D on every axis),
//       p = tr σ/D, ε_v = tr ε;  B = (1/(2D²)) Σ_αβ C_βα;
//   G = ½ dτ/dγ along isochoric pure shear in (x, y) (ε_xx = −γ/2, ε_yy = γ/2, other axes
//       fixed), τ = (σ_yy − σ_xx)/2, γ = ε_yy − ε_xx;  G = ((C_yy − C_yx) − (C_xy − C_xx))/8.
// Also reported: dτ/dε_v (the model's A at S = 1) and dp/dγ (A S), and the affine (Born) values
// without relaxation. Units: 2D N/m, 3D Pa. For a 2D isotropic linear-elastic medium of bulk
// modulus K and shear modulus μ (σ' = 2μ ε'), B = K/2 and G = μ/2.
// The configuration must be at a minimum (minimise first); residual_force reports how far it is.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "granum/concepts/system.hpp"
#include "granum/core/vector.hpp"
#include "granum/minimize/hessian.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize {

template <int D>
struct elastic_moduli_result {
  double bulk_modulus_B = 0;                        ///< ½ dp/dε_v, relaxed
  double shear_modulus_G = 0;                       ///< ½ dτ/dγ, relaxed
  double affine_bulk_modulus_B = 0;                 ///< the Born (affine) part of B
  double affine_shear_modulus_G = 0;                ///< the Born (affine) part of G
  double dtau_dvolumetric = 0;                      ///< dτ/dε_v along isotropic compression
  double dpressure_dshear = 0;                      ///< dp/dγ along pure shear
  mat<double, D> tangent = mat<double, D>::Zero();  ///< C_βα = dσ_ββ/dε_αα, relaxed
  mat<double, D> affine_tangent = mat<double, D>::Zero();  ///< the same without relaxation
  mat<double, D> stress = mat<double, D>::Zero();          ///< σ (conservative contact part)
  double pressure = 0;
  double deviatoric_stress = 0;
  std::size_t contacts = 0;
  double residual_force = 0;  ///< max_i |F_i| / f̄ at the configuration
  std::size_t cg_iterations = 0;
  double relative_residual = 0;  ///< worst |Ξ − H u|/|Ξ| of the D solves
  bool converged = false;        ///< all D solves met the tolerance
};

struct elastic_moduli_options {
  double tolerance = 1e-10;        ///< relative residual of the linear solves
  std::size_t max_iterations = 0;  ///< per solve; 0: 10 D N
};

template <HessianSystem System>
elastic_moduli_result<System::dimension> elastic_moduli(
    System& sys, typename System::particles_type& p, const elastic_moduli_options& options = {}) {
  constexpr int D = System::dimension;
  elastic_moduli_result<D> out;
  sys.prepare(p);
  landscape<System> l(sys, p, true);
  l.evaluate();
  const auto& contacts = l.curvature();  // indices in the particles' current order
  const Eigen::Index n = Eigen::Index(p.size());
  const double volume = sys.boundary().volume();
  mat<double, D> born = mat<double, D>::Zero();
  field<D> xi[D];
  for (int a = 0; a < D; ++a) xi[a] = field<D>::Zero(D, n);
  for (const auto& c : contacts) {
    const double f = c.force, d = c.distance, k = c.stiffness;
    for (int a = 0; a < D; ++a) {
      const double na2 = c.normal[a] * c.normal[a];
      out.stress(a, a) += f * d * na2;
      for (int b = 0; b < D; ++b) {
        born(a, b) += (k * d * d + f * d) * na2 * c.normal[b] * c.normal[b];
        if (b != a) out.stress(a, b) += f * d * c.normal[a] * c.normal[b];
      }
      born(a, a) -= 2 * f * d * na2;
      vec<double, D> w = (c.normal[a] * (k * d + f) * c.normal[a]) * c.normal;
      w[a] -= 2 * f * c.normal[a];
      xi[a].col(c.i) += w;
      xi[a].col(c.j) -= w;
    }
  }
  out.stress /= volume;
  out.contacts = contacts.size();
  out.pressure = out.stress.trace() / D;
  out.deviatoric_stress = 0.5 * (out.stress(1, 1) - out.stress(0, 0));
  out.residual_force = l.mean_contact_force() > 0 ? l.max_force() / l.mean_contact_force() : 0.0;

  // the translations of the particles in contact: removed from Ξ and from every product
  std::vector<char> in_contact(std::size_t(n), 0);
  for (const auto& c : contacts) in_contact[c.i] = in_contact[c.j] = 1;
  const double touching = double(std::count(in_contact.begin(), in_contact.end(), char(1)));
  auto project = [&](field<D>& v) {
    if (touching == 0) return;
    vec<double, D> mean = vec<double, D>::Zero();
    for (Eigen::Index i = 0; i < n; ++i)
      if (in_contact[std::size_t(i)]) mean += v.col(i);
    mean /= touching;
    for (Eigen::Index i = 0; i < n; ++i)
      if (in_contact[std::size_t(i)]) v.col(i) -= mean;
  };
  for (int a = 0; a < D; ++a) project(xi[a]);

  // H v on the contacts of the evaluation, in the particles' current order, projected
  auto hvp = [&](const field<D>& v, field<D>& hv) {
    hv.setZero(D, n);
    for (const auto& c : contacts) {
      const vec<double, D> w = v.col(c.i) - v.col(c.j);
      const double a = c.normal.dot(w);
      const vec<double, D> t = ((c.stiffness + c.tension) * a) * c.normal - c.tension * w;
      hv.col(c.i) += t;
      hv.col(c.j) -= t;
    }
    project(hv);
  };
  const std::size_t max_iterations =
      options.max_iterations ? options.max_iterations : std::size_t(10 * D * n);
  mat<double, D> relaxation = mat<double, D>::Zero();
  out.converged = true;
  field<D> u;
  for (int a = 0; a < D; ++a) {
    const linear_solve_result s =
        linear_conjugate_gradient<D>(hvp, xi[a], u, options.tolerance, max_iterations);
    out.cg_iterations += s.iterations;
    out.relative_residual = std::max(out.relative_residual, s.relative_residual);
    out.converged = out.converged && s.converged;
    for (int b = 0; b < D; ++b) relaxation(b, a) = (xi[b].array() * u.array()).sum();
  }
  for (int b = 0; b < D; ++b) {
    for (int a = 0; a < D; ++a) {
      out.tangent(b, a) = out.stress(b, b) + (born(b, a) - relaxation(b, a)) / volume;
      out.affine_tangent(b, a) = out.stress(b, b) + born(b, a) / volume;
    }
  }
  auto bulk = [](const mat<double, D>& c) { return c.sum() / (2.0 * D * D); };
  auto shear = [](const mat<double, D>& c) {
    return ((c(1, 1) - c(1, 0)) - (c(0, 1) - c(0, 0))) / 8.0;
  };
  out.bulk_modulus_B = bulk(out.tangent);
  out.shear_modulus_G = shear(out.tangent);
  out.affine_bulk_modulus_B = bulk(out.affine_tangent);
  out.affine_shear_modulus_G = shear(out.affine_tangent);
  // dτ/dε_v: dσ_ββ = Σ_α C_βα /D;  dp/dγ: dσ_ββ = (C_βy − C_βx)/2
  double dtau = 0, dp = 0;
  for (int a = 0; a < D; ++a) dtau += 0.5 * (out.tangent(1, a) - out.tangent(0, a)) / D;
  for (int b = 0; b < D; ++b) dp += 0.5 * (out.tangent(b, 1) - out.tangent(b, 0)) / D;
  out.dtau_dvolumetric = dtau;
  out.dpressure_dshear = dp;
  return out;
}

}  // namespace granum::minimize
