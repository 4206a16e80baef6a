#pragma once
// Structure-of-arrays particle storage, generic in dimension D and scalar S.
//
// Positions are double whatever S is (SPEC §4); velocities, forces, radii and masses are S.
// Velocities are stored relative to the affine streaming field of the box (peculiar velocities)
// when the box drives the particles by affine remapping, the default. A frictionless scene has
// no angular velocity and no torque: those fields do not exist in this type.

#include <cstdint>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"

namespace granum {

template <Scalar S, int D>
requires Dimension<D>
class particles {
 public:
  using scalar_type = S;
  static constexpr int dimension = D;
  using position_type = position<D>;
  using vector_type = vec<S, D>;

  particles() = default;

  /// Adds a particle of radius r and mass m at x with velocity v; returns its index.
  std::size_t add(const position_type& x, S radius, S mass,
                  const vector_type& v = vector_type::Zero(), std::int64_t id = -1) {
    for (int a = 0; a < D; ++a) require_finite("particle position", x[a]);
    for (int a = 0; a < D; ++a) require_finite("particle velocity", v[a]);
    require_positive("particle radius", radius);
    require_positive("particle mass", mass);
    const std::size_t index = size();
    x_.push_back(x);
    v_.push_back(v);
    f_.push_back(vector_type::Zero());
    radius_.push_back(radius);
    mass_.push_back(mass);
    inverse_mass_.push_back(S(1) / mass);
    id_.push_back(id >= 0 ? id : static_cast<std::int64_t>(index));
    return index;
  }

  /// Adds a particle whose mass follows from a density: ρπr² in 2D (ρ per area), ρ(4/3)πr³ in 3D.
  std::size_t add_with_density(const position_type& x, S radius, S density,
                               const vector_type& v = vector_type::Zero(), std::int64_t id = -1) {
    require_positive("particle radius", radius);
    require_positive("particle density", density);
    return add(x, radius, density * ball_volume<D>(radius), v, id);
  }

  void reserve(std::size_t n) {
    x_.reserve(n);
    v_.reserve(n);
    f_.reserve(n);
    radius_.reserve(n);
    mass_.reserve(n);
    inverse_mass_.reserve(n);
    id_.reserve(n);
  }

  std::size_t size() const noexcept { return x_.size(); }
  bool empty() const noexcept { return x_.empty(); }

  // Field access (whole arrays: the hot loops work on these).
  std::vector<position_type>& positions() noexcept { return x_; }
  const std::vector<position_type>& positions() const noexcept { return x_; }
  std::vector<vector_type>& velocities() noexcept { return v_; }
  const std::vector<vector_type>& velocities() const noexcept { return v_; }
  std::vector<vector_type>& forces() noexcept { return f_; }
  const std::vector<vector_type>& forces() const noexcept { return f_; }
  const std::vector<S>& radii() const noexcept { return radius_; }
  const std::vector<S>& masses() const noexcept { return mass_; }
  const std::vector<S>& inverse_masses() const noexcept { return inverse_mass_; }
  /// A stable identifier per particle: the input order, whatever order the library keeps.
  const std::vector<std::int64_t>& ids() const noexcept { return id_; }

  S max_radius() const noexcept {
    S r = 0;
    for (S ri : radius_) r = ri > r ? ri : r;
    return r;
  }
  S min_radius() const noexcept {
    if (radius_.empty()) return 0;
    S r = radius_.front();
    for (S ri : radius_) r = ri < r ? ri : r;
    return r;
  }
  double mean_radius() const noexcept {
    double sum = 0;
    for (S ri : radius_) sum += ri;
    return radius_.empty() ? 0.0 : sum / double(radius_.size());
  }
  /// Total volume of the particles (area in 2D).
  double solid_volume() const noexcept {
    double sum = 0;
    for (S ri : radius_) sum += ball_volume<D>(double(ri));
    return sum;
  }
  /// Total momentum Σ m v (of the stored, peculiar velocities).
  vec<double, D> momentum() const noexcept {
    vec<double, D> p = vec<double, D>::Zero();
    for (std::size_t i = 0; i < size(); ++i) p += double(mass_[i]) * v_[i].template cast<double>();
    return p;
  }

  /// Permutes every field so that new index k holds old particle order[k] (spatial sorting).
  void permute(const std::vector<std::uint32_t>& order) {
    permute_field(x_, order);
    permute_field(v_, order);
    permute_field(f_, order);
    permute_field(radius_, order);
    permute_field(mass_, order);
    permute_field(inverse_mass_, order);
    permute_field(id_, order);
  }

 protected:
  /// field[k] ← field[order[k]] (for the fields of derived particle types too).
  template <class T>
  static void permute_field(std::vector<T>& field, const std::vector<std::uint32_t>& order) {
    std::vector<T> sorted(field.size());
    for (std::size_t k = 0; k < order.size(); ++k) sorted[k] = field[order[k]];
    field.swap(sorted);
  }

 private:
  std::vector<position_type> x_;
  std::vector<vector_type> v_;
  std::vector<vector_type> f_;
  std::vector<S> radius_;
  std::vector<S> mass_;
  std::vector<S> inverse_mass_;
  std::vector<std::int64_t> id_;
};

}  // namespace granum
