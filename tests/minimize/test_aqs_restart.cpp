// Exact restart of the quasi-static path: a run_cycles(quasi_static{...}) run stopped between
// strain steps (its last observer writes a checkpoint file of the system and the run_state, and
// stops it), restored into a freshly constructed system and resumed from the restored run_state,
// takes the remaining strain steps to the same bits as the run that was never stopped: every
// step's energy and residual, the final positions and forces.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <granum/io/checkpoint.hpp>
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
}  // namespace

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
