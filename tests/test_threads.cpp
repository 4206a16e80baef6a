// Threads change nothing: the step (the box's move, then one parallel region: kick, drift, list,
// forces, kick) gives bit-identical positions, velocities, forces and energy ledger for 1, 2 and 3
// threads, and so do the observers' contact sums (stress, fabric, E_pot), with background
// friction in every frame and both drives. Without OpenMP the thread option is accepted
// and the run is serial, with the same bits.
#include <doctest/doctest.h>

#include <cmath>
#include <tuple>

#include "support.hpp"

namespace granum_test_threads {

using namespace granum;

namespace {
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
    std::size_t differing = 0;
    for (std::size_t i = 0; i < serial.size(); ++i) {
      REQUIRE(serial.ids()[i] == threaded.ids()[i]);
      differing += serial.positions()[i] != threaded.positions()[i] ||
                   serial.velocities()[i] != threaded.velocities()[i] ||
                   serial.forces()[i] != threaded.forces()[i];
    }
    MESSAGE(threads << " threads vs 1 after 200 steps: " << differing << " of " << serial.size()
                    << " particles differ in any bit");
    CHECK(differing == 0);
    CHECK(threaded_ledger.dissipated_dashpot == serial_ledger.dissipated_dashpot);
    CHECK(threaded_ledger.dissipated_background == serial_ledger.dissipated_background);
    CHECK(threaded_ledger.work == serial_ledger.work);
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

TEST_CASE("threads engage only with enough particles per thread") {
  using sys_type = particle_system<contact::linear_spring_dashpot<double>,
                                   boundary::periodic_box<2>, neighbor::verlet_list<2>>;
  system_options o;
  o.threads = 4;
  const sys_type sys(contact::linear_spring_dashpot<double>(1e4),
                     boundary::periodic_box<2>({1.0, 1.0}), {}, {}, o);
  const std::size_t per = sys_type::min_particles_per_thread;
  CHECK(sys.threads_for(per - 1) == 1);
#ifdef _OPENMP
  CHECK(sys.threads_for(2 * per) == 2);
  CHECK(sys.threads_for(100 * per) == 4);
#else
  CHECK(sys.threads_for(100 * per) == 1);
#endif
}

}  // namespace granum_test_threads
