// Bad input gets a clear error that names the problem.
#include <doctest/doctest.h>

#include <limits>

#include "support.hpp"

namespace granum_test_errors {

using namespace granum;

TEST_CASE("particles refuse non-positive or non-finite radius, density, mass") {
  particles<double, 2> p;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(p.add_with_density({0.1, 0.1}, -1e-3, 20.0), doctest::Contains("radius"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(p.add_with_density({0.1, 0.1}, 0.0, 20.0), doctest::Contains("radius"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(p.add_with_density({0.1, 0.1}, 1e-3, 0.0), doctest::Contains("density"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(p.add({0.1, nan}, 1e-3, 1.0), doctest::Contains("position"), invalid_input);
  CHECK_THROWS_WITH_AS(p.add({0.1, 0.1}, 1e-3, 1.0, {nan, 0.0}), doctest::Contains("velocity"),
                       invalid_input);
  CHECK(p.empty());
}

TEST_CASE("contact laws refuse non-positive stiffness and negative damping") {
  CHECK_THROWS_WITH_AS(contact::linear_spring_dashpot<double>(0.0, 0.1),
                       doctest::Contains("stiffness"), invalid_input);
  CHECK_THROWS_WITH_AS(contact::linear_spring_dashpot<double>(-1e4, 0.1),
                       doctest::Contains("stiffness"), invalid_input);
  CHECK_THROWS_WITH_AS(contact::linear_spring_dashpot<double>(1e4, -0.1),
                       doctest::Contains("damping"), invalid_input);
  CHECK_THROWS_WITH_AS(contact::hertz<float>(std::numeric_limits<float>::infinity()),
                       doctest::Contains("stiffness"), invalid_input);
  CHECK_THROWS_AS(damping::background_friction<double>(-0.1), invalid_input);
}

TEST_CASE("a time step at the stability limit is refused and names the limit") {
  particles<double, 2> p;
  p.add_with_density({0.1, 0.1}, 3.7e-3, 20.0);
  p.add_with_density({0.2, 0.1}, 3.7e-3, 20.0);
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.2938),
                              boundary::periodic_box<2>(vec<double, 2>{1.0, 1.0}),
                              neighbor::all_pairs{});
  const double m = p.masses()[0];
  const double limit = contact::stability_limit(1e4, contact::reduced_mass(m, m));
  CHECK_THROWS_WITH_AS(integrate_steps(velocity_verlet{}, sys, p, 1.01 * limit, 10),
                       doctest::Contains("stability limit"), invalid_input);
  CHECK_THROWS_AS(integrate_steps(velocity_verlet{}, sys, p, -1e-5, 10), invalid_input);
  // above t_c/10 but below the limit: runs, with a warning
  const auto r = integrate_steps(velocity_verlet{}, sys, p, 0.5 * limit, 10);
  CHECK(r.ok());
  REQUIRE(r.warnings.size() == 1);
  CHECK(r.warnings[0].find("t_c/10") != std::string::npos);
}

TEST_CASE("a particle outside the box is refused at preparation, with its id and the box") {
  particles<double, 2> p;
  p.add_with_density({0.1, 1.2}, 1e-2, 20.0);
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.0),
                              boundary::periodic_box<2>(vec<double, 2>{1.0, 1.0}),
                              neighbor::verlet_list<2>{});
  CHECK_THROWS_WITH_AS(sys.prepare(p), doctest::Contains("outside the box"), invalid_input);
}

TEST_CASE("non-finite or non-positive box lengths are refused") {
  const double inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(boundary::periodic_box<2>(vec<double, 2>{1.0, -1.0}),
                       doctest::Contains("box length"), invalid_input);
  CHECK_THROWS_AS(boundary::periodic_box<3>(vec<double, 3>{1.0, 1.0, inf}), invalid_input);
}

TEST_CASE("a run that explodes stops with status diverged and says why") {
  // a huge initial overlap with a time step near the limit: the pair flies apart violently but
  // stays finite; a law that explodes (Hertz, no a-priori limit) at a large step diverges
  particles<double, 2> p;
  p.add_with_density({0.10, 0.1}, 1e-2, 20.0);
  p.add_with_density({0.11, 0.1}, 1e-2, 20.0);
  granum::particle_system sys(contact::hertz<double>(1e9, 0.0),
                              boundary::periodic_box<2>(vec<double, 2>{1.0, 1.0}),
                              neighbor::verlet_list<2>{});
  const auto r = integrate_steps(velocity_verlet{}, sys, p, 1e-3, 100);
  CHECK(r.status == run_status::diverged);
  CHECK(r.message.find("unstable") != std::string::npos);
  CHECK(!r.ok());
}

}  // namespace granum_test_errors
