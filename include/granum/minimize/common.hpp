#pragma once
// Pieces the minimisers share: vector algebra on fields, the convergence test, the acceptance
// rule near round-off, and the result bookkeeping.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "granum/core/error.hpp"
#include "granum/minimize/convergence.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize::detail {

template <int D>
double dot(const field<D>& a, const field<D>& b) {
  return (a.array() * b.array()).sum();
}
/// max_k |a_k| over particles.
template <int D>
double max_norm(const field<D>& a) {
  return a.cols() ? std::sqrt(a.colwise().squaredNorm().maxCoeff()) : 0.0;
}

/// Energy changes below roundoff_factor ε_mach (|E| + Σ_c f_c d_c) are round-off: each overlap
/// δ = r_i + r_j − d carries an error ε_mach d, so E carries ε_mach Σ f d (A3.3 of the reference).
inline constexpr double roundoff_factor = 64.0;

/// E(x + αs) − E(x) after a trial along s: the difference of the energies, or, when that is
/// round-off, its trapezoid estimate −½ α (F(x) + F(x + αs))·s, exact for a quadratic energy and
/// free of cancellation.
template <class Landscape, int D>
double energy_change(const Landscape& l, const field<D>& s, double alpha) {
  const double e_new = l.energy(), e_old = l.previous_state().energy;
  const double noise = roundoff_factor * std::numeric_limits<double>::epsilon() *
                       (std::max(std::abs(e_old), std::abs(e_new)) + l.state().virial);
  if (std::abs(e_new - e_old) > noise) return e_new - e_old;
  return -0.5 * alpha * ((l.previous_state().force + l.force()).array() * s.array()).sum();
}

/// Fills the residual and the state of l into r; true when the criterion holds.
template <class Landscape>
bool converged(const Landscape& l, const convergence& c, double previous_energy, minimize_result& r) {
  r.max_force = l.max_force();
  r.mean_contact_force = l.mean_contact_force();
  r.energy = l.energy();
  r.contacts = l.state().contacts;
  r.residual = c.residual(r.max_force, r.mean_contact_force, r.energy, previous_energy);
  if (!std::isfinite(r.max_force)) return false;
  return r.residual <= c.tolerance;
}

template <class Landscape>
void close(minimize_result& r, const Landscape& l, run_status status, std::string message = {}) {
  r.status = status;
  r.message = std::move(message);
  r.force_evaluations = l.force_evaluations();
  r.hessian_vector_products = l.hessian_vector_products();
}

template <class Landscape>
void require_energy_for(const Landscape&, const convergence& c, const char* solver) {
  if (c.test == criterion::energy && !Landscape::has_energy) {
    throw invalid_input(granum::detail::concat(
        solver, ": the energy criterion needs a contact law with an energy (ConservativeContactLaw)"));
  }
}

inline std::string limit_message(const char* solver, std::size_t iterations, double residual,
                                 double tolerance) {
  return granum::detail::concat(solver, " reached ", iterations,
                                " iterations with residual ", residual, " above the tolerance ",
                                tolerance);
}

}  // namespace granum::minimize::detail
