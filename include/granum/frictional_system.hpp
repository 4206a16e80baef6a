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
// With rolling resistance (the Rolling policy, contact::rolling_resistance; none by default, and
// then no rolling field exists) a rolling spring on v_r = −R* (ω_i − ω_j) × n adds the torque
// −R* n × f_r to i and its opposite to j (its power f_r·v_r).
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
// Statics (minimize/frictional_landscape.hpp, FIRE): a minimisation increment holds the committed
// histories fixed. Its forces are functions of the configuration: with q the particles'
// displacements u_i and rotations θ_i since the increment began, and the affine displacement of a
// pair under the box's deformation since then (l ⊙ (1 − 1/λ) under the affine drive, λ the box's
// length ratio, −m ⊙ L ⊙ (1 − 1/λ) under images_only), each contact's trial spring is the
// committed one, turned into the current tangent plane, plus the tangential part of the contact
// points' relative displacement Δ = u_i − u_j + affine − θ_i × (a_i n) − θ_j × (a_j n), bounded by
// Coulomb with the elastic normal force; no dashpot acts. static_forces() evaluates that;
// commit_static() stores the trial springs as the new histories when the increment has converged
// (a contact that opened forgets its history). The box's deformation since the last commit or
// dynamic step is recorded by advance_to().
//
// The loop is serial and scalar: friction's history makes each pair's step depend on its past,
// which the vectorised frictionless kernel of particle_system does not carry. The Hessian
// minimisers are for frictionless systems (frictional ones are refused at compile time).
// state() and restore() carry every history, so io::save_system and io::restore_system restart a
// frictional run exactly.

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <string>
#include <tuple>
#include <type_traits>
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

/// Everything a frictional_system carries besides its parameters (checkpoints): particle_system's
/// parts, the pair histories (in the order of the search's table), the wall histories (per wall,
/// per particle), the forces on the walls and the box's deformation since the last static commit.
template <class BoxState, class SearchState, class ContactState, int D>
struct frictional_system_state {
  frictional_ledger ledger{};
  frictional_flows flows{};
  frictional_flows previous_flows{};
  std::size_t prepared_for = 0;
  BoxState box{};
  SearchState search{};
  std::vector<ContactState> contacts;
  std::vector<std::vector<ContactState>> walls;
  std::vector<vec<double, D>> wall_forces;
  vec<double, D> static_ratio = vec<double, D>::Ones();
};

template <ContactLaw Law, class Tangential, class Boundary, class Search,
          class Damping = damping::no_background_friction,
          class Body = boundary::no_body_force,
          class Rolling = contact::no_rolling_resistance>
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
  using rolling_type = Rolling;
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

  static constexpr bool resists_rolling = Rolling::enabled;
  /// The rolling spring and its last force (contact::rolling_resistance), where the scene has
  /// one; v_r is the same seen from either particle, so reversing a pair keeps it.
  struct rolling_state {
    contact::tangential_spring<scalar_type, dimension> spring{};
    vector_type force = vector_type::Zero();
    rolling_state reversed() const { return *this; }
  };
  struct no_rolling_state {
    no_rolling_state reversed() const { return {}; }
  };
  using rolling_history_type = std::conditional_t<resists_rolling, rolling_state, no_rolling_state>;

  /// What one contact keeps between steps: the law's history, the last tangential force and,
  /// with rolling resistance, the rolling spring.
  struct contact_state {
    history_type history{};
    vector_type tangential = vector_type::Zero();
    [[no_unique_address]] rolling_history_type rolling{};
    contact_state reversed() const {
      return {history.reversed(), vector_type(-tangential), rolling.reversed()};
    }
    /// As numbers (checkpoints): the history, f_t, and the rolling spring and force.
    static constexpr std::size_t values =
        history_type::values + dimension + (resists_rolling ? 2 * dimension : 0);
    void save(scalar_type* out) const noexcept {
      history.save(out);
      out += history_type::values;
      for (int a = 0; a < dimension; ++a) out[a] = tangential[a];
      if constexpr (resists_rolling) {
        rolling.spring.save(out + dimension);
        for (int a = 0; a < dimension; ++a) out[2 * dimension + a] = rolling.force[a];
      }
    }
    void load(const scalar_type* in) noexcept {
      history.load(in);
      in += history_type::values;
      for (int a = 0; a < dimension; ++a) tangential[a] = in[a];
      if constexpr (resists_rolling) {
        rolling.spring.load(in + dimension);
        for (int a = 0; a < dimension; ++a) rolling.force[a] = in[2 * dimension + a];
      }
    }
  };
  using search_state_type = typename detail::search_state<Search>::type;
  using state_type = frictional_system_state<typename Boundary::state_type, search_state_type,
                                             contact_state, dimension>;

  frictional_system(Law law, Tangential tangential, Boundary boundary, Search search = {},
                    Damping damping = {}, Body body = {}, std::vector<wall_type> walls = {},
                    dashpot_velocity contact_velocity = dashpot_velocity::full,
                    Rolling rolling = {})
      : law_(std::move(law)),
        tangential_(std::move(tangential)),
        box_(std::move(boundary)),
        search_(std::move(search)),
        damping_(std::move(damping)),
        body_(std::move(body)),
        walls_(std::move(walls)),
        full_velocity_(!remaps_positions || contact_velocity == dashpot_velocity::full),
        rolling_(std::move(rolling)) {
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
  const Rolling& rolling_resistance() const noexcept { return rolling_; }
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
    static_ratio_ = static_ratio_.cwiseProduct(ratio);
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
    if (dt > 0) static_ratio_.setOnes();
  }

  /// Turns the search's spatial reordering of the particles on or off (a minimiser holds vectors
  /// indexed by particle).
  void set_reordering(bool on) noexcept { detail::set_search_reordering(search_, on); }
  bool reordering() const noexcept { return detail::search_reordering(search_); }

  // ---- statics: a minimisation increment with the histories held (see the header) ----

  /// Rotational components per particle: 1 in 2D (about z), 3 in 3D.
  static constexpr int rotation_components = dimension == 2 ? 1 : 3;
  /// Rows of a static field: D of translation, then the rotation's components.
  static constexpr int static_rows = dimension + rotation_components;
  /// Column k: particle k's displacement and rotation [m, rad] (or force and torque [N, N m]).
  using static_field = Eigen::Matrix<double, static_rows, Eigen::Dynamic>;
  /// What one static evaluation saw at its contacts (pairs and walls).
  struct static_summary {
    std::size_t contacts = 0;
    double normal_force_sum = 0;      ///< Σ f_n, elastic
    double virial = 0;                ///< Σ f_n d
    double max_relative_overlap = 0;  ///< max δ/(r_i + r_j) (δ/r_i at a wall)
    std::size_t sliding = 0;          ///< contacts at Coulomb's bound
  };

  /// The box's length ratio λ since the last committed state or dynamic step.
  const vec<double, dimension>& static_box_ratio() const noexcept { return static_ratio_; }

  /// Forces and torques of the increment q from the committed state (see the header), into out;
  /// the histories stay as committed.
  void static_forces(const particles_type& p, const static_field& q, static_field& out,
                     static_summary& summary) {
    static_pass<false>(p, q, out, summary);
  }

  /// Ends a converged increment q: its trial springs become the histories, p holds its forces
  /// and torques, and the particles are at rest.
  void commit_static(particles_type& p, const static_field& q) {
    static_field out;
    static_summary summary;
    static_pass<true>(p, q, out, summary);
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (int a = 0; a < dimension; ++a) p.forces()[i][a] = scalar_type(out(a, Eigen::Index(i)));
      if constexpr (dimension == 2) {
        p.torques()[i] = scalar_type(out(2, Eigen::Index(i)));
        p.angular_velocities()[i] = scalar_type(0);
      } else {
        for (int a = 0; a < 3; ++a) {
          p.torques()[i][a] = scalar_type(out(3 + a, Eigen::Index(i)));
          p.angular_velocities()[i][a] = scalar_type(0);
        }
      }
      p.velocities()[i].setZero();
    }
    static_ratio_.setOnes();
  }

  /// The largest stiffness of the current contacts that a static solver's pseudo-dynamics must
  /// resolve: the normal law's (its φ'' or secant f/δ), μ times it (a sliding contact's force
  /// along the overlap) and the tangential spring's with the rotation of the contact's particles,
  /// k_t (1 + r²m/I).
  double max_contact_stiffness(const particles_type& p) const {
    double kmax = 0;
    for_each_contact(p, [&](const auto& c) {
      const double ri = double(p.radii()[c.i]), rj = double(p.radii()[c.j]);
      kmax = std::max(kmax, static_stiffness(c.overlap, ri, rj, ri * rj / (ri + rj)));
    });
    for (const auto& wall : walls_)
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double r = double(p.radii()[i]);
        const double overlap = r - wall.distance(p.positions()[i], box_.time());
        if (overlap > 0) kmax = std::max(kmax, static_stiffness(overlap, r, r, r));
      }
    return kmax;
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

  /// The ledger, flows, prepared state, box, neighbour list and every history (see
  /// frictional_system_state).
  state_type state() const {
    state_type s;
    s.ledger = ledger_;
    s.flows = flows_;
    s.previous_flows = previous_flows_;
    s.prepared_for = prepared_for_;
    detail::save_box_and_search(s, box_, search_);
    s.contacts = contacts_.values();
    s.walls = wall_states_;
    s.wall_forces = wall_forces_;
    s.static_ratio = static_ratio_;
    return s;
  }

  /// Sets the state saved by state() with the particles p as they were then. Refuses non-finite
  /// values, a state prepared for another number of particles or walls, histories that do not
  /// fit the restored neighbour list, and a box or list state these parameters do not give; the
  /// system is then unchanged.
  void restore(const state_type& s, particles_type& p) {
    if (s.prepared_for != 0 && s.prepared_for != p.size())
      throw invalid_input(detail::concat("system state: prepared for ", s.prepared_for,
                                         " particles, but there are ", p.size()));
    if (s.walls.size() != walls_.size() || s.wall_forces.size() != walls_.size())
      throw invalid_input(detail::concat("system state: ", s.walls.size(), " walls' histories and ",
                                         s.wall_forces.size(), " wall forces for ", walls_.size(),
                                         " walls"));
    for (const auto& states : s.walls)
      if (states.size() != (s.prepared_for ? p.size() : 0))
        throw invalid_input(detail::concat("system state: ", states.size(),
                                           " wall histories for ", p.size(), " particles"));
    for (double x : {s.ledger.dissipated_dashpot, s.ledger.dissipated_background, s.ledger.work,
                     s.ledger.dissipated_friction, s.ledger.work_box, s.ledger.work_walls,
                     s.ledger.work_body, s.flows.dashpot, s.flows.background, s.flows.box,
                     s.flows.walls, s.flows.body, s.flows.friction, s.previous_flows.dashpot,
                     s.previous_flows.background, s.previous_flows.box, s.previous_flows.walls,
                     s.previous_flows.body, s.previous_flows.friction})
      require_finite("system state: an energy ledger or flow entry", x);
    for (int a = 0; a < dimension; ++a)
      if (!(s.static_ratio[a] > 0) || !std::isfinite(s.static_ratio[a]))
        throw invalid_input("system state: a box ratio that is not positive and finite");
    detail::restore_box_and_search(box_, search_, s, p, [&] {
      contacts_.assign(pairs(), std::span<const std::int64_t>(p.ids()), s.contacts);
    });
    wall_states_ = s.walls;
    wall_forces_ = s.wall_forces;
    ledger_ = s.ledger;
    flows_ = s.flows;
    previous_flows_ = s.previous_flows;
    prepared_for_ = s.prepared_for;
    static_ratio_ = s.static_ratio;
    if constexpr (requires { search_.rebuild_count(); }) builds_seen_ = search_.rebuild_count();
    if constexpr (requires { search_.reorder_count(); }) reorders_seen_ = search_.reorder_count();
  }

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
    if constexpr (resists_rolling) {
      // the rolling spring on two turning particles: ω_r² = k_r R*² (1/I_i + 1/I_j) ≤ 2 k_r/(κ m)
      double mass = std::numeric_limits<double>::infinity();
      for (auto m : p.masses()) mass = std::min(mass, double(m));
      const double kr = double(rolling_.stiffness());
      const double limit = contact::stability_limit(kr, double(rolling_.damping()),
                                                    0.5 * inertia_factor<dimension>() * mass);
      if (!(dt < limit))
        throw invalid_input(detail::concat(
            "time step ", dt, " s is at or above the stability limit ", limit,
            " s of the rolling spring (k_r = ", kr, " N/m on the lightest particle, m = ", mass,
            " kg); take a smaller step or a softer k_r"));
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
        sum += spring_energy(wall_states_[w][i]);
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
      c.tangential_energy = spring_energy(contacts_[k]);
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
    vector_type force;            ///< F on the first body
    vector_type tangential;       ///< its tangential part
    angular_type rolling_torque;  ///< the rolling resistance's torque on the first body
    double elastic;               ///< the normal law's conservative part φ'(δ)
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
    double friction = -0.5 * double((previous + t.force).dot(vt)) * double(dt) -
                      (double(tangential_.energy(state.history)) - stored);
    angular_type rolling_torque = particles_type::zero_angular();
    if constexpr (resists_rolling) {
      // the rolling spring on v_r, its torque −R* n × f_r on i, its dissipation as the tangential one's
      const vector_type vr = Rolling::template rolling_velocity<dimension>(omega_i, omega_j, normal,
                                                                          effective_radius);
      auto& rolling = state.rolling;
      const vector_type previous_rolling = rolling.force;
      const double stored_rolling = double(rolling_.spring.energy(rolling.spring));
      rolling.force = rolling_.spring.update(rolling.spring, {normal, vr, fn, dt}).force;
      friction += -0.5 * double((previous_rolling + rolling.force).dot(vr)) * double(dt) -
                  (double(rolling_.spring.energy(rolling.spring)) - stored_rolling);
      rolling_torque = contact::moment<scalar_type, dimension>(vector_type(-effective_radius * normal),
                                                               rolling.force);
    }
    return {vector_type(fn * normal + t.force), t.force, rolling_torque, double(elastic),
            double(fn - elastic) * double(overlap_rate), friction};
  }

  /// The energy a contact's springs hold: E_t, and E_r with rolling resistance.
  double spring_energy(const contact_state& state) const noexcept {
    double e = double(tangential_.energy(state.history));
    if constexpr (resists_rolling) e += double(rolling_.spring.energy(state.rolling.spring));
    return e;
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
    flows.friction += spring_energy(state);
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
      if constexpr (resists_rolling) {
        torque[i] += r.rolling_torque;
        torque[j] -= r.rolling_torque;
      }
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
        require_in_front(d, p, i, wi, ": the step or the load is too large");
        const S overlap = S(double(radius[i]) - d);
        excessive |= overlap > S(divergence_overlap) * radius[i];
        const vector_type w = v[i] - wall_velocity.template cast<S>();
        const auto r = respond(states[i], normal, w, omega[i], particles_type::zero_angular(),
                               S(d), S(0), overlap, radius[i], radius[i], radius[i], dt);
        force[i] += r.force;
        add_torque(torque[i], normal, S(d), r.tangential);
        if constexpr (resists_rolling) torque[i] += r.rolling_torque;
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

  /// max(κ_n, μ κ_n, k_t (1 + r²m/I)) of a contact of overlap δ between radii r_i, r_j (reduced radius
  /// R* = r_i r_j/(r_i + r_j), r_i at a wall).
  double static_stiffness(double overlap, double radius_i, double radius_j, double reduced) const {
    const contact::normal_contact<scalar_type> nc{scalar_type(overlap), scalar_type(0),
                                                  scalar_type(radius_i), scalar_type(radius_j)};
    double k = 0;
    if constexpr (HessianContactLaw<Law>) {
      k = double(law_.stiffness(nc));
    } else {
      k = double(law_.elastic_force(nc)) / overlap;
    }
    double kt = 0;
    if constexpr (requires { tangential_.tangential_stiffness; }) {
      kt = double(tangential_.tangential_stiffness);
    } else if constexpr (requires { tangential_.stiffness(scalar_type(1)); }) {
      kt = double(tangential_.stiffness(scalar_type(std::sqrt(reduced * overlap))));
    }
    // a sliding contact's force μ f_n changes with the overlap at μ κ_n
    const double mu = double(tangential_.friction_coefficient);
    // the rolling spring turns the particles: k_r R*²/I ≤ k_r/(κ m) per unit mass (R* ≤ r)
    double kr = 0;
    if constexpr (resists_rolling) kr = double(rolling_.stiffness()) / inertia_factor<dimension>();
    return std::max({k, mu * k, kt * (1.0 + 1.0 / inertia_factor<dimension>()), kr});
  }

  /// The rolling resistance without its dashpot (statics).
  Rolling static_rolling() const {
    Rolling r = rolling_;
    if constexpr (resists_rolling) r.spring.tangential_damping = scalar_type(0);
    return r;
  }

  /// Refuses a touching particle whose centre lies at distance d behind wall wi.
  static void require_in_front(double d, const particles_type& p, std::size_t i, std::size_t wi,
                               const char* when) {
    if (!(d > 0))
      throw run_error(detail::concat("particle ", p.ids()[i], " passed through wall ", wi, " (its "
                                     "centre is ", -d, " m behind the plane)", when));
  }

  /// The tangential law without its dashpot: statics see the springs and Coulomb's bound only.
  Tangential static_tangential() const {
    Tangential t = tangential_;
    t.tangential_damping = scalar_type(0);
    return t;
  }

  template <bool Commit>
  void static_pass(const particles_type& p, const static_field& q, static_field& out,
                   static_summary& summary) {
    using S = scalar_type;
    using angular_type = typename particles_type::angular_type;
    constexpr int D = dimension;
    const std::size_t n = p.size();
    out.setZero(static_rows, Eigen::Index(n));
    summary = {};
    frictional_flows forgotten;  // statics keep no ledger
    const Tangential law_t = static_tangential();
    [[maybe_unused]] const Rolling rolling_static = static_rolling();
    const frame f = current_frame();
    const auto& radius = p.radii();
    const double* x = p.positions().data()->data();
    double strain[D];
    for (int a = 0; a < D; ++a) strain[a] = 1.0 - 1.0 / static_ratio_[a];
    auto displacement = [&](std::size_t i) {
      vector_type u;
      for (int a = 0; a < D; ++a) u[a] = S(q(a, Eigen::Index(i)));
      return u;
    };
    auto rotation = [&](std::size_t i) {
      if constexpr (D == 2) {
        return angular_type(S(q(2, Eigen::Index(i))));
      } else {
        return angular_type(S(q(3, Eigen::Index(i))), S(q(4, Eigen::Index(i))),
                            S(q(5, Eigen::Index(i))));
      }
    };
    auto add = [&](std::size_t i, const vector_type& force, const angular_type& torque) {
      for (int a = 0; a < D; ++a) out(a, Eigen::Index(i)) += double(force[a]);
      if constexpr (D == 2) {
        out(2, Eigen::Index(i)) += double(torque);
      } else {
        for (int a = 0; a < 3; ++a) out(3 + a, Eigen::Index(i)) += double(torque[a]);
      }
    };
    // one contact: the elastic normal force, the trial springs from the committed histories;
    // returns f_n, f_t and the rolling torque on i
    auto respond_static = [&](contact_state& committed, const vector_type& normal,
                              const vector_type& slip, const angular_type& turn_i,
                              const angular_type& turn_j, S overlap, S radius_i, S radius_j,
                              S effective_radius) {
      const contact::normal_contact<S> nc{overlap, S(0), radius_i, radius_j};
      const S fn = law_.elastic_force(nc);
      const contact::tangential_contact<S, D> tc{normal, slip, fn, S(1),
                                                 contact_radius(effective_radius, overlap)};
      history_type h = committed.history;
      const auto t = law_t.update(h, tc);
      angular_type rolling_torque = particles_type::zero_angular();
      if constexpr (resists_rolling) {
        auto spring = committed.rolling.spring;
        const vector_type roll =
            Rolling::template rolling_velocity<D>(turn_i, turn_j, normal, effective_radius);
        const vector_type fr = rolling_static.spring.update(spring, {normal, roll, fn, S(1)}).force;
        rolling_torque = contact::moment<S, D>(vector_type(-effective_radius * normal), fr);
        if constexpr (Commit) committed.rolling = {spring, fr};
      }
      if constexpr (Commit) {
        committed.history = h;
        committed.tangential = t.force;
      }
      ++summary.contacts;
      summary.normal_force_sum += double(fn);
      summary.sliding += t.sliding ? 1 : 0;
      return std::tuple(fn, t.force, rolling_torque);
    };
    const auto& table = pairs();
    for (std::size_t k = 0; k < table.size(); ++k) {
      const std::uint32_t i = table.first()[k], j = table.second()[k];
      auto g = pair_separation<S, D>(x + std::size_t(i) * D, x + std::size_t(j) * D,
                                     table.shifts()[k].data(), f.l, radius[i], radius[j]);
      if (!g.touching) {
        if constexpr (Commit) forget(contacts_[k], forgotten);
        continue;
      }
      resolve_contact(g);
      vector_type normal, slip = displacement(i) - displacement(j);
      for (int a = 0; a < D; ++a) {
        normal[a] = g.normal[a];
        slip[a] += remaps_positions ? S(strain[a] * double(g.branch[a]))
                                    : S(-double(g.image[a]) * f.l[a] * strain[a]);
      }
      const S half = S(0.5) * g.overlap;
      const S arm_i = radius[i] - half, arm_j = radius[j] - half;
      slip = contact::relative_contact_velocity<S, D>(slip, vector_type::Zero(), rotation(i),
                                                      rotation(j), normal, arm_i, arm_j);
      const auto [fn, ft, roll] =
          respond_static(contacts_[k], normal, slip, rotation(i), rotation(j), g.overlap,
                         radius[i], radius[j], radius[i] * radius[j] / g.contact_distance);
      const vector_type force = fn * normal + ft;
      const angular_type arm_torque_j = contact::moment<S, D>(vector_type(-arm_j * normal), ft);
      add(i, force, angular_type(contact::moment<S, D>(vector_type(-arm_i * normal), ft) + roll));
      add(j, vector_type(-force), angular_type(arm_torque_j - roll));
      summary.virial += double(fn) * double(g.distance);
      summary.max_relative_overlap =
          std::max(summary.max_relative_overlap, double(g.overlap / g.contact_distance));
    }
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      const wall_type& wall = walls_[wi];
      const vector_type normal = wall.normal.template cast<S>();
      vec<double, D> on_wall = vec<double, D>::Zero();
      for (std::size_t i = 0; i < n; ++i) {
        auto& state = wall_states_[wi][i];
        const double d = wall.distance(p.positions()[i], box_.time());
        if (!(d < double(radius[i]))) {
          if constexpr (Commit) forget(state, forgotten);
          continue;
        }
        require_in_front(d, p, i, wi, " during a minimisation");
        const S overlap = S(double(radius[i]) - d);
        const vector_type slip = contact::relative_contact_velocity<S, D>(
            displacement(i), vector_type::Zero(), rotation(i), particles_type::zero_angular(),
            normal, S(d), S(0));
        const auto [fn, ft, roll] =
            respond_static(state, normal, slip, rotation(i), particles_type::zero_angular(),
                           overlap, radius[i], radius[i], radius[i]);
        const vector_type force = fn * normal + ft;
        add(i, force, angular_type(contact::moment<S, D>(vector_type(-S(d) * normal), ft) + roll));
        on_wall -= force.template cast<double>();
        summary.virial += double(fn) * d;
        summary.max_relative_overlap =
            std::max(summary.max_relative_overlap, double(overlap) / double(radius[i]));
      }
      wall_forces_[wi] = on_wall;
    }
    if constexpr (Body::enabled) {
      for (std::size_t i = 0; i < n; ++i)
        out.template topRows<D>().col(Eigen::Index(i)) += double(p.masses()[i]) * body_.acceleration;
    }
  }

  Law law_;
  Tangential tangential_;
  Boundary box_;
  Search search_;
  Damping damping_;
  Body body_;
  std::vector<wall_type> walls_;
  bool full_velocity_;
  [[no_unique_address]] Rolling rolling_;
  neighbor::pair_history<contact_state> contacts_;
  std::vector<std::vector<contact_state>> wall_states_;
  std::vector<vec<double, dimension>> wall_forces_;
  std::size_t builds_seen_ = std::size_t(-1), reorders_seen_ = 0;
  std::size_t prepared_for_ = 0;
  frictional_flows flows_{}, previous_flows_{};
  frictional_ledger ledger_{};
  vec<double, dimension> static_ratio_ = vec<double, dimension>::Ones();
};

}  // namespace granum
