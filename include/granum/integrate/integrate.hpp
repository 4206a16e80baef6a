#pragma once
// Drivers: free functions that run a stepper on a system with observers (odeint's shape, with
// a result object and observers that may end the run).
//
// An observer is a callable obs(const System&, const Particles&, const step_info&) returning
// void or observer_action (core/run_result.hpp); it sees the state after every step (and the
// initial one, step 0), must not change the run, and may ask it to stop. every(k, obs) thins it
// out; stop_when(pred) turns a predicate into a stop condition. Cyclic protocols with samples,
// progress that can be saved and resumed, and the quasi-static path: run/cycles.hpp.

#include <cmath>
#include <cstddef>
#include <string>
#include <type_traits>
#include <utility>

#include "granum/concepts/stepper.hpp"
#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/integrate/time_step.hpp"
#include "granum/observe/measures.hpp"

namespace granum {

/// Calls obs on every k-th step (and step 0).
template <class Obs>
auto every(std::size_t k, Obs obs) {
  if (k == 0) throw invalid_input("every(k, ...) needs k >= 1");
  return [k, obs = std::move(obs)](const auto& sys, const auto& p, const step_info& s) mutable {
    if (s.step % k != 0) return observer_action::proceed;
    return detail::call_observer(obs, sys, p, s);
  };
}

/// Stops the run when pred(sys, p, info) is true.
template <class Pred>
auto stop_when(Pred pred) {
  return [pred = std::move(pred)](const auto& sys, const auto& p, const step_info& s) mutable {
    return pred(sys, p, s) ? observer_action::stop : observer_action::proceed;
  };
}

namespace detail {
/// Step n of a run (from t0 + n dt to t0 + (n + 1) dt) with the drivers' divergence guard: false,
/// with the result closed as diverged, when the kinetic energy is not finite, an overlap reached
/// the system's divergence_overlap, or the step raised a run_error (then steps and time are those
/// before it). Fills result.steps and result.time.
template <class St, class System>
bool guarded_step(const St& stepper, System& sys, typename System::particles_type& p, double t0,
                  double dt, std::size_t n, run_result& result) {
  const double t = t0 + double(n) * dt;
  const double t_next = t0 + double(n + 1) * dt;
  double kinetic = 0;
  try {
    kinetic = stepper.do_step(sys, p, t, t_next - t);
  } catch (const run_error& e) {  // the step cannot be taken (e.g. the box broke the minimum image)
    result.steps = n;
    result.time = t;
    result.status = run_status::diverged;
    result.message = detail::concat("the run stopped at step ", n + 1, " (t = ", t_next,
                                    " s): ", e.what());
    return false;
  }
  result.steps = n + 1;
  result.time = t_next;
  if (!std::isfinite(kinetic)) {
    std::size_t i = 0;
    while (i < p.size() && p.velocities()[i].allFinite() && p.positions()[i].allFinite()) ++i;
    result.status = run_status::diverged;
    result.message = detail::concat(
        "the run went unstable at step ", n + 1, " (t = ", t_next,
        " s): the kinetic energy is not finite",
        i < p.size() ? detail::concat(" (particle id ", p.ids()[i], " first)") : std::string());
    return false;
  }
  if (sys.flows().excessive_overlap) {
    const auto deepest = observe::deepest_contact(sys, p);
    result.status = run_status::diverged;
    result.message = detail::concat(
        "the run went unstable at step ", n + 1, " (t = ", t_next, " s): the overlap of particles ",
        deepest.first, " and ", deepest.second, " (ids) reached ", deepest.relative_overlap,
        " of their contact distance (limit ", System::divergence_overlap, ")");
    return false;
  }
  return true;
}
}  // namespace detail

/// Runs `steps` steps of size dt from the system's current time. A system, stepper or observer
/// that does not model DynamicsSystem, Stepper or Observer is refused at compile time with a
/// message naming what it misses.
template <class St, class System, class Particles, class... Observers>
run_result integrate_steps(const St& stepper, System& sys, Particles& p, double dt,
                           std::size_t steps, Observers&&... observers) {
  static_assert(detail::check_dynamics<St, System, Particles>() &&
                (detail::check_observer<System, std::remove_cvref_t<Observers>>() && ...));
  run_result result;
  result.warnings = check_system_time_step(sys, p, dt);
  sys.prepare(p);
  const double t0 = sys.boundary().time();
  result.time = t0;
  auto observe = [&](std::size_t n, double t) {
    step_info info{n, t, dt};
    info.sample = n;
    info.total_steps = steps;
    return detail::notify(sys, p, info, observers...);
  };
  if (observe(0, t0)) {
    result.status = run_status::stopped;
    result.message = "stopped by an observer at step 0";
    return result;
  }
  for (std::size_t n = 0; n < steps; ++n) {
    if (!detail::guarded_step(stepper, sys, p, t0, dt, n, result)) return result;
    if (observe(n + 1, result.time)) {
      result.status = run_status::stopped;
      result.message = detail::concat("stopped by an observer at step ", n + 1);
      return result;
    }
  }
  return result;
}

}  // namespace granum
