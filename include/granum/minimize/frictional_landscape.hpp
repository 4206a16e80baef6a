#pragma once
// The landscape of a frictional system, as FIRE sees it: one minimisation increment from the
// system's committed state, its tangential histories held (frictional_system.hpp, "Statics").
//
// The coordinates of particle k are its displacement u_k since the increment began and its
// rotation θ_k scaled by the radius of gyration, s_k = ρ_k θ_k with ρ_k = sqrt(I_k/m_k), so that
// the pseudo-dynamics of FIRE with the particle's mass m_k in every row turn the particle with
// its moment of inertia (m_k ρ_k² = I_k), the generalised force of s_k is τ_k/ρ_k, and a step's
// move cap is a length for every row. A particle whose rotation is locked (1/I = 0) does not
// turn: its rotational rows carry no force. A column of a field is (u_k, s_k): D + 1 rows in 2D,
// D + 3 in 3D.
//
// The forces depend on the configuration alone (the trial springs are the committed ones plus
// the contact points' relative displacement since the increment began, bounded by Coulomb), not
// on the path the minimiser takes, but they derive from no energy: sliding dissipates. So the
// landscape has no energy (has_energy = false) and no Hessian: FIRE applies, line searches and
// Newton do not. The criterion's largest force is the largest |(F_k, τ_k/ρ_k)| over particles;
// the mean contact force is the mean elastic normal force. finish() commits the increment: the
// trial springs become the histories, and p holds the forces and torques, at rest.

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <utility>

#include "granum/core/rotating_particles.hpp"
#include "granum/minimize/landscape.hpp"

namespace granum::minimize {

template <class System>
requires requires { requires System::frictional; }
class frictional_landscape
    : public detail::landscape_base<frictional_landscape<System>, System::static_rows> {
  using base = detail::landscape_base<frictional_landscape<System>, System::static_rows>;
  using base::active_;
  using base::evaluations_;

 public:
  using particles_type = typename System::particles_type;
  using scalar_type = typename System::scalar_type;
  /// D, the dimension of space.
  static constexpr int space_dimension = System::dimension;
  /// The rows of a field: translation and rotation.
  static constexpr int dimension = System::static_rows;
  static constexpr bool has_energy = false;
  static constexpr bool has_hessian = false;
  using field_type = field<dimension>;

  frictional_landscape(System& sys, particles_type& p)
      : base(p), sys_(sys), p_(p), reordering_(sys.reordering()) {
    sys_.set_reordering(false);
    const Eigen::Index n = Eigen::Index(p.size());
    q_.setZero(dimension, n);
    physical_.setZero(dimension, n);
    raw_.setZero(dimension, n);
    gyration_.resize(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const double m = double(p.masses()[std::size_t(k)]);
      const double inverse_inertia = double(p.inverse_inertias()[std::size_t(k)]);
      gyration_[k] = inverse_inertia > 0 ? std::sqrt(1.0 / (m * inverse_inertia)) : 0.0;
    }
    sys_.update_neighbors(p_);
  }
  ~frictional_landscape() { sys_.set_reordering(reordering_); }

  frictional_landscape(const frictional_landscape&) = delete;
  frictional_landscape& operator=(const frictional_landscape&) = delete;

  std::size_t size() const noexcept { return p_.size(); }
  System& system() noexcept { return sys_; }
  particles_type& particles() noexcept { return p_; }
  using base::state;
  /// Contacts at Coulomb's bound at the last evaluation.
  std::size_t sliding_contacts() const noexcept { return sliding_[active_]; }
  /// The increment so far: column k is (u_k, ρ_k θ_k).
  const field_type& coordinates() const noexcept { return q_; }
  std::size_t hessian_vector_products() const noexcept { return 0; }

  /// Forces and torques of the increment so far.
  void evaluate() {
    to_physical();
    typename System::static_summary summary;
    sys_.static_forces(p_, physical_, raw_, summary);
    auto& st = this->active_state();
    st.force = raw_;
    for (Eigen::Index k = 0; k < raw_.cols(); ++k) {
      const double rho = gyration_[k];
      auto torque = st.force.template bottomRows<dimension - space_dimension>().col(k);
      if (rho > 0) {
        torque /= rho;  // the generalised force of s = ρ θ
      } else {
        torque.setZero();  // rotation locked
      }
    }
    st.energy = std::numeric_limits<double>::quiet_NaN();
    st.contacts = summary.contacts;
    st.virial = summary.virial;
    st.max_relative_overlap = summary.max_relative_overlap;
    st.mean_contact_force =
        summary.contacts ? summary.normal_force_sum / double(summary.contacts) : 0.0;
    st.max_force = detail::max_norm(st.force);
    st.force_norm = st.force.norm();
    sliding_[active_] = summary.sliding;
    ++evaluations_;
  }

  /// q += alpha s: the particles move by the translation rows, and the search follows.
  void move(const field_type& s, double alpha) {
    q_ += alpha * s;
    auto& x = p_.positions();
    for (std::size_t k = 0; k < size(); ++k)
      for (int a = 0; a < space_dimension; ++a)
        x[k][a] += alpha * s(a, Eigen::Index(k));
    sys_.update_neighbors(p_);
  }
  /// The stiffest contact's normal or tangential-rotational stiffness (FIRE's time scale).
  double max_contact_stiffness() const { return sys_.max_contact_stiffness(p_); }

  /// Commits the increment: the trial springs become the histories, p holds the forces and
  /// torques of the final state, velocities and angular velocities are zero.
  void finish() {
    to_physical();
    sys_.commit_static(p_, physical_);
  }

 private:
  /// physical_ = q_ with the rotational rows turned into angles, θ = s/ρ.
  void to_physical() {
    physical_ = q_;
    for (Eigen::Index k = 0; k < q_.cols(); ++k) {
      const double rho = gyration_[k];
      auto rows = physical_.template bottomRows<dimension - space_dimension>().col(k);
      if (rho > 0) {
        rows /= rho;
      } else {
        rows.setZero();
      }
    }
  }

  System& sys_;
  particles_type& p_;
  bool reordering_;
  field_type q_, physical_, raw_;
  std::size_t sliding_[2] = {0, 0};
  Eigen::VectorXd gyration_;
};

}  // namespace granum::minimize
