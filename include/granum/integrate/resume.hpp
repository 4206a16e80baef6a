#pragma once
// Continuing a dynamics run that was stopped after a step (e.g. restored from a checkpoint) so
// that it ends bit-identical to the run that was never stopped.
//
// integrate_steps(stepper, sys, p, dt, steps) started at box time t₀ takes step n from
// t₀ + (n − 1) dt to t₀ + n dt, each product n·dt rounded once. A second call started from the
// box's time after k steps would compute (t₀ + k dt) + m dt instead, which differs in the last
// bit, and would prepare() the system again, which recomputes the forces with the end-of-step
// velocities. step_clock keeps t₀, dt and the step count, and continue_steps takes steps
// k + 1, k + 2, ... at exactly the times of the uninterrupted run, without preparing: the forces
// in p and the system's state are those the last step left (or a restore() put back).

#include <cstddef>
#include <cstdint>

#include "granum/core/error.hpp"
#include "granum/integrate/integrate.hpp"

namespace granum {

/// The clock of a run of equal steps: step n ends at origin + n dt, the time integrate_steps
/// gives step n of a run that started at origin.
struct step_clock {
  double origin = 0;       ///< the box's time at step 0 [s]
  double dt = 0;           ///< the step [s]
  std::uint64_t step = 0;  ///< steps taken
  double time_of(std::uint64_t n) const noexcept { return origin + double(n) * dt; }
  double time() const noexcept { return time_of(step); }
};

/// Takes `steps` more steps of a run stopped after clock.step steps; clock.step counts them.
/// Observers see the run's step count (clock.step after each step), not this call's. The box
/// must be at clock.time(), to the bit.
template <class St, ForceSystem System, class... Observers>
requires Stepper<St, System> &&(Observer<std::remove_cvref_t<Observers>, System>&&...)run_result
    continue_steps(const St& stepper, System& sys, typename System::particles_type& p,
                   step_clock& clock, std::size_t steps, Observers&&... observers) {
  require_positive("time step", clock.dt);
  if (sys.boundary().time() != clock.time()) {
    throw invalid_input(detail::concat("continue_steps: the box is at t = ", sys.boundary().time(),
                                       " s, but step ", clock.step, " of the clock ends at ",
                                       clock.time(), " s"));
  }
  run_result result;
  result.warnings = check_system_time_step(sys, p, clock.dt);
  result.time = clock.time();
  for (std::size_t done = 0; done < steps; ++done) {
    const std::uint64_t n = clock.step;
    const bool stable = detail::guarded_step(stepper, sys, p, clock.origin, clock.dt, n, result);
    clock.step = n + 1;
    result.steps = done + 1;  // guarded_step counts the run's steps; this call's are reported
    if (!stable) return result;
    if (detail::notify(sys, p, step_info{std::size_t(clock.step), result.time, clock.dt},
                       observers...)) {
      result.status = run_status::stopped;
      result.message = detail::concat("stopped by an observer at step ", clock.step);
      return result;
    }
  }
  return result;
}

}  // namespace granum
