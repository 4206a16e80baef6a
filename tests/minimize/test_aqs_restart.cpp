// Exact restart of the quasi-static path: an AQS run stopped between strain steps (its observer
// writes a checkpoint and stops it), restored into a freshly constructed system and resumed with
// aqs_options::first_step and origin_time, takes the remaining strain steps to the same bits as
// the run that was never stopped: every step's energy and residual, the final positions and forces.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <granum/io/checkpoint.hpp>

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
  // fire2 stopped before the reversal, the trust region at it
  for (const auto& run :
       {std::pair{"fire2", std::size_t(3)}, std::pair{"trust-region", std::size_t(4)}}) {
    const char* name = run.first;
    const std::size_t stop_after = run.second;
    const auto solver = gm::make_minimizer(name);
    CAPTURE(name);
    CAPTURE(stop_after);
    std::vector<step_record> whole_steps;
    auto p = s.p;
    auto whole = make();
    const auto whole_result =
        gm::aqs(whole, p, steps_per_cycle, 1, solver, criteria,
                [&](const auto&, const auto&, std::size_t k, const gm::minimize_result& r) {
                  whole_steps.push_back({k, r.energy, r.residual});
                });
    REQUIRE(whole_result.status == run_status::completed);
    {
      auto q = s.p;
      auto first = make();
      gm::aqs(
          first, q, steps_per_cycle, 1, solver, criteria,
          [&](const auto& sys, const auto& particles, std::size_t k, const gm::minimize_result&) {
            if (k < stop_after) return observer_action::proceed;
            io::checkpoint c;
            io::save_system(c, sys, particles);
            c.put_value<std::uint64_t>("aqs.step", k);
            c.put_value<double>("aqs.origin_time", 0.0);
            c.save(file.string());
            return observer_action::stop;
          });
      const auto c = io::checkpoint::load(file.string());
      auto resumed = make();
      particles<double, 2> r;
      io::restore_system(c, resumed, r);
      gm::aqs_options resume;
      resume.first_step = std::size_t(c.value<std::uint64_t>("aqs.step")) + 1;
      resume.origin_time = c.value<double>("aqs.origin_time");
      std::vector<step_record> resumed_steps;
      const auto result = gm::aqs(
          resumed, r, steps_per_cycle, 1, solver, criteria,
          [&](const auto&, const auto&, std::size_t k, const gm::minimize_result& m) {
            resumed_steps.push_back({k, m.energy, m.residual});
          },
          resume);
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
      // the box must be where the resumed step says, or the resume is refused
      gm::aqs_options wrong = resume;
      wrong.first_step += 1;
      auto again = make();
      particles<double, 2> t;
      io::restore_system(c, again, t);
      CHECK_THROWS_WITH_AS(
          gm::aqs(again, t, steps_per_cycle, 1, solver, criteria, gm::no_aqs_observer{}, wrong),
          doctest::Contains("needs the box at t = "), invalid_input);
    }
  }
  std::filesystem::remove(file);
}
