#pragma once
// The geometry of a pair, written once for every consumer (forces, observers, the energy
// landscape, the moduli).
//
// For the pair i < j with image shift m (x_j + m ⊙ L is the image of j nearest to i), the branch
// vector is l = x_i − x_j − m ⊙ L (formed in double, the positions' precision, then rounded to S),
// d = |l|, the normal n = l/d points from j to i, and the overlap is δ = r_i + r_j − d; the pair
// touches when d < r_i + r_j. The relative velocity of the affine field between the two centres, u,
// enters the dashpot and the box's power through n·u:
//   affine drive (positions remapped, velocities peculiar): u = ε̇ ⊙ l, so n·u = d Σ_α n_α² ε̇_α;
//   images-only drive (velocities absolute):              u = −m ⊙ L̇, so n·u = −Σ_α n_α m_α L̇_α.
// pair_separation is cheap (no square root); loops resolve the rest only for touching pairs.
// nearest_pair_geometry finds m itself, as the nearest image m_α = round((x_i − x_j)_α / L_α), the
// shift the list stores for every pair that can touch (the list's range is below L/2): the branch-free
// form for loops the compiler vectorises, which need no shift from memory.

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "granum/core/vector.hpp"

namespace granum {

template <Scalar S, int D>
struct contact_geometry {
  S branch[D];         ///< l = x_i − x_j − m ⊙ L
  S normal[D];         ///< n = l/d
  S image[D];          ///< m, the image shift of j
  S distance;          ///< d
  S contact_distance;  ///< r_i + r_j
  S overlap;           ///< δ = r_i + r_j − d (negative when apart)
  int touching;        ///< d < r_i + r_j (an int, not a bool: a type the vectoriser can hold)
};

/// The branch vector of a pair from its positions xi, xj, image shift m and the box lengths l,
/// and whether the pair touches; the rest of the geometry follows from resolve_contact.
template <Scalar S, int D>
inline contact_geometry<S, D> pair_separation(const double* xi, const double* xj,
                                              const std::int8_t* m, const double* l, S radius_i,
                                              S radius_j) noexcept {
  contact_geometry<S, D> g;
  S d2 = 0;
  for (int a = 0; a < D; ++a) {
    g.image[a] = S(m[a]);
    g.branch[a] = S(xi[a] - xj[a] - double(m[a]) * l[a]);
    d2 += g.branch[a] * g.branch[a];
  }
  g.contact_distance = radius_i + radius_j;
  g.touching = d2 < g.contact_distance * g.contact_distance;
  g.distance = d2;  // squared until resolved
  return g;
}

/// The whole geometry of the pair (i, j) of the positions x (D per particle) under the nearest
/// image m (see above); inverse_l = 1/L. Indexed rather than given pointers to the two particles,
/// so that the compiler sees the loads of a vectorised loop as gathers.
template <Scalar S, int D>
inline contact_geometry<S, D> nearest_pair_geometry(const double* x, std::size_t i, std::size_t j,
                                                    const double* l, const double* inverse_l,
                                                    S radius_i, S radius_j) noexcept {
  contact_geometry<S, D> g;
  S d2 = 0;
  for (int a = 0; a < D; ++a) {
    const double separation = x[i * D + a] - x[j * D + a];
    const double m = std::nearbyint(separation * inverse_l[a]);
    g.image[a] = S(m);
    g.branch[a] = S(separation - m * l[a]);
    d2 += g.branch[a] * g.branch[a];
  }
  g.contact_distance = radius_i + radius_j;
  g.touching = d2 < g.contact_distance * g.contact_distance;
  g.distance = std::sqrt(d2);
  const S inverse = S(1) / g.distance;
  for (int a = 0; a < D; ++a) g.normal[a] = g.branch[a] * inverse;
  g.overlap = g.contact_distance - g.distance;
  return g;
}

/// Distance, normal and overlap of a pair from its separation.
template <Scalar S, int D>
inline void resolve_contact(contact_geometry<S, D>& g) noexcept {
  g.distance = std::sqrt(g.distance);
  const S inverse = S(1) / g.distance;
  for (int a = 0; a < D; ++a) g.normal[a] = g.branch[a] * inverse;
  g.overlap = g.contact_distance - g.distance;
}

/// The whole geometry of a pair (pair_separation, then resolve_contact).
template <Scalar S, int D>
inline contact_geometry<S, D> pair_geometry(const double* xi, const double* xj,
                                            const std::int8_t* m, const double* l, S radius_i,
                                            S radius_j) noexcept {
  contact_geometry<S, D> g = pair_separation<S, D>(xi, xj, m, l, radius_i, radius_j);
  resolve_contact(g);
  return g;
}

/// n·u, the normal component of the affine relative velocity of the pair (see above): rate is
/// ε̇ (affine drive) and length_rate is L̇ (images-only drive); the other is unused.
template <bool RemapsPositions, Scalar S, int D>
inline S affine_normal_velocity(const contact_geometry<S, D>& g, const S* rate,
                                const S* length_rate) noexcept {
  S u = 0;
  if constexpr (RemapsPositions) {
    for (int a = 0; a < D; ++a) u += g.normal[a] * g.normal[a] * rate[a];
    u *= g.distance;
  } else {
    for (int a = 0; a < D; ++a) u -= g.normal[a] * g.image[a] * length_rate[a];
  }
  return u;
}

/// n·(v_i − v_j) of the velocities v (D per particle).
template <Scalar S, int D>
inline S normal_velocity(const contact_geometry<S, D>& g, const S* v, std::size_t i,
                         std::size_t j) noexcept {
  S vn = 0;
  for (int a = 0; a < D; ++a) vn += g.normal[a] * (v[i * D + a] - v[j * D + a]);
  return vn;
}

}  // namespace granum
