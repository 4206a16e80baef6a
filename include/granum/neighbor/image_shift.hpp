#pragma once
// The periodic image of a pair: j's image nearest to i is x_j + m ⊙ L, m integer per axis.

#include <array>
#include <cstdint>

#include "granum/core/vector.hpp"

namespace granum::neighbor {

template <int D>
using image_shift = std::array<std::int8_t, D>;

template <int D>
inline vec<double, D> shift_vector(const image_shift<D>& m,
                                   const vec<double, D>& lengths) noexcept {
  vec<double, D> s;
  for (int a = 0; a < D; ++a) s[a] = double(m[a]) * lengths[a];
  return s;
}

/// The integer shift that takes x_i − x_j to its minimum image.
template <int D>
inline image_shift<D> nearest_image(const vec<double, D>& xi, const vec<double, D>& xj,
                                    const vec<double, D>& lengths) noexcept {
  image_shift<D> m;
  for (int a = 0; a < D; ++a)
    m[a] = static_cast<std::int8_t>(std::nearbyint((xi[a] - xj[a]) / lengths[a]));
  return m;
}

}  // namespace granum::neighbor
