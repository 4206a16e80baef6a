#pragma once
// The vocabulary every run shares, dynamics and statics alike: how a run ended (run_status), the
// result it returns (run_result), what an observer is shown (step_info) and how it may end the
// run (observer_action).
//
// An observer is one callable for every driver, obs(const System&, const Particles&,
// const step_info&) returning void or observer_action; it must not change the run. The
// quasi-static driver also shows it the minimisation of the strain step (step_info::relaxation).

#include <cstddef>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

namespace granum {

enum class run_status {
  completed,      ///< ran the requested steps
  stopped,        ///< an observer or stop condition ended it
  diverged,       ///< the state became non-finite or unphysical
  converged,      ///< a minimiser met its criterion
  not_converged,  ///< a minimiser hit its iteration limit first (statics: some strain step did)
};

inline const char* to_string(run_status s) noexcept {
  switch (s) {
    case run_status::completed:
      return "completed";
    case run_status::stopped:
      return "stopped";
    case run_status::diverged:
      return "diverged";
    case run_status::converged:
      return "converged";
    case run_status::not_converged:
      return "not_converged";
  }
  return "unknown";
}

struct run_result {
  run_status status = run_status::completed;
  std::size_t steps = 0;  ///< steps taken (quasi-static runs: strain steps)
  double time = 0;        ///< simulated time at the end [s] (quasi-static runs have none: 0)
  std::string message;    ///< why it ended, when not completed
  std::vector<std::string> warnings;
  // what the minimisations of a quasi-static run cost (0 for dynamics)
  std::size_t iterations = 0;
  std::size_t force_evaluations = 0;
  std::size_t hessian_vector_products = 0;
  std::size_t failed_steps = 0;  ///< strain steps whose minimisation did not converge

  bool ok() const noexcept {
    return status == run_status::completed || status == run_status::stopped ||
           status == run_status::converged;
  }
};

struct minimize_result;

/// What an observer sees besides the state.
struct step_info {
  std::size_t step;        ///< steps taken in this run (quasi-static runs: strain steps)
  double time;             ///< simulated time [s] (quasi-static runs: the protocol's parameter)
  double dt;               ///< the step [s] (quasi-static runs: protocol time per strain step)
  std::size_t sample = 0;  ///< observations before this one in the run
  std::size_t cycle = 0;   ///< step / steps_per_cycle (0 outside a cyclic protocol)
  std::size_t steps_per_cycle = 0;  ///< 0 outside a cyclic protocol
  std::size_t total_steps = 0;      ///< steps the run is asked for
  /// The minimisation of this strain step (quasi-static runs); null in dynamics.
  const minimize_result* relaxation = nullptr;
  /// Quasi-static runs that recall their cycles: whether this step started from the minimum of
  /// the same phase a cycle earlier, and how far its minimum lies from that one (the largest
  /// displacement of a particle in contact, the contact network's translation removed, over the
  /// smallest radius; NaN where no minimum of that phase was kept).
  bool recalled = false;
  double cycle_distance = std::numeric_limits<double>::quiet_NaN();

  bool quasi_static() const noexcept { return relaxation != nullptr; }
  /// Whether this observation is the state at the start of a cycle.
  bool cycle_start() const noexcept { return steps_per_cycle > 0 && step % steps_per_cycle == 0; }
};

enum class observer_action { proceed, stop };

namespace detail {
template <class Obs, class System, class Particles>
observer_action call_observer(Obs& obs, const System& sys, const Particles& p, const step_info& s) {
  if constexpr (std::is_void_v<decltype(obs(sys, p, s))>) {
    obs(sys, p, s);
    return observer_action::proceed;
  } else {
    return obs(sys, p, s);
  }
}

/// Calls every observer (all of them, even after one asks to stop); true when one asks to stop.
template <class System, class Particles, class... Observers>
bool notify(const System& sys, const Particles& p, const step_info& info, Observers&... obs) {
  bool stop = false;
  ((stop = (call_observer(obs, sys, p, info) == observer_action::stop) || stop), ...);
  return stop;
}
}  // namespace detail

}  // namespace granum
