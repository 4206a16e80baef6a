#pragma once
// Particles that turn: the fields of particles<S, D> and, per particle, the angular velocity ω,
// the torque τ and the inverse moment of inertia 1/I. In 2D ω and τ are scalars (about z), in 3D
// vectors (contact::angular<S, D>). A disk of mass m and radius r has I = m r²/2, a sphere
// I = 2 m r²/5 (solid, uniform density). Only frictional scenes use this type: a frictionless
// scene keeps particles<S, D>, which has no rotational field at all.
//
// lock_rotation(i) gives particle i an infinite moment of inertia (1/I = 0): it keeps its
// angular velocity whatever torque it receives.

#include <cstdint>
#include <limits>
#include <vector>

#include "granum/contact/tangential.hpp"
#include "granum/core/particles.hpp"

namespace granum {

/// I/(m r²) of a uniform disk (2D) or sphere (3D).
template <int D>
constexpr double inertia_factor() {
  return D == 2 ? 0.5 : 0.4;
}

template <Scalar S, int D>
requires Dimension<D>
class rotating_particles : public particles<S, D> {
  using base = particles<S, D>;

 public:
  using typename base::position_type;
  using typename base::scalar_type;
  using typename base::vector_type;
  using angular_type = contact::angular<S, D>;
  static constexpr bool rotates = true;

  static angular_type zero_angular() noexcept {
    if constexpr (D == 2) {
      return S(0);
    } else {
      return angular_type::Zero();
    }
  }

  /// Adds a particle of radius r and mass m at x with velocity v and angular velocity ω; its
  /// moment of inertia is that of a uniform disk (2D) or sphere (3D).
  std::size_t add(const position_type& x, S radius, S mass,
                  const vector_type& v = vector_type::Zero(),
                  const angular_type& omega = zero_angular(), std::int64_t id = -1) {
    if constexpr (D == 2) {
      require_finite("particle angular velocity", omega);
    } else {
      for (int a = 0; a < 3; ++a) require_finite("particle angular velocity", omega[a]);
    }
    const std::size_t index = base::add(x, radius, mass, v, id);
    omega_.push_back(omega);
    torque_.push_back(zero_angular());
    inverse_inertia_.push_back(S(1) / (S(inertia_factor<D>()) * mass * radius * radius));
    return index;
  }

  /// Adds a particle whose mass follows from a density (ρπr² in 2D, ρ(4/3)πr³ in 3D).
  std::size_t add_with_density(const position_type& x, S radius, S density,
                               const vector_type& v = vector_type::Zero(),
                               const angular_type& omega = zero_angular(), std::int64_t id = -1) {
    require_positive("particle radius", radius);
    require_positive("particle density", density);
    return add(x, radius, density * ball_volume<D>(radius), v, omega, id);
  }

  /// Copies the particles of a frictionless packing, at rest in rotation.
  static rotating_particles from(const base& p) {
    rotating_particles out;
    out.reserve(p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
      out.add(p.positions()[i], p.radii()[i], p.masses()[i], p.velocities()[i], zero_angular(),
              p.ids()[i]);
    return out;
  }

  void reserve(std::size_t n) {
    base::reserve(n);
    omega_.reserve(n);
    torque_.reserve(n);
    inverse_inertia_.reserve(n);
  }

  std::vector<angular_type>& angular_velocities() noexcept { return omega_; }
  const std::vector<angular_type>& angular_velocities() const noexcept { return omega_; }
  std::vector<angular_type>& torques() noexcept { return torque_; }
  const std::vector<angular_type>& torques() const noexcept { return torque_; }
  const std::vector<S>& inverse_inertias() const noexcept { return inverse_inertia_; }
  /// I_i (infinite for a locked particle).
  double inertia(std::size_t i) const noexcept {
    return inverse_inertia_[i] > S(0) ? 1.0 / double(inverse_inertia_[i])
                                      : std::numeric_limits<double>::infinity();
  }

  /// Particle i keeps its angular velocity: 1/I = 0.
  void lock_rotation(std::size_t i) { inverse_inertia_.at(i) = S(0); }

  /// Σ ½ I ω² (locked particles excluded).
  double rotational_energy() const noexcept {
    double sum = 0;
    for (std::size_t i = 0; i < omega_.size(); ++i) {
      if (!(inverse_inertia_[i] > S(0))) continue;
      double w2;
      if constexpr (D == 2) {
        w2 = double(omega_[i]) * double(omega_[i]);
      } else {
        w2 = omega_[i].template cast<double>().squaredNorm();
      }
      sum += 0.5 * w2 / double(inverse_inertia_[i]);
    }
    return sum;
  }

  /// Permutes every field so that new index k holds old particle order[k].
  void permute(const std::vector<std::uint32_t>& order) {
    base::permute(order);
    permute_field(omega_, order);
    permute_field(torque_, order);
    permute_field(inverse_inertia_, order);
  }

 private:
  using base::permute_field;

  std::vector<angular_type> omega_;
  std::vector<angular_type> torque_;
  std::vector<S> inverse_inertia_;
};

}  // namespace granum
