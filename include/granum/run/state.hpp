#pragma once
// The progress of a cyclic run as a plain value: the drivers of run/cycles.hpp read it when they
// start and update it as they go, so that a run can be saved between steps and resumed.
//
// A driver given a state in phase not_started records the box's clock as start_time, observes the
// initial state and moves to cycling; given one in phase cycling it continues after `step`
// without observing it again; at the end it sets finished. The driver updates the state before
// it calls the observers of a step, so an observer that saves a checkpoint (the last in the list,
// after those that write the sample) saves a state in which this sample is done.
//
// What a restart restores, besides the particles and the system (core state, ledger, box clock):
// this value, the lengths of the output files (output_directory::lengths(), to truncate
// them to on resuming), and the public members of the observers that accumulate (energy
// balance, inertial-number maximum, VTK series). A quasi-static run that recalls its cycles
// (quasi_static::recall_cycles) keeps the last cycle's minima here as well (cycle_minima).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "granum/core/run_result.hpp"

namespace granum {

enum class run_phase {
  not_started,  ///< nothing done yet: the driver observes the initial state first
  cycling,      ///< the protocol is under way; `step` is done and observed
  finished,     ///< the protocol's steps are all done
};

inline const char* to_string(run_phase p) noexcept {
  switch (p) {
    case run_phase::not_started:
      return "not_started";
    case run_phase::cycling:
      return "cycling";
    case run_phase::finished:
      return "finished";
  }
  return "unknown";
}

/// The minima of the last cycle's strain steps, one per phase of the cycle, kept by a
/// quasi-static run that recalls its cycles (run/quasi_static.hpp): plain values, so that a
/// checkpoint holds them and a resumed run recalls as the whole run does.
struct cycle_minima {
  std::size_t phases = 0;     ///< strain steps per cycle (0: nothing kept)
  std::size_t particles = 0;  ///< N
  int dimension = 0;          ///< D
  /// phases × N × D: the relaxed positions of the last step of each phase, particle by rank of
  /// id (the smallest id first)
  std::vector<double> positions;
  /// phases × D: the box lengths of those steps
  std::vector<double> lengths;
  std::vector<std::uint64_t> contacts;  ///< phases: the touching pairs of those minima
  std::vector<std::int8_t> kept;        ///< phases: whether that phase holds a minimum
  /// Whether the last step's minimum repeated the one of the same phase a cycle earlier, and the
  /// translation of the contact network between the two (D values).
  bool repeated = false;
  std::vector<double> drift;

  bool empty() const noexcept { return phases == 0; }
};

struct run_state {
  run_phase phase = run_phase::not_started;
  std::size_t step = 0;     ///< time steps taken (quasi-static: the last strain step done)
  std::size_t cycle = 0;    ///< step / steps per cycle
  std::size_t samples = 0;  ///< observations made, the initial one included
  double start_time = 0;    ///< the box's clock at step 0 [s]
  // quasi-static runs: what the minimisations so far cost
  std::size_t iterations = 0;
  std::size_t force_evaluations = 0;
  std::size_t hessian_vector_products = 0;
  std::size_t failed_steps = 0;  ///< strain steps whose minimisation did not converge
  std::string first_failure;     ///< the message of the first of them
  cycle_minima minima;           ///< quasi-static runs that recall their cycles

  /// The counters as a result (status and message are the driver's).
  run_result result() const {
    run_result r;
    r.steps = step;
    r.iterations = iterations;
    r.force_evaluations = force_evaluations;
    r.hessian_vector_products = hessian_vector_products;
    r.failed_steps = failed_steps;
    return r;
  }
};

}  // namespace granum
