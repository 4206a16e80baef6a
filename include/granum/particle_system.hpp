#pragma once
// The system: a contact law, a periodic boundary, a neighbour search and (optionally) background
// friction, composed into forces, energies and the energy flows of a deforming box.
//
// A system holds no particles; steppers and minimisers advance an explicit particles object with
// it. Per contact (pair i < j, branch vector r = x_i − x_j − m ⊙ L, d = |r|, n = r/d, δ = r_i +
// r_j − d > 0), the law gives the normal force f and particle i receives +f n, j receives −f n.
// The dashpot sees the overlap rate δ̇ = −n·(v_i − v_j + u), where u is the relative velocity of
// the affine field, ε̇ ⊙ r under the affine drive and −m ⊙ L̇ under images_only; under the affine
// drive, dashpot_velocity::peculiar drops u (what LAMMPS does with fix deform remap x).
//
// Energy flows (SPEC §3): with energy tracking on, each force evaluation also gives the power
// dissipated by the dashpots, Σ_c (f − φ'(δ)) δ̇, by background friction, −Σ_i v_i·F^b_i, and the
// power of the box on the particles, −Σ_c f_box n·u (f_box: the part of f that sees u). The
// stepper integrates them (trapezoid rule) into the ledger, so that
//   E_kin + E_pot + dissipated − work = const.
// Whether energy is tracked or not, every evaluation checks the overlaps against
// divergence_overlap of the contact distance, the divergence guard of the drivers.
//
// The contact kernel (one per evaluation, two passes over the neighbour search's pair_table, in
// fixed blocks of particles): the particles are cut into system_options::force_partitions runs
// of equal length, each into blocks (detail::particle_blocks);
//   1. pairs, by partition: for the pairs k = (i, j) whose first particle is in a block of
//      partition c, block by block (first the blocks whose pairs stay inside the partition, then
//      those with a pair reaching beyond it) and in increasing k, the geometry
//      (core/contact_geometry.hpp) and the law's force f_k n_k, scattered into the partition's own
//      force array (F_i += f_k n_k, F_j −= f_k n_k), and the block's sums of the energy flows;
//   2. particles: F_i = the arrays of the partitions up to its own added in partition order, then
//      background friction (a partition's pass 1 clears its sums of the later partitions' particles
//      it reaches, the particle pass those of its own).
// A thread works on whole partitions in pass 1 and on whole blocks in pass 2, no pass writes to
// memory another thread writes, and block sums are added in block order, so forces, flows and
// everything observed from them are bit-identical for any number of threads (they depend on the
// number of partitions, which fixes the order of the sums).
// In a step of a team with no more members than partitions, each member owns whole partitions
// and their particles and waits only for what it reads (overlapped_step): since i < j, a pair
// lies in the partition of its first particle and adds to particles at or after it, so a
// member's kick, drift and inner blocks read only its own particles, its outer blocks wait for
// the later members' drift, and its particle pass for the earlier members' pair pass.
// Pass 1 has two forms, chosen when compiling (GRANUM_VECTOR_PAIRS): a branch-free loop over every
// pair of the list, which the compiler vectorises with gathers, writes the pair forces and flows to
// pair fields, which are then scattered (the faster form on AVX-512; it needs -fno-math-errno); or
// a scalar loop that skips the pairs apart before the square root and scatters at once.
//
// State: besides its parameters (law, boundary protocol, search options, damping, options), a
// system carries the energy ledger, the flows of the last evaluation (the trapezoid rule's
// start), whether it was prepared, the box's clock and the neighbour list. state() returns them
// as one value (particle_system_state) and restore() sets them, so that a run stopped after a
// step and restored into a freshly constructed system continues bit for bit (io/checkpoint.hpp
// writes them to a file). The step that follows a restore must not prepare() again: prepare
// recomputes the forces with the velocities of the end of the step, where the stepper carries the
// forces of its half-step velocities (integrate/resume.hpp continues a run without it).
//
// Threads: advance_collective, forces_collective and step_collective are called by every thread
// of a parallel region and share their work out; advance_to, update_neighbors, compute_forces and
// reduce_contacts open their own region of threads_for(N) threads. step_collective has a
// contract of its own: begin_step runs first on one thread outside the region, and
// step_collective is the region's last call (its particle pass ends without a barrier, which the
// region's end supplies), and close_step(dt) follows the region and sums the step's flows, as
// velocity_verlet does.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <exception>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "granum/boundary/periodic_box.hpp"
#include "granum/concepts/contact_law.hpp"
#include "granum/contact/linear_spring_dashpot.hpp"
#include "granum/contact/normal_contact.hpp"
#include "granum/contact/undamped.hpp"
#include "granum/core/contact_geometry.hpp"
#include "granum/core/error.hpp"
#include "granum/core/particles.hpp"
#include "granum/damping/background_friction.hpp"
#include "granum/detail/compensated_sum.hpp"
#include "granum/detail/pair_avx2.hpp"
#include "granum/detail/parallel.hpp"
#include "granum/detail/vectorise.hpp"
#include "granum/neighbor/image_shift.hpp"
#include "granum/neighbor/pair_table.hpp"

namespace granum {

/// Which relative velocity the dashpot sees under the affine drive.
enum class dashpot_velocity {
  full,      ///< peculiar + affine (default, SPEC §2)
  peculiar,  ///< peculiar only
};

struct system_options {
  dashpot_velocity dashpot = dashpot_velocity::full;
  /// Integrate dissipation and box work (a few flops per contact); off for the leanest loop.
  bool track_energy = true;
  /// Threads of the step (detail/thread_team.hpp); 1 runs serially. Fewer are used for small
  /// systems (see particle_system::threads_for); the results do not depend on the number.
  int threads = 1;
  /// Partitions of the contact forces: the pairs are cut into this many runs of blocks, each
  /// summed into its own force array, and the arrays are added in order. Threads share the
  /// partitions out, so at most this many work on the pairs; the results depend on this number
  /// (the order of the sums), never on the threads.
  int force_partitions = 2;
  /// The explicit AVX2 pair loops where they apply (detail/pair_avx2.hpp: disks, double, the
  /// linear spring-dashpot law with or without its dashpot, an AVX2 and FMA build), in the
  /// dynamics' pass and the statics'; off, the compiler's vectorised loops run. The two agree to
  /// rounding; either gives the same bits for any number of threads.
  bool explicit_simd = true;
};

/// Powers at one force evaluation [W].
struct energy_flows {
  double dashpot = 0;              ///< dissipated by the dashpots
  double background = 0;           ///< dissipated by background friction
  double box = 0;                  ///< work rate of the box on the particles
  bool excessive_overlap = false;  ///< some δ/(r_i + r_j) exceeded system::divergence_overlap
};

/// Time integrals of the flows since the start [J].
struct energy_ledger {
  double dissipated_dashpot = 0;
  double dissipated_background = 0;
  double work = 0;  ///< work done by the box on the particles
};

/// One contact as observers see it (double precision, recomputed from the particles).
template <int D>
struct contact_view {
  std::uint32_t i, j;
  vec<double, D> branch;  ///< l_ij = x_i − x_j by minimum image
  vec<double, D> normal;  ///< n = l_ij/|l_ij|, from j to i
  double distance;
  double overlap;
  double overlap_rate;
  double force;          ///< total repulsive normal force on i along n
  double elastic_force;  ///< its conservative part
  double energy;         ///< φ(δ) (0 for laws without an energy)
  double stiffness;      ///< φ''(δ) (0 for laws without one)
  /// The total force on i from j: f n (a frictional contact adds its tangential force).
  vec<double, D> force_vector() const noexcept { return force * normal; }
};

namespace detail {
/// The kernel's particle blocks: n particles cut into `partitions` runs, all but the last of
/// n/partitions particles rounded down to a multiple of 16 (so that each run of a particle array
/// starts on a cache line of its own when the array does), the last of the rest; each run into
/// the same number of blocks of at most `block` particles (the last ones shorter, possibly
/// empty). The blocks depend on n, the partitions and the block length, never on the threads.
struct particle_blocks {
  std::size_t n = 0, partitions = 1, per_partition = 0, block = 1, run = 0;

  particle_blocks(std::size_t particles, std::size_t requested, std::size_t block_length) noexcept
      : n(particles), block(block_length) {
    partitions = std::max<std::size_t>(1, std::min(requested, (n + block - 1) / block));
    run = n / partitions / 16 * 16;
    per_partition = (n - (partitions - 1) * run + block - 1) / block;
  }
  std::size_t count() const noexcept { return partitions * per_partition; }
  /// First particle of partition c (n for c = partitions).
  std::size_t start(std::size_t c) const noexcept { return c >= partitions ? n : c * run; }
  std::size_t partition_of(std::size_t b) const noexcept { return b / per_partition; }
  std::size_t begin(std::size_t b) const noexcept {
    const std::size_t c = b / per_partition;
    return std::min(c * run + (b - c * per_partition) * block, start(c + 1));
  }
  std::size_t end(std::size_t b) const noexcept {
    const std::size_t c = b / per_partition;
    return std::min(c * run + (b - c * per_partition + 1) * block, start(c + 1));
  }
};

/// Fills the contact view of the touching pair (i, j) of geometry g and overlap rate δ̇ with the
/// law's force, its conservative part, φ(δ) and φ''(δ) where the law has them.
template <int D, class Law, class View>
GRANUM_ALWAYS_INLINE void describe_contact(View& c, const Law& law, std::uint32_t i,
                                           std::uint32_t j, const contact_geometry<double, D>& g,
                                           double overlap_rate, typename Law::scalar_type radius_i,
                                           typename Law::scalar_type radius_j) {
  using S = typename Law::scalar_type;
  c.i = i;
  c.j = j;
  for (int a = 0; a < D; ++a) {
    c.branch[a] = g.branch[a];
    c.normal[a] = g.normal[a];
  }
  c.distance = g.distance;
  c.overlap = g.overlap;
  c.overlap_rate = overlap_rate;
  const contact::normal_contact<S> nc{S(c.overlap), S(overlap_rate), radius_i, radius_j};
  c.force = double(law.normal_force(nc));
  c.elastic_force = double(law.elastic_force(nc));
  c.energy = 0;
  c.stiffness = 0;
  if constexpr (ConservativeContactLaw<Law>) c.energy = double(law.energy(nc));
  if constexpr (HessianContactLaw<Law>) c.stiffness = double(law.stiffness(nc));
}

/// Moves the box to t and checks that the minimum image still holds for the search's range;
/// returns the map of the positions (box.move_to's).
template <class Box, class Search>
vec<double, Box::dimension> move_box_checked(Box& box, const Search& search, double t) {
  const vec<double, Box::dimension> ratio = box.move_to(t);
  if (!(search.interaction_range() < 0.5 * box.lengths().minCoeff())) {
    throw run_error(concat("minimum image became invalid at t = ", t, " s: the box length ",
                           box.lengths().minCoeff(), " m fell to twice the neighbour range ",
                           search.interaction_range(),
                           " m or less; the deformation is too large for this box"));
  }
  return ratio;
}

/// Restores the box and the search from a system state s (its box, search and prepared_for)
/// with the particles p, then calls then(); each restore checks before it changes anything, and
/// a refused list state (or a then() that throws) puts the box back.
template <class Box, class Search, class State, class Particles, class Then>
void restore_box_and_search(Box& box, Search& search, const State& s, Particles& p, Then&& then) {
  const auto box_before = box.state();
  box.restore(s.box);
  try {
    if constexpr (requires { search.restore(s.search, p); }) {
      search.restore(s.search, p);
    } else {  // a search without state (all pairs): its table follows from the positions
      if (s.prepared_for != 0) search.update(p, box);
    }
    then();
  } catch (...) {
    box.restore(box_before);
    throw;
  }
}

/// Turns a search's reordering of the particles on or off (searches that never reorder ignore
/// it), and whether it is on.
template <class Search>
void set_search_reordering(Search& search, bool on) noexcept {
  if constexpr (requires { search.set_reordering(on); }) search.set_reordering(on);
}
template <class Search>
bool search_reordering(const Search& search) noexcept {
  if constexpr (requires { search.reordering(); }) {
    return search.reordering();
  } else {
    return false;
  }
}

/// The velocity of particle i relative to the affine field: the stored one under the affine drive
/// (stored velocities are peculiar), v − ε̇ ⊙ x under images_only.
template <class Box, class Particles>
vec<double, Box::dimension> peculiar_velocity(const Box& box, const Particles& p,
                                              std::size_t i) noexcept {
  vec<double, Box::dimension> v = p.velocities()[i].template cast<double>();
  if constexpr (!Box::drive_type::remaps_positions)
    v -= box.strain_rate().cwiseProduct(box.wrap(p.positions()[i]));
  return v;
}

/// Σ ½ m v'² with sys.peculiar_velocity(p, i).
template <class System, class Particles>
double peculiar_kinetic_energy(const System& sys, const Particles& p) noexcept {
  double sum = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    sum += 0.5 * double(p.masses()[i]) * sys.peculiar_velocity(p, i).squaredNorm();
  return sum;
}
}  // namespace detail

/// The state of a search that keeps none between updates (it rebuilds from the positions).
struct stateless_search {};

/// Everything a particle_system carries besides its parameters (see the header).
template <class BoxState, class SearchState>
struct particle_system_state {
  energy_ledger ledger{};
  energy_flows flows{};           ///< of the last force evaluation
  energy_flows previous_flows{};  ///< where the trapezoid rule of the next step starts
  std::size_t prepared_for = 0;   ///< particles of the last prepare() (0: never prepared)
  BoxState box{};
  SearchState search{};
};

namespace detail {
template <class Search>
struct search_state {
  using type = stateless_search;
};
template <class Search>
requires requires(const Search& s) {
  s.state();
}
struct search_state<Search> {
  using type = decltype(std::declval<const Search&>().state());
};

/// The box's and the search's parts of a system's state (restore_box_and_search's twin).
template <class State, class Box, class Search>
void save_box_and_search(State& s, const Box& box, const Search& search) {
  s.box = box.state();
  if constexpr (!std::same_as<typename search_state<Search>::type, stateless_search>)
    s.search = search.state();
}
}  // namespace detail

namespace neighbor {
/// The pair table of a search (verlet_list::pairs(), all_pairs::pairs<D>()).
template <int D, class Search>
const pair_table<D>& pairs_of(const Search& search) noexcept {
  if constexpr (requires { search.pairs(); }) {
    return search.pairs();
  } else {
    return search.template pairs<D>();
  }
}
}  // namespace neighbor

template <ContactLaw Law, class Boundary, class Search,
          class Damping = damping::no_background_friction>
requires HistoryFreeContactLaw<Law>
class particle_system {
 public:
  using law_type = Law;
  using boundary_type = Boundary;
  using search_type = Search;
  using damping_type = Damping;
  using scalar_type = typename Law::scalar_type;
  static constexpr int dimension = Boundary::dimension;
  using particles_type = particles<scalar_type, dimension>;
  using vector_type = vec<scalar_type, dimension>;
  static constexpr bool remaps_positions = Boundary::drive_type::remaps_positions;
  /// Whether the pair loop has its explicit AVX2 form here (system_options::explicit_simd).
  static constexpr bool avx2_pairs =
      GRANUM_PAIR_AVX2 && GRANUM_PAIR_SIMD && GRANUM_VECTOR_PAIRS && dimension == 2 &&
      std::is_same_v<scalar_type, double> &&
      (std::is_same_v<Law, contact::linear_spring_dashpot<double>> ||
       std::is_same_v<Law, contact::undamped<contact::linear_spring_dashpot<double>>>);
  /// Whether the search has a skin to check each step (a Verlet list), or updates every step.
  static constexpr bool checks_skin =
      requires(const Search& s, const particles_type& q, const Boundary& b) {
    s.moved_beyond(q, b, 0.0, std::size_t(0), std::size_t(0));
  };
  /// Overlap fraction δ/(r_i + r_j) at which a run counts as diverged.
  static constexpr double divergence_overlap = 0.5;
  /// Particles per block of the kernel (the unit of work and of summation order).
  static constexpr std::size_t particle_block = 512;
  /// Threads engage only with at least this many particles per thread (measured: below it the
  /// region's synchronisation costs more than the thread saves; benchmarks/dynamics.cpp).
  static constexpr std::size_t min_particles_per_thread = 1000;

  using search_state_type = typename detail::search_state<Search>::type;
  using state_type = particle_system_state<typename Boundary::state_type, search_state_type>;

  static_assert(sizeof(vector_type) == dimension * sizeof(scalar_type) &&
                    sizeof(position<dimension>) == dimension * sizeof(double),
                "the kernel reads particle vectors as contiguous scalars");

  particle_system(Law law, Boundary boundary, Search search = {}, Damping damping = {},
                  system_options options = {})
      : law_(std::move(law)),
        box_(std::move(boundary)),
        search_(std::move(search)),
        damping_(std::move(damping)),
        options_(options) {
    if (options_.threads < 1) {
      throw invalid_input(detail::concat("threads must be at least 1, got ", options_.threads));
    }
    if (options_.force_partitions < 1) {
      throw invalid_input(
          detail::concat("force partitions must be at least 1, got ", options_.force_partitions));
    }
  }

  const Law& law() const noexcept { return law_; }
  Law& law() noexcept { return law_; }
  const Boundary& boundary() const noexcept { return box_; }
  Boundary& boundary() noexcept { return box_; }
  const Search& search() const noexcept { return search_; }
  const Damping& damping() const noexcept { return damping_; }
  const system_options& options() const noexcept { return options_; }
  void set_threads(int threads) {
    if (threads < 1)
      throw invalid_input(detail::concat("threads must be at least 1, got ", threads));
    options_.threads = threads;
  }
  /// Whether neighbour-list builds may reorder the particles (searches that never reorder ignore
  /// it). A minimiser turns reordering off while it holds vectors indexed by particle.
  void set_reordering(bool on) noexcept { detail::set_search_reordering(search_, on); }
  bool reordering() const noexcept { return detail::search_reordering(search_); }
  /// The candidate pairs of the last neighbour update.
  const neighbor::pair_table<dimension>& pairs() const noexcept {
    return neighbor::pairs_of<dimension>(search_);
  }

  /// Checks the particles against the box, builds the neighbour list and computes the forces.
  /// Refuses particles outside [0, L) or non-finite state.
  void prepare(particles_type& p) {
    if (p.empty()) throw invalid_input("the system has no particles");
    if (prepared_for_ != p.size()) {
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (!box_.contains(p.positions()[i])) {
          throw invalid_input(detail::concat(
              "particle ", p.ids()[i], " at (", format(p.positions()[i]),
              ") lies outside the box [0, L) with L = (", format(box_.lengths()), ")"));
        }
        for (int a = 0; a < dimension; ++a)
          require_finite("particle velocity", p.velocities()[i][a]);
      }
      search_.rebuild(p, box_);
      prepared_for_ = p.size();
    } else {
      search_.update(p, box_);
    }
    list_changed();
    compute_forces(p);
    previous_flows_ = flows_;
  }

  /// The kernel's particle blocks for n particles (the unit of work and of summation order).
  detail::particle_blocks blocks_for(std::size_t n) const noexcept {
    return {n, std::size_t(options_.force_partitions), particle_block};
  }

  /// Threads used for n particles: at least min_particles_per_thread each.
  int threads_for(std::size_t n) const noexcept {
    return std::max(1, std::min<int>(options_.threads, int(n / min_particles_per_thread)));
  }

  /// Moves the box to time t (remapping positions under the affine drive) and updates the list.
  void advance_to(double t, particles_type& p) {
    detail::parallel_region(threads_for(p.size()), [&] { advance_collective(t, p); });
    errors_.rethrow();
  }

  /// Rebuilds the neighbour list if the particles moved too far since it was built (it may
  /// reorder them; p.ids() keeps their identity).
  void update_neighbors(particles_type& p) {
    detail::parallel_region(threads_for(p.size()), [&] { update_collective(p); });
    errors_.rethrow();
  }

  /// F(x, v) into p.forces(); the flows of this evaluation (with energy tracking) and whether an
  /// overlap exceeded divergence_overlap (always).
  void compute_forces(particles_type& p) {
    detail::parallel_region(threads_for(p.size()), [&] { forces_collective(p); });
    errors_.rethrow();
  }

  /// Collective advance_to (see the header): every thread of the region calls it.
  void advance_collective(double t, particles_type& p) {
    errors_.single([&] { move_box(t); });
    if (errors_.failed()) return;
    if constexpr (remaps_positions) {
      const std::size_t n = p.size();
      double* x = p.positions().data()->data();
      const vec<double, dimension> ratio = ratio_;
      const detail::particle_blocks layout = blocks_for(n);
      detail::for_blocks(layout.count(), [&](std::size_t b) {
        for (std::size_t i = layout.begin(b); i < layout.end(b); ++i)
          for (int a = 0; a < dimension; ++a) x[i * dimension + a] *= ratio[a];
      });
    }
    update_collective(p);
  }

  /// Collective update_neighbors.
  void update_collective(particles_type& p) {
    if constexpr (requires { search_.moved_beyond(p, box_, 0.0, 0, 0); }) {
      const std::size_t n = p.size();
      const detail::particle_blocks layout = blocks_for(n);
      errors_.single([&] {
        allowed_ = search_.allowed_displacement(box_);
        rebuild_ = search_.built_size() != n || !(allowed_ > 0);
        moved_.assign(layout.count(), {});
      });
      if (!rebuild_) {
        detail::for_blocks(layout.count(), [&](std::size_t b) {
          moved_[b].value = search_.moved_beyond(p, box_, allowed_, layout.begin(b), layout.end(b));
        });
      }
      errors_.single([&] {
        for (const auto& m : moved_) rebuild_ = rebuild_ || m.value;
        if (rebuild_) {
          search_.rebuild(p, box_);
          list_changed();
        }
      });
    } else {
      errors_.single([&] {
        search_.update(p, box_);
        list_changed();
      });
    }
  }

  /// Collective compute_forces.
  void forces_collective(particles_type& p) {
    auto nothing = [](std::size_t, std::size_t, std::size_t) {};
    forces_collective(p, nothing, false);
  }

  /// Collective compute_forces that calls after(block, begin, end) on each particle block as soon
  /// as its forces are final (the stepper's second kick). buffers_ready: the kernel's buffers were
  /// sized for the current pair table by this team already.
  template <class After>
  void forces_collective(particles_type& p, After& after, bool buffers_ready,
                         bool last_in_region = false) {
    if (errors_.failed()) return;
    with_kernel([&](auto track, auto dashpot_full, auto friction_term) {
      evaluate<decltype(track)::value, decltype(dashpot_full)::value,
               decltype(friction_term)::value>(p, after, buffers_ready, last_in_region);
    });
  }

  /// The serial start of a step: moves the box to t and decides from the list's skin whether the
  /// list must be rebuilt already. step_collective(p, …) follows, in a parallel region.
  void begin_step(double t, const particles_type& p) {
    move_box(t);
    flows_pending_ = true;
    ++step_number_;
    const std::size_t n = p.size();
    if constexpr (checks_skin) {
      allowed_ = search_.allowed_displacement(box_);
      rebuild_ = search_.built_size() != n || !(allowed_ > 0);
      moved_.assign(blocks_for(n).count(), {});
    }
    if (progress_.size() < std::size_t(threads_for(n))) progress_.resize(threads_for(n));
    // the list may have changed since the buffers were sized (a restore, an update outside a
    // step); a rebuild in the step sizes them itself
    if (pairs().particles() == n && !buffers_fit(n)) resize_buffers(n);
  }

  /// The rest of the step begun by begin_step(t), collective: each particle block runs
  /// before(block, begin, end) (the stepper's kick and drift), is remapped by the box and checked
  /// against the list's skin; the pair pass follows, then the particle pass, where
  /// after(block, begin, end) runs on each block once its forces are final; close_step(dt) sums
  /// the flows. On a team of no more members than partitions, with a list that holds at the
  /// start, the members wait only for what they read (overlapped_step); otherwise, or when the
  /// skin check asks for a rebuild, every member waits for all at each phase.
  template <class Before, class After>
  void step_collective(particles_type& p, Before& before, After& after) {
    const std::size_t n = p.size();
    const detail::particle_blocks layout = blocks_for(n);
    if constexpr (checks_skin) {
      const std::size_t team = std::size_t(detail::team_size());
      // begin_step sized the buffers for the list unless it must be rebuilt
      if (team > 1 && team <= layout.partitions && !rebuild_ && !list_changed_ &&
          progress_.size() >= team) {
        with_kernel([&](auto track, auto dashpot_full, auto friction_term) {
          overlapped_step<decltype(track)::value, decltype(dashpot_full)::value,
                          decltype(friction_term)::value>(p, layout, before, after);
        });
        return;
      }
    }
    const vec<double, dimension> ratio = ratio_;
    detail::for_blocks(layout.count(), [&](std::size_t b) {
      drift_block(p, b, layout.begin(b), layout.end(b), ratio, before);
    });
    if constexpr (checks_skin) {
      // every thread reads the same checks after the barrier, so all take the same branch
      bool rebuild = rebuild_;
      for (const auto& m : moved_) rebuild = rebuild || m.value;
      if (rebuild) rebuild_in_step(p);
    } else {
      rebuild_in_step(p);
    }
    if (errors_.failed()) return;
    forces_collective(p, after, true, true);
  }

  /// Steps whose threads waited only for what they read (overlapped_step; none on one thread).
  std::uint64_t overlapped_steps() const noexcept { return overlapped_steps_; }

  /// Whether the last collective call failed (its exception is rethrown by rethrow_if_failed).
  bool failed() const noexcept {
    return errors_.failed();
  }
  void rethrow_if_failed() {
    errors_.rethrow();
  }

  /// Adds the flows of the step just taken to the ledger (trapezoid rule); after a
  /// step_collective, sums them first.
  void close_step(double dt) noexcept {
    if (flows_pending_) {
      options_.track_energy ? sum_flows<true>() : sum_flows<false>();
      flows_pending_ = false;
    }
    ledger_.dissipated_dashpot += 0.5 * dt * (previous_flows_.dashpot + flows_.dashpot);
    ledger_.dissipated_background += 0.5 * dt * (previous_flows_.background + flows_.background);
    ledger_.work += 0.5 * dt * (previous_flows_.box + flows_.box);
    previous_flows_ = flows_;
  }
  const energy_ledger& ledger() const noexcept {
    return ledger_;
  }
  void reset_ledger() noexcept {
    ledger_ = {};
  }
  const energy_flows& flows() const noexcept {
    return flows_;
  }

  /// The ledger, flows, prepared state, box and neighbour list (see the header).
  state_type state() const {
    state_type s;
    s.ledger = ledger_;
    s.flows = flows_;
    s.previous_flows = previous_flows_;
    s.prepared_for = prepared_for_;
    detail::save_box_and_search(s, box_, search_);
    return s;
  }

  /// Sets the state saved by state() with the particles p as they were then (positions,
  /// velocities and forces in the same order). Refuses non-finite values, a state prepared for
  /// another number of particles, and a box or list state these parameters do not give.
  void restore(const state_type& s, particles_type& p) {
    if (s.prepared_for != 0 && s.prepared_for != p.size()) {
      throw invalid_input(detail::concat("system state: prepared for ", s.prepared_for,
                                         " particles, but there are ", p.size()));
    }
    for (double x : {s.ledger.dissipated_dashpot, s.ledger.dissipated_background, s.ledger.work,
                     s.flows.dashpot, s.flows.background, s.flows.box, s.previous_flows.dashpot,
                     s.previous_flows.background, s.previous_flows.box})
      require_finite("system state: an energy ledger or flow entry", x);
    detail::restore_box_and_search(box_, search_, s, p, [] {});
    list_changed();
    ledger_ = s.ledger;
    flows_ = s.flows;
    flows_pending_ = false;
    previous_flows_ = s.previous_flows;
    prepared_for_ = s.prepared_for;
  }

  /// The largest δ/(r_i + r_j) over the contacts.
  double max_relative_overlap(const particles_type& p) const {
    double worst = 0;
    for_each_contact(p, [&](const contact_view<dimension>& c) {
      worst = std::max(worst, c.overlap / (c.overlap + c.distance));
    });
    return worst;
  }

  /// E_pot = Σ_c φ(δ_c), summed by reduce_contacts (the same bits for any number of threads).
  double potential_energy(const particles_type& p) const requires ConservativeContactLaw<Law> {
    return reduce_contacts(
        p, 0.0, [](double& sum, const contact_view<dimension>& c) { sum += c.energy; },
        [](double& total, double block) { total += block; });
  }

  /// Σ ½ m v² of the stored velocities (peculiar under the affine drive, absolute otherwise):
  /// the kinetic energy of the energy balance.
  double stored_kinetic_energy(const particles_type& p) const noexcept {
    double sum = 0;
    const auto& v = p.velocities();
    for (std::size_t i = 0; i < p.size(); ++i)
      sum += 0.5 * double(p.masses()[i]) * v[i].template cast<double>().squaredNorm();
    return sum;
  }

  /// The peculiar velocity of particle i, relative to the affine field.
  vec<double, dimension> peculiar_velocity(const particles_type& p, std::size_t i) const noexcept {
    return detail::peculiar_velocity(box_, p, i);
  }

  /// E_kin = Σ ½ m v'², v' the peculiar velocity (SPEC §3).
  double kinetic_energy(const particles_type& p) const noexcept {
    if constexpr (remaps_positions) {
      return stored_kinetic_energy(p);
    } else {
      return detail::peculiar_kinetic_energy(*this, p);
    }
  }

  /// Calls fn(contact_view) for every contact (δ > 0), in double precision, in the pair table's
  /// order.
  template <class Fn>
  void for_each_contact(const particles_type& p, Fn&& fn) const {
    contacts_between(p, 0, pairs().size(), fn);
  }

  /// A sum over the contacts on threads_for(N) threads that does not depend on their number:
  /// each particle block's contacts (its pairs of the table, in order) are accumulated by
  /// fn(acc, contact_view) into a copy of `zero`, and the blocks are then added in block order
  /// by add(total, block) into another copy. An exception thrown by fn is rethrown, the first
  /// block's first. Called inside a parallel region, it runs on the calling thread.
  template <class Acc, class Fn, class Add>
  Acc reduce_contacts(const particles_type& p, const Acc& zero, Fn&& fn, Add&& add) const {
    static_assert(!std::is_same_v<Acc, bool>,
                  "reduce_contacts: a bool accumulator would be a packed std::vector<bool>, which "
                  "threads cannot write apart; accumulate a char or an int");
    const std::size_t n = p.size();
    const auto& table = pairs();
    Acc total = zero;
    if (table.particles() != n || n == 0) {  // not built for these particles: one run
      for_each_contact(p, [&](const contact_view<dimension>& c) { fn(total, c); });
      return total;
    }
    const detail::particle_blocks layout = blocks_for(n);
    const std::size_t blocks = layout.count();
    const std::uint32_t* rows = table.row_offsets().data();
    std::vector<Acc> partial(blocks, zero);
    std::vector<std::exception_ptr> errors(blocks);
    auto block = [&](std::size_t b) {
      try {
        // a block sums into a local copy (its registers, not a cache line that the next block's
        // thread writes) and stores it once
        Acc sum = zero;
        contacts_between(p, rows[layout.begin(b)], rows[layout.end(b)],
                         [&](const contact_view<dimension>& c) { fn(sum, c); });
        partial[b] = std::move(sum);
      } catch (...) {
        errors[b] = std::current_exception();
      }
    };
    if (detail::in_parallel()) {
      for (std::size_t b = 0; b < blocks; ++b) block(b);
    } else {
      detail::parallel_region(threads_for(n), [&] { detail::for_blocks(blocks, block); });
    }
    for (std::size_t b = 0; b < blocks; ++b) {
      if (errors[b]) std::rethrow_exception(errors[b]);
      add(total, partial[b]);
    }
    return total;
  }

  /// What static_forces sums over the contacts of one evaluation.
  struct static_sums {
    double energy = 0;            ///< Σ φ(δ) (Energy), in block order, Neumaier-compensated
    double force_sum = 0;         ///< Σ f over the contacts
    double virial = 0;            ///< Σ f d
    double relative_overlap = 0;  ///< max δ/(r_i + r_j)
    std::size_t contacts = 0;     ///< touching pairs
  };

#if GRANUM_VECTOR_PAIRS
  /// The conservative forces F = −∂E/∂x at p's positions, F_i = Σ_j φ'(δ_ij) n_ij (the law's
  /// elastic force: velocities, dashpots and background friction play no part), in double
  /// whatever the scalar, into force (D·N, the particles' order), with their sums (the energy
  /// only with Energy). The kernel's two passes on threads_for(N) threads: the pairs by
  /// partition (a branch-free loop per particle block into a chunk field, then the scatter into
  /// the partition's array), then the partitions' arrays added per particle block in partition
  /// order; block sums are added in block order, so forces and sums are the same bits for any
  /// number of threads. The statics' evaluation (minimize::landscape without curvature).
  template <bool Energy>
  static_sums static_forces(const particles_type& p, double* force) {
    static_sums out;
    static_evaluation<true, Energy>(p, force, out);
    return out;
  }

  /// The energy static_forces<true> sums at p's positions, to the bit, without the forces.
  double static_energy(const particles_type& p) {
    static_sums out;
    static_evaluation<false, true>(p, nullptr, out);
    return out.energy;
  }
#endif

 private:
  /// Calls run(track, dashpot_full, friction_term) with the kernel's compile-time choices for
  /// the options (std::true_type or std::false_type each): energy tracking, the dashpot on the
  /// full normal velocity, background friction against the affine flow.
  template <class Run>
  void with_kernel(Run&& run) {
    const bool full = !remaps_positions || options_.dashpot == dashpot_velocity::full;
    const bool affine_friction =
        Damping::enabled &&
        remaps_positions == (friction_frame() == damping::reference_frame::absolute);
    auto with_friction = [&](auto track, auto dashpot_full) {
      affine_friction ? run(track, dashpot_full, std::true_type{})
                      : run(track, dashpot_full, std::false_type{});
    };
    auto with_dashpot = [&](auto track) {
      full ? with_friction(track, std::true_type{}) : with_friction(track, std::false_type{});
    };
    options_.track_energy ? with_dashpot(std::true_type{}) : with_dashpot(std::false_type{});
  }

  /// Marks the list as changed: the kernel's buffers and the blocks' crossing flags follow it at
  /// the next resize_buffers.
  void list_changed() noexcept {
    list_changed_ = true;
  }

  /// The step's first phase on particle block b, [begin, end): before(b, begin, end), the
  /// remap by the box, the check against the skin.
  template <class Before>
  void drift_block(particles_type& p, std::size_t b, std::size_t begin, std::size_t end,
                   const vec<double, dimension>& ratio, Before& before) {
    before(b, begin, end);
    if constexpr (remaps_positions) {
      double* x = p.positions().data()->data();
      for (std::size_t i = begin; i < end; ++i)
        for (int a = 0; a < dimension; ++a) x[i * dimension + a] *= ratio[a];
    }
    if constexpr (checks_skin) {
      if (!rebuild_) moved_[b].value = search_.moved_beyond(p, box_, allowed_, begin, end);
    }
  }

  /// A step's update of the list (collective: member 0 rebuilds, the others wait).
  void rebuild_in_step(particles_type& p) {
    errors_.single([&] {
      if constexpr (checks_skin) {
        search_.rebuild(p, box_);
      } else {
        search_.update(p, box_);
      }
      list_changed();
      resize_buffers(p.size());
    });
  }

  /// The step after begin_step on a team of T members and P ≥ T partitions, without a barrier
  /// while the list holds. Member m owns partitions [m P/T, (m+1) P/T) and their particles, and
  /// waits only for what it reads:
  ///   1. kick, drift, remap and skin check of its particles (reads only its own);
  ///   2. pass 1 of its partitions: first the blocks whose pairs stay inside their partition
  ///      (a pair i < j lies in the partition of i, so these read only the member's own
  ///      particles), then, once the later members have drifted, the blocks with a pair
  ///      reaching beyond (crossing_);
  ///   3. once the earlier members' pass 1 is done (they add into partitions before its own, to
  ///      particles up to any index) and every member has drifted, the skin checks of all; if one
  ///      asks for a rebuild, every member drops the pass: a barrier, the rebuild, and the pass
  ///      again as step_collective's;
  ///   4. pass 2 and after(…) on its particles (the later members add only to their own).
  /// The blocks and the order of every sum are those of the other paths, so the results are.
  template <bool Track, bool DashpotFull, bool AffineFriction, class Before, class After>
  void overlapped_step(particles_type& p, const detail::particle_blocks& layout, Before& before,
                       After& after) {
    const std::size_t team = std::size_t(detail::team_size());
    const std::size_t m = std::size_t(detail::current_member.index);
    const std::size_t first = m * layout.partitions / team;
    const std::size_t last = (m + 1) * layout.partitions / team;
    const std::uint64_t step = step_number_;
    const vec<double, dimension> ratio = ratio_;
    for (std::size_t b = first * layout.per_partition; b < last * layout.per_partition; ++b)
      drift_block(p, b, layout.begin(b), layout.end(b), ratio, before);
    progress_[m].drifted.store(step, std::memory_order_release);
    auto pass_1 = [&](bool crossing) {
      for (std::size_t c = first; c < last; ++c)
        partition_pass<Track, DashpotFull>(p, layout, c, crossing);
    };
    pass_1(false);
    for (std::size_t k = m + 1; k < team; ++k) detail::wait_until(progress_[k].drifted, step);
    pass_1(true);
    progress_[m].paired.store(step, std::memory_order_release);
    for (std::size_t k = 0; k < m; ++k) detail::wait_until(progress_[k].paired, step);
    bool rebuild = false;
    for (const auto& moved : moved_) rebuild = rebuild || moved.value;
    if (rebuild) {
      // the pass ran on a list that no longer holds: every member drops it (the rebuild clears
      // the partitions' sums)
      detail::team_barrier();
      rebuild_in_step(p);
      if (errors_.failed()) return;
      forces_collective(p, after, true, true);
      return;
    }
    for (std::size_t b = first * layout.per_partition; b < last * layout.per_partition; ++b) {
      particle_pass<Track, AffineFriction>(p, b, layout);
      after(b, layout.begin(b), layout.end(b));
    }
    if (m == 0) ++overlapped_steps_;
  }

  /// Pass 1 on the blocks of partition c whose pairs reach beyond it (crossing) or stay inside
  /// it, in order, into the partition's sums: every path takes a partition's inner blocks first,
  /// so that the order of its sums is one.
  /// The inner pass (every path runs it first) begins by clearing the partition's sums of the
  /// particles beyond it (outbound_): their particle pass only read them.
  template <bool Track, bool DashpotFull>
  void partition_pass(const particles_type& p, const detail::particle_blocks& layout,
                      std::size_t c, bool crossing) {
    if (!crossing) {
      scalar_type* __restrict sums = partial_force_[c].data();
      for (const std::uint32_t j : outbound_[c])
        for (int a = 0; a < dimension; ++a) sums[std::size_t(j) * dimension + a] = scalar_type(0);
    }
    for (std::size_t b = c * layout.per_partition; b < (c + 1) * layout.per_partition; ++b)
      if (bool(crossing_[b]) == crossing)
        pair_pass<Track, DashpotFull>(p, b, partial_force_[c].data(), scratch_[c]);
  }

  /// fn(contact_view) for the contacts among the pairs [begin, end) of the table.
  template <class Fn>
  void contacts_between(const particles_type& p, std::size_t begin, std::size_t end,
                        Fn&& fn) const {
    constexpr int D = dimension;
    const auto& table = pairs();
    const double* x = p.positions().data()->data();
    const auto& v = p.velocities();
    const auto& radius = p.radii();
    double l[D], rate[D], length_rate[D];
    for (int a = 0; a < D; ++a) {
      l[a] = box_.lengths()[a];
      rate[a] = box_.strain_rate()[a];
      length_rate[a] = box_.length_rate()[a];
    }
    const bool full = !remaps_positions || options_.dashpot == dashpot_velocity::full;
    for (std::size_t k = begin; k < end; ++k) {
      const std::uint32_t i = table.first()[k], j = table.second()[k];
      const std::int8_t* m = table.shifts()[k].data();
      const auto g = pair_geometry<double, D>(x + std::size_t(i) * D, x + std::size_t(j) * D, m, l,
                                              double(radius[i]), double(radius[j]));
      if (!g.touching) continue;
      contact_view<D> c;
      double vn = 0;
      for (int a = 0; a < D; ++a) vn += g.normal[a] * double(v[i][a] - v[j][a]);
      if (full) vn += affine_normal_velocity<remaps_positions>(g, rate, length_rate);
      detail::describe_contact(c, law_, i, j, g, -vn, radius[i], radius[j]);
      fn(c);
    }
  }

  static std::string format(const vec<double, dimension>& x) {
    std::string s;
    for (int a = 0; a < dimension; ++a) s += (a ? ", " : "") + detail::concat(x[a]);
    return s;
  }

  /// Moves the box to t (ratio_ = the positions' map) and checks that the minimum image holds.
  void move_box(double t) {
    ratio_ = detail::move_box_checked(box_, search_, t);
  }

  damping::reference_frame friction_frame() const noexcept {
    if constexpr (Damping::enabled) {
      return damping_.frame;
    } else {
      return damping::reference_frame::affine;
    }
  }

  /// A partition's fields of one block's pairs in the vector pair loop: f_k n_k, and without
  /// GRANUM_PAIR_SIMD the flows (unused by the scalar loop).
  struct pair_scratch {
    std::vector<scalar_type> force;
    std::vector<double> dashpot, box;
  };

  /// Pass 1 on the pairs whose first particle is in block b: the geometry and the law's force
  /// f_k n_k of every pair and the block's flows, into the partition's sums `force` (one
  /// thread). Where the compiler can vectorise the pair loop (GRANUM_VECTOR_PAIRS), pair_forces
  /// writes the row-order field first, without branches, and scatter_rows distributes it;
  /// otherwise one scalar loop skips the pairs apart and adds to F_i and subtracts from F_j in
  /// increasing k. Either way one binary runs one arithmetic for any number of threads, so that
  /// the sums agree to the bit. Never inlined: its loops compile the same whatever calls it.
  template <bool Track, bool DashpotFull>
  [[gnu::noinline]] void pair_pass(const particles_type& p, std::size_t b,
                                   scalar_type* __restrict force,
                                   [[maybe_unused]] pair_scratch& scratch) {
    const std::size_t n = p.size();
    const auto [begin, end] = block_pairs(n, b);
#if GRANUM_VECTOR_PAIRS
    pair_forces<Track, DashpotFull>(p, b, begin, end, scratch);
    scatter_rows(b, n, begin, scratch.force.data(), force);
#else
    using S = scalar_type;
    constexpr int D = dimension;
    const auto& table = pairs();
    const std::uint32_t* first = table.first();
    const std::uint32_t* second = table.second();
    const double* x = p.positions().data()->data();
    const S* v = p.velocities().data()->data();
    const S* radius = p.radii().data();
    const neighbor::image_shift<D>* shifts = table.shifts();
    const pair_frame frame = this->frame();
    const Law law = law_;
    double dashpot = 0, box_power = 0;
    bool excessive = false;
    for (std::size_t k = begin; k < end; ++k) {
      const std::size_t i = first[k], j = second[k];
      auto g = pair_separation<S, D>(x + i * D, x + j * D, shifts[k].data(), frame.l, radius[i],
                                     radius[j]);
      if (!g.touching) continue;
      resolve_contact(g);
      const auto r = respond<Track, DashpotFull>(law, g, v, i, j, frame, radius[i], radius[j]);
      for (int a = 0; a < D; ++a) {
        const S fa = r.force * g.normal[a];
        force[i * D + a] += fa;
        force[j * D + a] -= fa;
      }
      if constexpr (Track) {
        dashpot = detail::multiply_add(double(r.dashpot_force), double(r.overlap_rate), dashpot);
        box_power =
            detail::multiply_add(-double(r.box_force), double(r.affine_velocity), box_power);
      }
      excessive |= g.overlap > S(divergence_overlap) * g.contact_distance;
    }
    block_flows_[b].dashpot = dashpot;
    block_flows_[b].box = box_power;
    block_flows_[b].excessive = excessive;
#endif
  }

  /// The box's lengths and rates as a pair loop reads them.
  struct pair_frame {
    double l[dimension], inverse_l[dimension];
    scalar_type rate[dimension], length_rate[dimension];
  };
  pair_frame frame() const noexcept {
    pair_frame f;
    for (int a = 0; a < dimension; ++a) {
      f.l[a] = box_.lengths()[a];
      f.inverse_l[a] = 1.0 / f.l[a];
      f.rate[a] = scalar_type(box_.strain_rate()[a]);
      f.length_rate[a] = scalar_type(box_.length_rate()[a]);
    }
    return f;
  }

  /// The law on one touching pair: its force f and, for the flows, the dashpot's share f − φ'(δ)
  /// with the overlap rate δ̇ (dashpot power (f − φ'(δ)) δ̇) and the part of f that sees the affine
  /// velocity with n·u (box power −f_box n·u).
  struct pair_response {
    scalar_type force, dashpot_force = 0, overlap_rate = 0, box_force = 0, affine_velocity = 0;
  };
  template <bool Track, bool DashpotFull>
  GRANUM_ALWAYS_INLINE static pair_response respond(
      const Law& law, const contact_geometry<scalar_type, dimension>& g, const scalar_type* v,
      std::size_t i, std::size_t j, const pair_frame& frame, scalar_type radius_i,
      scalar_type radius_j) noexcept {
    using S = scalar_type;
    contact::normal_contact<S> c{g.overlap, S(0), radius_i, radius_j};
    S un = 0;
    if constexpr (Law::is_dissipative || Track)
      un = affine_normal_velocity<remaps_positions>(g, frame.rate, frame.length_rate);
    if constexpr (Law::is_dissipative) {
      S vn = normal_velocity(g, v, i, j);
      if constexpr (DashpotFull) vn += un;
      c.overlap_rate = -vn;
    }
    pair_response r{law.normal_force(c)};
    if constexpr (Track) {
      const S elastic = law.elastic_force(c);
      r.dashpot_force = r.force - elastic;
      r.overlap_rate = c.overlap_rate;
      r.box_force = DashpotFull ? r.force : elastic;
      r.affine_velocity = un;
    }
    return r;
  }

#if GRANUM_VECTOR_PAIRS
  /// f_k n_k of the pairs [begin, end) into the row-order pair field, and block b's flows: every
  /// pair is resolved under its nearest image, and a pair apart gets the law at zero overlap
  /// multiplied by 0 (arithmetic on every pair: no branch, no masked load).
  template <bool Track, bool DashpotFull>
  void pair_forces(const particles_type& p, std::size_t b, std::size_t begin, std::size_t end,
                   pair_scratch& scratch) {
    using S = scalar_type;
    constexpr int D = dimension;
    const auto& table = pairs();
    const double* __restrict x = p.positions().data()->data();
    const S* __restrict v = p.velocities().data()->data();
    const S* __restrict radius = p.radii().data();
    const std::uint32_t* __restrict first = table.first();
    const std::uint32_t* __restrict second = table.second();
    // the scratch holds block b's pairs: pair k at k − begin
    S* __restrict row_force = scratch.force.data();
#if !GRANUM_PAIR_SIMD
    double* __restrict pair_dashpot = scratch.dashpot.data();
    double* __restrict pair_box = scratch.box.data();
#endif
    const pair_frame frame = this->frame();
    const Law law = law_;
    const S limit = S(divergence_overlap);
    int excessive = 0;
    double dashpot = 0, box_power = 0;
    std::size_t start = begin;
#if GRANUM_PAIR_AVX2 && GRANUM_PAIR_SIMD
    if constexpr (avx2_pairs) {
      // the seed's case in AVX2 (detail/pair_avx2.hpp); the remainder of the block below
      if (options_.explicit_simd) {
        constexpr bool dissipative = Law::is_dissipative;
        const auto sums =
            detail::linear_pairs_avx2<remaps_positions, dissipative, Track, DashpotFull>(
                x, v, radius, first + begin, second + begin, end - begin, frame.l,
                frame.inverse_l, frame.rate, frame.length_rate, law.normal_stiffness,
                dissipative ? law.normal_damping : 0.0, limit, row_force);
        dashpot = sums.dashpot;
        box_power = sums.box;
        excessive = int(sums.excessive);
        start = begin + sums.pairs;
      }
    }
#endif
    // the loop writes only the pair fields, which nothing in it reads
#if GRANUM_PAIR_SIMD
#pragma omp simd reduction(+ : dashpot, box_power) reduction(| : excessive)
#else
    GRANUM_IVDEP
#endif
    for (std::size_t k = start; k < end; ++k) {
      const std::size_t i = first[k], j = second[k];
      auto g = nearest_pair_geometry<S, D>(x, i, j, frame.l, frame.inverse_l, radius[i], radius[j]);
      excessive |= int(g.overlap > limit * g.contact_distance);
      const S on = g.touching ? S(1) : S(0);
      g.overlap = g.touching ? g.overlap : S(0);
      const auto r = respond<Track, DashpotFull>(law, g, v, i, j, frame, radius[i], radius[j]);
      const S f = on * r.force;
      for (int a = 0; a < D; ++a) row_force[(k - begin) * D + a] = f * g.normal[a];
      if constexpr (Track) {
        const double dashpot_k = double(on * r.dashpot_force) * double(r.overlap_rate);
        const double box_k = -double(on * r.box_force) * double(r.affine_velocity);
#if GRANUM_PAIR_SIMD
        dashpot += dashpot_k;
        box_power += box_k;
#else
        pair_dashpot[k - begin] = dashpot_k;
        pair_box[k - begin] = box_k;
#endif
      }
    }
#if !GRANUM_PAIR_SIMD
    if constexpr (Track) {
      for (std::size_t k = 0; k < end - begin; ++k) {
        dashpot += pair_dashpot[k];
        box_power += pair_box[k];
      }
    }
#endif
    block_flows_[b].dashpot = dashpot;
    block_flows_[b].box = box_power;
    block_flows_[b].excessive = excessive != 0;
  }
#endif

  /// Pass 2 on particle block b of partition q: F_i = the sums of partitions 0 … q added in
  /// partition order (a later partition adds nothing to i), then background friction. It clears
  /// its own partition's sums, which the next pass 1 starts from; an earlier partition c's sums of
  /// i are only read here and cleared by c's next pass 1, so that a line the pass of c wrote comes
  /// to this thread once and goes back once.
  template <bool Track, bool AffineFriction>
  void particle_pass(particles_type& p, std::size_t b, const detail::particle_blocks& layout) {
    using S = scalar_type;
    constexpr int D = dimension;
    const std::size_t own = layout.partition_of(b);
    const std::size_t begin = layout.begin(b), end = layout.end(b);
    S* __restrict force = p.forces().data()->data();
    const S* first_partial = partial_force_[0].data();
    S* own_partial = partial_force_[own].data();
    double background = 0;
    for (std::size_t i = begin; i < end; ++i) {
      S sum[D];
      for (int a = 0; a < D; ++a) sum[a] = first_partial[i * D + a];
      for (std::size_t c = 1; c <= own; ++c) {
        const S* partial = partial_force_[c].data() + i * D;
        for (int a = 0; a < D; ++a) sum[a] += partial[a];
      }
      for (int a = 0; a < D; ++a) own_partial[i * D + a] = S(0);
      if constexpr (Damping::enabled) {
        const S gamma = damping_.coefficient;
        const S* vi = p.velocities()[i].data();
        S relative[D];
        for (int a = 0; a < D; ++a) relative[a] = vi[a];
        if constexpr (AffineFriction) {
          // absolute frame under the affine drive: +ε̇ x; affine frame under images-only: −ε̇ x
          const double sign = remaps_positions ? 1.0 : -1.0;
          const vec<double, D> xi = box_.wrap(p.positions()[i]);
          for (int a = 0; a < D; ++a)
            relative[a] += S(detail::rounded(sign * box_.strain_rate()[a] * xi[a]));
        }
        double power = 0;
        for (int a = 0; a < D; ++a) {
          sum[a] -= detail::rounded(gamma * relative[a]);
          power += double(detail::rounded(gamma * vi[a] * relative[a]));
        }
        if constexpr (Track) background += power;
      }
      for (int a = 0; a < D; ++a) force[i * D + a] = sum[a];
    }
    block_flows_[b].background = background;
  }

  template <bool Track, bool DashpotFull, bool AffineFriction, class After>
  void evaluate(particles_type& p, After& after, bool buffers_ready, bool last_in_region) {
    const std::size_t n = p.size();
    const detail::particle_blocks layout = blocks_for(n);
    const std::size_t blocks = layout.count(), partitions = layout.partitions;
    if (!buffers_ready)
      errors_.single([&] {
        if (!buffers_fit(n)) resize_buffers(n);
      });
    // pass 1 by partition, scattered into the partition's own sums (zero here: resize_buffers
    // sets them, each particle pass clears them): the blocks whose pairs stay inside the
    // partition, then those with a pair reaching beyond it, each in order (overlapped_step's
    // order)
    auto partition = [&](std::size_t c) {
      partition_pass<Track, DashpotFull>(p, layout, c, false);
      partition_pass<Track, DashpotFull>(p, layout, c, true);
    };
    auto finish = [&](std::size_t b) {
      particle_pass<Track, AffineFriction>(p, b, layout);
      after(b, layout.begin(b), layout.end(b));
    };
    if (detail::team_size() == 1) {
      for (std::size_t c = 0; c < partitions; ++c) partition(c);
      for (std::size_t b = 0; b < blocks; ++b) finish(b);
    } else {
      detail::for_blocks(partitions, partition);
      // the last call of a region needs no barrier after it: the region's end waits
      last_in_region ? detail::for_blocks_nowait(blocks, finish)
                     : detail::for_blocks(blocks, finish);
    }
    // the last call of a region (step_collective's) leaves the sum to close_step, after it
    if (!last_in_region)
      errors_.single([&] {
        sum_flows<Track>();
        flows_pending_ = false;
      });
  }

  /// The flows of the last evaluation from the blocks' sums, in block order.
  template <bool Track>
  void sum_flows() noexcept {
    energy_flows flows;
    bool excessive = false;
    for (const block_sums& b : block_flows_) {
      flows.dashpot += b.dashpot;
      flows.box += b.box;
      flows.background += b.background;
      excessive = excessive || b.excessive;
    }
    if constexpr (!Track) flows = energy_flows{};
    flows.excessive_overlap = excessive;
    flows_ = flows;
  }

#if GRANUM_VECTOR_PAIRS
  /// One particle block's sums in the statics' pass (see static_forces), on a cache line of its
  /// own (the threads write theirs at once).
  struct alignas(64) static_block {
    double energy = 0, compensation = 0, force_sum = 0, virial = 0, relative_overlap = 0;
    std::size_t contacts = 0;
  };
  /// A partition's chunk fields in the statics' pass: f_k n_k and φ_k of one block's pairs.
  struct static_scratch {
    std::vector<double> force, energy;
  };

  /// The statics' pair pass on block b (Forces: f n scattered into `force`; Energy: φ summed).
  template <bool Forces, bool Energy>
  void static_pair_pass(const particles_type& p, std::size_t b, double* __restrict force,
                        static_scratch& scratch, static_block& sums) const {
    using S = scalar_type;
    constexpr int D = dimension;
    const auto& table = pairs();
    const std::size_t n = p.size();
    const auto [begin, end] = block_pairs(n, b);
    const double* __restrict x = p.positions().data()->data();
    const S* __restrict radius = p.radii().data();
    const std::uint32_t* __restrict first = table.first();
    const std::uint32_t* __restrict second = table.second();
    double* __restrict pair_force = scratch.force.data();
    double* __restrict pair_energy = scratch.energy.data();
    const pair_frame frame = this->frame();
    const Law law = law_;
    double force_sum = 0, virial = 0, relative = 0;
    int touching = 0;
    std::size_t start = begin;
#if GRANUM_PAIR_AVX2 && GRANUM_PAIR_SIMD
    if constexpr (avx2_pairs) {
      // the seed's case in AVX2 (detail/pair_avx2.hpp); the remainder of the block below
      if (options_.explicit_simd) {
        const auto avx2 = detail::linear_static_pairs_avx2<Forces, Energy>(
            x, radius, first + begin, second + begin, end - begin, frame.l, frame.inverse_l,
            law.normal_stiffness, pair_force, pair_energy);
        force_sum = avx2.force_sum;
        virial = avx2.virial;
        relative = avx2.relative_overlap;
        touching = int(avx2.touching);
        start = begin + avx2.pairs;
      }
    }
#endif
#if GRANUM_PAIR_SIMD
#pragma omp simd reduction(+ : force_sum, virial, touching) reduction(max : relative)
#else
    GRANUM_IVDEP
#endif
    for (std::size_t k = start; k < end; ++k) {
      const std::size_t i = first[k], j = second[k];
      const auto g = nearest_pair_geometry<double, D>(x, i, j, frame.l, frame.inverse_l,
                                                      double(radius[i]), double(radius[j]));
      const double on = g.touching ? 1.0 : 0.0;
      // a pair apart is given the law at zero overlap, times 0
      const contact::normal_contact<S> c{S(g.touching ? g.overlap : 0.0), S(0), radius[i],
                                         radius[j]};
      if constexpr (Forces) {
        const double f = on * double(law.elastic_force(c));
        for (int a = 0; a < D; ++a) pair_force[(k - begin) * D + a] = f * g.normal[a];
        force_sum += f;
        virial += f * g.distance;
        touching += g.touching;
        relative = std::max(relative, on * (g.overlap / g.contact_distance));
      }
      if constexpr (Energy) pair_energy[k - begin] = on * double(law.energy(c));
    }
    if constexpr (Forces) scatter_rows(b, n, begin, pair_force, force);
    double energy = 0, compensation = 0;
    if constexpr (Energy)
      for (std::size_t k = begin; k < end; ++k)
        detail::add_compensated(energy, compensation, pair_energy[k - begin]);
    sums = {energy, compensation, force_sum, virial, relative, std::size_t(touching)};
  }

  template <bool Forces, bool Energy>
  void static_evaluation(const particles_type& p, double* force, static_sums& out) {
    const std::size_t n = p.size();
    const detail::particle_blocks layout = blocks_for(n);
    const std::size_t blocks = layout.count(), partitions = layout.partitions;
    // buffers: each partition's scratch holds the largest block's pairs
    const std::size_t largest = largest_block_pairs(n);
    static_scratch_.resize(partitions);
    for (auto& scratch : static_scratch_) {
      if (scratch.force.size() < largest * dimension) scratch.force.resize(largest * dimension);
      if (scratch.energy.size() < largest) scratch.energy.resize(largest);
    }
    static_blocks_.assign(blocks, static_block{});
    if constexpr (Forces) {
      // each partition's sums, zero between evaluations (finish clears what it reads)
      const std::size_t size = n * std::size_t(dimension);
      if (static_partial_.size() != partitions || static_partial_.front().size() != size)
        static_partial_.assign(partitions, std::vector<double>(size, 0.0));
    }
    auto partition = [&](std::size_t c) {
      double* target = nullptr;
      if constexpr (Forces) target = static_partial_[c].data();
      for (std::size_t b = c * layout.per_partition; b < (c + 1) * layout.per_partition; ++b)
        static_pair_pass<Forces, Energy>(p, b, target, static_scratch_[c], static_blocks_[b]);
    };
    auto finish = [&](std::size_t b) {
      const std::size_t begin = layout.begin(b) * dimension;
      const std::size_t end = layout.end(b) * dimension;
      double* __restrict first = static_partial_[0].data();
      for (std::size_t m = begin; m < end; ++m) force[m] = first[m];
      std::fill(first + begin, first + end, 0.0);
      for (std::size_t c = 1; c < partitions; ++c) {
        double* __restrict partial = static_partial_[c].data();
        for (std::size_t m = begin; m < end; ++m) force[m] += partial[m];
        std::fill(partial + begin, partial + end, 0.0);
      }
    };
    detail::parallel_region(threads_for(n), [&] {
      if (detail::team_size() == 1) {
        for (std::size_t c = 0; c < partitions; ++c) partition(c);
        if constexpr (Forces)
          for (std::size_t b = 0; b < blocks; ++b) finish(b);
      } else {
        detail::for_blocks(partitions, partition);
        if constexpr (Forces) detail::for_blocks(blocks, finish);
      }
    });
    double compensation = 0;
    for (const static_block& s : static_blocks_) {
      if constexpr (Energy) {
        detail::add_compensated(out.energy, compensation, s.energy);
        compensation += s.compensation;
      }
      out.force_sum += s.force_sum;
      out.virial += s.virial;
      out.relative_overlap = std::max(out.relative_overlap, s.relative_overlap);
      out.contacts += s.contacts;
    }
    out.energy += compensation;
  }
#endif

  /// Scatters block b's pair forces f_k n_k (row order from pair `begin` of the table, D per
  /// pair) into force: + onto the first particle, − onto the second. Row by row: a particle's
  /// row is summed in registers and added to it once, so that only the second particles' forces
  /// are read and written per pair.
  template <class S>
  GRANUM_ALIGNED_LOOPS void scatter_rows(std::size_t b, std::size_t n, std::size_t begin, const S* __restrict pair_force,
                    S* __restrict force) const noexcept {
    constexpr int D = dimension;
    const std::uint32_t* __restrict rows = pairs().row_offsets().data();
    const std::uint32_t* __restrict second = pairs().second();
    const detail::particle_blocks layout = blocks_for(n);
    const std::size_t last = layout.end(b);
#if GRANUM_PAIR_AVX2
    if constexpr (D == 2 && std::is_same_v<S, double>) {
      // a particle's two components as one vector (the compiler keeps them scalar)
      for (std::size_t i = layout.begin(b); i < last; ++i) {
        __m128d sum = _mm_setzero_pd();
        for (std::size_t k = rows[i]; k < rows[i + 1]; ++k) {
          const __m128d fk = _mm_loadu_pd(pair_force + (k - begin) * 2);
          double* force_j = force + std::size_t(second[k]) * 2;
          sum = _mm_add_pd(sum, fk);
          _mm_storeu_pd(force_j, _mm_sub_pd(_mm_loadu_pd(force_j), fk));
        }
        _mm_storeu_pd(force + i * 2, _mm_add_pd(_mm_loadu_pd(force + i * 2), sum));
      }
      return;
    }
#endif
    for (std::size_t i = layout.begin(b); i < last; ++i) {
      S sum[D] = {};
      for (std::size_t k = rows[i]; k < rows[i + 1]; ++k) {
        // through a pointer to j's D-vector: adjacent components to the compiler, which then
        // loads and stores the vector at once
        S* __restrict force_j = force + std::size_t(second[k]) * D;
        const S* fk = pair_force + (k - begin) * D;
        for (int a = 0; a < D; ++a) sum[a] += fk[a];
        for (int a = 0; a < D; ++a) force_j[a] -= fk[a];
      }
      for (int a = 0; a < D; ++a) force[i * D + a] += sum[a];
    }
  }

  /// The pairs [begin, end) of the table whose first particle is in block b (n particles).
  std::pair<std::size_t, std::size_t> block_pairs(std::size_t n, std::size_t b) const noexcept {
    return block_pairs(blocks_for(n), b);
  }
  std::pair<std::size_t, std::size_t> block_pairs(const detail::particle_blocks& layout,
                                                  std::size_t b) const noexcept {
    const std::uint32_t* rows = pairs().row_offsets().data();
    return {rows[layout.begin(b)], rows[layout.end(b)]};
  }

  /// The most pairs any particle block of the table (built for n particles) owns.
  std::size_t largest_block_pairs(std::size_t n) const {
    const detail::particle_blocks layout = blocks_for(n);
    std::size_t largest = 0;
    for (std::size_t b = 0; b < layout.count(); ++b) {
      const auto [begin, end] = block_pairs(layout, b);
      largest = std::max(largest, end - begin);
    }
    return largest;
  }

  /// Whether the kernel's buffers fit the pair table (built for n particles) and follow its last
  /// change: a list restored or rebuilt outside a step may need larger ones.
  bool buffers_fit(std::size_t n) const {
    if (list_changed_) return false;
    const detail::particle_blocks layout = blocks_for(n);
    const std::size_t blocks = layout.count();
    if (block_flows_.size() != blocks || crossing_.size() != blocks) return false;
    if (scratch_.size() != layout.partitions || partial_force_.size() != layout.partitions)
      return false;
    for (const auto& f : partial_force_)
      if (f.size() != n * std::size_t(dimension)) return false;
#if GRANUM_VECTOR_PAIRS
    const std::size_t largest = largest_block_pairs(n) * std::size_t(dimension);
    for (const auto& scratch : scratch_)
      if (scratch.force.size() < largest) return false;
#endif
    return true;
  }

  /// Sizes the kernel's buffers for the pair table (built for n particles), clears the
  /// partitions' sums and marks the blocks with a pair that reaches beyond their partition.
  void resize_buffers(std::size_t n) {
    const detail::particle_blocks layout = blocks_for(n);
    const std::size_t blocks = layout.count();
    scratch_.resize(layout.partitions);
#if GRANUM_VECTOR_PAIRS
    // each partition's scratch holds the largest block's pairs: it stays in the cache between
    // pair_forces and the scatter, and no field of all pairs goes through memory
    const std::size_t largest = largest_block_pairs(n);
    for (auto& scratch : scratch_) {
      scratch.force.resize(largest * std::size_t(dimension));
#if !GRANUM_PAIR_SIMD
      scratch.dashpot.resize(largest);
      scratch.box.resize(largest);
#endif
    }
#endif
    partial_force_.resize(layout.partitions);
    for (auto& f : partial_force_) f.assign(n * std::size_t(dimension), scalar_type(0));
    block_flows_.assign(blocks, {});
    crossing_.assign(blocks, 0);
    outbound_.resize(layout.partitions);
    const std::uint32_t* second = pairs().second();
    for (std::size_t c = 0; c < layout.partitions; ++c) {
      auto& out = outbound_[c];
      out.clear();
      const std::size_t end = layout.start(c + 1);
      const std::size_t pairs_begin = block_pairs(layout, c * layout.per_partition).first;
      const std::size_t pairs_end = block_pairs(layout, (c + 1) * layout.per_partition - 1).second;
      for (std::size_t k = pairs_begin; k < pairs_end; ++k)
        if (second[k] >= end) out.push_back(second[k]);
      std::sort(out.begin(), out.end());
      out.erase(std::unique(out.begin(), out.end()), out.end());
    }
    if constexpr (checks_skin) {
      // a search that updates every step keeps all blocks in order (the overlapped step needs a
      // list that holds for many steps)
      for (std::size_t b = 0; b < blocks; ++b) {
        const std::size_t end = layout.start(layout.partition_of(b) + 1);
        const auto [first_pair, last_pair] = block_pairs(layout, b);
        for (std::size_t k = first_pair; k < last_pair && !crossing_[b]; ++k)
          crossing_[b] = second[k] >= end;
      }
    }
    list_changed_ = false;
  }

  Law law_;
  Boundary box_;
  Search search_;
  Damping damping_;
  system_options options_;
  std::size_t prepared_for_ = 0;
  energy_flows flows_{}, previous_flows_{};
  energy_ledger ledger_{};
  detail::collective_error errors_;
  // shared state of the collective calls
  vec<double, dimension> ratio_ = vec<double, dimension>::Ones();
  double allowed_ = 0;
  bool rebuild_ = false;
  bool flows_pending_ = false;  // a step_collective's flows, summed by close_step
  std::vector<detail::own_line<bool>> moved_;  // per block: a particle moved beyond the skin
  // per block: a pair reaches beyond the block's partition (resize_buffers)
  std::vector<std::uint8_t> crossing_;
  std::vector<std::vector<std::uint32_t>>
      outbound_;              // per partition: the particles beyond it its pairs reach
  bool list_changed_ = true;  // since resize_buffers
  // the overlapped step's progress: per member, the last step whose drift and whose pass 1 it
  // finished (copies start afresh)
  struct alignas(64) member_progress {
    std::atomic<std::uint64_t> drifted{0};
    alignas(64) std::atomic<std::uint64_t> paired{0};
    member_progress() = default;
    member_progress(const member_progress&) noexcept {}
    member_progress& operator=(const member_progress&) noexcept {
      drifted.store(0, std::memory_order_relaxed);
      paired.store(0, std::memory_order_relaxed);
      return *this;
    }
  };
  std::vector<member_progress> progress_;
  std::uint64_t step_number_ = 0;       // steps begun (begin_step)
  std::uint64_t overlapped_steps_ = 0;  // of them, run without barriers (member 0 counts)
  std::vector<pair_scratch> scratch_;  // one per partition
  std::vector<std::vector<scalar_type>> partial_force_;  // one per partition, zero between passes
  // each block's flows, on a cache line of its own: the threads write theirs at once
  struct alignas(64) block_sums {
    double dashpot = 0, box = 0, background = 0;
    bool excessive = false;
  };
  std::vector<block_sums> block_flows_;
#if GRANUM_VECTOR_PAIRS
  // the statics' pass (static_forces)
  std::vector<static_scratch> static_scratch_;  // one per partition
  std::vector<std::vector<double>> static_partial_;  // one per partition, zero between passes
  std::vector<static_block> static_blocks_;
#endif
};

}  // namespace granum
