#pragma once
// Integration of the model along a load path with Boost.Odeint (the only header of granum that
// includes Boost; link granum::odeint).
//
// The path (path.hpp) is cut into pieces: consecutive intervals whose increments point the same way
// in the plane of the two prescribed quantities form one piece, so a piece ends at every reversal
// and sign(δγ) is constant inside it (the law has |δγ| and sign(δγ): it is smooth only inside a
// piece). Each piece is a straight line in that plane, parametrised by its length u; the ODE is
//   d(σ^h, τ, A, ε_v, γ)/du = respond(model, state, control, e_first, e_second)
// with e the unit direction of the piece. The default stepper is Dormand–Prince 5(4) with step-size
// control (runge_kutta_dopri5 via make_controlled), which lands exactly on every observed node; the
// fixed-step option is classical RK4 with a step the user sets, for speed comparisons.

#include <array>
#include <cmath>
#include <cstddef>
#include <exception>
#include <vector>

#include <boost/numeric/odeint.hpp>

#include "granum/core/error.hpp"
#include "granum/model/concepts.hpp"
#include "granum/model/path.hpp"
#include "granum/model/response.hpp"

namespace granum::model {

enum class stepping { adaptive, fixed };

struct integration_options {
  stepping method = stepping::adaptive;
  double absolute_tolerance = 1e-10;  ///< per step, in the units of the state (N/m; γ)
  double relative_tolerance = 1e-10;
  double fixed_step = 1e-5;  ///< RK4 step in the piece parameter (Δγ for isochoric paths)
  /// Adaptive stepping: accepted steps allowed between two consecutive path nodes. A model whose
  /// rates are far beyond the path's scale (β_A = 1e17, reached by a fitter's trial step) is
  /// stiff for the explicit stepper, which would take ~1/β_A steps per node; past this bound the
  /// integration stops with a run_error instead (a fit counts that trial as outside the domain).
  int max_steps_per_node = 20000;
};

/// What an integration did.
struct integration_result {
  std::size_t steps = 0;         ///< accepted steps of the stepper, over all pieces
  std::size_t pieces = 0;        ///< monotonic pieces the path was cut into
  std::size_t observations = 0;  ///< nodes reported to the observer
};

namespace detail {

using ode_state = std::array<double, 5>;  // σ^h, τ, A, ε_v, γ

inline state model_state(const ode_state& x) {
  return {x[0], x[1], x[2]};
}

/// Initial strain of the path: node 0's value where a strain is prescribed, else 0.
inline double initial_strain(const load_path& path, quantity q) {
  if (path.control.first == q) return path.first[0];
  if (path.control.second == q) return path.second[0];
  return 0;
}

struct path_piece {
  double direction_first = 0, direction_second = 0;  // unit direction e
  std::vector<double> times;                         // u of each node, from 0
  std::vector<std::size_t> nodes;                    // the node at times[i]
};

/// Cuts the path into straight, same-direction pieces; zero-length intervals are dropped (their
/// nodes repeat the previous state).
inline std::vector<path_piece> cut_into_pieces(const load_path& path,
                                               std::vector<std::size_t>& repeats_of) {
  std::vector<path_piece> pieces;
  repeats_of.assign(path.size(), static_cast<std::size_t>(-1));
  path_piece current;
  std::size_t last_node = 0;
  const auto flush = [&]() {
    if (current.times.size() > 1) pieces.push_back(current);
    current = path_piece{};
  };
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double d1 = path.first[i] - path.first[last_node];
    const double d2 = path.second[i] - path.second[last_node];
    const double length = std::hypot(d1, d2);
    if (length == 0) {
      repeats_of[i] = last_node;  // no movement: same state as the previous moving node
      continue;
    }
    const double e1 = d1 / length, e2 = d2 / length;
    const bool same_direction =
        current.times.size() > 1 &&
        std::abs(e1 * current.direction_second - e2 * current.direction_first) <= 1e-9 &&
        e1 * current.direction_first + e2 * current.direction_second > 0;
    if (!same_direction) {
      flush();
      current.direction_first = e1;
      current.direction_second = e2;
      current.times.push_back(0.0);
      current.nodes.push_back(last_node);
    }
    current.times.push_back(current.times.back() + length);
    current.nodes.push_back(i);
    last_node = i;
  }
  flush();
  return pieces;
}

inline int direction_of(const load_path& path, const path_piece& piece) {
  const double dgamma = path.control.first == quantity::shear_strain    ? piece.direction_first
                        : path.control.second == quantity::shear_strain ? piece.direction_second
                                                                        : 0.0;
  return dgamma < 0 ? -1 : 1;
}

}  // namespace detail

/// Integrates `model` from its initial state along `path`, calling `observer(node, point)` at every
/// observed node in order (node 0 first). Throws run_error when the model leaves its domain
/// (non-positive pressure, non-finite state) or the stepper cannot meet the tolerance.
template <ConstitutiveModel M, ModelObserver O>
integration_result integrate(const M& model, const load_path& path, O&& observer,
                             const integration_options& options = {}) {
  namespace odeint = boost::numeric::odeint;
  detail::check_path(path);
  if (options.method == stepping::adaptive) {
    require_positive("absolute tolerance", options.absolute_tolerance);
    require_positive("relative tolerance", options.relative_tolerance);
    require_positive("steps per node", options.max_steps_per_node);
  } else {
    require_positive("fixed step", options.fixed_step);
  }
  const state& start = model.parameters().initial;
  detail::ode_state x = {start.pressure, start.shear_stress, start.anisotropy,
                         detail::initial_strain(path, quantity::volumetric_strain),
                         detail::initial_strain(path, quantity::shear_strain)};
  std::vector<std::size_t> repeats_of;
  const std::vector<detail::path_piece> pieces = detail::cut_into_pieces(path, repeats_of);
  integration_result result;
  result.pieces = pieces.size();

  // Reports node i (and the zero-length nodes that follow it) with S for direction `direction`.
  std::size_t next_node = 0;
  const auto report = [&](std::size_t node, const detail::ode_state& y, int direction) {
    for (std::size_t k = 0; k < 5; ++k) {
      if (!std::isfinite(y[k])) {
        throw run_error(detail::concat("the model state became non-finite at path node ", node,
                                       " (gamma = ", y[4], ")"));
      }
    }
    if (!(y[0] > 0)) {
      throw run_error(detail::concat("the model pressure fell to ", y[0], " at path node ", node,
                                     " (gamma = ", y[4], "): the model is undefined there"));
    }
    const model::tangent t = model.tangent(detail::model_state(y), direction);
    const model_point point{y[3], y[4], y[0], y[1], y[2], t.stress_anisotropy};
    for (; next_node <= node; ++next_node) {
      if (next_node == node || repeats_of[next_node] != static_cast<std::size_t>(-1)) {
        if (path.observed[next_node]) {
          observer(next_node, point);
          ++result.observations;
        }
      }
    }
  };

  const int first_direction = pieces.empty() ? 1 : detail::direction_of(path, pieces.front());
  report(0, x, first_direction);
  int direction = first_direction;
  for (const detail::path_piece& piece : pieces) {
    direction = detail::direction_of(path, piece);
    const control mode = path.control;
    const auto system = [&](const detail::ode_state& y, detail::ode_state& dydu, double) {
      const increment d = respond(model, detail::model_state(y), mode, piece.direction_first,
                                  piece.direction_second, direction);
      dydu = {d.pressure, d.shear_stress, d.anisotropy, d.volumetric_strain, d.shear_strain};
    };
    std::size_t index = 0;
    const auto observe = [&](const detail::ode_state& y, double) {
      if (index > 0) report(piece.nodes[index], y, direction);
      ++index;
    };
    const double length = piece.times.back();
    try {
      if (options.method == stepping::adaptive) {
        auto stepper =
            odeint::make_controlled(options.absolute_tolerance, options.relative_tolerance,
                                    odeint::runge_kutta_dopri5<detail::ode_state>());
        const double first_step = std::min(length / 16, piece.times[1]);
        result.steps += odeint::integrate_times(stepper, system, x, piece.times.begin(),
                                                piece.times.end(), first_step, observe,
                                                odeint::max_step_checker(options.max_steps_per_node));
      } else {
        // GCC 12 flags the stepper's scratch arrays as maybe-uninitialized; they are written
        // before they are read.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
        odeint::runge_kutta4<detail::ode_state> stepper;
        result.steps += odeint::integrate_times(stepper, system, x, piece.times.begin(),
                                                piece.times.end(), options.fixed_step, observe);
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
      }
    } catch (const granum::run_error&) {
      throw;
    } catch (const granum::invalid_input&) {
      throw;
    } catch (const std::exception& e) {
      throw run_error(detail::concat("the ODE stepper failed on the piece starting at path node ",
                                     piece.nodes.front(), ": ", e.what()));
    }
  }
  // Trailing zero-length nodes repeat the final state.
  if (next_node < path.size()) report(path.size() - 1, x, direction);
  return result;
}

/// The model at every observed node of `path`, in order.
template <ConstitutiveModel M>
std::vector<model_point> integrate(const M& model, const load_path& path,
                                   const integration_options& options = {}) {
  std::vector<model_point> points;
  points.reserve(path.size());
  integrate(
      model, path, [&](std::size_t, const model_point& p) { points.push_back(p); }, options);
  return points;
}

}  // namespace granum::model
