#pragma once
// Observers of the cyclic drivers (run/cycles.hpp), one call signature for dynamics and statics:
//   trace_recorder<D>    trace.csv, one row per sample: strain, box, stress, fabric,
//                        coordination, energies, inertial number (statics: time, E_kin and I
//                        are 0), the coordination without rattlers
//   cycle_recorder       cycles.csv, the state at the start of every cycle
//   energy_balance       the drift of E_kin + E_pot + dissipated − work (dynamics)
//   solver_costs         solver_steps.csv, the cost of every minimisation (statics), flushed per
//                        row so that a long run keeps what it did
//   progress_line        percentage, cycle, speed and ETA on a terminal line, once a second
//   vtk_series<D>        ParaView snapshots every k samples and their collection snapshots.pvd
//   contact_network<D>   contacts.csv every k samples: per contact the particle ids, branch
//                        vector, normal, overlap and normal force (force-chain analysis)
// Files are opened in a output_directory, so a checkpoint can record their lengths. The
// members an observer accumulates are public: a restart restores them with the run_state.
// Numbers are written with 17 significant digits; columns are only ever added at the end.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "granum/core/convergence.hpp"
#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/io/packing_csv.hpp"
#include "granum/io/vtk.hpp"
#include "granum/observe/measures.hpp"
#include "granum/run/output.hpp"

namespace granum {

namespace detail {
/// "eps_xx,eps_yy[,eps_zz]" (the axis doubled) or, with doubled = false, "Lx,Ly[,Lz]".
inline std::string axis_columns(int dimension, const std::string& prefix, bool doubled = true) {
  const char* axes[] = {"x", "y", "z"};
  std::string s;
  for (int a = 0; a < dimension; ++a)
    s += (a ? "," : "") + prefix + axes[a] + (doubled ? axes[a] : "");
  return s;
}
}  // namespace detail

struct trace_options {
  double mean_diameter;  ///< d̄ of the inertial number [m]
  double density;        ///< ρ of the inertial number
  /// The inertial number the run was set up for (reported by quasi_static_warning).
  double inertial_target = std::numeric_limits<double>::infinity();
  /// The quasi-static criterion: E_kin/E_pot below this at every sample after the first
  /// energy_ratio_grace of the first cycle (the seed's 0.002; infinity: not checked).
  double energy_ratio_limit = std::numeric_limits<double>::infinity();
  double energy_ratio_grace = 0.01;  ///< the fraction of the first cycle left out of the check
};

/// trace.csv: step,time,cycle,gamma,eps_αα…,L_α…,sigma_αα…,sigma_xy,p,tau,tau_over_p,
/// fabric_αα…,fabric_xy,coordination,ekin,epot,ekin_over_epot,inertial_number,
/// coordination_without_rattlers (2 N_c'/(N − N_r), observe::fabric's rattlers removed).
template <int D>
class trace_recorder {
 public:
  trace_recorder(output_directory& out, trace_options options,
                 const std::string& name = "trace.csv")
      : options_(options), out_(&out.open(name, header())) {}

  static std::string header() {
    using detail::axis_columns;
    return "step,time,cycle,gamma," + axis_columns(D, "eps_") + "," + axis_columns(D, "L", false) +
           "," + axis_columns(D, "sigma_") + ",sigma_xy,p,tau,tau_over_p," +
           axis_columns(D, "fabric_") +
           ",fabric_xy,coordination,ekin,epot,ekin_over_epot,inertial_number,"
           "coordination_without_rattlers\n";
  }

  template <class System, class Particles>
  void operator()(const System& s, const Particles& q, const step_info& info) {
    using io::detail::exact;
    const bool statics = info.quasi_static();
    const auto sigma = observe::stress(s, q);
    const auto fab = observe::fabric(s, q);
    const auto e = observe::energies(s, q);
    const double pressure = observe::pressure<D>(sigma);
    const double tau = observe::deviatoric_stress<D>(sigma);
    const auto eps = observe::strain(s.boundary());
    const double gamma = eps[1] - eps[0];
    double inertial = 0;
    if (!statics && info.step > 0) {
      inertial = observe::inertial_number(observe::deviatoric_strain_rate(s.boundary()),
                                          options_.mean_diameter, pressure, options_.density);
      max_inertial_number = std::max(max_inertial_number, inertial);
      if (inertial > options_.inertial_target && !inertial_exceeded) {
        inertial_exceeded = true;
        inertial_exceeded_at = info.step;
      }
      const bool grace =
          info.steps_per_cycle > 0 && info.step < info.steps_per_cycle &&
          double(info.step) < options_.energy_ratio_grace * double(info.steps_per_cycle);
      if (!grace && e.ratio > max_energy_ratio) {
        max_energy_ratio = e.ratio;
        max_energy_ratio_at = info.step;
      }
    }
    std::ostream& o = *out_;
    o << info.step << ',' << exact(statics ? 0.0 : info.time) << ',' << info.cycle << ','
      << exact(gamma);
    for (int a = 0; a < D; ++a) o << ',' << exact(eps[a]);
    for (int a = 0; a < D; ++a) o << ',' << exact(s.boundary().lengths()[a]);
    for (int a = 0; a < D; ++a) o << ',' << exact(sigma(a, a));
    o << ',' << exact(sigma(0, 1)) << ',' << exact(pressure) << ',' << exact(tau) << ','
      << exact(pressure > 0 ? tau / pressure : 0.0);
    for (int a = 0; a < D; ++a) o << ',' << exact(fab.tensor(a, a));
    o << ',' << exact(fab.tensor(0, 1)) << ',' << exact(fab.coordination) << ','
      << exact(statics ? 0.0 : e.kinetic) << ',' << exact(e.potential) << ','
      << exact(statics ? 0.0 : e.ratio) << ',' << exact(inertial) << ','
      << exact(fab.coordination_without_rattlers) << '\n';
  }

  /// Whether the samples so far meet the quasi-static criterion (always in statics).
  bool quasi_static() const noexcept { return !(max_energy_ratio >= options_.energy_ratio_limit); }

  /// The one quasi-static check of a dynamics run: empty when every sample after the grace
  /// period had E_kin/E_pot below the limit; otherwise one message with the largest ratio, where
  /// it was, and the inertial number against the target the run was set up for.
  std::string quasi_static_warning() const {
    if (quasi_static()) return {};
    std::string inertial =
        granum::detail::concat("the inertial number reached ", max_inertial_number);
    if (std::isfinite(options_.inertial_target))
      inertial += granum::detail::concat(
          " against the target ", options_.inertial_target,
          inertial_exceeded
              ? granum::detail::concat(" (above it from step ", inertial_exceeded_at, ")")
              : std::string(" (never above it)"));
    return granum::detail::concat(
        "not quasi-static: E_kin/E_pot reached ", max_energy_ratio, " at step ",
        max_energy_ratio_at, ", above the limit ", options_.energy_ratio_limit,
        " (checked after the first ", 100 * options_.energy_ratio_grace, " % of the first cycle); ",
        inertial, "; a slower shear (a lower inertial number or more steps per cycle) lowers it");
  }

  // accumulated over the run
  double max_inertial_number = 0;        ///< the largest inertial number sampled (dynamics)
  bool inertial_exceeded = false;        ///< whether it went above the target
  std::size_t inertial_exceeded_at = 0;  ///< the first step it did
  double max_energy_ratio = 0;           ///< the largest E_kin/E_pot after the grace period
  std::size_t max_energy_ratio_at = 0;   ///< the step of that sample

 private:
  trace_options options_;
  std::ostream* out_;
};

/// cycles.csv: cycle,step,p,tau,tau_over_p,fabric_anisotropy,coordination,ekin_over_epot at the
/// start of every cycle (and the end of the last).
class cycle_recorder {
 public:
  explicit cycle_recorder(output_directory& out, const std::string& name = "cycles.csv")
      : out_(&out.open(name, header())) {}
  static std::string header() {
    return "cycle,step,p,tau,tau_over_p,fabric_anisotropy,coordination,ekin_over_epot\n";
  }

  template <class System, class Particles>
  void operator()(const System& s, const Particles& q, const step_info& info) {
    using io::detail::exact;
    constexpr int D = System::dimension;
    if (!info.cycle_start()) return;
    const auto sigma = observe::stress(s, q);
    const auto fab = observe::fabric(s, q);
    const double pressure = observe::pressure<D>(sigma);
    const double tau = observe::deviatoric_stress<D>(sigma);
    const double ratio = info.quasi_static() ? 0.0 : observe::energies(s, q).ratio;
    *out_ << info.cycle << ',' << info.step << ',' << exact(pressure) << ',' << exact(tau) << ','
          << exact(pressure > 0 ? tau / pressure : 0.0) << ',' << exact(fab.anisotropy) << ','
          << exact(fab.coordination) << ',' << exact(ratio) << '\n';
  }

 private:
  std::ostream* out_;
};

/// The energy balance B = E_kin + E_pot + dissipated − work (constant in an exact run) at every
/// sample of a dynamics run: its largest drift from the first sample, and the scale of the
/// energies it is measured against. Needs the system's energy tracking.
struct energy_balance {
  double initial = 0;  ///< B at step 0
  double scale = 0;    ///< max over samples of E_kin + E_pot, the dissipated energy and |work|
  double error = 0;    ///< max |B − B(0)| [J]

  /// error / scale (0 before anything moved).
  double relative_error() const noexcept { return scale > 0 ? error / scale : 0.0; }

  template <class System, class Particles>
  void operator()(const System& s, const Particles& q, const step_info& info) {
    if (info.quasi_static()) return;
    const auto e = observe::energies(s, q);
    if (info.step == 0) initial = e.balance;
    scale = std::max({scale, e.kinetic + e.potential,
                      e.dissipated_dashpot + e.dissipated_background + e.dissipated_friction,
                      std::abs(e.work)});
    error = std::max(error, std::abs(e.balance - initial));
  }
};

/// solver_steps.csv: step,cycle,status,iterations,force_evaluations,hessian_vector_products,
/// residual,energy,seconds,recalled,cycle_distance for every minimisation of a quasi-static run
/// (the last two: step_info's, empty where no minimum of the phase was kept).
class solver_costs {
 public:
  explicit solver_costs(output_directory& out, const std::string& name = "solver_steps.csv")
      : out_(&out.open(name, header())) {}
  static std::string header() {
    return "step,cycle,status,iterations,force_evaluations,hessian_vector_products,residual,"
           "energy,seconds,recalled,cycle_distance\n";
  }

  template <class System, class Particles>
  void operator()(const System&, const Particles&, const step_info& info) {
    if (!info.quasi_static()) return;
    const minimize_result& r = *info.relaxation;
    const auto now = std::chrono::steady_clock::now();
    *out_ << info.step << ',' << info.cycle << ',' << to_string(r.status) << ',' << r.iterations
          << ',' << r.force_evaluations << ',' << r.hessian_vector_products << ','
          << io::detail::exact(r.residual) << ',' << io::detail::exact(r.energy) << ','
          << std::chrono::duration<double>(now - previous_).count() << ',' << int(info.recalled)
          << ',';
    if (std::isfinite(info.cycle_distance)) *out_ << io::detail::exact(info.cycle_distance);
    *out_ << std::endl;
    previous_ = now;
  }

 private:
  std::ostream* out_;
  std::chrono::steady_clock::time_point previous_ = std::chrono::steady_clock::now();
};

/// "\r 42.0%  cycle 84/200  1.2e+05 steps/s  ETA 31 s" on a terminal stream, at most once a
/// second and at the last step.
class progress_line {
 public:
  explicit progress_line(bool enabled = true, std::FILE* stream = stderr)
      : enabled_(enabled), stream_(stream) {}

  template <class System, class Particles>
  void operator()(const System&, const Particles&, const step_info& info) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (!started_) {
      started_ = true;
      first_step_ = info.step;
      start_ = last_ = now;
    }
    const bool last = info.step == info.total_steps;
    if (std::chrono::duration<double>(now - last_).count() < 1.0 && !last) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double speed = double(info.step - first_step_) / std::max(elapsed, 1e-9);
    const std::size_t cycles = info.steps_per_cycle ? info.total_steps / info.steps_per_cycle : 0;
    std::fprintf(stream_, "\r%5.1f%%  cycle %zu/%zu  %.3g steps/s  ETA %.0f s   ",
                 100.0 * double(info.step) / double(std::max<std::size_t>(info.total_steps, 1)),
                 info.cycle, cycles, speed,
                 double(info.total_steps - info.step) / std::max(speed, 1e-9));
    if (last) std::fprintf(stream_, "\n");
  }

 private:
  bool enabled_;
  std::FILE* stream_;
  bool started_ = false;
  std::size_t first_step_ = 0;
  std::chrono::steady_clock::time_point start_, last_;
};

/// snapshot_NNNNNN.vtu every `every` samples (0: none) and snapshots.pvd listing them, with the
/// time of each (statics: the strain step).
template <int D>
class vtk_series {
 public:
  vtk_series(std::filesystem::path dir, std::size_t every) : dir_(std::move(dir)), every_(every) {}

  template <class System, class Particles>
  void operator()(const System& s, const Particles& q, const step_info& info) {
    if (every_ == 0 || info.sample % every_ != 0) return;
    char name[64];
    std::snprintf(name, sizeof name, "snapshot_%06zu.vtu", snapshots.size());
    io::write_vtu((dir_ / name).string(), q, s.boundary());
    snapshots.emplace_back(name, info.quasi_static() ? double(info.step) : info.time);
    io::write_pvd((dir_ / "snapshots.pvd").string(), snapshots);
  }

  std::vector<std::pair<std::string, double>> snapshots;  ///< file names and times so far

 private:
  std::filesystem::path dir_;
  std::size_t every_;
};

/// contacts.csv every `every` samples (0: none): one row per contact,
/// step,time,id_i,id_j,branch_α…,normal_α…,overlap,normal_force, the branch vector l = x_i − x_j
/// by minimum image, the normal n = l/|l| (from j to i) and the total normal force on i along n.
/// Statics write time 0. A tangential force, once a law has one, goes after normal_force.
template <int D>
class contact_network {
 public:
  contact_network(output_directory& out, std::size_t every,
                  const std::string& name = "contacts.csv")
      : every_(every), out_(every ? &out.open(name, header()) : nullptr) {}
  static std::string header() {
    return "step,time,id_i,id_j," + detail::axis_columns(D, "branch_", false) + "," +
           detail::axis_columns(D, "normal_", false) + ",overlap,normal_force\n";
  }

  template <class System, class Particles>
  void operator()(const System& s, const Particles& q, const step_info& info) {
    if (every_ == 0 || info.sample % every_ != 0) return;
    using io::detail::exact;
    const std::string head =
        std::to_string(info.step) + ',' + exact(info.quasi_static() ? 0.0 : info.time) + ',';
    s.for_each_contact(q, [&](const auto& c) {
      std::ostream& o = *out_;
      o << head << q.ids()[c.i] << ',' << q.ids()[c.j];
      for (int a = 0; a < D; ++a) o << ',' << exact(c.branch[a]);
      for (int a = 0; a < D; ++a) o << ',' << exact(c.normal[a]);
      o << ',' << exact(c.overlap) << ',' << exact(c.force) << '\n';
    });
  }

 private:
  std::size_t every_;
  std::ostream* out_;
};

}  // namespace granum
