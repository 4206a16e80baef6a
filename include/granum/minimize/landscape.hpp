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
// particle k. While a landscape exists it turns the neighbour list's reordering off (and restores
// it when it goes), so particle k stays particle k. Positions are only ever changed by adding
// displacements, which commutes with the list's wrapping into the box. The pair geometry is the
// kernel's (core/contact_geometry.hpp), over the search's pair table. An evaluation without
// curvature (FIRE, CG, L-BFGS) runs in the system's kernel (particle_system::static_forces, on its
// threads, the same bits for any number); one that keeps curvature (the Newton steps) is the
// serial loop here, in pair order, which stores each contact's κ, f and n.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <tuple>
#include <utility>
#include <vector>

#include "granum/concepts/contact_law.hpp"
#include "granum/concepts/system.hpp"
#include "granum/contact/normal_contact.hpp"
#include "granum/core/contact_geometry.hpp"
#include "granum/core/vector.hpp"
#include "granum/detail/compensated_sum.hpp"
#include "granum/detail/vectorise.hpp"
#include "granum/neighbor/image_shift.hpp"

namespace granum::minimize {

/// D×N: column k is the D-vector of particle k.
template <int D>
using field = Eigen::Matrix<double, D, Eigen::Dynamic>;

/// One contact of the last evaluation, with what the Hessian needs.
template <int D>
struct contact_curvature {
  std::uint32_t i, j;     ///< particle indices
  vec<double, D> normal;  ///< n, from j to i
  double distance;        ///< d
  double stiffness;       ///< κ = φ''(δ)
  double force;           ///< f = φ'(δ)
  double tension;         ///< f/d
  /// K_c = κ n nᵀ − (f/d)(I − n nᵀ), the contact's block of the Hessian.
  mat<double, D> block() const {
    return (stiffness + tension) * (normal * normal.transpose()) -
           tension * mat<double, D>::Identity();
  }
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
  double max_relative_overlap = 0;  ///< max_c δ_c/(r_i + r_j)
  std::size_t contacts = 0;
  std::vector<contact_curvature<D>> curvature;  ///< kept when the landscape keeps curvature
  /// Evaluated without the energy (a landscape not tracking it): energy() sums it when asked.
  bool energy_pending = false;
};

namespace detail {
/// max_k |a_k| over particles and |a|₂, in one pass.
template <int D>
std::pair<double, double> max_and_norm(const field<D>& a) {
  const double* __restrict v = a.data();
  const std::size_t n = std::size_t(a.cols());
  double largest = 0, sum = 0;
#if GRANUM_PAIR_SIMD
#pragma omp simd reduction(max : largest) reduction(+ : sum)
#endif
  for (std::size_t k = 0; k < n; ++k) {
    double squared = 0;
    for (int c = 0; c < D; ++c) squared += v[k * D + c] * v[k * D + c];
    largest = std::max(largest, squared);
    sum += squared;
  }
  return {std::sqrt(largest), std::sqrt(sum)};
}

/// max_k |a_k| over particles (a max-reduction the compiler vectorises: exact in any order).
template <int D>
double max_norm(const field<D>& a) {
  return max_and_norm(a).first;
}

/// What every particle landscape keeps and answers: the last evaluation and the one before the
/// last trial, the particles' 1/m and smallest radius, a monitor and the evaluation counter;
/// trial() and reject() through Derived's move() and evaluate().
template <class Derived, int Rows>
class landscape_base {
 public:
  const landscape_state<Rows>& state() const noexcept { return state_[active_]; }
  /// The state before the last trial (valid after trial()).
  const landscape_state<Rows>& previous_state() const noexcept { return state_[previous_]; }
  const field<Rows>& force() const noexcept { return state().force; }
  double energy() const noexcept { return state().energy; }
  double max_force() const noexcept { return state().max_force; }
  double force_norm() const noexcept { return state().force_norm; }
  double mean_contact_force() const noexcept { return state().mean_contact_force; }
  /// 1/m_k in minimisation order.
  const Eigen::VectorXd& inverse_masses() const noexcept { return inverse_mass_; }
  double min_radius() const noexcept { return min_radius_; }

  /// Called by the minimisers after every outer iteration with the accepted state (tests, traces).
  using monitor_type = std::function<void(std::size_t, const landscape_state<Rows>&)>;
  void set_monitor(monitor_type monitor) { monitor_ = std::move(monitor); }
  void iteration_done(std::size_t iteration) const {
    if (monitor_) monitor_(iteration, state());
  }
  std::size_t force_evaluations() const noexcept { return evaluations_; }

  /// Moves by alpha s and evaluates there, keeping the state before the move for reject().
  void trial(const field<Rows>& s, double alpha) {
    self().move(s, alpha);
    previous_ = active_;
    active_ = 1 - active_;
    self().evaluate();
  }
  /// Undoes the last trial: moves back and restores the state before it.
  void reject(const field<Rows>& s, double alpha) {
    self().move(s, -alpha);
    active_ = previous_;
  }

 protected:
  /// Zero forces of p's size, p's 1/m and smallest radius.
  template <class Particles>
  explicit landscape_base(const Particles& p) {
    const Eigen::Index n = Eigen::Index(p.size());
    for (auto& st : state_) st.force.setZero(Rows, n);
    inverse_mass_.resize(n);
    for (Eigen::Index k = 0; k < n; ++k)
      inverse_mass_[k] = double(p.inverse_masses()[std::size_t(k)]);
    min_radius_ = double(p.min_radius());
  }
  landscape_state<Rows>& active_state() noexcept { return state_[active_]; }

  landscape_state<Rows> state_[2];
  int active_ = 0, previous_ = 0;
  Eigen::VectorXd inverse_mass_;
  double min_radius_ = 0;
  std::size_t evaluations_ = 0;
  monitor_type monitor_;

 private:
  Derived& self() noexcept { return static_cast<Derived&>(*this); }
};
}  // namespace detail

template <ForceSystem System>
class landscape : public detail::landscape_base<landscape<System>, System::dimension> {
  using base = detail::landscape_base<landscape<System>, System::dimension>;
  using base::active_;
  using base::evaluations_;
  using base::state_;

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
      : base(p),
        sys_(sys),
        p_(p),
        keep_curvature_(keep_curvature && has_hessian),
        reordering_(sys.reordering()) {
    sys_.set_reordering(false);
    sys_.update_neighbors(p_);
    measure_drift();
  }
  ~landscape() { sys_.set_reordering(reordering_); }

  landscape(const landscape&) = delete;
  landscape& operator=(const landscape&) = delete;

  std::size_t size() const noexcept { return p_.size(); }
  System& system() noexcept { return sys_; }
  particles_type& particles() noexcept { return p_; }
  using base::state;
  std::size_t hessian_vector_products() const noexcept { return products_; }

  /// Whether evaluate() sums the energy (on by default). Off, an evaluation leaves its energy
  /// pending and energy() sums it when it is asked for, one more pass over the pairs at the
  /// particles' positions then (those of the evaluation unless the landscape moved since), with
  /// the same value to the bit as an evaluation's: a minimiser that reads only forces (FIRE) then
  /// does not pay for the energy at every iteration. Evaluations that keep curvature always sum
  /// it. The minimisers set it for their run (detail::energy_tracking).
  void track_energy(bool on) noexcept { track_energy_ = on; }
  bool tracks_energy() const noexcept { return track_energy_; }
  /// Whether the current state's energy is summed already (energy() costs nothing).
  bool energy_known() const noexcept { return !state().energy_pending; }
  /// E at the current state (summed now if its evaluation left it pending).
  double energy() const {
    if (state().energy_pending) {
      // the cache of a logically const value: the state is this landscape's own
      auto& st = const_cast<landscape&>(*this).active_state();
      st.energy = pending_energy();
      st.energy_pending = false;
    }
    return state().energy;
  }

  /// Forces, energy and contact statistics at the current positions.
  void evaluate() {
#if GRANUM_VECTOR_PAIRS
    if constexpr (kernel_statics) {
      if (!keep_curvature_) {
        if (has_energy && !track_energy_) return evaluate_vectorised<false>();
        return evaluate_vectorised<true>();
      }
    }
#endif
    auto& st = state_[active_];
    field_type& out = st.force;
    out.setZero(dimension, Eigen::Index(size()));
    double energy = 0, compensation = 0, force_sum = 0, virial = 0, relative_overlap = 0;
    std::size_t contacts = 0;
    const bool keep = keep_curvature_;
    const bool sum_energy = track_energy_ || keep;
    if (keep) st.curvature.clear();
    for_each_touching([&](std::uint32_t i, std::uint32_t j,
                          const contact_geometry<double, dimension>& g,
                          const contact::normal_contact<scalar_type>& c) {
      const auto& law = sys_.law();
      const double f = double(law.elastic_force(c));
      for (int a = 0; a < dimension; ++a) {
        out(a, i) += f * g.normal[a];
        out(a, j) -= f * g.normal[a];
      }
      force_sum += f;
      virial += f * g.distance;
      relative_overlap = std::max(relative_overlap, g.overlap / (g.overlap + g.distance));
      ++contacts;
      if constexpr (has_energy) {
        // Neumaier's compensated sum: energy changes near convergence are ~1e-16 E
        if (sum_energy)
          granum::detail::add_compensated(energy, compensation, double(law.energy(c)));
      }
      if constexpr (has_hessian) {
        if (keep) {
          vec<double, dimension> n;
          for (int a = 0; a < dimension; ++a) n[a] = g.normal[a];
          st.curvature.push_back(
              {i, j, n, g.distance, double(law.stiffness(c)), f, f / g.distance});
        }
      }
    });
    finish_evaluation(st, energy + compensation, contacts, force_sum, virial, relative_overlap);
    st.energy_pending = has_energy && !sum_energy;
  }

#if GRANUM_VECTOR_PAIRS
  /// Whether the system evaluates the statics in its kernel (particle_system::static_forces).
  static constexpr bool kernel_statics = requires(System & s, const particles_type& q, double* f) {
    s.template static_forces<true>(q, f);
    s.static_energy(q);
  };

  /// evaluate() without curvature, through the system's kernel (static_forces: the pair pass
  /// by partition and particle block on the system's threads, the same bits for any number).
  /// Without Energy the energy is left pending (pending_energy() sums it the same way).
  template <bool Energy>
  void evaluate_vectorised() requires kernel_statics {
    auto& st = state_[active_];
    st.force.resize(dimension, Eigen::Index(size()));
    constexpr bool with_energy = has_energy && Energy;
    const auto sums = sys_.template static_forces<with_energy>(p_, st.force.data());
    finish_evaluation(st, sums.energy, sums.contacts, sums.force_sum, sums.virial,
                      sums.relative_overlap);
    st.energy_pending = has_energy && !Energy;
  }
#endif

  /// The energy of the current positions as an evaluation sums it, without the forces.
  double pending_energy() const {
    if constexpr (!has_energy) {
      return std::numeric_limits<double>::quiet_NaN();
    } else {
#if GRANUM_VECTOR_PAIRS
      if constexpr (kernel_statics) return sys_.static_energy(p_);
#endif
      double energy = 0, compensation = 0;
      for_each_touching([&](std::uint32_t, std::uint32_t,
                            const contact_geometry<double, dimension>&,
                            const contact::normal_contact<scalar_type>& c) {
        granum::detail::add_compensated(energy, compensation, double(sys_.law().energy(c)));
      });
      return energy + compensation;
    }
  }

  /// out = H v at the configuration of the last evaluation (needs keep_curvature).
  void hessian_vector(const field_type& v, field_type& out) requires has_hessian {
    const auto& st = state_[active_];
    out.setZero(dimension, Eigen::Index(size()));
    for (const auto& c : st.curvature) {
      const vec<double, dimension> w = v.col(c.i) - v.col(c.j);
      const double a = c.normal.dot(w);
      const vec<double, dimension> t = ((c.stiffness + c.tension) * a) * c.normal - c.tension * w;
      out.col(c.i) += t;
      out.col(c.j) -= t;
    }
    ++products_;
  }

  /// The D×D diagonal blocks of H at the last evaluation, H_kk = Σ_{c ∋ k} K_c, from the
  /// contacts' stored curvature (needs keep_curvature); blocks[k] for particle k.
  void diagonal_blocks(std::vector<mat<double, dimension>>& blocks) const requires has_hessian {
    blocks.assign(size(), mat<double, dimension>::Zero());
    for (const auto& c : state().curvature) {
      const mat<double, dimension> k = c.block();
      blocks[c.i] += k;
      blocks[c.j] += k;
    }
  }

  /// The contacts of the last evaluation.
  const std::vector<contact_curvature<dimension>>& curvature() const noexcept {
    return state().curvature;
  }
  bool keeps_curvature() const noexcept {
    return keep_curvature_;
  }

  /// x += alpha s, then updates the neighbour search.
  void move(const field_type& s, double alpha) {
    if constexpr (tracks_drift) {
      move(s, alpha, detail::max_norm(s), false);
    } else {
      add(s, alpha);
      sys_.update_neighbors(p_);
    }
  }
  /// move(s, alpha) where the caller knows a bound on s: `largest` is max_k |s_k| over the
  /// particles, or (components) max over every component (then √D times it bounds |s_k|).
  void move(const field_type& s, double alpha, double largest, bool components) {
    add(s, alpha);
    if constexpr (tracks_drift) {
      drift_ += std::abs(alpha) * largest * (components ? std::sqrt(double(dimension)) : 1.0);
      // the list holds while no particle can have moved its allowed distance since the build
      // (the margin covers the rounding of the sums)
      if (drift_ < 0.999 * allowed_) return;
      sys_.update_neighbors(p_);
      measure_drift();
    } else {
      sys_.update_neighbors(p_);
    }
  }

  /// The largest contact stiffness κ (secant f/δ for laws without φ'') at the current positions.
  double max_contact_stiffness() const {
    double kmax = 0;
    for_each_touching([&](std::uint32_t, std::uint32_t, const contact_geometry<double, dimension>&,
                          const contact::normal_contact<scalar_type>& c) {
      double k = 0;
      if constexpr (has_hessian) {
        k = double(sys_.law().stiffness(c));
      } else {
        k = double(sys_.law().elastic_force(c)) / double(c.overlap);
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
      f[k] = st.force.col(Eigen::Index(k)).template cast<scalar_type>();
      v[k].setZero();
    }
  }

 private:
  /// fn(i, j, geometry, contact) for every touching pair of the search's table (statics: the
  /// contact's rate is zero).
  template <class Fn>
  void for_each_touching(Fn&& fn) const {
    constexpr int D = dimension;
    const auto& table = sys_.pairs();
    const double* x = p_.positions().data()->data();
    const auto& radius = p_.radii();
    double l[D];
    for (int a = 0; a < D; ++a) l[a] = sys_.boundary().lengths()[a];
    for (std::size_t k = 0; k < table.size(); ++k) {
      const std::uint32_t i = table.first()[k], j = table.second()[k];
      const auto g = pair_geometry<double, D>(x + std::size_t(i) * D, x + std::size_t(j) * D,
                                              table.shifts()[k].data(), l, double(radius[i]),
                                              double(radius[j]));
      if (!g.touching) continue;
      const contact::normal_contact<scalar_type> c{scalar_type(g.overlap), scalar_type(0),
                                                   radius[i], radius[j]};
      fn(i, j, g, c);
    }
  }

  /// The statistics of an evaluation whose forces are in st.force.
  void finish_evaluation(landscape_state<dimension>& st, double energy, std::size_t contacts,
                         double force_sum, double virial, double relative_overlap) {
    st.energy = has_energy ? energy : std::numeric_limits<double>::quiet_NaN();
    st.contacts = contacts;
    st.virial = virial;
    st.max_relative_overlap = relative_overlap;
    st.mean_contact_force = contacts ? force_sum / double(contacts) : 0.0;
    std::tie(st.max_force, st.force_norm) = detail::max_and_norm(st.force);
    st.energy_pending = false;
    ++evaluations_;
  }

  /// Whether the search is a Verlet list whose build the landscape can follow: then a move calls
  /// the list's check only once the particles' summed displacement bound reaches its allowed
  /// distance (the check would find nothing before), which leaves every result unchanged.
  static constexpr bool tracks_drift = requires(const System& s, const particles_type& q) {
    s.search().max_displacement(q, s.boundary());
    s.search().allowed_displacement(s.boundary());
    s.search().built_size();
  };

  void add(const field_type& s, double alpha) {
    double* __restrict x = p_.positions().data()->data();
    const double* __restrict step = s.data();
    const std::size_t components = size() * std::size_t(dimension);
    for (std::size_t m = 0; m < components; ++m) x[m] += alpha * step[m];
  }

  /// The list's allowed distance and the particles' largest displacement since its build.
  void measure_drift() {
    if constexpr (tracks_drift) {
      const auto& search = sys_.search();
      allowed_ = search.allowed_displacement(sys_.boundary());
      drift_ = search.built_size() == size() ? search.max_displacement(p_, sys_.boundary())
                                             : std::numeric_limits<double>::infinity();
    }
  }

  System& sys_;
  particles_type& p_;
  double drift_ = std::numeric_limits<double>::infinity(), allowed_ = 0;
  bool keep_curvature_;
  bool reordering_;
  bool track_energy_ = true;
  std::size_t products_ = 0;
};

}  // namespace granum::minimize
