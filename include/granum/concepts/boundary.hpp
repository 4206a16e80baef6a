#pragma once
// Boundary concepts.
//
// DeformationProtocol<P, D>: the box lengths as a function of time.
//   p.lengths(t) -> vec<double, D>   box lengths at time t (t = 0 is the start of the protocol)
//
// Drive<Dr>: how a changing box moves the particles.
//   Dr::remaps_positions             true: positions follow the affine map each step and stored
//                                    velocities are peculiar; false: only the periodic images move
//                                    (the walls drag the packing) and velocities are absolute.

#include <concepts>

#include "granum/core/vector.hpp"

namespace granum {

template <class P, int D>
concept DeformationProtocol = requires(const P& p, double t) {
  { p.lengths(t) } -> std::convertible_to<vec<double, D>>;
};

template <class Dr>
concept Drive = requires {
  { Dr::remaps_positions } -> std::convertible_to<bool>;
};

}  // namespace granum
