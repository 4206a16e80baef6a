#pragma once
// Choosing a cyclic protocol's rate: the steps per cycle that give a target peak inertial number
// at the packing's pressure (SPEC §2), and that pressure, measured on the packing as it is.
//
// With I = |dγ/dt| d̄ / sqrt(p/ρ) and T max|dγ/dt| = c (boundary::peak_rate_factor), the period
// that peaks at I is T = c d̄ / (I sqrt(p/ρ)); in steps of Δt, rounded up to a whole number of
// samples, at least one sample's worth.

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "granum/boundary/periodic_box.hpp"
#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"
#include "granum/neighbor/verlet_list.hpp"
#include "granum/observe/measures.hpp"
#include "granum/particle_system.hpp"

namespace granum {

/// The period T [s] of a protocol with T max|dγ/dt| = rate_factor whose peak inertial number is
/// inertial_number at pressure p [N/m in 2D, Pa in 3D], for particles of mean diameter d̄ and
/// density ρ.
inline double cycle_time_for_inertial_number(double rate_factor, double mean_diameter,
                                             double pressure, double density,
                                             double inertial_number) {
  if (!(pressure > 0)) {
    throw invalid_input(
        "the packing has no pressure, so an inertial number cannot set the shear rate; give the "
        "steps per cycle");
  }
  require_positive("inertial number", inertial_number);
  require_positive("particle density", density);
  return rate_factor * mean_diameter / (inertial_number * std::sqrt(pressure / density));
}

/// That period in steps of dt, rounded up to a multiple of samples_per_cycle (at least one).
inline std::size_t steps_per_cycle_for(double cycle_time, double dt,
                                       std::size_t samples_per_cycle) {
  require_positive("time step", dt);
  if (samples_per_cycle == 0) throw invalid_input("samples per cycle must be at least 1");
  const double k = double(samples_per_cycle);
  return std::max<std::size_t>(samples_per_cycle,
                               std::size_t(std::ceil(cycle_time / dt / k)) * samples_per_cycle);
}

/// The pressure p = tr σ/D of particles p under law in a fixed box of the given lengths (the
/// particles are copied: p is not changed).
template <class Law, class Particles>
double packing_pressure(const Law& law, const vec<double, Particles::dimension>& lengths,
                        const Particles& p) {
  constexpr int D = Particles::dimension;
  granum::particle_system probe(law, boundary::periodic_box<D>(lengths),
                                neighbor::verlet_list<D>{});
  auto copy = p;
  probe.prepare(copy);
  return observe::pressure<D>(observe::stress(probe, copy));
}

}  // namespace granum
