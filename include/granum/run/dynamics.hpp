#pragma once
// run_cycles(dynamics{...}, sys, p, cycles, [state,] observers...): `cycles` cycles of the box's
// protocol by time stepping, with the observers called on samples_per_cycle evenly spaced
// samples of every cycle and on the initial state (step 0); an observer that declares
// `static constexpr bool every_step = true` (run/checkpoint.hpp's writer) after every step.
//
// Step n goes from t₀ + n Δt to t₀ + (n + 1) Δt, t₀ the box's clock when the run starts
// (run_state::start_time), so a resumed run takes bit for bit the steps of an uninterrupted one.
// The divergence guard and the time-step check are integrate_steps's. The result's status is
// completed, stopped (an observer asked) or diverged.
//
// A run that starts (state not_started) prepares the system. A resumed one (state cycling) does
// not: the system and the particles must be those of the step the state names, forces included,
// as a checkpoint keeps them. Recomputing the forces would change the run, since the stepper's
// last forces saw the half-step velocities (the dashpot) and the ledger's last flows with them.

#include <cstddef>
#include <limits>
#include <type_traits>
#include <utility>

#include "granum/concepts/stepper.hpp"
#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/integrate/integrate.hpp"
#include "granum/integrate/time_step.hpp"
#include "granum/integrate/velocity_verlet.hpp"
#include "granum/run/state.hpp"

namespace granum {

/// A cyclic protocol by time stepping.
template <class St = velocity_verlet>
struct dynamics {
  double dt;                          ///< the time step [s]
  std::size_t steps_per_cycle;        ///< time steps of one protocol period
  std::size_t samples_per_cycle = 1;  ///< observations per cycle; divides steps_per_cycle
  St stepper{};

  void validate() const {
    require_positive("time step", dt);
    if (steps_per_cycle == 0) throw invalid_input("dynamics needs at least one step per cycle");
    if (samples_per_cycle == 0 || steps_per_cycle % samples_per_cycle != 0) {
      throw invalid_input(detail::concat("steps per cycle ", steps_per_cycle,
                                         " is not a multiple of the samples per cycle ",
                                         samples_per_cycle));
    }
  }
};

namespace detail {
inline std::size_t total_steps(std::size_t per_cycle, std::size_t cycles) {
  if (cycles > std::numeric_limits<std::size_t>::max() / per_cycle) {
    throw invalid_input(
        detail::concat(cycles, " cycles of ", per_cycle, " steps do not fit a step counter"));
  }
  return per_cycle * cycles;
}
/// Observers that declare `static constexpr bool every_step = true` (a checkpoint writer) are
/// called after every step, the others only on samples.
template <class Obs>
concept every_step_observer = requires {
  requires std::remove_cvref_t<Obs>::every_step;
};
template <class System, class Particles, class... Observers>
bool notify_every_step(const System& sys, const Particles& p, const step_info& info,
                       Observers&... obs) {
  bool stop = false;
  (
      [&] {
        if constexpr (every_step_observer<Observers>)
          stop |= call_observer(obs, sys, p, info) == observer_action::stop;
      }(),
      ...);
  return stop;
}
inline void check_resume(const run_state& state, std::size_t total) {
  if (state.phase != run_phase::not_started && state.step > total) {
    throw invalid_input(detail::concat("the run's state is at step ", state.step, ", past the ",
                                       total, " steps of the protocol"));
  }
}
}  // namespace detail

/// A system, stepper or observer that does not model DynamicsSystem, Stepper or Observer is
/// refused at compile time with a message naming what it misses.
template <class St, class System, class Particles, class... Observers>
run_result run_cycles(const dynamics<St>& protocol, System& sys, Particles& p, std::size_t cycles,
                      run_state& state, Observers&&... observers) {
  static_assert(detail::check_dynamics<St, System, Particles>() &&
                (detail::check_observer<System, std::remove_cvref_t<Observers>>() && ...));
  protocol.validate();
  const std::size_t per_cycle = protocol.steps_per_cycle;
  const std::size_t total = detail::total_steps(per_cycle, cycles);
  const std::size_t every = per_cycle / protocol.samples_per_cycle;
  detail::check_resume(state, total);
  const double dt = protocol.dt;
  run_result result = state.result();
  result.warnings = check_system_time_step(sys, p, dt);
  if (state.phase == run_phase::not_started) {
    sys.prepare(p);
    state.start_time = sys.boundary().time();
  }
  const double t0 = state.start_time;
  result.time = t0 + double(state.step) * dt;
  auto observe = [&](std::size_t n, double t) {
    const step_info info{n, t, dt, state.samples, state.cycle, per_cycle, total};
    ++state.samples;
    return detail::notify(sys, p, info, observers...);
  };
  if (state.phase == run_phase::not_started) {
    state.phase = run_phase::cycling;
    state.step = state.cycle = 0;
    if (observe(0, t0)) {
      result.status = run_status::stopped;
      result.message = "stopped by an observer at step 0";
      return result;
    }
  }
  for (std::size_t n = state.step; n < total; ++n) {
    const bool stable = detail::guarded_step(protocol.stepper, sys, p, t0, dt, n, result);
    state.step = n + 1;
    state.cycle = state.step / per_cycle;
    if (!stable) return result;
    const bool sample = state.step % every == 0;
    if (sample ? observe(state.step, result.time)
               : detail::notify_every_step(std::as_const(sys), std::as_const(p),
                                           step_info{state.step, result.time, dt, state.samples,
                                                     state.cycle, per_cycle, total},
                                           observers...)) {
      result.status = run_status::stopped;
      result.message = detail::concat("stopped by an observer at step ", state.step);
      return result;
    }
  }
  state.phase = run_phase::finished;
  return result;
}

/// The same from the start, with a progress value of its own.
template <class St, class System, class Particles, class... Observers>
requires(!std::same_as<std::remove_cvref_t<Observers>, run_state> && ...) run_result
    run_cycles(const dynamics<St>& protocol, System& sys, Particles& p, std::size_t cycles,
               Observers&&... observers) {
  run_state state;
  return run_cycles(protocol, sys, p, cycles, state, std::forward<Observers>(observers)...);
}

}  // namespace granum
