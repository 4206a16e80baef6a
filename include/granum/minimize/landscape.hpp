#pragma once
// The energy landscape of a system at fixed box, as the minimisers see it (SPEC §4).
//
// E(x) = Σ_c φ(δ_c) over the contacts (δ_c = r_i + r_j − d_c > 0), the force F = −∇E with
// F_i = Σ_j φ'(δ_ij) n_ij, and the exact Hessian H = ∇²E, assembled from the contact blocks
//   K_c = κ n nᵀ − (f/d)(I − n nᵀ),   f = φ'(δ), κ = φ''(δ),
//   H_ii += K_c,  H_jj += K_c,  H_ij = H_ji −= K_c,
// (the transverse term −f/d is negative for repulsive contacts: a sideways move u of i shortens
// the overlap by u²/(2d)). The Hessian-vector product is one pass over the contacts of the last
// evaluation: w = v_i − v_j, t = κ (n·w) n − (f/d)(w − (n·w) n), (Hv)_i += t, (Hv)_j −= t.
//
// Statics see only the conservative force φ'(δ): the loop here calls law.elastic_force, so the
// dashpot (which sees the velocities and, after a box move, the affine strain rate) and
// background friction play no part, whatever the velocities and the box's rate are.
//
// The minimisers' vectors (forces, directions, velocities) are D×N matrices whose column k is
// particle k in the order the particles had when the landscape was made ("minimisation order").
// The Verlet list may reorder the particles when it rebuilds (spatial sort); the landscape
// follows the reorder through the particles' ids, so the minimisers never see it. Positions are
// only ever changed by adding displacements, which commutes with the list's wrapping into the box.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <utility>
#include <vector>

#include "granum/concepts/contact_law.hpp"
#include "granum/concepts/system.hpp"
#include "granum/contact/normal_contact.hpp"
#include "granum/core/vector.hpp"
#include "granum/neighbor/image_shift.hpp"

namespace granum::minimize {

/// D×N: column k is the D-vector of particle k.
template <int D>
using field = Eigen::Matrix<double, D, Eigen::Dynamic>;

/// One contact of the last evaluation, with what the Hessian needs.
template <int D>
struct contact_curvature {
  std::uint32_t i, j;     ///< particle indices in the particles' current order
  vec<double, D> normal;  ///< n, from j to i
  double distance;        ///< d
  double stiffness;       ///< κ = φ''(δ)
  double force;           ///< f = φ'(δ)
  double tension;         ///< f/d
};

/// Forces, energy and contact statistics at one configuration.
template <int D>
struct landscape_state {
  field<D> force;  ///< F = −∇E, minimisation order
  double energy = std::numeric_limits<double>::quiet_NaN();
  double max_force = 0;   ///< max_k |F_k|
  double force_norm = 0;  ///< |F|₂ over all components
  double mean_contact_force = 0;
  double virial = 0;  ///< Σ_c f_c d_c, the scale of the round-off in E (δ = r_i + r_j − d cancels)
  std::size_t contacts = 0;
  std::vector<contact_curvature<D>> curvature;  ///< kept when the landscape keeps curvature
  std::size_t order_epoch = 0;                  ///< particle order the curvature indices refer to
};

template <ForceSystem System>
class landscape {
 public:
  using particles_type = typename System::particles_type;
  using law_type = typename System::law_type;
  using scalar_type = typename System::scalar_type;
  static constexpr int dimension = System::dimension;
  static constexpr bool has_energy = ConservativeContactLaw<law_type>;
  static constexpr bool has_hessian = HessianContactLaw<law_type>;
  using field_type = field<dimension>;

  /// keep_curvature: store the contacts' κ, f, n at every evaluation (for Hessian products).
  landscape(System& sys, particles_type& p, bool keep_curvature)
      : sys_(sys), p_(p), keep_curvature_(keep_curvature && has_hessian) {
    const std::size_t n = p.size();
    current_.resize(n);
    std::iota(current_.begin(), current_.end(), 0u);
    ids_now_ = p.ids();
    index_ids();
    for (auto& s : state_) s.force.setZero(dimension, Eigen::Index(n));
    inverse_mass_.resize(Eigen::Index(n));
    for (std::size_t k = 0; k < n; ++k)
      inverse_mass_[Eigen::Index(k)] = double(p.inverse_masses()[k]);
    min_radius_ = double(p.min_radius());
    refresh();
  }

  landscape(const landscape&) = delete;
  landscape& operator=(const landscape&) = delete;

  std::size_t size() const noexcept { return current_.size(); }
  System& system() noexcept { return sys_; }
  particles_type& particles() noexcept { return p_; }
  const landscape_state<dimension>& state() const noexcept { return state_[active_]; }
  const field_type& force() const noexcept { return state().force; }
  double energy() const noexcept { return state().energy; }
  double max_force() const noexcept { return state().max_force; }
  double force_norm() const noexcept { return state().force_norm; }
  double mean_contact_force() const noexcept { return state().mean_contact_force; }
  /// The state before the last trial (valid after trial()).
  const landscape_state<dimension>& previous_state() const noexcept { return state_[previous_]; }
  /// 1/m_k in minimisation order.
  const Eigen::VectorXd& inverse_masses() const noexcept { return inverse_mass_; }
  double min_radius() const noexcept { return min_radius_; }

  /// Called by the minimisers after every outer iteration with the accepted state (tests, traces).
  using monitor_type = std::function<void(std::size_t, const landscape_state<dimension>&)>;
  void set_monitor(monitor_type monitor) { monitor_ = std::move(monitor); }
  void iteration_done(std::size_t iteration) const {
    if (monitor_) monitor_(iteration, state());
  }

  std::size_t force_evaluations() const noexcept { return evaluations_; }
  std::size_t hessian_vector_products() const noexcept { return products_; }
  std::size_t reorders() const noexcept { return order_epoch_; }

  /// Forces, energy and contact statistics at the current positions.
  void evaluate() {
    auto& st = state_[active_];
    field_type& out = identity_ ? st.force : scratch_out_;
    if (!identity_) out.resize(dimension, Eigen::Index(size()));
    out.setZero();
    const auto& x = p_.positions();
    const auto& radius = p_.radii();
    const auto& law = sys_.law();
    const vec<double, dimension> l = sys_.boundary().lengths();
    double energy = 0, compensation = 0, force_sum = 0, virial = 0;
    std::size_t contacts = 0;
    const bool keep = keep_curvature_;
    if (keep) st.curvature.clear();
    sys_.search().for_each_pair(
        0, 1, p_, sys_.boundary(),
        [&](std::uint32_t i, std::uint32_t j, const neighbor::image_shift<dimension>& m) {
          vec<double, dimension> r = x[i] - x[j];
          for (int a = 0; a < dimension; ++a) r[a] -= double(m[a]) * l[a];
          const double d2 = r.squaredNorm();
          const double sum = double(radius[i]) + double(radius[j]);
          if (!(d2 < sum * sum)) return;
          const double d = std::sqrt(d2);
          const vec<double, dimension> n = r / d;
          const contact::normal_contact<scalar_type> c{scalar_type(sum - d), scalar_type(0),
                                                       radius[i], radius[j]};
          const double f = double(law.elastic_force(c));
          out.col(i) += f * n;
          out.col(j) -= f * n;
          force_sum += f;
          virial += f * d;
          ++contacts;
          if constexpr (has_energy) {
            // Neumaier's compensated sum: energy changes near convergence are ~1e-16 E
            const double e = double(law.energy(c));
            const double t = energy + e;
            compensation += std::abs(energy) >= std::abs(e) ? (energy - t) + e : (e - t) + energy;
            energy = t;
          }
          if constexpr (has_hessian) {
            if (keep) st.curvature.push_back({i, j, n, d, double(law.stiffness(c)), f, f / d});
          }
        });
    if (!identity_) gather(scratch_out_, st.force);
    st.energy = has_energy ? energy + compensation : std::numeric_limits<double>::quiet_NaN();
    st.contacts = contacts;
    st.virial = virial;
    st.mean_contact_force = contacts ? force_sum / double(contacts) : 0.0;
    st.max_force = size() ? std::sqrt(st.force.colwise().squaredNorm().maxCoeff()) : 0.0;
    st.force_norm = st.force.norm();
    st.order_epoch = order_epoch_;
    ++evaluations_;
  }

  /// out = H v at the configuration of the last evaluation (needs keep_curvature).
  void hessian_vector(const field_type& v, field_type& out) requires has_hessian {
    const auto& st = state_[active_];
    const field_type* in = &v;
    field_type* o = &out;
    out.resize(dimension, Eigen::Index(size()));
    if (!identity_) {
      scatter(v, scratch_in_);
      scratch_out_.resize(dimension, Eigen::Index(size()));
      in = &scratch_in_;
      o = &scratch_out_;
    }
    o->setZero();
    for (const auto& c : st.curvature) {
      const vec<double, dimension> w = in->col(c.i) - in->col(c.j);
      const double a = c.normal.dot(w);
      const vec<double, dimension> t = ((c.stiffness + c.tension) * a) * c.normal - c.tension * w;
      o->col(c.i) += t;
      o->col(c.j) -= t;
    }
    if (!identity_) gather(scratch_out_, out);
    ++products_;
  }

  /// The contacts of the last evaluation (indices in the particles' current order).
  const std::vector<contact_curvature<dimension>>& curvature() const noexcept {
    return state().curvature;
  }
  /// Current index of the particle in minimisation slot k.
  std::uint32_t current_index(std::size_t k) const noexcept { return current_[k]; }
  bool keeps_curvature() const noexcept { return keep_curvature_; }

  /// x += alpha s, then updates the neighbour search (which may reorder the particles).
  void move(const field_type& s, double alpha) {
    auto& x = p_.positions();
    const std::size_t n = size();
    if (identity_) {
      for (std::size_t k = 0; k < n; ++k) x[k] += alpha * s.col(Eigen::Index(k));
    } else {
      for (std::size_t k = 0; k < n; ++k) x[current_[k]] += alpha * s.col(Eigen::Index(k));
    }
    refresh();
  }

  /// Moves by alpha s and evaluates there, keeping the state before the move for reject().
  void trial(const field_type& s, double alpha) {
    move(s, alpha);
    previous_ = active_;
    active_ = 1 - active_;
    evaluate();
  }
  /// Undoes the last trial: moves back and restores the state before it.
  void reject(const field_type& s, double alpha) {
    move(s, -alpha);
    active_ = previous_;
    if (state_[active_].order_epoch != order_epoch_) evaluate();
  }

  /// The largest contact stiffness κ (secant f/δ for laws without φ'') at the current positions.
  double max_contact_stiffness() const {
    const auto& x = p_.positions();
    const auto& radius = p_.radii();
    const auto& law = sys_.law();
    const vec<double, dimension> l = sys_.boundary().lengths();
    double kmax = 0;
    sys_.search().for_each_pair(
        0, 1, p_, sys_.boundary(),
        [&](std::uint32_t i, std::uint32_t j, const neighbor::image_shift<dimension>& m) {
          vec<double, dimension> r = x[i] - x[j];
          for (int a = 0; a < dimension; ++a) r[a] -= double(m[a]) * l[a];
          const double sum = double(radius[i]) + double(radius[j]);
          const double d2 = r.squaredNorm();
          if (!(d2 < sum * sum)) return;
          const double overlap = sum - std::sqrt(d2);
          const contact::normal_contact<scalar_type> c{scalar_type(overlap), scalar_type(0),
                                                       radius[i], radius[j]};
          double k = 0;
          if constexpr (has_hessian) {
            k = double(law.stiffness(c));
          } else {
            k = double(law.elastic_force(c)) / overlap;
          }
          kmax = std::max(kmax, k);
        });
    return kmax;
  }

  /// Leaves the particles in the state statics describe: the conservative forces of the last
  /// evaluation in p.forces(), velocities zero.
  void finish() {
    auto& f = p_.forces();
    auto& v = p_.velocities();
    const auto& st = state();
    for (std::size_t k = 0; k < size(); ++k) {
      f[current_[k]] = st.force.col(Eigen::Index(k)).template cast<scalar_type>();
      v[current_[k]].setZero();
    }
  }

 private:
  void gather(const field_type& current_order, field_type& out) const {
    out.resize(dimension, Eigen::Index(size()));
    for (std::size_t k = 0; k < size(); ++k)
      out.col(Eigen::Index(k)) = current_order.col(Eigen::Index(current_[k]));
  }
  void scatter(const field_type& in, field_type& current_order) const {
    current_order.resize(dimension, Eigen::Index(size()));
    for (std::size_t k = 0; k < size(); ++k)
      current_order.col(Eigen::Index(current_[k])) = in.col(Eigen::Index(k));
  }

  // id -> minimisation slot: a table when the ids are 0..N−1 (the default), else a sorted list
  void index_ids() {
    const std::size_t n = ids_now_.size();
    dense_.assign(n, std::uint32_t(-1));
    bool dense = true;
    for (std::size_t k = 0; k < n && dense; ++k) {
      const auto id = ids_now_[k];
      if (id < 0 || std::size_t(id) >= n || dense_[std::size_t(id)] != std::uint32_t(-1)) {
        dense = false;
      } else {
        dense_[std::size_t(id)] = std::uint32_t(k);
      }
    }
    dense_ids_ = dense;
    if (!dense) {
      dense_.clear();
      sorted_.resize(n);
      for (std::size_t k = 0; k < n; ++k) sorted_[k] = {ids_now_[k], std::uint32_t(k)};
      std::sort(sorted_.begin(), sorted_.end());
    }
  }
  std::uint32_t slot_of(std::int64_t id) const {
    if (dense_ids_) return dense_[std::size_t(id)];
    const auto it = std::lower_bound(sorted_.begin(), sorted_.end(),
                                     std::pair<std::int64_t, std::uint32_t>{id, 0u});
    return it->second;
  }

  std::size_t search_builds() const {
    if constexpr (requires { sys_.search().rebuild_count(); }) {
      return sys_.search().rebuild_count();
    } else {
      return std::size_t(-1);  // unknown: compare the ids every time
    }
  }

  void refresh() {
    const std::size_t builds = search_builds();
    sys_.update_neighbors(p_);
    if (builds == std::size_t(-1) || search_builds() != builds) follow_reorder();
  }

  void follow_reorder() {
    const auto& ids = p_.ids();
    if (std::equal(ids.begin(), ids.end(), ids_now_.begin())) return;
    ids_now_ = ids;
    bool identity = true;
    for (std::size_t j = 0; j < ids.size(); ++j) {
      const std::uint32_t k = slot_of(ids[j]);
      current_[k] = std::uint32_t(j);
      identity = identity && k == j;
    }
    identity_ = identity;
    ++order_epoch_;
  }

  System& sys_;
  particles_type& p_;
  bool keep_curvature_;
  landscape_state<dimension> state_[2];
  int active_ = 0, previous_ = 0;
  std::vector<std::uint32_t> current_;  // minimisation slot -> current index
  bool identity_ = true;
  std::vector<std::int64_t> ids_now_;
  bool dense_ids_ = true;
  std::vector<std::uint32_t> dense_;
  std::vector<std::pair<std::int64_t, std::uint32_t>> sorted_;
  std::size_t order_epoch_ = 0;
  field_type scratch_in_, scratch_out_;
  Eigen::VectorXd inverse_mass_;
  double min_radius_ = 0;
  std::size_t evaluations_ = 0, products_ = 0;
  monitor_type monitor_;
};

}  // namespace granum::minimize
