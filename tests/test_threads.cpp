// Threads change nothing: the step (the box's move, then one parallel region: kick, drift, list,
// forces, kick) gives bit-identical positions, velocities, forces and energy ledger for 1, 2 and 3
// threads, and so do the observers' contact sums (stress, fabric, E_pot), with background
// friction in every frame and both drives. The explicit AVX2 pair loop (detail/pair_avx2.hpp)
// gives the compiler's loop's forces, flows and trajectories to rounding.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>
#include <tuple>
#include <vector>

#include "support.hpp"

namespace granum_test_threads {

using namespace granum;

namespace {
/// Particles of two runs (the same ids in the same order) whose position, velocity or force
/// differ in any bit; and the two ledgers equal to the bit.
template <class Particles>
std::size_t differing_particles(const Particles& a, const Particles& b) {
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a.ids()[i] == b.ids()[i]);
    differing += a.positions()[i] != b.positions()[i] || a.velocities()[i] != b.velocities()[i] ||
                 a.forces()[i] != b.forces()[i];
  }
  return differing;
}
void check_same_ledger(const energy_ledger& a, const energy_ledger& b) {
  CHECK(a.dissipated_dashpot == b.dissipated_dashpot);
  CHECK(a.dissipated_background == b.dissipated_background);
  CHECK(a.work == b.work);
}

/// The observers' contact sums of one run.
struct observed {
  mat<double, 2> stress;
  observe::fabric_measure<2> fabric;
  double potential;
};

template <class Drive>
void compare_threads(damping::reference_frame frame) {
  constexpr int D = 2;
  const int n = 96;  // 9216 disks: two threads of the force loop
  const double r0 = 5e-3;
  const auto start = testing::lattice_packing<double, D>(n, r0, 0.02, 0.1, 0.05, 0.05, 31);
  using shear = boundary::pure_shear<D, boundary::symmetric_sine>;
  const shear protocol(testing::cube<D>(n * 2 * r0 * 0.98), {0.01, 0.005});
  auto run = [&](int threads) {
    auto p = start;
    system_options o;
    o.threads = threads;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.05),
                                boundary::periodic_box<D, shear, Drive>(protocol),
                                neighbor::verlet_list<D>{},
                                damping::background_friction<double>(0.01, frame), o);
    const auto r = integrate_steps(velocity_verlet{}, sys, p, 1e-5, 200);
    REQUIRE(r.ok());
    // the observers' sums (reduce_contacts) at this thread count
    const observed seen{observe::stress(sys, p), observe::fabric(sys, p),
                        sys.potential_energy(p)};
    // against one serial pass in the table's order: the same contacts, sums equal to rounding
    mat<double, D> sigma = mat<double, D>::Zero();
    double energy = 0;
    std::size_t contacts = 0;
    sys.for_each_contact(p, [&](const auto& c) {
      sigma += c.force_vector() * c.branch.transpose();
      energy += c.energy;
      ++contacts;
    });
    sigma /= sys.boundary().volume();
    CHECK(seen.fabric.contacts == contacts);
    CHECK(std::abs(seen.potential - energy) <= 1e-12 * energy);
    CHECK((observe::stress(sys, p, false) - sigma).norm() <= 1e-12 * sigma.norm());
    return std::make_tuple(p, sys.ledger(), seen);
  };
  const auto [serial, serial_ledger, serial_seen] = run(1);
  CHECK(serial_seen.fabric.contacts > serial.size());
  for (int threads : {2, 3}) {
    const auto [threaded, threaded_ledger, threaded_seen] = run(threads);
    CHECK(threaded_seen.stress == serial_seen.stress);
    CHECK(threaded_seen.fabric.tensor == serial_seen.fabric.tensor);
    CHECK(threaded_seen.fabric.rattlers == serial_seen.fabric.rattlers);
    CHECK(threaded_seen.fabric.coordination_without_rattlers ==
          serial_seen.fabric.coordination_without_rattlers);
    CHECK(threaded_seen.potential == serial_seen.potential);
    const std::size_t differing = differing_particles(serial, threaded);
    MESSAGE(threads << " threads vs 1 after 200 steps: " << differing << " of " << serial.size()
                    << " particles differ in any bit");
    CHECK(differing == 0);
    check_same_ledger(threaded_ledger, serial_ledger);
  }
  CHECK(serial_ledger.dissipated_dashpot > 0);
  CHECK(serial_ledger.dissipated_background > 0);
}
}  // namespace

TEST_CASE("1, 2 and 3 threads give bit-identical trajectories, forces and energy ledgers") {
  compare_threads<boundary::affine_remap>(damping::reference_frame::affine);
  compare_threads<boundary::affine_remap>(damping::reference_frame::absolute);
  compare_threads<boundary::images_only>(damping::reference_frame::affine);
  compare_threads<boundary::images_only>(damping::reference_frame::absolute);
}

namespace {
/// One force evaluation and 50 steps with the explicit AVX2 pair loop and with the compiler's
/// (system_options::explicit_simd): forces, flows and trajectories equal to rounding.
template <class Drive, class Law>
void compare_pair_loops(const Law& law, dashpot_velocity dashpot, bool track) {
  constexpr int D = 2;
  const int n = 24;
  const double r0 = 5e-3;
  const auto start = testing::lattice_packing<double, D>(n, r0, 0.02, 0.1, 0.05, 0.05, 17);
  using shear = boundary::pure_shear<D, boundary::symmetric_sine>;
  const shear protocol(testing::cube<D>(n * 2 * r0 * 0.98), {0.01, 0.005});
  auto run = [&](bool simd, int steps) {
    auto p = start;
    system_options o;
    o.dashpot = dashpot;
    o.track_energy = track;
    o.explicit_simd = simd;
    granum::particle_system sys(law, boundary::periodic_box<D, shear, Drive>(protocol),
                                neighbor::verlet_list<D>{},
                                damping::background_friction<double>(0.01), o);
    static_assert(decltype(sys)::avx2_pairs == bool(GRANUM_PAIR_AVX2 && GRANUM_PAIR_SIMD &&
                                                    GRANUM_VECTOR_PAIRS));
    sys.prepare(p);
    sys.advance_to(0.001, p);  // the box at a strain rate: the affine terms are not zero
    sys.compute_forces(p);
    const energy_flows flows = sys.flows();
    const auto forces = p.forces();
    if (steps > 0) REQUIRE(integrate_steps(velocity_verlet{}, sys, p, 1e-5, steps).ok());
    return std::make_tuple(forces, flows, p);
  };
  for (int steps : {0, 50}) {
    const auto [f_simd, flows_simd, p_simd] = run(true, steps);
    const auto [f_plain, flows_plain, p_plain] = run(false, steps);
    double largest = 0, difference = 0;
    for (std::size_t i = 0; i < f_plain.size(); ++i) {
      largest = std::max(largest, f_plain[i].norm());
      difference = std::max(difference, (f_simd[i] - f_plain[i]).norm());
    }
    REQUIRE(largest > 0);
    CHECK(difference <= 1e-12 * largest);
    CHECK(flows_simd.excessive_overlap == flows_plain.excessive_overlap);
    if (track) {
      CHECK((flows_plain.dashpot > 0) == Law::is_dissipative);
      CHECK(flows_plain.box != 0);
      CHECK(std::abs(flows_simd.dashpot - flows_plain.dashpot) <=
            1e-10 * std::abs(flows_plain.dashpot));
      CHECK(std::abs(flows_simd.box - flows_plain.box) <= 1e-10 * std::abs(flows_plain.box));
    } else {
      CHECK(flows_simd.dashpot == 0);
      CHECK(flows_simd.box == 0);
    }
    double moved = 0;
    for (std::size_t i = 0; i < p_plain.size(); ++i) {
      REQUIRE(p_simd.ids()[i] == p_plain.ids()[i]);
      moved = std::max(moved, (p_simd.positions()[i] - p_plain.positions()[i]).norm());
    }
    CHECK(moved <= 1e-12 * r0);
  }
}
}  // namespace

TEST_CASE("the explicit AVX2 pair loop gives the compiler's forces, flows and trajectories, with and without the dashpot") {
  using sys_type = particle_system<contact::linear_spring_dashpot<double>,
                                   boundary::periodic_box<2>, neighbor::verlet_list<2>>;
  MESSAGE("explicit AVX2 pair loop in this build: " << std::string(sys_type::avx2_pairs ? "yes" : "no"));
  const contact::linear_spring_dashpot<double> law(1e4, 0.05);
  const contact::undamped<contact::linear_spring_dashpot<double>> undamped(law);
  for (bool track : {true, false}) {
    compare_pair_loops<boundary::affine_remap>(law, dashpot_velocity::full, track);
    compare_pair_loops<boundary::affine_remap>(law, dashpot_velocity::peculiar, track);
    compare_pair_loops<boundary::images_only>(law, dashpot_velocity::full, track);
    compare_pair_loops<boundary::affine_remap>(undamped, dashpot_velocity::full, track);
    compare_pair_loops<boundary::images_only>(undamped, dashpot_velocity::full, track);
  }
}

TEST_CASE("the explicit AVX2 pair loop reports an excessive overlap as the compiler's does") {
  for (bool simd : {true, false}) {
    // five pairs overlapping by δ = 0.012 = 0.6 (r_i + r_j): more than one vector of four
    particles<double, 2> p;
    for (int k = 0; k < 5; ++k) {
      p.add_with_density({0.500, 0.1 + 0.15 * k}, 0.01, 20.0);
      p.add_with_density({0.508, 0.1 + 0.15 * k}, 0.01, 20.0);
    }
    system_options o;
    o.explicit_simd = simd;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.05),
                                boundary::periodic_box<2>({1.0, 1.0}), neighbor::verlet_list<2>{},
                                damping::no_background_friction{}, o);
    sys.prepare(p);
    sys.compute_forces(p);
    CHECK(sys.flows().excessive_overlap);
    for (std::size_t i = 0; i < p.size(); ++i) {
      // k δ along x, the left disk of each pair (even id) pushed to −x
      const double sign = p.ids()[i] % 2 == 0 ? -1.0 : 1.0;
      CHECK(std::abs(p.forces()[i][0] - sign * 1e4 * 0.012) <= 1e-9);
      CHECK(std::abs(p.forces()[i][1]) <= 1e-9);
    }
  }
}

TEST_CASE(
    "members that wait only for what they read give one thread's bits, with rebuilds in the step") {
  // a team of no more members than partitions runs the step without barriers while the list
  // holds, and drops its pair pass when the skin check asks for a rebuild; a thin skin makes
  // the list rebuild every few steps, inside the step
  constexpr int D = 2;
  const int n = 96;  // 9216 disks
  const double r0 = 5e-3;
  const auto start = testing::lattice_packing<double, D>(n, r0, 0.02, 0.1, 0.05, 0.05, 41);
  using shear = boundary::pure_shear<D, boundary::symmetric_sine>;
  const shear protocol(testing::cube<D>(n * 2 * r0 * 0.98), {0.01, 0.005});
  neighbor::verlet_list_options list;
  list.skin_fraction = 0.05;
  auto run = [&](int threads, int partitions) {
    auto p = start;
    system_options o;
    o.threads = threads;
    o.force_partitions = partitions;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.05),
                                boundary::periodic_box<D, shear>(protocol),
                                neighbor::verlet_list<D>(list),
                                damping::background_friction<double>(0.01), o);
    REQUIRE(integrate_steps(velocity_verlet{}, sys, p, 1e-5, 100).ok());
    return std::make_tuple(p, sys.ledger(), sys.search().rebuild_count(), sys.overlapped_steps());
  };
  for (int partitions : {2, 3, 4}) {
    const auto [serial, serial_ledger, serial_builds, serial_overlapped] = run(1, partitions);
    CHECK(serial_overlapped == 0);
    MESSAGE(partitions << " partitions: " << serial_builds << " list builds in 100 steps");
    // steps that rebuild and steps that do not
    CHECK(serial_builds >= 10);
    CHECK(serial_builds <= 60);
    for (int threads = 2; threads <= partitions; ++threads) {
      const auto [threaded, threaded_ledger, threaded_builds, overlapped] =
          run(threads, partitions);
      CHECK(threaded_builds == serial_builds);
      // every step whose list held ran without barriers, every other rebuilt it (the first
      // build is prepare's)
      CHECK(overlapped == 100 - (threaded_builds - 1));
      CHECK(differing_particles(serial, threaded) == 0);
      check_same_ledger(threaded_ledger, serial_ledger);
    }
  }
}

TEST_CASE("the kernel's blocks cover the particles once, in partitions of equal length") {
  for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(100), std::size_t(600),
                        std::size_t(1000), std::size_t(9000), std::size_t(10007)}) {
    for (std::size_t partitions : {1, 2, 3, 4}) {
      const detail::particle_blocks blocks(n, partitions, 512);
      CAPTURE(n);
      CAPTURE(partitions);
      // as many partitions as asked, but none for fewer particles than a block
      CHECK(blocks.partitions == std::max<std::size_t>(1, std::min(partitions, (n + 511) / 512)));
      std::size_t next = 0;
      for (std::size_t b = 0; b < blocks.count(); ++b) {
        CHECK(blocks.begin(b) == next);
        CHECK(blocks.end(b) >= blocks.begin(b));
        CHECK(blocks.end(b) - blocks.begin(b) <= 512);
        next = blocks.end(b);
      }
      CHECK(next == n);
      if (n == 0) {
        CHECK(blocks.count() == 0);
        continue;
      }
      for (std::size_t c = 0; c < blocks.partitions; ++c) {
        CHECK(blocks.start(c) % 16 == 0);
        CHECK(blocks.begin(c * blocks.per_partition) == blocks.start(c));
        // the last partition holds the rest: fewer than 16 more per partition
        CHECK(blocks.start(c + 1) - blocks.start(c) <=
              n / blocks.partitions + 16 * blocks.partitions);
      }
    }
  }
}

TEST_CASE("threads engage only with enough particles per thread") {
  using sys_type = particle_system<contact::linear_spring_dashpot<double>,
                                   boundary::periodic_box<2>, neighbor::verlet_list<2>>;
  system_options o;
  o.threads = 4;
  const sys_type sys(contact::linear_spring_dashpot<double>(1e4),
                     boundary::periodic_box<2>({1.0, 1.0}), {}, {}, o);
  const std::size_t per = sys_type::min_particles_per_thread;
  CHECK(sys.threads_for(per - 1) == 1);
  CHECK(sys.threads_for(2 * per) == 2);
  CHECK(sys.threads_for(100 * per) == 4);
}

TEST_CASE("a thread team shares out every block once and its barriers order the phases") {
  // three members on any number of cores: regions back to back, then after pauses long enough
  // for the workers to fall asleep
  const std::size_t blocks = 1000;
  for (int round = 0; round < 300; ++round) {
    std::vector<int> written(blocks, 0), owner(blocks, -1);
    std::vector<long> seen(3, 0);
    std::atomic<int> singles{0};
    detail::collective_error errors;
    detail::parallel_region(3, [&] {
      CHECK(detail::in_parallel());
      const int me = detail::current_member.index;
      detail::for_blocks(blocks, [&](std::size_t b) {
        written[b] += 1;
        owner[b] = me;
      });
      // after the barrier every member sees all the blocks written
      long sum = 0;
      for (int w : written) sum += w;
      seen[std::size_t(me)] = sum;
      errors.single([&] { singles.fetch_add(1); });
      // a region inside a region runs on the enclosing team, collectively
      detail::parallel_region(2, [&] { detail::team_barrier(); });
    });
    CHECK(!detail::in_parallel());
    long once = 0;
    for (std::size_t b = 0; b < blocks; ++b) once += written[b] == 1;
    CHECK(once == long(blocks));
    // member k takes the run [k·blocks/3, (k+1)·blocks/3): 333, 333 and 334 blocks
    for (std::size_t b = 0; b < blocks; ++b) CHECK(owner[b] == (b < 333 ? 0 : b < 666 ? 1 : 2));
    for (long s : seen) CHECK(s == long(blocks));
    CHECK(singles.load() == 1);
    if (round % 100 == 99) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

TEST_CASE("an exception in a member of a team is rethrown after the region, and the team goes on") {
  std::atomic<int> finished{0};
  auto throwing = [&] {
    detail::team_barrier();
    if (detail::current_member.index == 1) throw std::runtime_error("member 1 failed");
    finished.fetch_add(1);
  };
  CHECK_THROWS_WITH_AS(detail::parallel_region(2, throwing), "member 1 failed", std::runtime_error);
  CHECK(finished.load() == 1);
  CHECK(!detail::in_parallel());
  std::vector<int> hit(64, 0);
  detail::parallel_region(2, [&] { detail::for_blocks(64, [&](std::size_t b) { hit[b] = 1; }); });
  for (int h : hit) CHECK(h == 1);
}

}  // namespace granum_test_threads
