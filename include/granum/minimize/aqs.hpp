#pragma once
// Athermal quasi-static (AQS) deformation (SPEC §4; Maloney & Lemaître, PRE 74, 016118 (2006),
// doi:10.1103/PhysRevE.74.016118): the box follows its deformation protocol (the same protocols
// as the dynamics) in K strain steps per cycle; each step maps the box and the positions
// affinely (x_α ← x_α L'_α/L_α, the system's affine drive), then minimises the energy at fixed
// box. The observer sees the initial state (step 0, after a first minimisation) and every step.
//
// Protocol time is only a parameter of the box path here: step k of a run starting at t₀ puts
// the box at t₀ + k T/K, T the protocol's period (one cycle; for linear_ramp, its duration).
// Statics have no rate: after each affine step the box is held (zero strain rate) and the
// velocities are zero, so observers that read contact forces (stress) see the conservative
// forces only. p.forces() holds the conservative forces after every step.
//
// The observer is obs(const System&, const Particles&, std::size_t step, const minimize_result&)
// returning void or observer_action (stop ends the run). A step that does not converge is
// reported in its minimize_result and counted; options.stop_on_failure ends the run there.
//
// Resuming: the driver's state between strain steps is the step reached and the box's time at
// step 0. A run stopped after step k (e.g. restored from a checkpoint written by its observer)
// continues with options.first_step = k + 1 and options.origin_time = that time: step j then puts
// the box at origin_time + j T/K as in the run that was never stopped, and there is no initial
// minimisation. The result's steps is the last strain step reached; its evaluation and failure
// counts are those of this call.

#include <cstddef>
#include <string>
#include <type_traits>
#include <utility>

#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/integrate/integrate.hpp"
#include "granum/minimize/driver.hpp"
#include "granum/minimize/solver.hpp"

namespace granum::minimize {

struct aqs_options {
  bool stop_on_failure = false;  ///< end the run at the first step that does not converge
  /// Resume at this strain step (0: a fresh run, which starts with step 0's minimisation).
  std::size_t first_step = 0;
  /// With first_step > 0: the box's time at step 0 of the run being resumed [s].
  double origin_time = 0;
};

struct aqs_result {
  run_status status = run_status::completed;  ///< completed, stopped or not_converged
  std::string message;
  std::size_t steps = 0;         ///< strain steps taken
  std::size_t failed_steps = 0;  ///< steps whose minimisation did not converge
  std::size_t iterations = 0;
  std::size_t force_evaluations = 0;
  std::size_t hessian_vector_products = 0;
  bool ok() const noexcept {
    return status == run_status::completed || status == run_status::stopped;
  }
};

namespace detail {

template <class Obs, class System, class Particles>
observer_action call_aqs_observer(Obs& obs, const System& sys, const Particles& p, std::size_t step,
                                  const minimize_result& r) {
  if constexpr (std::is_void_v<decltype(obs(sys, p, step, r))>) {
    obs(sys, p, step, r);
    return observer_action::proceed;
  } else {
    return obs(sys, p, step, r);
  }
}

}  // namespace detail

/// An observer that does nothing.
struct no_aqs_observer {
  template <class System, class Particles>
  void operator()(const System&, const Particles&, std::size_t, const minimize_result&) const {}
};

/// Runs `cycles` cycles of `strain_steps_per_cycle` AQS steps of the box's protocol with solver
/// (a minimiser policy or an any_minimizer) to the given criteria.
template <ForceSystem System, class Solver, class Observer = no_aqs_observer>
aqs_result aqs(System& sys, typename System::particles_type& p, std::size_t strain_steps_per_cycle,
               std::size_t cycles, const Solver& solver, const convergence& criteria = {},
               Observer&& observer = {}, const aqs_options& options = {}) {
  if (strain_steps_per_cycle == 0)
    throw invalid_input("aqs needs at least one strain step per cycle");
  const double period = sys.boundary().protocol().period();
  require_positive("protocol period", period);
  aqs_result out;
  const std::size_t total = strain_steps_per_cycle * cycles;
  const std::size_t first = options.first_step;
  const double t0 = first > 0 ? options.origin_time : sys.boundary().time();
  auto time_of = [&](std::size_t k) {
    return t0 + period * double(k) / double(strain_steps_per_cycle);
  };
  if (first > 0) {
    if (first > total + 1)
      throw invalid_input(granum::detail::concat("aqs: resuming at strain step ", first,
                                                 ", but the run has ", total + 1, " steps"));
    if (sys.boundary().time() != time_of(first - 1)) {
      throw invalid_input(granum::detail::concat(
          "aqs: resuming at strain step ", first, " needs the box at t = ", time_of(first - 1),
          " (step ", first - 1, "), but it is at t = ", sys.boundary().time()));
    }
    out.steps = first - 1;
  }
  for (std::size_t k = first; k <= total; ++k) {
    if (k > 0) sys.advance_to(time_of(k), p);
    for (auto& v : p.velocities()) v.setZero();
    sys.boundary().hold();
    const minimize_result r = minimize(sys, p, solver, criteria);
    out.steps = k;
    out.iterations += r.iterations;
    out.force_evaluations += r.force_evaluations;
    out.hessian_vector_products += r.hessian_vector_products;
    if (!r.converged()) {
      if (out.failed_steps++ == 0) {
        out.message = granum::detail::concat("strain step ", k, " did not converge: ", r.message);
      }
    }
    const bool stop = detail::call_aqs_observer(observer, std::as_const(sys), std::as_const(p), k,
                                                r) == observer_action::stop;
    if (!r.converged() && options.stop_on_failure) {
      out.status = run_status::not_converged;
      return out;
    }
    if (stop) {
      out.status = out.failed_steps ? run_status::not_converged : run_status::stopped;
      if (!out.failed_steps)
        out.message = granum::detail::concat("stopped by the observer at step ", k);
      return out;
    }
  }
  out.status = out.failed_steps ? run_status::not_converged : run_status::completed;
  if (out.failed_steps) {
    out.message =
        granum::detail::concat(out.failed_steps, " of ", total + 1,
                               " minimisations did not converge; the first: ", out.message);
  }
  return out;
}

}  // namespace granum::minimize
