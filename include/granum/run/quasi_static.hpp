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
// initial minimisation; the box must be where step k left it (at t₀ + k T/K), or it is refused.
// Statics have no rate: after each affine step the box is held (zero strain rate) and the
// velocities are zero, so observers that read contact forces (stress) see the conservative forces
// only. p.forces() holds the conservative forces after every step.
//
// A frictional system (FIRE only) holds its tangential histories through each strain step,
// the affine map included, and commits them when the step's minimisation ends; its steps start
// cold (a warm start is refused).
//
// A step that does not converge is reported in its minimize_result and counted (the result's
// failed_steps and a warning; status not_converged); stop_on_failure ends the run there.
//
// Recalling the cycles (quasi_static::recall_cycles, on by default; frictionless systems): a
// periodic protocol at small amplitude settles into a limit cycle, where every strain step
// returns to the minimum it reached a cycle earlier (10 000 disks at g = 0.001: from the 16th
// cycle on, the particles in contact to 7e-10 of the smallest radius once the network's
// translation, a zero mode, is removed). The driver keeps the last cycle's minima, one per phase
// (run_state::minima, so that checkpoints hold them). When step k − 1 ended at the minimum of
// its phase a cycle earlier — the same box, the same number of touching pairs, and every
// particle in contact within recall_distance × the smallest radius of it, the translation
// removed — the cold step k would start where it started a cycle earlier, so step k starts
// instead from the minimum its own phase reached then (translated with the network; rattlers
// where they were then) and the minimiser runs from there to the same criteria: in a limit cycle
// it has nothing left to do. A run's first cycle, and any step whose predecessor moved away
// from its phase's last minimum (a plastic event that does not repeat), start from the affine
// map as before. step_info::recalled and cycle_distance report it per step.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "granum/concepts/stepper.hpp"
#include "granum/core/convergence.hpp"
#include "granum/core/error.hpp"
#include "granum/core/run_result.hpp"
#include "granum/core/vector.hpp"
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
  /// Start each strain step's minimisation from the affine map plus the previous step's
  /// non-affine displacement, scaled by the ratio of the strain increments (see below).
  bool warm_start = false;
  /// Start a step from its phase's minimum of the last cycle where the step before it repeated
  /// its own (see the header); frictionless systems only (a frictional system's steps start
  /// from the affine map whatever this says: its tangential histories are not kept per phase).
  bool recall_cycles = true;
  /// How close two minima of one phase must be to count as the same: the largest displacement
  /// of a particle in contact, the network's translation removed, over the smallest radius.
  double recall_distance = 1e-8;
};

namespace detail {

/// slot[k]: the rank of particle k's id among the ids (sorted: the ids in increasing order, kept
/// between calls while the count holds).
inline void id_ranks(const std::vector<std::int64_t>& ids, std::vector<std::int64_t>& sorted,
                     std::vector<std::size_t>& slot) {
  if (sorted.size() != ids.size()) {
    sorted = ids;
    std::sort(sorted.begin(), sorted.end());
  }
  slot.resize(ids.size());
  for (std::size_t k = 0; k < ids.size(); ++k)
    slot[k] = std::size_t(std::lower_bound(sorted.begin(), sorted.end(), ids[k]) - sorted.begin());
}

/// The warm start of strain step k: with u_{k−1} = x_{k−1} − a_{k−1} the previous step's
/// non-affine displacement (relaxed minus affinely mapped positions, minimum image) and
/// e_k = Δ ln L the step's logarithmic strain increment, the minimisation starts from
/// a_k + (e_k·e_{k−1} / e_{k−1}·e_{k−1}) u_{k−1}: the linear response extrapolated, exact between
/// plastic events to first order in the strain step. u's mean over the particles (a uniform
/// translation, which costs no energy) is not extrapolated. The first strain step of a run (and the
/// first after a resume) starts cold. Displacements are kept by particle id (the neighbour list
/// may reorder the particles between steps).
template <int D>
class warm_start_state {
 public:
  using point = vec<double, D>;

  /// After the affine map of step k: records the affine positions and adds the extrapolated
  /// displacement. previous_lengths: the box before the map.
  template <class System, class Particles>
  void start_step(System& sys, Particles& p, const point& previous_lengths) {
    const point lengths = sys.boundary().lengths().template cast<double>();
    point increment;
    for (int a = 0; a < D; ++a) increment[a] = std::log(lengths[a] / previous_lengths[a]);
    const double norm = previous_increment_.squaredNorm();
    const double ratio = have_displacement_ && norm > 0 ? increment.dot(previous_increment_) / norm
                                                        : 0.0;
    increment_ = increment;
    const auto& ids = p.ids();
    auto& x = p.positions();
    affine_.resize(p.size());
    index_of(ids);
    bool outside = false;
    for (std::size_t k = 0; k < p.size(); ++k) {
      const std::size_t slot = slot_[k];
      affine_[slot] = x[k].template cast<double>();
      if (ratio != 0) {
        const point moved = affine_[slot] + ratio * displacement_[slot];
        x[k] = moved.template cast<typename std::remove_cvref_t<decltype(x[k])>::Scalar>();
        if (!sys.boundary().contains(x[k])) {
          x[k] = sys.boundary().wrap(x[k]);
          outside = true;
        }
      }
    }
    if (outside) sys.update_neighbors(p);
    started_ = true;
  }

  /// Drops the kept displacement (a step that did not start from the affine map has none).
  void forget() noexcept {
    have_displacement_ = false;
    started_ = false;
  }

  /// After the minimisation of a step begun by start_step: keeps its non-affine displacement.
  template <class System, class Particles>
  void end_step(const System& sys, const Particles& p) {
    if (!started_) return;
    index_of(p.ids());
    displacement_.resize(p.size());
    const auto& x = p.positions();
    point mean = point::Zero();
    for (std::size_t k = 0; k < p.size(); ++k) {
      const std::size_t slot = slot_[k];
      displacement_[slot] = sys.boundary().minimum_image(
          (x[k].template cast<double>() - affine_[slot]).eval());
      mean += displacement_[slot];
    }
    // a uniform translation is a zero mode of the periodic landscape: extrapolated, the one a
    // minimisation happens to leave would carry the packing through the box step after step
    if (!p.empty()) mean /= double(p.size());
    for (auto& u : displacement_) u -= mean;
    previous_increment_ = increment_;
    have_displacement_ = true;
    started_ = false;
  }

 private:
  /// slot_[k]: the storage slot of the particle at position k (its rank among the ids).
  void index_of(const std::vector<std::int64_t>& ids) { id_ranks(ids, sorted_ids_, slot_); }

  std::vector<point> affine_, displacement_;
  std::vector<std::int64_t> sorted_ids_;
  std::vector<std::size_t> slot_;
  point increment_ = point::Zero(), previous_increment_ = point::Zero();
  bool have_displacement_ = false, started_ = false;
};

/// The recall of the cycles (see the header) over a run_state's cycle_minima.
template <int D>
class cycle_recall {
 public:
  using point = vec<double, D>;

  cycle_recall(cycle_minima& minima, double distance) : m_(minima), distance_(distance) {}

  /// After the minimisation of step k (K steps per cycle): how far its minimum lies from the one
  /// its phase kept (NaN if none), which it then replaces; records whether the two repeat. A
  /// minimisation that did not converge keeps nothing for its phase and repeats nothing.
  template <class System, class Particles>
  double keep(const System& sys, const Particles& p, std::size_t k, std::size_t per_cycle,
              bool converged) {
    const std::size_t n = p.size();
    if (m_.phases != per_cycle || m_.particles != n || m_.dimension != D) {
      m_ = cycle_minima{};
      m_.phases = per_cycle;
      m_.particles = n;
      m_.dimension = D;
      m_.positions.assign(per_cycle * n * D, 0.0);
      m_.lengths.assign(per_cycle * D, 0.0);
      m_.contacts.assign(per_cycle, 0);
      m_.kept.assign(per_cycle, 0);
      m_.drift.assign(D, 0.0);
    }
    const std::size_t phase = k % per_cycle;
    if (!converged) {
      m_.kept[phase] = 0;
      m_.repeated = false;
      return std::numeric_limits<double>::quiet_NaN();
    }
    id_ranks(p.ids(), sorted_ids_, slot_);
    touching_.assign(n, 0);
    std::uint64_t pairs = 0;
    sys.for_each_contact(p, [&](const auto& c) {
      ++touching_[c.i];
      ++touching_[c.j];
      ++pairs;
    });
    double* kept = m_.positions.data() + phase * n * D;
    const auto& x = p.positions();
    const point lengths = sys.boundary().lengths().template cast<double>();
    double distance = std::numeric_limits<double>::quiet_NaN();
    bool repeated = false;
    point drift = point::Zero();
    if (m_.kept[phase] && pairs > 0) {
      // the network's translation from the kept minimum, then the largest displacement beyond it
      std::size_t count = 0;
      for (std::size_t q = 0; q < n; ++q) {
        if (!touching_[q]) continue;
        drift += offset(sys, x[q], kept + slot_[q] * D);
        ++count;
      }
      drift /= double(count);
      double largest = 0, smallest_radius = std::numeric_limits<double>::infinity();
      for (std::size_t q = 0; q < n; ++q) {
        smallest_radius = std::min(smallest_radius, double(p.radii()[q]));
        if (touching_[q])
          largest = std::max(largest, (offset(sys, x[q], kept + slot_[q] * D) - drift).norm());
      }
      distance = largest / smallest_radius;
      repeated = same_box(lengths, phase) && m_.contacts[phase] == pairs && distance <= distance_;
    }
    for (std::size_t q = 0; q < n; ++q)
      for (int a = 0; a < D; ++a) kept[slot_[q] * D + a] = double(x[q][a]);
    for (int a = 0; a < D; ++a) m_.lengths[phase * D + a] = lengths[a];
    m_.contacts[phase] = pairs;
    m_.kept[phase] = 1;
    m_.repeated = repeated;
    for (int a = 0; a < D; ++a) m_.drift[a] = drift[a];
    return distance;
  }

  /// After the affine map of step k: when step k − 1 repeated its phase's minimum and step k's
  /// phase holds one for this box, puts the particles there (translated with the network) and
  /// returns true.
  template <class System, class Particles>
  bool recall(System& sys, Particles& p, std::size_t k, std::size_t per_cycle) {
    const std::size_t n = p.size();
    if (!m_.repeated || m_.phases != per_cycle || m_.particles != n || m_.dimension != D)
      return false;
    const std::size_t phase = k % per_cycle;
    if (!m_.kept[phase] || !same_box(sys.boundary().lengths().template cast<double>(), phase))
      return false;
    id_ranks(p.ids(), sorted_ids_, slot_);
    const double* kept = m_.positions.data() + phase * n * D;
    auto& x = p.positions();
    using X = typename std::remove_cvref_t<decltype(x[0])>;
    for (std::size_t q = 0; q < n; ++q) {
      point y;
      for (int a = 0; a < D; ++a) y[a] = kept[slot_[q] * D + a] + m_.drift[a];
      x[q] = y.template cast<typename X::Scalar>();
      if (!sys.boundary().contains(x[q])) x[q] = sys.boundary().wrap(x[q]);
    }
    sys.update_neighbors(p);
    return true;
  }

 private:
  /// x − y under the minimum image.
  template <class System, class V>
  static point offset(const System& sys, const V& x, const double* y) {
    point d;
    for (int a = 0; a < D; ++a) d[a] = double(x[a]) - y[a];
    return sys.boundary().minimum_image(d);
  }

  /// Whether the box has the lengths of the phase's kept minimum (to 1e-12: the protocol is
  /// periodic, its lengths at one phase agree to rounding).
  bool same_box(const point& lengths, std::size_t phase) const noexcept {
    for (int a = 0; a < D; ++a)
      if (std::abs(lengths[a] - m_.lengths[phase * D + a]) > 1e-12 * lengths[a]) return false;
    return true;
  }

  cycle_minima& m_;
  double distance_;
  std::vector<std::int64_t> sorted_ids_;
  std::vector<std::size_t> slot_;
  std::vector<std::uint32_t> touching_;
};

}  // namespace detail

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
  if constexpr (requires { requires System::frictional; }) {
    if (protocol.warm_start)
      throw invalid_input(
          "a frictional system's strain steps start cold: a warm start would move the particles "
          "outside the increment whose tangential history the minimiser holds");
  }
  if (!(protocol.recall_distance >= 0) || !std::isfinite(protocol.recall_distance))
    throw invalid_input(detail::concat("the recall distance must be finite and not negative, got ",
                                       protocol.recall_distance));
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
  constexpr int D = System::dimension;
  detail::warm_start_state<D> warm;
  constexpr bool frictional = requires {
    requires System::frictional;
  };
  const bool recalls = protocol.recall_cycles && !frictional;
  if (!recalls) state.minima = cycle_minima{};
  detail::cycle_recall<D> recall(state.minima, protocol.recall_distance);
  for (std::size_t k = first; k <= total; ++k) {
    bool recalled = false;
    if (k > 0) {
      const vec<double, D> before = sys.boundary().lengths().template cast<double>();
      try {
        sys.advance_to(time_of(k), p);
      } catch (const run_error& e) {  // the box cannot take the step (e.g. the minimum image)
        result.message = detail::concat("the run stopped at strain step ", k, ": ", e.what());
        return close(run_status::diverged);
      }
      if constexpr (!frictional)
        if (recalls) recalled = recall.recall(sys, p, k, per_cycle);
      if (recalled)
        warm.forget();
      else if (protocol.warm_start)
        warm.start_step(sys, p, before);
    }
    for (auto& v : p.velocities()) v.setZero();
    sys.boundary().hold();
    const minimize_result r = minimize::minimize(sys, p, protocol.solver, protocol.criteria);
    if (protocol.warm_start) warm.end_step(sys, p);
    double distance = std::numeric_limits<double>::quiet_NaN();
    if constexpr (!frictional)
      if (recalls) distance = recall.keep(sys, p, k, per_cycle, r.converged());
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
    info.recalled = recalled;
    info.cycle_distance = distance;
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
