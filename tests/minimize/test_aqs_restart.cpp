// Exact restart of the quasi-static path: an AQS run stopped between strain steps (its observer
// writes a checkpoint and stops it), restored into a freshly constructed system and resumed through
// the driver's run_state, takes the remaining strain steps to the same bits as the run that was
// never stopped: every step's energy and residual, the final positions and forces.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <granum/io/checkpoint.hpp>
#include <granum/run/quasi_static.hpp>

#include "support.hpp"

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
  for (const char* name : {"fire2", "trust-region"}) {
    const auto solver = gm::make_minimizer(name);
    CAPTURE(name);
    const quasi_static<gm::any_minimizer> aqs{steps_per_cycle, solver, criteria};
    std::vector<step_record> whole_steps;
    auto record = [](std::vector<step_record>& steps) {
      return [&steps](const auto&, const auto&, const step_info& info) {
        steps.push_back({info.step, info.relaxation->energy, info.relaxation->residual});
      };
    };
    auto p = s.p;
    auto whole = make();
    const auto whole_result = run_cycles(aqs, whole, p, 1, record(whole_steps));
    REQUIRE(whole_result.status == run_status::completed);
    for (std::size_t stop_after : {3u, 4u}) {
      CAPTURE(stop_after);
      auto q = s.p;
      auto first = make();
      run_state state;
      run_cycles(aqs, first, q, 1, state,
                 [&](const auto& sys, const auto& particles, const step_info& info) {
                   if (info.step < stop_after) return observer_action::proceed;
                   io::checkpoint c;
                   io::save_system(c, sys, particles);
                   c.put_array<std::uint64_t>("aqs.counters", {state.step, state.cycle,
                                                               state.samples, state.iterations,
                                                               state.force_evaluations});
                   c.put_value<double>("aqs.start_time", state.start_time);
                   c.save(file.string());
                   return observer_action::stop;
                 });
      const auto c = io::checkpoint::load(file.string());
      auto resumed = make();
      particles<double, 2> r;
      io::restore_system(c, resumed, r);
      const auto counters = c.array<std::uint64_t>("aqs.counters", 5);
      run_state resume;
      resume.phase = run_phase::cycling;
      resume.step = counters[0];
      resume.cycle = counters[1];
      resume.samples = counters[2];
      resume.iterations = counters[3];
      resume.force_evaluations = counters[4];
      resume.start_time = c.value<double>("aqs.start_time");
      const run_state wrong = resume;
      std::vector<step_record> resumed_steps;
      const auto result = run_cycles(aqs, resumed, r, 1, resume, record(resumed_steps));
      CHECK(result.status == run_status::completed);
      CHECK(result.iterations == whole_result.iterations);
      CHECK(result.force_evaluations == whole_result.force_evaluations);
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
      // the box must be where the state's step left it, or the resume is refused
      run_state ahead = wrong;
      ahead.step += 1;
      auto again = make();
      particles<double, 2> t;
      io::restore_system(c, again, t);
      CHECK_THROWS_WITH_AS(run_cycles(aqs, again, t, 1, ahead),
                           doctest::Contains("needs the box at t = "), invalid_input);
    }
  }
  std::filesystem::remove(file);
}
