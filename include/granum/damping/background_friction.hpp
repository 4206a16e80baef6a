#pragma once
// Background friction, a force −γ_b (v_i − u(x_i)) on every particle (SPEC §1, seed eq. 8 with
// the sign corrected). In a deforming box it acts on the velocity relative to the affine
// streaming field u(x) = ε̇ ⊙ x by default, or it would resist the deformation itself; the
// absolute velocity (u = 0) is an option. no_background_friction carries nothing.

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"

namespace granum::damping {

struct no_background_friction {
  static constexpr bool enabled = false;
};

enum class reference_frame {
  affine,    ///< relative to the affine field (peculiar velocity); the default
  absolute,  ///< relative to the lab frame
};

template <Scalar S>
struct background_friction {
  static constexpr bool enabled = true;
  S coefficient;  ///< γ_b [N s/m]
  reference_frame frame = reference_frame::affine;

  explicit background_friction(S gamma, reference_frame f = reference_frame::affine)
      : coefficient(gamma), frame(f) {
    require_non_negative("background friction coefficient", gamma);
  }
};

}  // namespace granum::damping
