#pragma once
// Checkpoints of a cyclic run (run/cycles.hpp) and resuming from them, bit for bit.
//
// A checkpoint of a run holds, in sections of granum/io/checkpoint.hpp (docs/checkpoint.md):
// the system's exact state and the particles (io::save_system: "system.*"), the driver's
// progress (run_state: "run.state.*"), the length of every output file (output_directory::
// lengths(): "run.outputs.*"), the run's parameters ("run.parameters") and what the program adds
// (derived values, the accumulated members of its observers: save_accumulated below).
//
//   checkpoint_writer writer(path, every, parameters, state, out, [&](io::checkpoint& c) {...});
//   run_cycles(protocol, sys, p, cycles, state, trace, ..., writer);   // the writer last
//
// The writer is an every-step observer: the dynamics driver calls it after every time step (the
// other observers only on samples), the quasi-static driver after every strain step. It writes
// when the step is a multiple of `every` and, after SIGINT or SIGTERM (install_stop_signals()),
// at the next step, then stops the run. Being last, it records the files with this step's rows.
//
// Resuming: load the checkpoint, compare its parameters (io::check_parameters), construct the
// system from them, io::restore_system, load_run_state, open the output_directory with
// load_output_lengths (which cuts every file back), restore_accumulated into the observers, and
// call run_cycles with the restored state: it does not prepare the system again.

#include <cmath>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/io/checkpoint.hpp"
#include "granum/run/observers.hpp"
#include "granum/run/output.hpp"
#include "granum/run/state.hpp"

namespace granum {

inline void save_run_state(io::checkpoint& c, const run_state& s) {
  c.put_array<std::uint64_t>("run.state.counters",
                             {std::uint64_t(s.phase), s.step, s.cycle, s.samples, s.iterations,
                              s.force_evaluations, s.hessian_vector_products, s.failed_steps});
  c.put_value<double>("run.state.start_time", s.start_time);
  c.put_text("run.state.first_failure", s.first_failure);
  const cycle_minima& m = s.minima;
  if (m.empty()) return;
  c.put_array<std::uint64_t>(
      "run.state.minima.counters",
      {m.phases, m.particles, std::uint64_t(m.dimension), std::uint64_t(m.repeated)});
  c.put_array<double>("run.state.minima.positions", m.positions);
  c.put_array<double>("run.state.minima.lengths", m.lengths);
  c.put_array<std::uint64_t>("run.state.minima.contacts", m.contacts);
  c.put_array<std::int8_t>("run.state.minima.kept", m.kept);
  c.put_array<double>("run.state.minima.drift", m.drift);
}

/// The run_state save_run_state saved; refuses an unknown phase or counters that contradict it.
inline run_state load_run_state(const io::checkpoint& c) {
  const auto n = c.array<std::uint64_t>("run.state.counters", 8);
  if (n[0] > std::uint64_t(run_phase::finished))
    c.refuse_section("run.state.counters", detail::concat("has an unknown run phase ", n[0]));
  if (n[3] > n[1] + 1 || n[7] > n[1] + 1)
    c.refuse_section("run.state.counters", "counts more samples or failures than steps");
  run_state s;
  s.phase = run_phase(n[0]);
  s.step = std::size_t(n[1]);
  s.cycle = std::size_t(n[2]);
  s.samples = std::size_t(n[3]);
  s.iterations = std::size_t(n[4]);
  s.force_evaluations = std::size_t(n[5]);
  s.hessian_vector_products = std::size_t(n[6]);
  s.failed_steps = std::size_t(n[7]);
  s.start_time = c.value<double>("run.state.start_time");
  if (!std::isfinite(s.start_time))
    c.refuse_section("run.state.start_time", "is not finite");
  s.first_failure = c.text("run.state.first_failure");
  if (c.contains("run.state.minima.counters")) {  // a quasi-static run that recalls its cycles
    const auto m = c.array<std::uint64_t>("run.state.minima.counters", 4);
    if (m[0] == 0 || m[1] == 0 || m[2] < 1 || m[2] > 3 || m[3] > 1 ||
        m[0] > std::uint64_t(-1) / m[1] / m[2])
      c.refuse_section("run.state.minima.counters", "describes no cycle of minima");
    cycle_minima& k = s.minima;
    k.phases = std::size_t(m[0]);
    k.particles = std::size_t(m[1]);
    k.dimension = int(m[2]);
    k.repeated = m[3] != 0;
    const std::size_t d = std::size_t(k.dimension);
    k.positions = c.array<double>("run.state.minima.positions", k.phases * k.particles * d);
    k.lengths = c.array<double>("run.state.minima.lengths", k.phases * d);
    k.contacts = c.array<std::uint64_t>("run.state.minima.contacts", k.phases);
    k.kept = c.array<std::int8_t>("run.state.minima.kept", k.phases);
    k.drift = c.array<double>("run.state.minima.drift", d);
    for (double v : k.positions)
      if (!std::isfinite(v))
        c.refuse_section("run.state.minima.positions", "holds a value that is not finite");
    for (std::size_t phase = 0; phase < k.phases; ++phase) {
      if (k.kept[phase] != 0 && k.kept[phase] != 1)
        c.refuse_section("run.state.minima.kept", "holds a flag that is neither 0 nor 1");
      for (std::size_t a = 0; a < d; ++a) {
        const double v = k.lengths[phase * d + a];
        if (!std::isfinite(v) || (k.kept[phase] ? !(v > 0) : v < 0))
          c.refuse_section("run.state.minima.lengths",
                           "holds a box length that is not finite, negative, or 0 for a kept "
                           "phase");
      }
    }
  }
  return s;
}

inline void save_output_lengths(io::checkpoint& c, const std::vector<output_length>& files) {
  std::vector<std::string> names;
  std::vector<std::uint64_t> bytes;
  for (const auto& f : files) names.push_back(f.name), bytes.push_back(f.bytes);
  c.put_strings("run.outputs.names", names);
  c.put_array<std::uint64_t>("run.outputs.bytes", bytes);
}

/// The lengths save_output_lengths saved; refuses a name that is not a plain file name and, with
/// `dir` given, a file of dir that is missing or shorter than recorded (before any is cut back).
inline std::vector<output_length> load_output_lengths(const io::checkpoint& c,
                                                      const std::filesystem::path& dir = {}) {
  const auto names = c.strings("run.outputs.names");
  const auto bytes = c.array<std::uint64_t>("run.outputs.bytes", names.size());
  std::vector<output_length> out;
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (names[k].empty() || names[k] == "." || names[k] == ".." ||
        names[k].find_first_of("/\\") != std::string::npos)
      c.refuse_section("run.outputs.names", "names '" + names[k] + "', not a file name");
    out.push_back({names[k], bytes[k]});
    std::error_code error;
    const auto size = std::filesystem::file_size(dir / names[k], error);
    if (!dir.empty() && (error || size < bytes[k]))
      throw invalid_input(detail::concat(c.source(), ": output ", (dir / names[k]).string(),
                                         " cannot be resumed: it holds ", error ? 0 : size,
                                         " bytes, fewer than the ", bytes[k], " recorded"));
  }
  return out;
}

/// The checkpoint at `path`, for a restart with parameters `current`: refuses (a
/// parameter_conflict naming it) the first parameter that differs from the checkpoint's
/// run.parameters, except those in may_differ and those the checkpoint lacks that are at their
/// `defaults` value, with the values of the parameters in `paths` compared as file paths
/// (io::check_parameters); malformed files as io::checkpoint::load does.
inline io::checkpoint load_for_restart(const std::string& path, const io::parameter_list& current,
                                       std::initializer_list<std::string_view> may_differ,
                                       std::string_view what = "parameter",
                                       const io::parameter_list& defaults = {},
                                       std::initializer_list<std::string_view> paths = {}) {
  io::checkpoint c = io::checkpoint::load(path);
  try {
    io::check_parameters(c.parameters("run.parameters"), current, may_differ, what, defaults,
                         paths);
  } catch (const invalid_input& e) {
    throw parameter_conflict(detail::concat(path, ": ", e.what()));
  }
  return c;
}

// ---- the accumulated members of the observers ----

inline void save_accumulated(io::checkpoint& c, const energy_balance& b) {
  c.put_array<double>("run.energy_balance", {b.initial, b.scale, b.error});
}
inline void restore_accumulated(const io::checkpoint& c, energy_balance& b) {
  const auto v = c.array<double>("run.energy_balance", 3);
  b.initial = v[0], b.scale = v[1], b.error = v[2];
}

template <int D>
void save_accumulated(io::checkpoint& c, const trace_recorder<D>& t) {
  c.put_value<double>("run.trace.max_inertial_number", t.max_inertial_number);
  c.put_array<std::uint64_t>("run.trace.inertial_exceeded",
                             {std::uint64_t(t.inertial_exceeded), t.inertial_exceeded_at});
  c.put_value<double>("run.trace.max_energy_ratio", t.max_energy_ratio);
  c.put_value<std::uint64_t>("run.trace.max_energy_ratio_at", t.max_energy_ratio_at);
}
template <int D>
void restore_accumulated(const io::checkpoint& c, trace_recorder<D>& t) {
  t.max_inertial_number = c.value<double>("run.trace.max_inertial_number");
  const auto v = c.array<std::uint64_t>("run.trace.inertial_exceeded", 2);
  t.inertial_exceeded = v[0] != 0;
  t.inertial_exceeded_at = std::size_t(v[1]);
  t.max_energy_ratio = c.value<double>("run.trace.max_energy_ratio");
  t.max_energy_ratio_at = std::size_t(c.value<std::uint64_t>("run.trace.max_energy_ratio_at"));
}

template <int D>
void save_accumulated(io::checkpoint& c, const vtk_series<D>& v) {
  std::vector<std::string> names;
  std::vector<double> times;
  for (const auto& [name, time] : v.snapshots) names.push_back(name), times.push_back(time);
  c.put_strings("run.vtk.names", names);
  c.put_array<double>("run.vtk.times", times);
}
template <int D>
void restore_accumulated(const io::checkpoint& c, vtk_series<D>& v) {
  const auto names = c.strings("run.vtk.names");
  const auto times = c.array<double>("run.vtk.times", names.size());
  v.snapshots.clear();
  for (std::size_t k = 0; k < names.size(); ++k) v.snapshots.emplace_back(names[k], times[k]);
}

/// Each observer's save_accumulated / restore_accumulated, in turn.
template <class... Observers>
requires(sizeof...(Observers) > 1) void save_accumulated(io::checkpoint& c,
                                                         const Observers&... observers) {
  (save_accumulated(c, observers), ...);
}
template <class... Observers>
requires(sizeof...(Observers) > 1) void restore_accumulated(const io::checkpoint& c,
                                                            Observers&... observers) {
  (restore_accumulated(c, observers), ...);
}

// ---- stopping on a signal ----

namespace detail {
inline volatile std::sig_atomic_t stop_signal = 0;
inline void record_stop_signal(int signal) { stop_signal = signal; }
}  // namespace detail

/// SIGINT and SIGTERM only record that they arrived (stop_signal_received()); a
/// checkpoint_writer then writes a checkpoint at the next step and stops the run.
inline void install_stop_signals() {
  std::signal(SIGINT, detail::record_stop_signal);
  std::signal(SIGTERM, detail::record_stop_signal);
}
/// The last SIGINT or SIGTERM received since install_stop_signals(), or 0.
inline int stop_signal_received() noexcept { return detail::stop_signal; }

/// The observer that writes a run's checkpoints (see the header), atomically, to `path`.
class checkpoint_writer {
 public:
  static constexpr bool every_step = true;  ///< the dynamics driver calls it after every step

  /// `every`: steps between checkpoints (0: only on a stop signal); `extra` adds the program's
  /// sections (derived values, observers' accumulated members).
  checkpoint_writer(std::string path, std::size_t every, io::parameter_list parameters,
                    const run_state& state, output_directory& out,
                    std::function<void(io::checkpoint&)> extra = {})
      : path_(std::move(path)),
        every_(every),
        parameters_(std::move(parameters)),
        state_(&state),
        out_(&out),
        extra_(std::move(extra)) {}

  template <class System, class Particles>
  observer_action operator()(const System& sys, const Particles& p, const step_info& info) {
    const int sig = stop_signal_received();
    if constexpr (!requires { sys.state(); }) {
      // a system without a state to save (frictional_system): a stop signal only ends the run
      if (!sig) return observer_action::proceed;
      signal = sig;
      last_step = state_->step;
      resumable_ = false;
      return observer_action::stop;
    } else {
      if (!sig && (every_ == 0 || info.step == 0 || info.step % every_ != 0))
        return observer_action::proceed;
      save(sys, p);
      if (!sig) return observer_action::proceed;
      signal = sig;
      return observer_action::stop;
    }
  }

  /// Writes the checkpoint of the system and particles as they are now.
  template <class System, class Particles>
  void save(const System& sys, const Particles& p) {
    io::checkpoint c;
    io::save_system(c, sys, p);
    c.put_parameters("run.parameters", parameters_);
    save_run_state(c, *state_);
    save_output_lengths(c, out_->lengths());
    if (extra_) extra_(c);
    c.save(path_);
    ++written;
    last_step = state_->step;
  }

  /// "interrupted by signal 2 after step 1200; resume with --restart PATH" (when signal is set).
  std::string interruption() const {
    if (!resumable_)
      return detail::concat("interrupted by signal ", signal, " after step ", last_step,
                            "; this system keeps no checkpoint, so the run cannot resume");
    return detail::concat("interrupted by signal ", signal, " after step ", last_step,
                          "; resume with --restart ", path_);
  }

  int signal = 0;             ///< the signal that stopped the run (0: none)
  std::size_t written = 0;    ///< checkpoints written
  std::size_t last_step = 0;  ///< the step of the last of them

 private:
  std::string path_;
  std::size_t every_;
  io::parameter_list parameters_;
  const run_state* state_;
  output_directory* out_;
  std::function<void(io::checkpoint&)> extra_;
  bool resumable_ = true;
};

}  // namespace granum
