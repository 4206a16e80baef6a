#pragma once
// Shared helpers for the tests: small packings with printed seeds.

#include <doctest/doctest.h>

#include <cstdint>
#include <cstdio>
#include <random>

#include <granum/granum.hpp>

namespace granum::testing {

/// A box of side `side` filled by a jittered square/cubic lattice of n^D particles whose radii
/// are spread by ±spread around r0 and whose spacing is 2 r0 (1 − squeeze): a dense packing with
/// overlaps of order squeeze·r0, and no two centres closer than needed for stability.
template <class S, int D>
particles<S, D> lattice_packing(int n, double r0, double squeeze, double spread, double jitter,
                                double speed, std::uint64_t seed, double density = 20.0) {
  MESSAGE("lattice packing seed " << seed);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  particles<S, D> p;
  const double a = 2.0 * r0 * (1.0 - squeeze);
  int count = 1;
  for (int d = 0; d < D; ++d) count *= n;
  for (int k = 0; k < count; ++k) {
    vec<double, D> x;
    int rest = k;
    for (int d = 0; d < D; ++d) {
      x[d] = (rest % n + 0.5) * a + jitter * r0 * u(rng);
      rest /= n;
    }
    vec<S, D> v;
    for (int d = 0; d < D; ++d) v[d] = S(speed * u(rng));
    p.add_with_density(x, S(r0 * (1.0 + spread * u(rng))), S(density), v);
  }
  return p;
}

template <int D>
vec<double, D> cube(double side) {
  return vec<double, D>::Constant(side);
}

/// The dense packing of the energy-balance tests: lattice_packing(n, r0, 0.02, 0.05, 0.05, 0.02,
/// 9) in a box 3 % smaller than its lattice, with a dashpot at a fifth of critical damping for
/// the lightest pair of a spring k, in 2D and 3D alike.
template <int D>
struct balance_packing {
  int n;
  double side, gamma_n, collision_time;
  balance_packing(int n_per_side, double k, double r0)
      : n(n_per_side), side(n_per_side * 2 * r0 * 0.97) {
    const double m = 20.0 * ball_volume<D>(0.95 * r0);
    const double mstar = contact::reduced_mass(m, m);
    gamma_n = 0.4 * std::sqrt(k * mstar);
    collision_time = contact::collision_time(k, gamma_n, mstar);
  }
  particles<double, D> particles_of(double r0) const {
    return lattice_packing<double, D>(n, r0, 0.02, 0.05, 0.05, 0.02, 9);
  }
};

}  // namespace granum::testing
