#pragma once
// Pieces the minimisers share: vector algebra on fields, the convergence test, the acceptance
// rule near round-off, the capped quadratic-model step with Armijo backtracking, and the result
// bookkeeping (the start of a run, the end of an iteration, the closing of the result).

#include <algorithm>
#include <cmath>
#include <cstddef>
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

/// Whether every contact left is an overlap the positions cannot resolve: δ = r_i + r_j − d
/// carries an error ε_mach (r_i + r_j), and below roundoff_factor times that a contact is
/// indistinguishable from touching. A packing below jamming relaxes towards E = 0 by shrinking
/// its overlaps, and its force ratio max|F|/f̄ stays of order one however small they get, so the
/// relative criterion alone would never hold; this state is its minimum.
/// A landscape without contacts' overlaps (an analytic energy) is never unjammed.
template <class Landscape>
bool unjammed(const Landscape& l) {
  if constexpr (requires { l.state().max_relative_overlap; }) {
    return l.state().contacts > 0 &&
           l.state().max_relative_overlap <= roundoff_factor * std::numeric_limits<double>::epsilon();
  } else {
    return false;
  }
}

/// Fills the residual and the state of l into r; true when the criterion holds (for the relative
/// criterion also when the packing is unjammed, said in r.message).
template <class Landscape>
bool converged(const Landscape& l, const convergence& c, double previous_energy,
               minimize_result& r) {
  r.max_force = l.max_force();
  r.mean_contact_force = l.mean_contact_force();
  // an energy left pending (a minimiser of forces only) is summed once, when the run closes
  if constexpr (requires { l.energy_known(); }) {
    r.energy = l.energy_known() ? l.energy() : std::numeric_limits<double>::quiet_NaN();
  } else {
    r.energy = l.energy();
  }
  r.contacts = l.state().contacts;
  r.residual = c.residual(r.max_force, r.mean_contact_force, r.energy, previous_energy);
  r.message.clear();
  if (!std::isfinite(r.max_force)) return false;
  if (r.residual <= c.tolerance) return true;
  if constexpr (requires { l.state().max_relative_overlap; }) {
    if (c.test == criterion::relative_force && unjammed(l)) {
      r.message = granum::detail::concat(
          "unjammed: the ", r.contacts, " contacts left overlap by at most ",
          l.state().max_relative_overlap,
          " of their contact distance, the resolution of the positions (E = 0 to round-off)");
      return true;
    }
  }
  return false;
}

template <class Landscape>
void close(minimize_result& r, const Landscape& l, run_status status, std::string message = {}) {
  r.status = status;
  r.message = std::move(message);
  if constexpr (requires { l.energy_known(); }) {
    if (std::isnan(r.energy)) r.energy = l.energy();
  }
  r.force_evaluations = l.force_evaluations();
  r.hessian_vector_products = l.hessian_vector_products();
}

/// converged(), and when it holds r closed as converged.
template <class Landscape>
bool converged_and_closed(const Landscape& l, const convergence& c, double previous_energy,
                          minimize_result& r) {
  if (!converged(l, c, previous_energy, r)) return false;
  std::string message = std::move(r.message);
  close(r, l, run_status::converged, std::move(message));
  return true;
}

/// While it lives, a landscape that has the switch (landscape::track_energy) sums the energy at
/// every evaluation or not, as asked: off for minimisers that read forces only (the energy is
/// then summed when asked for), on for those whose steps compare energies. Restores the
/// landscape's setting when it goes; landscapes without the switch are left alone.
template <class Landscape>
class energy_tracking {
 public:
  energy_tracking(Landscape& l, bool on) : l_(l) {
    if constexpr (requires { l.track_energy(on); }) {
      was_ = l.tracks_energy();
      l.track_energy(on);
    }
  }
  ~energy_tracking() {
    if constexpr (requires { l_.track_energy(was_); }) l_.track_energy(was_);
  }
  energy_tracking(const energy_tracking&) = delete;
  energy_tracking& operator=(const energy_tracking&) = delete;

 private:
  Landscape& l_;
  bool was_ = true;
};

/// The result of a run of solver, after validating the criteria.
inline minimize_result start_result(const char* solver, const convergence& c) {
  c.validate();
  minimize_result r;
  r.solver = solver;
  return r;
}

/// The start of every run: evaluates the starting state; true (r closed as converged) when it
/// already meets the criterion.
template <class Landscape>
bool converged_at_start(Landscape& l, const convergence& c, minimize_result& r) {
  l.evaluate();
  return converged_and_closed(l, c, std::numeric_limits<double>::quiet_NaN(), r);
}

/// The end of an outer iteration it: l.iteration_done(it), then converged_and_closed().
template <class Landscape>
bool converged_after(Landscape& l, std::size_t it, const convergence& c, double previous_energy,
                     minimize_result& r) {
  l.iteration_done(it);
  return converged_and_closed(l, c, previous_energy, r);
}

/// Armijo's sufficient-decrease constant c₁ of the line searches.
inline constexpr double armijo_c1 = 1e-4;

/// The step α = slope/curvature that minimises the quadratic model along a direction (slope =
/// −dE/dα and curvature = d²E/dα² at α = 0), or cap where the curvature is not positive; never
/// above cap (the step at which the fastest particle moves max_move).
inline double capped_model_step(double slope, double curvature, double cap) {
  return std::min(curvature > 0 ? slope / curvature : cap, cap);
}

/// Armijo backtracking along s from the step alpha (slope = −dE/dα at α = 0): trials x + αs and
/// halves α until E falls by c₁ α slope (energy_change, so by the trapezoid rule once the
/// difference is round-off), at most max_halvings times. True with the step taken and alpha the
/// accepted step; false with the state back at x.
template <class Landscape, int D>
bool armijo_backtrack(Landscape& l, const field<D>& s, double slope, double& alpha,
                      std::size_t max_halvings) {
  for (std::size_t h = 0; h <= max_halvings; ++h) {
    l.trial(s, alpha);
    if (energy_change(l, s, alpha) <= -armijo_c1 * alpha * slope) return true;
    l.reject(s, alpha);
    alpha *= 0.5;
  }
  return false;
}

/// Closes r as not converged after a line search without descent, with the residual of the
/// current state: "<solver><what><max_halvings> halvings (residual …)".
template <class Landscape>
void close_without_descent(minimize_result& r, const Landscape& l, const convergence& c,
                           double previous_energy, const char* what, std::size_t max_halvings) {
  converged(l, c, previous_energy, r);
  close(r, l, run_status::not_converged,
        granum::detail::concat(r.solver, what, max_halvings, " halvings (residual ", r.residual,
                               ")"));
}

template <class Landscape>
void require_energy_for(const Landscape&, const convergence& c, const char* solver) {
  if (c.test == criterion::energy && !Landscape::has_energy) {
    throw invalid_input(granum::detail::concat(
        solver,
        ": the energy criterion needs a contact law with an energy (ConservativeContactLaw)"));
  }
}

inline std::string limit_message(const char* solver, std::size_t iterations, double residual,
                                 double tolerance) {
  return granum::detail::concat(solver, " reached ", iterations, " iterations with residual ",
                                residual, " above the tolerance ", tolerance);
}

}  // namespace granum::minimize::detail
