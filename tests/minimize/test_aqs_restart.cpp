// Exact restart of the quasi-static path: a run_cycles(quasi_static{...}) run stopped between
// strain steps (its last observer writes a checkpoint file of the system and the run_state, and
// stops it), restored into a freshly constructed system and resumed from the restored run_state,
// takes the remaining strain steps to the same bits as the run that was never stopped: every
// step's energy and residual, the final positions and forces.
//
// The recall of the cycles (quasi_static::recall_cycles): on a cycle that repeats the first, the
// steps after the first cycle start from the last cycle's minima and end where the cold steps
// end; a protocol whose boxes do not repeat never recalls; and a run that recalls resumes from
// save_run_state / load_run_state to the same bits.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <granum/io/checkpoint.hpp>
#include <granum/run/checkpoint.hpp>
#include <granum/run/cycles.hpp>

#include "support.hpp"

namespace granum_test_aqs_restart {

namespace {
using namespace granum;
namespace gm = granum::minimize;

struct step_record {
  std::size_t step;
  double energy, residual;
};

bool same_bits(const std::vector<vec<double, 2>>& a, const std::vector<vec<double, 2>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

/// Pure shear of the one-sided cosine, `steps` strain steps per cycle (one protocol time unit
/// each), undamped.
template <int D = 2>
auto cyclic_system(const vec<double, D>& lengths, std::size_t steps, double amplitude) {
  using protocol = boundary::pure_shear<D, boundary::one_sided_cosine>;
  return granum::particle_system(
      contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
      boundary::periodic_box<D, protocol>(protocol(lengths, {amplitude, 0.5 * double(steps)})),
      neighbor::verlet_list<D>{});
}

struct recall_record {
  bool recalled;
  double distance, energy, residual;
  std::size_t iterations;
};

template <class System, int D = 2>
std::vector<recall_record> recall_run(System sys, particles<double, D> p, std::size_t steps,
                                      std::size_t cycles, bool recall) {
  quasi_static<gm::any_minimizer> aqs{steps, gm::make_minimizer("fire"),
                                      gm::convergence::relative(1e-10)};
  aqs.recall_cycles = recall;
  std::vector<recall_record> out;
  const auto result =
      run_cycles(aqs, sys, p, cycles, [&](const auto&, const auto&, const step_info& info) {
        out.push_back({info.recalled, info.cycle_distance, info.relaxation->energy,
                       info.relaxation->residual, info.relaxation->iterations});
      });
  REQUIRE(result.status == run_status::completed);
  return out;
}
}  // namespace

TEST_CASE("recalled cycles: a repeating cycle's steps start from the last cycle's minima") {
  auto s = testing::random_disks<2>(120, 0.88, 31);
  {
    auto relax = testing::periodic_system<2>(s.lengths);
    REQUIRE(gm::minimize(relax, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  }
  const std::size_t steps = 8, cycles = 3;
  const auto on = recall_run(cyclic_system(s.lengths, steps, 1e-5), s.p, steps, cycles, true);
  const auto off = recall_run(cyclic_system(s.lengths, steps, 1e-5), s.p, steps, cycles, false);
  REQUIRE(on.size() == steps * cycles + 1);
  REQUIRE(off.size() == on.size());
  std::size_t iterations_on = 0, iterations_off = 0;
  for (std::size_t k = 0; k < on.size(); ++k) {
    CAPTURE(k);
    // the first cycle keeps the minima; the second returns to them (step 8 to step 0's: the
    // steps are elastic), and from the third on every step starts from its phase's minimum of
    // the cycle before (step 9 may not: step 0 came from the packing's own relaxation, and a
    // pair at the edge of contact can count in one of the two minima and not in the other)
    if (k <= steps) CHECK(!on[k].recalled);
    if (k > 2 * steps) CHECK(on[k].recalled);
    CHECK(std::isnan(on[k].distance) == (k < steps));
    if (k >= steps) CHECK(on[k].distance <= 1e-8);
    if (on[k].recalled) CHECK(on[k].iterations <= 10);
    CHECK(on[k].residual <= 1e-10);
    // the cold steps reach the same minima (elastic steps: the energy to the tolerance's square)
    CHECK(on[k].energy == doctest::Approx(off[k].energy).epsilon(1e-12));
    CHECK(!off[k].recalled);
    CHECK(std::isnan(off[k].distance));
    iterations_on += on[k].iterations;
    iterations_off += off[k].iterations;
  }
  MESSAGE("FIRE iterations over 3 cycles: recalled " << iterations_on << ", cold "
                                                     << iterations_off);
  CHECK(iterations_on < iterations_off / 2);

  // a ramp's boxes never repeat: nothing is recalled, though phases are kept
  using ramp = boundary::pure_shear<2, boundary::linear_ramp>;
  auto ramped = granum::particle_system(
      contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
      boundary::periodic_box<2, ramp>(ramp(s.lengths, {1e-5, double(steps)})),
      neighbor::verlet_list<2>{});
  for (const auto& r : recall_run(ramped, s.p, steps, 2, true)) CHECK(!r.recalled);

  quasi_static<gm::any_minimizer> bad{steps, gm::make_minimizer("fire"),
                                      gm::convergence::relative(1e-10)};
  bad.recall_distance = -1;
  auto sys = cyclic_system(s.lengths, steps, 1e-5);
  auto q = s.p;
  CHECK_THROWS_WITH_AS(run_cycles(bad, sys, q, 1), doctest::Contains("recall distance"),
                       invalid_input);
}

TEST_CASE("recalled cycles in 3D: the third cycle's steps from the second's minima") {
  auto s = testing::random_disks<3>(150, 0.67, 127);
  {
    auto relax = testing::periodic_system<3>(s.lengths);
    REQUIRE(gm::minimize(relax, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  }
  const std::size_t steps = 6, cycles = 3;
  const auto on = recall_run(cyclic_system<3>(s.lengths, steps, 1e-5), s.p, steps, cycles, true);
  const auto off = recall_run(cyclic_system<3>(s.lengths, steps, 1e-5), s.p, steps, cycles, false);
  REQUIRE(on.size() == steps * cycles + 1);
  for (std::size_t k = 0; k < on.size(); ++k) {
    CAPTURE(k);
    if (k <= steps) CHECK(!on[k].recalled);
    if (k > 2 * steps) CHECK(on[k].recalled);
    CHECK(on[k].residual <= 1e-10);
    CHECK(on[k].energy == doctest::Approx(off[k].energy).epsilon(1e-12));
  }
}

TEST_CASE("a run that recalls its cycles resumes from its checkpoint to the same bits") {
  auto s = testing::random_disks<2>(120, 0.88, 31);
  {
    auto relax = testing::periodic_system<2>(s.lengths);
    REQUIRE(gm::minimize(relax, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  }
  const std::size_t steps = 8, cycles = 3, stop_after = 12;
  const quasi_static<gm::any_minimizer> aqs{steps, gm::make_minimizer("fire"),
                                            gm::convergence::relative(1e-10)};
  std::vector<step_record> whole_steps, resumed_steps;
  auto record = [](std::vector<step_record>& into) {
    return [&into](const auto&, const auto&, const step_info& info) {
      into.push_back({info.step, info.relaxation->energy, info.relaxation->residual});
    };
  };
  auto p = s.p;
  auto whole = cyclic_system(s.lengths, steps, 1e-5);
  REQUIRE(run_cycles(aqs, whole, p, cycles, record(whole_steps)).status == run_status::completed);

  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("granum-aqs-recall-" + std::to_string(::getpid()) + ".bin");
  auto q = s.p;
  auto first = cyclic_system(s.lengths, steps, 1e-5);
  run_state state;
  auto checkpoint = [&](const auto& sys, const auto& particles, const step_info& info) {
    if (info.step < stop_after) return observer_action::proceed;
    io::checkpoint c;
    io::save_system(c, sys, particles);
    save_run_state(c, state);
    c.save(file.string());
    return observer_action::stop;
  };
  run_cycles(aqs, first, q, cycles, state, checkpoint);
  REQUIRE(!state.minima.empty());

  const auto c = io::checkpoint::load(file.string());
  auto resumed = cyclic_system(s.lengths, steps, 1e-5);
  particles<double, 2> r;
  io::restore_system(c, resumed, r);
  run_state restored = load_run_state(c);
  CHECK(restored.minima.positions == state.minima.positions);
  CHECK(restored.minima.repeated == state.minima.repeated);
  std::size_t recalled = 0;
  auto count = [&](const auto&, const auto&, const step_info& info) { recalled += info.recalled; };
  REQUIRE(run_cycles(aqs, resumed, r, cycles, restored, record(resumed_steps), count).status ==
          run_status::completed);
  CHECK(recalled > 0);
  REQUIRE(resumed_steps.size() == steps * cycles - stop_after);
  for (std::size_t i = 0; i < resumed_steps.size(); ++i) {
    const auto& expected = whole_steps[stop_after + 1 + i];
    CHECK(resumed_steps[i].step == expected.step);
    CHECK(std::memcmp(&resumed_steps[i].energy, &expected.energy, sizeof(double)) == 0);
    CHECK(std::memcmp(&resumed_steps[i].residual, &expected.residual, sizeof(double)) == 0);
  }
  CHECK(same_bits(r.positions(), p.positions()));
  std::filesystem::remove(file);
}

TEST_CASE("an AQS run resumed from a checkpoint between strain steps ends bit-identical") {
  const auto s = testing::random_disks<2>(80, 0.87, 23);
  const std::size_t steps_per_cycle = 8;
  // statics: protocol time is one unit per strain step; the one-sided cosine reverses at step 4
  using protocol = boundary::pure_shear<2, boundary::one_sided_cosine>;
  auto make = [&] {
    return granum::particle_system(
        contact::linear_spring_dashpot<double>(testing::stiffness, 0.2938),
        boundary::periodic_box<2, protocol>(
            protocol(s.lengths, {0.02, 0.5 * double(steps_per_cycle)})),
        neighbor::verlet_list<2>{}, damping::background_friction<double>(0.0294));
  };
  const auto criteria = gm::convergence::relative(1e-9);
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("granum-aqs-" + std::to_string(::getpid()) + ".bin");
  // fire2 stopped before the reversal, the trust region at it
  for (const auto& run :
       {std::pair{"fire2", std::size_t(3)}, std::pair{"trust-region", std::size_t(4)}}) {
    const char* name = run.first;
    const std::size_t stop_after = run.second;
    const quasi_static<gm::any_minimizer> statics{steps_per_cycle, gm::make_minimizer(name),
                                                  criteria};
    CAPTURE(name);
    CAPTURE(stop_after);
    std::vector<step_record> whole_steps;
    auto record = [](std::vector<step_record>& into) {
      return [&into](const auto&, const auto&, const step_info& info) {
        into.push_back({info.step, info.relaxation->energy, info.relaxation->residual});
      };
    };
    auto p = s.p;
    auto whole = make();
    REQUIRE(run_cycles(statics, whole, p, 1, record(whole_steps)).status ==
            run_status::completed);

    auto q = s.p;
    auto first = make();
    run_state state;
    auto checkpoint = [&](const auto& sys, const auto& particles, const step_info& info) {
      if (info.step < stop_after) return observer_action::proceed;
      io::checkpoint c;
      io::save_system(c, sys, particles);
      c.put_array<std::uint64_t>("run.state", {std::uint64_t(state.phase), state.step,
                                               state.cycle, state.samples});
      c.put_value<double>("run.start_time", state.start_time);
      c.save(file.string());
      return observer_action::stop;
    };
    run_cycles(statics, first, q, 1, state, checkpoint);

    const auto c = io::checkpoint::load(file.string());
    auto resumed = make();
    particles<double, 2> r;
    io::restore_system(c, resumed, r);
    const auto counters = c.array<std::uint64_t>("run.state", 4);
    run_state restored;
    restored.phase = run_phase(counters[0]);
    restored.step = counters[1];
    restored.cycle = counters[2];
    restored.samples = counters[3];
    restored.start_time = c.value<double>("run.start_time");
    CHECK(restored.phase == run_phase::cycling);
    CHECK(restored.step == stop_after);
    std::vector<step_record> resumed_steps;
    const auto result = run_cycles(statics, resumed, r, 1, restored, record(resumed_steps));
    CHECK(result.status == run_status::completed);
    REQUIRE(resumed_steps.size() == steps_per_cycle - stop_after);
    for (std::size_t i = 0; i < resumed_steps.size(); ++i) {
      const auto& expected = whole_steps[stop_after + 1 + i];
      CHECK(resumed_steps[i].step == expected.step);
      CHECK(std::memcmp(&resumed_steps[i].energy, &expected.energy, sizeof(double)) == 0);
      CHECK(std::memcmp(&resumed_steps[i].residual, &expected.residual, sizeof(double)) == 0);
    }
    CHECK(r.ids() == p.ids());
    CHECK(same_bits(r.positions(), p.positions()));
    CHECK(same_bits(r.forces(), p.forces()));
    CHECK(resumed.boundary().time() == whole.boundary().time());
    // a state whose step is not where the box is (here one step ahead) is refused
    run_state ahead = restored;
    ahead.phase = run_phase::cycling;
    ahead.step = stop_after + 1;
    auto again = make();
    particles<double, 2> t;
    io::restore_system(c, again, t);
    CHECK_THROWS_WITH_AS(run_cycles(statics, again, t, 1, ahead),
                         doctest::Contains("needs the box at t = "), invalid_input);
  }
  std::filesystem::remove(file);
}

}  // namespace granum_test_aqs_restart
