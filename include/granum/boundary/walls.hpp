#pragma once
// Flat walls and body forces for frictional scenes (frictional_system.hpp).
//
// A flat wall is the plane n·x = c(t), c(t) = c₀ + ċ t, with the unit normal n pointing to the
// side the particles are on; its surface moves with velocity ċ n + u_t (u_t in the plane: a
// shearing wall). Particle i touches it when its centre is closer than r_i: d = n·x_i − c(t) < r_i,
// overlap δ = r_i − d, contact point on the plane (lever arm d from the centre). Walls are fixed
// planes of the lab frame, so they live in a box of fixed shape; the box must be longer along n
// than the scene is tall, so that no particle wraps across its periodic boundary there.
//
// A body force acts on every particle: gravity gives m_i g.

#include <cmath>

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"

namespace granum::boundary {

template <int D>
requires Dimension<D>
struct flat_wall {
  vec<double, D> normal;       ///< n, unit, towards the particles
  double offset = 0;           ///< c₀ = n·x on the plane at t = 0 [m]
  double normal_speed = 0;     ///< ċ [m/s]
  vec<double, D> surface_velocity = vec<double, D>::Zero();  ///< u_t, in the plane [m/s]

  /// A wall through the point n·x = offset; the normal is normalised, the surface velocity must
  /// lie in the plane.
  flat_wall(vec<double, D> n, double c0, double speed = 0,
            vec<double, D> u = vec<double, D>::Zero())
      : normal(n), offset(c0), normal_speed(speed), surface_velocity(u) {
    for (int a = 0; a < D; ++a) {
      require_finite("wall normal", n[a]);
      require_finite("wall surface velocity", u[a]);
    }
    require_finite("wall offset", c0);
    require_finite("wall speed", speed);
    const double length = n.norm();
    if (!(length > 0)) throw invalid_input("a wall's normal must not be zero");
    normal = n / length;
    if (std::abs(surface_velocity.dot(normal)) > 1e-12 * (surface_velocity.norm() + 1e-300))
      throw invalid_input(
          "a wall's surface velocity must lie in its plane (use the normal speed for motion "
          "along the normal)");
  }

  /// c(t).
  double position(double t) const noexcept { return offset + normal_speed * t; }
  /// The velocity of the wall's surface.
  vec<double, D> velocity() const noexcept { return normal_speed * normal + surface_velocity; }
  /// d = n·x − c(t).
  double distance(const vec<double, D>& x, double t) const noexcept {
    return normal.dot(x) - position(t);
  }
};

/// No body force.
struct no_body_force {
  static constexpr bool enabled = false;
};

/// Gravity: the force m_i g on every particle.
template <int D>
struct gravity {
  static constexpr bool enabled = true;
  vec<double, D> acceleration;  ///< g [m/s²]
  explicit gravity(vec<double, D> g) : acceleration(g) {
    for (int a = 0; a < D; ++a) require_finite("gravitational acceleration", g[a]);
  }
};

}  // namespace granum::boundary
