#pragma once
// Convergence criteria of the minimisers and the result every minimisation returns: vocabulary
// shared by the minimisers, the quasi-static driver and its observers (step_info::relaxation).
//
// relative_force (default, SPEC §4):  max_i |F_i| ≤ tol · f̄,   f̄ = ⟨φ'(δ_c)⟩ over the contacts,
//   scale-free, and meaningful near jamming where every contact force vanishes with the
//   pressure (an absolute force tolerance does not). A packing without contacts has F = 0 and
//   is converged. Double-precision force sums carry noise of order ε_mach f̄ √z, so tolerances
//   below ~1e-14 cannot be met; float laws stop near 1e-6.
// absolute_force:  max_i |F_i| ≤ tol [N].
// energy:          |E_k − E_{k−1}| ≤ tol · |E_k| between accepted iterations (the test of
//   O'Hern, Silbert, Liu & Nagel, PRE 68, 011306 (2003), doi:10.1103/PhysRevE.68.011306, who
//   use 1e-16); needs an energy, and says nothing about forces.
// Not converging is a status (not_converged, with a message), never a silent return.

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"

namespace granum {

enum class criterion { relative_force, absolute_force, energy };

inline const char* to_string(criterion c) noexcept {
  switch (c) {
    case criterion::relative_force:
      return "relative_force";
    case criterion::absolute_force:
      return "absolute_force";
    case criterion::energy:
      return "energy";
  }
  return "unknown";
}

struct convergence {
  criterion test = criterion::relative_force;
  double tolerance = 1e-10;
  /// Outer iterations before the run is declared not converged.
  std::size_t max_iterations = 1'000'000;

  static convergence relative(double tol) { return {criterion::relative_force, tol}; }
  static convergence absolute(double force) { return {criterion::absolute_force, force}; }
  static convergence energy_change(double tol) { return {criterion::energy, tol}; }

  void validate() const {
    require_positive("convergence tolerance", tolerance);
    if (max_iterations == 0) throw invalid_input("max_iterations must be at least 1");
  }

  /// The measure the test compares with its tolerance.
  double residual(double max_force, double mean_contact_force, double energy,
                  double previous_energy) const noexcept {
    switch (test) {
      case criterion::relative_force:
        if (max_force == 0) return 0;
        return mean_contact_force > 0 ? max_force / mean_contact_force
                                      : std::numeric_limits<double>::infinity();
      case criterion::absolute_force:
        return max_force;
      case criterion::energy:
        if (!std::isfinite(previous_energy)) return std::numeric_limits<double>::infinity();
        if (energy == previous_energy) return 0;
        return std::abs(energy - previous_energy) / std::abs(energy);
    }
    return std::numeric_limits<double>::infinity();
  }
};

/// What a minimisation did.
struct minimize_result {
  run_status status = run_status::not_converged;
  std::string message;         ///< why it ended when it did not converge
  const char* solver = "";     ///< which minimiser produced it
  std::size_t iterations = 0;  ///< outer iterations
  std::size_t force_evaluations = 0;
  std::size_t hessian_vector_products = 0;
  double residual = std::numeric_limits<double>::infinity();  ///< the criterion's measure
  double max_force = 0;                                       ///< max_i |F_i| [N]
  double mean_contact_force = 0;                              ///< f̄ [N]
  double energy = std::numeric_limits<double>::quiet_NaN();   ///< E [J] (NaN without an energy)
  std::size_t contacts = 0;

  bool converged() const noexcept { return status == run_status::converged; }
};

}  // namespace granum
