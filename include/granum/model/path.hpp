#pragma once
// Load paths: the prescribed pair of a control mode (response.hpp) tabulated at nodes, linear in
// between. The model is rate independent, so only the sequence of values matters, not the time at
// which the particle simulation reached them; the integrator (odeint.hpp) merges consecutive
// intervals with the same direction into one piece and splits at every reversal, so that
// sign(δγ) is constant inside each piece.
//
// The seed's protocol (SPEC §2) in granum's convention (SPEC §3): the box follows
// L_x = L_x0 λ, L_y = L_y0/λ, so ε_v = 0 and γ = ε_yy − ε_xx = 2 ln λ, with the cycle phase φ
// (one cycle = 1) and the wall-law amplitude g
//   one-sided  λ = 1 + g (1 − cos 2πφ)   γ ∈ [0, 2 ln(1 + 2g)], reversals at φ = 1/2 and φ = 1
//   symmetric  λ = 1 + g sin 2πφ         γ ∈ ±2 ln(1 + g),      reversals at φ = 1/4 and 3/4
// Sample n of a cycle of K samples is at φ = n/K, the rows of cyclic_pure_shear's trace.csv.
// Reversals that fall between samples become unobserved nodes, so the model turns exactly there.

#include <cmath>
#include <cstddef>
#include <numbers>
#include <span>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/model/response.hpp"

namespace granum::model {

/// Values of the two prescribed quantities at the nodes. Only differences between nodes are
/// prescribed; the initial stresses come from the parameter set, the initial strains from node 0.
struct load_path {
  model::control control = isochoric();
  std::vector<double> first;   ///< control.first at each node
  std::vector<double> second;  ///< control.second at each node
  std::vector<char> observed;  ///< non-zero: the integrator reports the model at this node

  std::size_t size() const { return first.size(); }
  void add(double first_value, double second_value, bool observe = true) {
    first.push_back(first_value);
    second.push_back(second_value);
    observed.push_back(observe ? 1 : 0);
  }
};

enum class cycle_profile { one_sided, symmetric };

inline const char* to_string(cycle_profile p) {
  return p == cycle_profile::one_sided ? "one-sided" : "symmetric";
}

/// γ = 2 ln λ at cycle phase φ for wall-law amplitude g (SPEC §2–3).
inline double cyclic_shear_strain(cycle_profile profile, double amplitude, double phase) {
  const double angle = 2 * std::numbers::pi * phase;
  if (profile == cycle_profile::one_sided) {
    const double half = std::sin(angle / 2);  // 1 − cos 2πφ = 2 sin² πφ, exact near φ = 0
    return 2 * std::log1p(2 * amplitude * half * half);
  }
  return 2 * std::log1p(amplitude * std::sin(angle));
}

/// The seed's cyclic pure shear, sampled K times per cycle.
struct cyclic_shear {
  double amplitude = 0.001;  ///< g of the wall law (the paper's value; the slides use 0.01)
  cycle_profile profile = cycle_profile::one_sided;
  int cycles = 200;
  int points_per_cycle = 80;  ///< K, the seed's 80 comparison points per cycle
};

/// Isochoric path (δε_v = 0) through C·K + 1 observed samples, with the reversals as nodes.
inline load_path make_path(const cyclic_shear& protocol) {
  require_positive("strain amplitude g", protocol.amplitude);
  if (protocol.profile == cycle_profile::symmetric && !(protocol.amplitude < 1)) {
    throw invalid_input(
        detail::concat("the symmetric profile needs g < 1 (L_x = L_x0 (1 + g sin)),",
                       " got g = ", protocol.amplitude));
  }
  if (protocol.cycles < 1) {
    throw invalid_input(
        detail::concat("number of cycles must be at least 1, got ", protocol.cycles));
  }
  if (protocol.points_per_cycle < 2) {
    throw invalid_input(
        detail::concat("points per cycle must be at least 2, got ", protocol.points_per_cycle));
  }
  const int k = protocol.points_per_cycle;
  std::vector<double> reversals;  // phases inside (0, 1) where γ turns
  if (protocol.profile == cycle_profile::one_sided) {
    reversals = {0.5};
  } else {
    reversals = {0.25, 0.75};
  }
  load_path path;
  path.control = isochoric();
  const auto add_phase = [&](double phase, bool observe) {
    path.add(0.0, cyclic_shear_strain(protocol.profile, protocol.amplitude, phase), observe);
  };
  for (int c = 0; c < protocol.cycles; ++c) {
    std::size_t next_reversal = 0;
    for (int n = 0; n < k; ++n) {
      const double at = static_cast<double>(n) / k;
      while (next_reversal < reversals.size() && reversals[next_reversal] * k < n) {
        add_phase(c + reversals[next_reversal], false);  // a turn between samples n−1 and n
        ++next_reversal;
      }
      if (next_reversal < reversals.size() && reversals[next_reversal] * k == n) ++next_reversal;
      add_phase(c + at, true);
    }
    while (next_reversal < reversals.size()) add_phase(c + reversals[next_reversal++], false);
  }
  add_phase(protocol.cycles, true);
  return path;
}

/// Isochoric path along recorded shear strains (e.g. the gamma column of a trace), all observed.
inline load_path make_path(std::span<const double> shear_strain) {
  if (shear_strain.empty()) throw invalid_input("a recorded strain path needs at least one value");
  load_path path;
  path.control = isochoric();
  for (std::size_t i = 0; i < shear_strain.size(); ++i) {
    require_finite("recorded shear strain gamma", shear_strain[i]);
    path.add(0.0, shear_strain[i], true);
  }
  return path;
}

namespace detail {

inline void check_path(const load_path& path) {
  check_control(path.control);
  if (path.first.size() != path.second.size() || path.first.size() != path.observed.size()) {
    throw invalid_input(concat("a load path needs as many values of each prescribed quantity as ",
                               "nodes, got ", path.first.size(), ", ", path.second.size(), " and ",
                               path.observed.size()));
  }
  if (path.size() == 0) throw invalid_input("a load path needs at least one node");
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (!std::isfinite(path.first[i]) || !std::isfinite(path.second[i])) {
      throw invalid_input(
          concat("load path node ", i, " is not finite: ", path.first[i], ", ", path.second[i]));
    }
  }
}

}  // namespace detail
}  // namespace granum::model
