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
// initial minimisation; the box must be where step k left it (at t₀ + k T/K), or it is refused. Statics have no rate: after each affine step the box is held (zero strain rate) and
// the velocities are zero, so observers that read contact forces (stress) see the conservative
// forces only. p.forces() holds the conservative forces after every step.
//
// A frictional system (FIRE only) holds its tangential histories through each strain step,
// the affine map included, and commits them when the step's minimisation ends; its steps start
// cold (a warm start is refused).
//
// A step that does not converge is reported in its minimize_result and counted (the result's
// failed_steps and a warning; status not_converged); stop_on_failure ends the run there.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>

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
};

namespace detail {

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
  void index_of(const std::vector<std::int64_t>& ids) {
    if (sorted_ids_.size() != ids.size()) {
      sorted_ids_ = ids;
      std::sort(sorted_ids_.begin(), sorted_ids_.end());
    }
    slot_.resize(ids.size());
    for (std::size_t k = 0; k < ids.size(); ++k) {
      slot_[k] = std::size_t(std::lower_bound(sorted_ids_.begin(), sorted_ids_.end(), ids[k]) -
                             sorted_ids_.begin());
    }
  }

  std::vector<point> affine_, displacement_;
  std::vector<std::int64_t> sorted_ids_;
  std::vector<std::size_t> slot_;
  point increment_ = point::Zero(), previous_increment_ = point::Zero();
  bool have_displacement_ = false, started_ = false;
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
  for (std::size_t k = first; k <= total; ++k) {
    if (k > 0) {
      const vec<double, D> before = sys.boundary().lengths().template cast<double>();
      try {
        sys.advance_to(time_of(k), p);
      } catch (const run_error& e) {  // the box cannot take the step (e.g. the minimum image)
        result.message = detail::concat("the run stopped at strain step ", k, ": ", e.what());
        return close(run_status::diverged);
      }
      if (protocol.warm_start) warm.start_step(sys, p, before);
    }
    for (auto& v : p.velocities()) v.setZero();
    sys.boundary().hold();
    const minimize_result r = minimize::minimize(sys, p, protocol.solver, protocol.criteria);
    if (protocol.warm_start) warm.end_step(sys, p);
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
