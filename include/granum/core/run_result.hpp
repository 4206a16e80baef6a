#pragma once
// The result every run returns: how it ended, how far it got, and what it warned about.

#include <cstddef>
#include <string>
#include <vector>

namespace granum {

enum class run_status {
  completed,      ///< ran the requested steps
  stopped,        ///< an observer or stop condition ended it
  diverged,       ///< the state became non-finite or unphysical
  converged,      ///< a minimiser met its criterion
  not_converged,  ///< a minimiser hit its iteration limit first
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
  std::size_t steps = 0;  ///< steps (or iterations) taken
  double time = 0;        ///< simulated time at the end [s]
  std::string message;    ///< why it ended, when not completed
  std::vector<std::string> warnings;

  bool ok() const noexcept {
    return status == run_status::completed || status == run_status::stopped ||
           status == run_status::converged;
  }
};

}  // namespace granum
