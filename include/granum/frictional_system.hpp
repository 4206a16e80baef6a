#pragma once
// The frictional system: a normal contact law, a tangential law with a per-contact history
// (contact/tangential.hpp), a periodic boundary, a neighbour search, background friction, flat
// walls and a body force, composed into forces, torques, energies and energy flows of particles
// that turn (rotating_particles<S, D>).
//
// Per contact (pair i < j as in particle_system: branch l = x_i − x_j − m ⊙ L, d = |l|, n = l/d,
// δ = r_i + r_j − d > 0), with w = v_i − v_j + u the relative velocity of the centres (u the
// affine field's: ε̇ ⊙ l under the affine drive, −m ⊙ L̇ under images_only):
//   normal      f_n = law(δ, δ̇ = −n·w)                         on i along n
//   tangential  f_t = tangential law(history, n, v_c, f_n, Δt)  on i at the contact point
//   v_c = w − ω_i × (a_i n) − ω_j × (a_j n),  a_i = r_i − δ/2 (the overlap's middle)
// i receives F = f_n n + f_t and the torque (−a_i n) × f_t, j receives −F and (−a_j n) × f_t.
// A flat wall (boundary/walls.hpp) touches particle i as a pair whose second body is the wall:
// n the wall's normal, δ = r_i − d, w = v_i − v_wall, lever arm a_i = d (the contact point on the
// plane); the force on the wall, −Σ F, is kept per wall (wall_forces()).
//
// Histories: one value per pair of the neighbour list (neighbor::pair_history, carried by the
// particles' ids through every rebuild, reorder and wrap) and one per particle and wall (permuted
// with the particles). A contact that opens forgets its history.
//
// Each force evaluation with a time step Δt > 0 (the stepper's, compute_forces(p, dt)) advances
// the histories by that step; compute_forces(p) (Δt = 0: prepare, a force query) adds no
// displacement, but still turns the springs into the current tangent planes, bounds them by the
// current normal forces and forgets the contacts that opened. Where a contact opens, the energy
// its spring held counts as dissipated by friction.
//
// Energy (SPEC §3 with friction): E_kin = Σ ½ m v'² + ½ I ω², E_pot = Σ_c φ(δ_c) + E_t(history_c)
// over pairs and wall contacts; the ledger adds the normal dashpots' power, background friction,
// the tangential dissipation of each step, and the work of the box
// (−Σ_c F_c·u_c), the walls (Σ F·v_wall) and the body force (Σ m g·v), so that
//   E_kin + E_pot + dissipated − work = const.
// The tangential dissipation of a step is the work of the step's mean tangential force on the
// relative motion of the contact points less what the spring stored,
//   −½ (f_t,n + f_t,n+1)·v_t Δt − ΔE_t,
// the trapezoid rule of velocity Verlet's work, so that a sticking contact without dashpot
// dissipates nothing (the law's own dissipation, with the end-of-step force, books ½ k_t |v_t|² Δt²
// more: a first-order error in the balance). Under the affine drive, dashpot_velocity::peculiar
// drops u from w (what LAMMPS does with fix deform remap x): the dashpots and the tangential springs
// then see the peculiar motion alone, and the box works on the elastic normal forces only.
//
// The loop is serial and scalar: friction's history makes each pair's step depend on its past,
// which the vectorised frictionless kernel of particle_system does not carry. Minimisers, the
// Hessian and checkpoints are for frictionless systems (frictional ones are refused at compile
// time).

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "granum/boundary/periodic_box.hpp"
#include "granum/boundary/walls.hpp"
#include "granum/concepts/contact_law.hpp"
#include "granum/contact/collision.hpp"
#include "granum/contact/normal_contact.hpp"
#include "granum/contact/tangential.hpp"
#include "granum/core/contact_geometry.hpp"
#include "granum/core/error.hpp"
#include "granum/core/rotating_particles.hpp"
#include "granum/damping/background_friction.hpp"
#include "granum/integrate/time_step.hpp"
#include "granum/neighbor/pair_history.hpp"
#include "granum/neighbor/pair_table.hpp"
#include "granum/particle_system.hpp"

namespace granum {

/// A tangential law (contact/tangential.hpp): a history type per dimension, an update for one
/// step and the energy its history holds.
template <class T, int D>
concept TangentialLaw = requires(const T& law, typename T::template history_type<D>& h,
                                 const contact::tangential_contact<typename T::scalar_type, D>& c) {
  typename T::scalar_type;
  { law.update(h, c) } -> std::same_as<contact::tangential_response<typename T::scalar_type, D>>;
  { law.energy(h) } -> std::convertible_to<typename T::scalar_type>;
  { h.reversed() } -> std::convertible_to<typename T::template history_type<D>>;
};

/// The frictional system's ledger: particle_system's and its own parts. work is the total work
/// done on the particles (box, walls and body force).
struct frictional_ledger : energy_ledger {
  double dissipated_friction = 0;  ///< by the tangential laws (slip and tangential dashpots)
  double work_box = 0;
  double work_walls = 0;
  double work_body = 0;
};

/// The powers of one evaluation, and the friction's dissipation over its step [J].
struct frictional_flows : energy_flows {
  double walls = 0;  ///< power of the walls on the particles
  double body = 0;   ///< power of the body force
  double friction = 0;
};

/// One contact as observers see it: contact_view and the tangential force of the last
/// evaluation.
template <int D>
struct frictional_contact_view : contact_view<D> {
  vec<double, D> tangential = vec<double, D>::Zero();  ///< f_t on i
  double tangential_energy = 0;                        ///< E_t of the contact's history
  /// The total force on i from j.
  vec<double, D> force_vector() const noexcept { return this->force * this->normal + tangential; }
};

template <ContactLaw Law, class Tangential, class Boundary, class Search,
          class Damping = damping::no_background_friction,
          class Body = boundary::no_body_force>
requires HistoryFreeContactLaw<Law> && TangentialLaw<Tangential, Boundary::dimension> &&
    std::same_as<typename Law::scalar_type, typename Tangential::scalar_type>
class frictional_system {
 public:
  using law_type = Law;
  using tangential_law_type = Tangential;
  using boundary_type = Boundary;
  using search_type = Search;
  using damping_type = Damping;
  using body_type = Body;
  using scalar_type = typename Law::scalar_type;
  static constexpr int dimension = Boundary::dimension;
  using particles_type = rotating_particles<scalar_type, dimension>;
  using vector_type = vec<scalar_type, dimension>;
  using angular_type = contact::angular<scalar_type, dimension>;
  using wall_type = boundary::flat_wall<dimension>;
  using history_type = typename Tangential::template history_type<dimension>;
  static constexpr bool frictional = true;
  static constexpr bool remaps_positions = Boundary::drive_type::remaps_positions;
  /// Overlap fraction at which a run counts as diverged (δ/(r_i + r_j), δ/r_i at a wall).
  static constexpr double divergence_overlap = 0.5;

  /// What one contact keeps between steps: the law's history and the last tangential force.
  struct contact_state {
    history_type history{};
    vector_type tangential = vector_type::Zero();
    contact_state reversed() const { return {history.reversed(), vector_type(-tangential)}; }
  };

  frictional_system(Law law, Tangential tangential, Boundary boundary, Search search = {},
                    Damping damping = {}, Body body = {}, std::vector<wall_type> walls = {},
                    dashpot_velocity contact_velocity = dashpot_velocity::full)
      : law_(std::move(law)),
        tangential_(std::move(tangential)),
        box_(std::move(boundary)),
        search_(std::move(search)),
        damping_(std::move(damping)),
        body_(std::move(body)),
        walls_(std::move(walls)),
        full_velocity_(!remaps_positions || contact_velocity == dashpot_velocity::full) {
    constexpr bool fixed_box =
        std::same_as<typename Boundary::protocol_type, boundary::fixed_shape<dimension>>;
    if (!walls_.empty() && !fixed_box)
      throw invalid_input(
          "walls are fixed planes of the lab frame: they need a box of fixed shape "
          "(boundary::fixed_shape), not a deforming one");
    wall_states_.resize(walls_.size());
    wall_forces_.assign(walls_.size(), vec<double, dimension>::Zero());
  }

  const Law& law() const noexcept { return law_; }
  const Tangential& tangential_law() const noexcept { return tangential_; }
  const Boundary& boundary() const noexcept { return box_; }
  Boundary& boundary() noexcept { return box_; }
  const Search& search() const noexcept { return search_; }
  const Damping& damping() const noexcept { return damping_; }
  const Body& body_force() const noexcept { return body_; }
  const std::vector<wall_type>& walls() const noexcept { return walls_; }
  /// The force of the particles on each wall at the last evaluation [N].
  const std::vector<vec<double, dimension>>& wall_forces() const noexcept { return wall_forces_; }
  const neighbor::pair_table<dimension>& pairs() const noexcept {
    return neighbor::pairs_of<dimension>(search_);
  }
  /// The history of pair k of pairs().
  const contact_state& contact(std::size_t k) const noexcept { return contacts_[k]; }
  /// The history of particle i's contact with wall w.
  const contact_state& wall_contact(std::size_t w, std::size_t i) const noexcept {
    return wall_states_[w][i];
  }
  int threads_for(std::size_t) const noexcept { return 1; }

  /// Checks the particles against the box, builds the list and computes the forces (advancing
  /// no history).
  void prepare(particles_type& p) {
    if (p.empty()) throw invalid_input("the system has no particles");
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!box_.contains(p.positions()[i]))
        throw invalid_input(detail::concat("particle ", p.ids()[i],
                                           " lies outside the box [0, L)"));
      for (int a = 0; a < dimension; ++a) require_finite("particle velocity", p.velocities()[i][a]);
      for (std::size_t w = 0; w < walls_.size(); ++w) {
        if (!(walls_[w].distance(p.positions()[i], box_.time()) > 0))
          throw invalid_input(detail::concat("particle ", p.ids()[i], " lies behind wall ", w));
      }
    }
    if (prepared_for_ != p.size()) {
      for (auto& states : wall_states_) states.assign(p.size(), contact_state{});
      builds_seen_ = std::size_t(-1);
      search_.rebuild(p, box_);
      prepared_for_ = p.size();
    } else {
      search_.update(p, box_);
    }
    follow_search(p);
    compute_forces(p, 0.0);
    previous_flows_ = flows_;
  }

  /// Moves the box to t (remapping positions under the affine drive) and updates the list.
  void advance_to(double t, particles_type& p) {
    const vec<double, dimension> ratio = detail::move_box_checked(box_, search_, t);
    if constexpr (remaps_positions) {
      for (auto& x : p.positions()) x = x.cwiseProduct(ratio);
    }
    search_.update(p, box_);
    follow_search(p);
  }

  /// Rebuilds the list if the particles moved too far since it was built.
  void update_neighbors(particles_type& p) {
    search_.update(p, box_);
    follow_search(p);
  }

  /// Forces and torques, advancing no history (a query: prepare, observers).
  void compute_forces(particles_type& p) { compute_forces(p, 0.0); }

  /// Forces and torques of a step of length dt that ends at the particles' state: the histories
  /// advance by dt, and the friction's dissipation over it is booked by close_step.
  void compute_forces(particles_type& p, double dt) {
    evaluate(p, scalar_type(dt));
  }

  /// Adds the flows of the step just taken to the ledger (trapezoid rule for the powers).
  void close_step(double dt) noexcept {
    auto trapezoid = [&](double a, double b) { return 0.5 * dt * (a + b); };
    ledger_.dissipated_dashpot += trapezoid(previous_flows_.dashpot, flows_.dashpot);
    ledger_.dissipated_background += trapezoid(previous_flows_.background, flows_.background);
    ledger_.dissipated_friction += flows_.friction;
    const double box = trapezoid(previous_flows_.box, flows_.box);
    const double walls = trapezoid(previous_flows_.walls, flows_.walls);
    const double body = trapezoid(previous_flows_.body, flows_.body);
    ledger_.work_box += box;
    ledger_.work_walls += walls;
    ledger_.work_body += body;
    ledger_.work += box + walls + body;
    previous_flows_ = flows_;
  }
  const frictional_ledger& ledger() const noexcept { return ledger_; }
  void reset_ledger() noexcept { ledger_ = {}; }
  const frictional_flows& flows() const noexcept { return flows_; }

  /// The normal law's check (check_time_step) and the tangential one: velocity Verlet on the
  /// tangential spring of the lightest particle is stable for Δt < (2/ω_t)(sqrt(1 + ζ_t²) − ζ_t),
  /// ω_t² = k_t (2/m + 2 r²/I) (translation and rotation of both particles; 6 k_t/m for disks,
  /// 7 k_t/m for spheres), the stiffness k_t of the linear law or Mindlin's at the expected
  /// largest overlap.
  std::vector<std::string> check_time_step(const particles_type& p, double dt) const {
    std::vector<std::string> warnings = granum::check_time_step(law_, p, dt);
    double kt = 0;
    if constexpr (requires { tangential_.tangential_stiffness; }) {
      kt = double(tangential_.tangential_stiffness);
    } else if constexpr (requires { tangential_.stiffness(scalar_type(1)); }) {
      const double r = double(p.min_radius());
      const double overlap = expected_relative_overlap * 2 * r;
      kt = double(tangential_.stiffness(scalar_type(std::sqrt(0.5 * r * overlap))));
    }
    if (kt > 0) {
      double mass = std::numeric_limits<double>::infinity();
      for (auto m : p.masses()) mass = std::min(mass, double(m));
      const double factor = inertia_factor<dimension>();
      const double effective = mass / (2.0 + 2.0 / factor);  // 1/(2/m + 2 r²/I)
      const double damping = double(tangential_.tangential_damping);
      const double limit = contact::stability_limit(kt, damping, effective);
      if (!(dt < limit))
        throw invalid_input(detail::concat(
            "time step ", dt, " s is at or above the stability limit ", limit,
            " s of the tangential spring (k_t = ", kt, " N/m with translation and rotation of the "
            "lightest particle, m = ", mass, " kg); take a smaller step or a softer k_t"));
    }
    return warnings;
  }

  /// The largest δ/(r_i + r_j) over the pairs and δ/r_i over the wall contacts.
  double max_relative_overlap(const particles_type& p) const {
    double worst = 0;
    for_each_contact(p, [&](const auto& c) {
      worst = std::max(worst, c.overlap / (c.overlap + c.distance));
    });
    for (std::size_t w = 0; w < walls_.size(); ++w)
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double d = walls_[w].distance(p.positions()[i], box_.time());
        worst = std::max(worst, (double(p.radii()[i]) - d) / double(p.radii()[i]));
      }
    return worst;
  }

  /// E_pot: the normal laws' φ(δ) and the tangential histories' E_t, pairs and walls.
  double potential_energy(const particles_type& p) const requires ConservativeContactLaw<Law> {
    double sum = 0;
    for_each_contact(p, [&](const auto& c) { sum += c.energy + c.tangential_energy; });
    for (std::size_t w = 0; w < walls_.size(); ++w)
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double overlap =
            double(p.radii()[i]) - walls_[w].distance(p.positions()[i], box_.time());
        if (!(overlap > 0)) continue;
        const scalar_type r = p.radii()[i];
        sum += double(law_.energy(contact::normal_contact<scalar_type>{scalar_type(overlap),
                                                                       scalar_type(0), r, r}));
        sum += double(tangential_.energy(wall_states_[w][i].history));
      }
    return sum;
  }

  /// Σ ½ m v² + ½ I ω² of the stored velocities.
  double stored_kinetic_energy(const particles_type& p) const noexcept {
    double sum = p.rotational_energy();
    for (std::size_t i = 0; i < p.size(); ++i)
      sum += 0.5 * double(p.masses()[i]) * p.velocities()[i].template cast<double>().squaredNorm();
    return sum;
  }

  vec<double, dimension> peculiar_velocity(const particles_type& p, std::size_t i) const noexcept {
    return detail::peculiar_velocity(box_, p, i);
  }

  /// E_kin = Σ ½ m v'² + ½ I ω².
  double kinetic_energy(const particles_type& p) const noexcept {
    return p.rotational_energy() + detail::peculiar_kinetic_energy(*this, p);
  }

  /// Calls fn(frictional_contact_view) for every touching pair, in the pair table's order, with
  /// the tangential force of the last evaluation.
  template <class Fn>
  void for_each_contact(const particles_type& p, Fn&& fn) const {
    constexpr int D = dimension;
    const auto& table = pairs();
    const double* x = p.positions().data()->data();
    const auto& v = p.velocities();
    const auto& radius = p.radii();
    const frame f = this->current_frame();
    for (std::size_t k = 0; k < table.size(); ++k) {
      const std::uint32_t i = table.first()[k], j = table.second()[k];
      const auto g = pair_geometry<double, D>(x + std::size_t(i) * D, x + std::size_t(j) * D,
                                              table.shifts()[k].data(), f.l, double(radius[i]),
                                              double(radius[j]));
      if (!g.touching) continue;
      frictional_contact_view<D> c;
      vec<double, D> w = (v[i] - v[j]).template cast<double>();
      if (full_velocity_) w += affine_velocity<double>(g, f);
      double vn = 0;
      for (int a = 0; a < D; ++a) vn += g.normal[a] * w[a];
      detail::describe_contact(c, law_, i, j, g, -vn, radius[i], radius[j]);
      c.tangential = contacts_[k].tangential.template cast<double>();
      c.tangential_energy = double(tangential_.energy(contacts_[k].history));
      fn(c);
    }
  }

 private:
  struct frame {
    double l[dimension];
    double rate[dimension], length_rate[dimension];
  };
  frame current_frame() const noexcept {
    frame f;
    for (int a = 0; a < dimension; ++a) {
      f.l[a] = box_.lengths()[a];
      f.rate[a] = box_.strain_rate()[a];
      f.length_rate[a] = box_.length_rate()[a];
    }
    return f;
  }

  /// u, the affine field's velocity of i relative to j (see the header).
  template <class T, class G>
  static vec<T, dimension> affine_velocity(const G& g, const frame& f) noexcept {
    vec<T, dimension> u;
    for (int a = 0; a < dimension; ++a) {
      if constexpr (remaps_positions) {
        u[a] = T(f.rate[a] * double(g.branch[a]));
      } else {
        u[a] = T(-double(g.image[a]) * f.length_rate[a]);
      }
    }
    return u;
  }

  /// After any update of the search: the pair histories follow a rebuild, the wall histories
  /// a reorder.
  void follow_search(particles_type& p) {
    std::size_t builds = 0, reorders = 0;
    if constexpr (requires { search_.rebuild_count(); }) builds = search_.rebuild_count();
    if constexpr (requires { search_.reorder_count(); }) reorders = search_.reorder_count();
    if (builds != builds_seen_ || contacts_.size() != pairs().size()) {
      contacts_.carry(pairs(), std::span<const std::int64_t>(p.ids()));
      builds_seen_ = builds;
    }
    if (reorders != reorders_seen_) {
      if constexpr (requires { search_.last_permutation(); }) {
        const auto& order = search_.last_permutation();
        for (auto& states : wall_states_) {
          if (states.size() != order.size()) continue;
          std::vector<contact_state> sorted(states.size());
          for (std::size_t k = 0; k < order.size(); ++k) sorted[k] = states[order[k]];
          states.swap(sorted);
        }
      }
      reorders_seen_ = reorders;
    }
  }

  /// The contact response shared by pairs and walls: normal law, tangential law and the flows.
  struct response {
    vector_type force;      ///< F on the first body
    vector_type tangential; ///< its tangential part
    double elastic;         ///< the normal law's conservative part φ'(δ)
    double dashpot_power;
    double friction;
  };
  response respond(contact_state& state, const vector_type& normal, const vector_type& w,
                   const angular_type& omega_i, const angular_type& omega_j, scalar_type arm_i,
                   scalar_type arm_j, scalar_type overlap, scalar_type radius_i,
                   scalar_type radius_j, scalar_type effective_radius, scalar_type dt) const {
    const scalar_type overlap_rate = -normal.dot(w);
    const contact::normal_contact<scalar_type> nc{overlap, overlap_rate, radius_i, radius_j};
    const scalar_type fn = law_.normal_force(nc);
    const scalar_type elastic = law_.elastic_force(nc);
    const contact::tangential_contact<scalar_type, dimension> tc{
        normal,
        contact::relative_contact_velocity<scalar_type, dimension>(w, vector_type::Zero(), omega_i,
                                                                   omega_j, normal, arm_i, arm_j),
        fn, dt, contact_radius(effective_radius, overlap)};
    const vector_type previous = state.tangential;
    const double stored = double(tangential_.energy(state.history));
    const auto t = tangential_.update(state.history, tc);
    state.tangential = t.force;
    // the work of the step's mean force on the relative motion, less what the spring stored
    const vector_type vt = contact::tangential_part<scalar_type, dimension>(tc.contact_velocity, normal);
    const double friction = -0.5 * double((previous + t.force).dot(vt)) * double(dt) -
                            (double(tangential_.energy(state.history)) - stored);
    return {vector_type(fn * normal + t.force), t.force, double(elastic),
            double(fn - elastic) * double(overlap_rate), friction};
  }

  /// a = sqrt(R* δ) for a law whose stiffness depends on it (Mindlin's), else 0 (unused).
  scalar_type contact_radius(scalar_type effective_radius, scalar_type overlap) const noexcept {
    if constexpr (requires { tangential_.stiffness(scalar_type(1)); }) {
      return std::sqrt(effective_radius * overlap);
    } else {
      return scalar_type(0);
    }
  }

  /// A contact that opened: its spring's energy counts as dissipated, and it starts afresh.
  void forget(contact_state& state, frictional_flows& flows) const noexcept {
    flows.friction += double(tangential_.energy(state.history));
    state = contact_state{};
  }

  void add_torque(angular_type& torque, const vector_type& normal, scalar_type arm,
                  const vector_type& ft) const noexcept {
    torque += contact::moment<scalar_type, dimension>(vector_type(-arm * normal), ft);
  }

  void evaluate(particles_type& p, scalar_type dt) {
    using S = scalar_type;
    constexpr int D = dimension;
    const std::size_t n = p.size();
    auto& force = p.forces();
    auto& torque = p.torques();
    const auto& v = p.velocities();
    const auto& omega = p.angular_velocities();
    const auto& radius = p.radii();
    const double* x = p.positions().data()->data();
    for (std::size_t i = 0; i < n; ++i) {
      force[i].setZero();
      torque[i] = particles_type::zero_angular();
    }
    frictional_flows flows;
    bool excessive = false;
    const frame f = current_frame();
    const auto& table = pairs();
    for (std::size_t k = 0; k < table.size(); ++k) {
      const std::uint32_t i = table.first()[k], j = table.second()[k];
      auto& state = contacts_[k];
      auto g = pair_separation<S, D>(x + std::size_t(i) * D, x + std::size_t(j) * D,
                                     table.shifts()[k].data(), f.l, radius[i], radius[j]);
      if (!g.touching) {
        forget(state, flows);
        continue;
      }
      resolve_contact(g);
      excessive |= g.overlap > S(divergence_overlap) * g.contact_distance;
      vector_type normal;
      for (int a = 0; a < D; ++a) normal[a] = g.normal[a];
      const vector_type u = affine_velocity<S>(g, f);
      const vector_type w = full_velocity_ ? vector_type(v[i] - v[j] + u) : vector_type(v[i] - v[j]);
      const S half = S(0.5) * g.overlap;
      const S arm_i = radius[i] - half, arm_j = radius[j] - half;
      const auto r = respond(state, normal, w, omega[i], omega[j], arm_i, arm_j, g.overlap,
                             radius[i], radius[j], radius[i] * radius[j] / g.contact_distance,
                             dt);
      force[i] += r.force;
      force[j] -= r.force;
      add_torque(torque[i], normal, arm_i, r.tangential);
      add_torque(torque[j], normal, arm_j, r.tangential);
      flows.dashpot += r.dashpot_power;
      // the box's work: on every force that sees u, else on the elastic normal force alone
      flows.box -= full_velocity_ ? double(r.force.dot(u)) : r.elastic * double(normal.dot(u));
      flows.friction += r.friction;
    }
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      const wall_type& wall = walls_[wi];
      const vector_type normal = wall.normal.template cast<S>();
      const vec<double, D> wall_velocity = wall.velocity();
      vec<double, D> on_wall = vec<double, D>::Zero();
      auto& states = wall_states_[wi];
      for (std::size_t i = 0; i < n; ++i) {
        const double d = wall.distance(p.positions()[i], box_.time());
        if (!(d < double(radius[i]))) {
          forget(states[i], flows);
          continue;
        }
        if (!(d > 0))
          throw run_error(detail::concat("particle ", p.ids()[i], " passed through wall ", wi,
                                         " (its centre is ", -d,
                                         " m behind the plane): the step or the load is too large"));
        const S overlap = S(double(radius[i]) - d);
        excessive |= overlap > S(divergence_overlap) * radius[i];
        const vector_type w = v[i] - wall_velocity.template cast<S>();
        const auto r = respond(states[i], normal, w, omega[i], particles_type::zero_angular(),
                               S(d), S(0), overlap, radius[i], radius[i], radius[i], dt);
        force[i] += r.force;
        add_torque(torque[i], normal, S(d), r.tangential);
        on_wall -= r.force.template cast<double>();
        flows.dashpot += r.dashpot_power;
        flows.walls += double(r.force.template cast<double>().dot(wall_velocity));
        flows.friction += r.friction;
      }
      wall_forces_[wi] = on_wall;
    }
    if constexpr (Body::enabled) {
      const vec<double, D> g = body_.acceleration;
      for (std::size_t i = 0; i < n; ++i) {
        force[i] += (double(p.masses()[i]) * g).template cast<S>();
        flows.body += double(p.masses()[i]) * g.dot(v[i].template cast<double>());
      }
    }
    if constexpr (Damping::enabled) {
      const S gamma = damping_.coefficient;
      const bool shift = remaps_positions == (damping_.frame == damping::reference_frame::absolute);
      const double sign = remaps_positions ? 1.0 : -1.0;
      for (std::size_t i = 0; i < n; ++i) {
        vector_type relative = v[i];
        if (shift)
          relative += (sign * box_.strain_rate().cwiseProduct(box_.wrap(p.positions()[i])))
                          .template cast<S>();
        force[i] -= gamma * relative;
        flows.background += double(gamma) * double(v[i].dot(relative));
      }
    }
    flows.excessive_overlap = excessive;
    flows_ = flows;
  }

  Law law_;
  Tangential tangential_;
  Boundary box_;
  Search search_;
  Damping damping_;
  Body body_;
  std::vector<wall_type> walls_;
  bool full_velocity_;
  neighbor::pair_history<contact_state> contacts_;
  std::vector<std::vector<contact_state>> wall_states_;
  std::vector<vec<double, dimension>> wall_forces_;
  std::size_t builds_seen_ = std::size_t(-1), reorders_seen_ = 0;
  std::size_t prepared_for_ = 0;
  frictional_flows flows_{}, previous_flows_{};
  frictional_ledger ledger_{};
};

}  // namespace granum
