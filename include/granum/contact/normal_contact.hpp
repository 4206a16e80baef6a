#pragma once
// What a normal contact law sees: the overlap, its rate and the two radii. A law is a pure
// function of this (and of its own typed history, if it has one); it never sees particle arrays.

#include "granum/core/vector.hpp"

namespace granum::contact {

template <Scalar S>
struct normal_contact {
  S overlap;       ///< δ = r_i + r_j − d > 0
  S overlap_rate;  ///< δ̇ = −n·v_ij, positive while approaching (v_ij: velocity of i relative to j)
  S radius_i;
  S radius_j;
};

/// The history of a law that keeps none. Laws without history carry no per-contact storage.
struct no_history {};

}  // namespace granum::contact
