#pragma once
// run_cycles(quasi_static{...}, sys, p, cycles, [state,] observers...): athermal quasi-static
// (AQS) deformation (SPEC §4; Maloney & Lemaître, PRE 74, 016118 (2006),
// doi:10.1103/PhysRevE.74.016118). The box follows its deformation protocol (the same protocols
// as the dynamics) in K strain steps per cycle; each step maps the box and the positions
// affinely (x_α ← x_α L'_α/L_α, the system's affine drive), then minimises the energy at fixed
// box. The observers see the initial state (step 0, after a first minimisation) and every step,
// with the step's minimize_result in step_info::relaxation.
//
// Protocol time is only a parameter of the box path here: step k puts the box at t₀ + k T/K, T
// the protocol's period (one cycle; for linear_ramp, its duration), t₀ the box's clock when the
// run starts. A resumed run (state cycling after step k) continues at step k + 1 without the
// initial minimisation; the box must be where step k left it (at t₀ + k T/K), or it is refused. Statics have no rate: after each affine step the box is held (zero strain rate) and
// the velocities are zero, so observers that read contact forces (stress) see the conservative
// forces only. p.forces() holds the conservative forces after every step.
//
// A step that does not converge is reported in its minimize_result and counted (the result's
// failed_steps and a warning; status not_converged); stop_on_failure ends the run there.

#include <cstddef>
#include <type_traits>
#include <utility>

#include "granum/concepts/stepper.hpp"
#include "granum/core/convergence.hpp"
#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/minimize/solver.hpp"
#include "granum/run/dynamics.hpp"
#include "granum/run/state.hpp"

namespace granum {

/// A cyclic protocol as athermal quasi-static steps with a minimiser (a policy of
/// granum/minimize or a minimize::any_minimizer).
template <class Solver>
struct quasi_static {
  std::size_t strain_steps_per_cycle;  ///< K
  Solver solver;
  convergence criteria{};
  bool stop_on_failure = false;  ///< end the run at the first step that does not converge
};

template <class Solver, class System, class Particles, class... Observers>
run_result run_cycles(const quasi_static<Solver>& protocol, System& sys, Particles& p,
                      std::size_t cycles, run_state& state, Observers&&... observers) {
  static_assert(detail::check_force_system<System, Particles>() &&
                (detail::check_observer<System, std::remove_cvref_t<Observers>>() && ...));
  const std::size_t per_cycle = protocol.strain_steps_per_cycle;
  if (per_cycle == 0)
    throw invalid_input("quasi-static runs need at least one strain step per cycle");
  const double period = sys.boundary().protocol().period();
  require_positive("protocol period", period);
  const std::size_t total = detail::total_steps(per_cycle, cycles);
  detail::check_resume(state, total);
  if (state.phase == run_phase::not_started) state.start_time = sys.boundary().time();
  const double t0 = state.start_time;
  const auto time_of = [&](std::size_t k) {
    return t0 + period * double(k) / double(per_cycle);
  };
  if (state.phase != run_phase::not_started && sys.boundary().time() != time_of(state.step)) {
    throw invalid_input(detail::concat("resuming after strain step ", state.step,
                                       " needs the box at t = ", time_of(state.step),
                                       ", but it is at t = ", sys.boundary().time()));
  }
  const std::size_t first = state.phase == run_phase::not_started ? 0 : state.step + 1;
  state.phase = run_phase::cycling;
  run_result result;
  auto close = [&](run_status status) {
    const std::string message = std::move(result.message);
    result = state.result();
    result.status = status;
    result.message = message;
    if (state.failed_steps > 0) {
      result.warnings.push_back(
          detail::concat(state.failed_steps, " strain steps did not converge"));
    }
    return result;
  };
  for (std::size_t k = first; k <= total; ++k) {
    if (k > 0) sys.advance_to(time_of(k), p);
    for (auto& v : p.velocities()) v.setZero();
    sys.boundary().hold();
    const minimize_result r = minimize::minimize(sys, p, protocol.solver, protocol.criteria);
    state.step = k;
    state.cycle = k / per_cycle;
    state.iterations += r.iterations;
    state.force_evaluations += r.force_evaluations;
    state.hessian_vector_products += r.hessian_vector_products;
    if (!r.converged() && state.failed_steps++ == 0) {
      state.first_failure = detail::concat("strain step ", k, " did not converge: ", r.message);
    }
    step_info info{k,
                   sys.boundary().time(),
                   period / double(per_cycle),
                   state.samples,
                   state.cycle,
                   per_cycle,
                   total};
    info.relaxation = &r;
    ++state.samples;
    const bool stop = detail::notify(std::as_const(sys), std::as_const(p), info, observers...);
    if (!r.converged() && protocol.stop_on_failure) {
      result.message = state.first_failure;
      return close(run_status::not_converged);
    }
    if (stop) {
      result.message = state.failed_steps ? state.first_failure
                                          : detail::concat("stopped by the observer at step ", k);
      return close(state.failed_steps ? run_status::not_converged : run_status::stopped);
    }
  }
  state.phase = run_phase::finished;
  if (state.failed_steps) {
    result.message =
        detail::concat(state.failed_steps, " of ", total + 1,
                       " minimisations did not converge; the first: ", state.first_failure);
  }
  return close(state.failed_steps ? run_status::not_converged : run_status::completed);
}

/// The same from the start, with a progress value of its own.
template <class Solver, class System, class Particles, class... Observers>
requires(!std::same_as<std::remove_cvref_t<Observers>, run_state> && ...) run_result
    run_cycles(const quasi_static<Solver>& protocol, System& sys, Particles& p, std::size_t cycles,
               Observers&&... observers) {
  run_state state;
  return run_cycles(protocol, sys, p, cycles, state, std::forward<Observers>(observers)...);
}

}  // namespace granum
