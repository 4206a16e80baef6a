#pragma once
// Vector vocabulary. Dimension D and scalar S are template parameters everywhere; per-particle
// vectors are fixed-size Eigen column vectors.

#include <Eigen/Core>
#include <concepts>
#include <cstddef>

namespace granum {

/// A D-vector of scalar S (a fixed-size Eigen column vector).
template <class S, int D>
using vec = Eigen::Matrix<S, D, 1>;

/// A D×D matrix of scalar S.
template <class S, int D>
using mat = Eigen::Matrix<S, D, D>;

/// Scalars granum is instantiated with.
template <class S>
concept Scalar = std::same_as<S, float> || std::same_as<S, double>;

/// Dimensions granum supports.
template <int D>
concept Dimension = (D == 2 || D == 3);

/// Positions are always double: an affine step of a slow protocol (~1e-8 m at x ~ 1 m) is below
/// float resolution, so float positions would lose the deformation (SPEC §4).
using position_scalar = double;

template <int D>
using position = vec<position_scalar, D>;

/// The volume of a ball of radius r in D dimensions (the area of a disk in 2D).
template <int D, class S>
constexpr S ball_volume(S radius) {
  constexpr S pi = S(3.14159265358979323846);
  if constexpr (D == 2) {
    return pi * radius * radius;
  } else {
    return S(4) / S(3) * pi * radius * radius * radius;
  }
}

}  // namespace granum
