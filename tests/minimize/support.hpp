#pragma once
// Packings for the static-solver tests, with printed seeds.

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>

#include <granum/granum.hpp>
#include <granum/minimize/minimize.hpp>

namespace granum::testing {

constexpr double stiffness = 1e4;  // k [N/m], the seed's
constexpr double min_radius = 3.7e-3, max_radius = 7.4e-3;

template <int D>
struct scene {
  particles<double, D> p;
  vec<double, D> lengths;
};

/// A periodic box of the seed's harmonic law (dashpot `damping`, statics ignore it), Verlet list.
template <int D>
auto periodic_system(const vec<double, D>& lengths, double damping = 0.0,
                     const system_options& options = {}) {
  return granum::particle_system(contact::linear_spring_dashpot<double>(stiffness, damping),
                                 boundary::periodic_box<D>(lengths), neighbor::verlet_list<D>{},
                                 damping::no_background_friction{}, options);
}

/// n particles of radii uniform in [r_min, r_max] at uniformly random positions in a cube of
/// packing fraction phi (overlapping: a start for minimisation).
template <int D>
scene<D> random_disks(std::size_t n, double phi, std::uint64_t seed) {
  MESSAGE("random disks seed " << seed);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> radius(n);
  double solid = 0;
  for (auto& r : radius) {
    r = min_radius + (max_radius - min_radius) * u(rng);
    solid += ball_volume<D>(r);
  }
  const double side = std::pow(solid / phi, 1.0 / D);
  scene<D> s;
  s.lengths = vec<double, D>::Constant(side);
  for (std::size_t i = 0; i < n; ++i) {
    vec<double, D> x;
    for (int a = 0; a < D; ++a) x[a] = side * u(rng);
    s.p.add_with_density(x, radius[i], 20.0);
  }
  return s;
}

/// A triangular crystal of nx × ny equal disks of radius r at spacing a < 2r (ny even): every
/// disk has six contacts of overlap 2r − a and the net force on each is zero by symmetry.
inline scene<2> triangular_crystal(int nx, int ny, double r, double a) {
  scene<2> s;
  s.lengths = vec<double, 2>(nx * a, ny * a * std::sqrt(3.0) / 2);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      s.p.add_with_density(
          vec<double, 2>((i + 0.5 * (j % 2) + 0.25) * a, (j + 0.5) * a * std::sqrt(3.0) / 2), r,
          20.0);
  return s;
}

/// Moves every particle by a uniform random vector of size up to `amplitude` per component.
template <int D>
void jitter(particles<double, D>& p, const vec<double, D>& lengths, double amplitude,
            std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& x : p.positions()) {
    for (int a = 0; a < D; ++a) {
      x[a] += amplitude * u(rng);
      x[a] -= lengths[a] * std::floor(x[a] / lengths[a]);
      if (x[a] >= lengths[a]) x[a] = 0;
    }
  }
}

}  // namespace granum::testing
