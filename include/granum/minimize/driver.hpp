#pragma once
// minimize(sys, p, solver, criteria): relaxes the particles to a minimum of the system's energy
// at fixed box with a minimiser policy, and returns what it did (status, iterations, force and
// Hessian-vector evaluations, residual, energy). Afterwards p holds the conservative forces of
// the final state and zero velocities (statics), whatever the minimiser, and its positions lie
// in the box [0, L): a minimiser moves particles without wrapping them (as the dynamics do between
// list rebuilds), so those that left the box are mapped back and the neighbour list is rebuilt
// for them (which may reorder the particles; p.ids() keeps their identity). The relaxed packing
// is then valid input for another system or a writer.
//
// A minimiser that needs more than the system offers is refused at compile time: trust_region
// and gradient_descent need a HessianSystem (a law with stiffness(c)), nonlinear_cg and lbfgs an
// EnergySystem (a law with energy(c)), fire and fire2 only forces.
//
// A frictional system (frictional_system.hpp) is relaxed by fire or fire2 alone, on forces and
// torques (minimize/frictional_landscape.hpp): one call is one increment from the committed
// state, whose tangential histories are held while the minimiser runs and committed when it ends
// (converged or not: the state the particles are left in). The box's deformation since the last
// commit or dynamic step (advance_to under the affine drive: a strain step) loads the springs
// as part of the increment. Sliding contacts make the forces non-conservative, and FIRE can
// circle such an equilibrium without settling; an increment that has not converged after
// frictional_split_iterations iterations (or that FIRE gives up as stuck) is therefore split: the
// state reached is committed as a sub-increment (the sliding so far becomes history) and FIRE
// starts again from it, until the criterion holds or criteria.max_iterations are spent. Only
// such increments depend on FIRE's path; the result's message counts their sub-increments.

#include <algorithm>
#include <string>
#include <type_traits>

#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/convergence.hpp"
#include "granum/minimize/frictional_landscape.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize {

namespace detail {
template <class M>
constexpr bool uses_curvature() {
  if constexpr (requires { M::uses_curvature; }) {
    return M::uses_curvature;
  } else {
    return M::needs == requirement::hessian;
  }
}
}  // namespace detail

/// Maps the particles that left the box back into [0, L) and rebuilds the neighbour list for
/// them (a no-op when all are inside).
template <ForceSystem System>
void wrap_into_box(System& sys, typename System::particles_type& p) {
  if constexpr (requires { sys.update_neighbors(p); }) {
    bool wrapped = false;
    for (auto& x : p.positions()) {
      if (!sys.boundary().contains(x)) {
        x = sys.boundary().wrap(x);
        wrapped = true;
      }
    }
    if (wrapped) sys.update_neighbors(p);
  }
}

/// FIRE iterations after which a frictional increment is split (see the header).
inline constexpr std::size_t frictional_split_iterations = 20000;

template <class M, ForceSystem System>
requires requires { requires System::frictional; }
minimize_result minimize(System& sys, typename System::particles_type& p, const M& solver,
                         const convergence& criteria = {}) {
  static_assert(M::needs == requirement::forces,
                "granum::minimize: the system is frictional: its tangential forces depend on the "
                "path (sliding dissipates), so no energy or Hessian of the positions exists; "
                "relax it with fire or fire2, which need forces and torques only");
  static_assert(LandscapeMinimizer<M, frictional_landscape<System>>,
                "granum::minimize: the solver does not model LandscapeMinimizer");
  criteria.validate();
  sys.prepare(p);
  minimize_result r;
  std::size_t iterations = 0, evaluations = 0, parts = 0;
  do {
    convergence part = criteria;
    part.max_iterations = std::min(frictional_split_iterations, criteria.max_iterations - iterations);
    {
      frictional_landscape<System> l(sys, p);
      r = solver.run(l, part);
      l.finish();
    }
    ++parts;
    iterations += r.iterations;
    evaluations += r.force_evaluations;
  } while (!r.converged() && r.status != run_status::diverged &&
           iterations < criteria.max_iterations && r.iterations > 0);
  r.iterations = iterations;
  r.force_evaluations = evaluations;
  if (parts > 1) {
    const std::string what = granum::detail::concat("split into ", parts, " sub-increments");
    r.message = r.message.empty() ? what : r.message + "; " + what;
    if (!r.converged())
      r.message = granum::detail::concat(r.solver, " reached ", iterations,
                                         " iterations with residual ", r.residual,
                                         " above the tolerance ", criteria.tolerance, "; ", what);
  }
  wrap_into_box(sys, p);
  return r;
}

template <class M, ForceSystem System>
minimize_result minimize(System& sys, typename System::particles_type& p, const M& solver,
                         const convergence& criteria = {}) {
  static_assert(M::needs != requirement::hessian || HessianSystem<System>,
                "granum::minimize: this minimiser uses Hessian-vector products, but the system's "
                "contact law has no stiffness(c) = φ''(δ) (it does not model HessianContactLaw); "
                "use fire, fire2, cg or lbfgs, or give the law a stiffness");
  static_assert(
      M::needs != requirement::energy || EnergySystem<System>,
      "granum::minimize: this minimiser needs an energy, but the system's contact law "
      "has no energy(c) = φ(δ) (it does not model ConservativeContactLaw); use fire or fire2");
  static_assert(Minimizer<M, System>, "granum::minimize: the solver does not model Minimizer");
  sys.prepare(p);
  minimize_result r;
  {
    landscape<System> l(sys, p, detail::uses_curvature<M>());
    r = solver.run(l, criteria);
    l.finish();
  }  // the landscape is gone: the list may reorder the particles again
  wrap_into_box(sys, p);
  return r;
}

}  // namespace granum::minimize
