#pragma once
// Particles in another scalar: the same particles (positions stay double, ids kept) with radii,
// masses and velocities converted to T, e.g. a float run's packing for a double minimisation or
// the same packing run in both precisions.

#include <cstddef>

#include "granum/core/particles.hpp"

namespace granum {

template <Scalar T, Scalar S, int D>
particles<T, D> scalar_cast(const particles<S, D>& p) {
  particles<T, D> q;
  q.reserve(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    q.add(p.positions()[i], T(p.radii()[i]), T(p.masses()[i]), p.velocities()[i].template cast<T>(),
          p.ids()[i]);
  }
  return q;
}

}  // namespace granum
