// Preparation reaches the target packing fraction and the relaxation threshold, deterministically;
// protocols give their box lengths exactly at the sample points and conserve the area.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

#include <granum/prepare/random_packing.hpp>
#include <granum/run/dynamics.hpp>
#include "support.hpp"

namespace granum_test_prepare {

using namespace granum;

namespace {
prepare::packing_options small(std::size_t n, std::uint64_t seed) {
  prepare::packing_options o;
  o.particles = n;
  o.seed = seed;
  return o;
}
const contact::linear_spring_dashpot<double> table1(1e4, 0.2938);
}  // namespace

TEST_CASE_TEMPLATE("preparation reaches φ and E_kin/E_pot, the same seed gives the same packing", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  auto o = small(D == 2 ? 200 : 150, 42);
  o.packing_fraction = D == 2 ? 0.85 : 0.68;
  MESSAGE("preparation seed " << o.seed);
  const auto law = D == 2 ? table1 : contact::linear_spring_dashpot<double>(50.0, 0.002);
  const auto a = prepare::random_packing<double, D>(o, law);
  CHECK(std::abs(a.packing_fraction - o.packing_fraction) < 1e-3);
  CHECK(a.ekin_over_epot < o.relaxation_threshold);
  CHECK(a.pressure > 0);
  CHECK(a.mean_overlap < 0.05);
  CHECK(a.warnings.empty());
  for (const auto& x : a.particles.positions())
    for (int k = 0; k < D; ++k) CHECK((x[k] >= 0 && x[k] < a.box_lengths[k]));
  const auto b = prepare::random_packing<double, D>(o, law);
  REQUIRE(a.particles.size() == b.particles.size());
  bool identical = true;
  for (std::size_t i = 0; i < a.particles.size(); ++i)
    identical = identical && a.particles.positions()[i] == b.particles.positions()[i] &&
                a.particles.ids()[i] == b.particles.ids()[i];
  CHECK(identical);
  auto other = o;
  other.seed = 43;
  const auto c = prepare::random_packing<double, D>(other, law);
  CHECK(c.particles.positions()[0] != a.particles.positions()[0]);
}

TEST_CASE_TEMPLATE("relaxation by FIRE: a force balance at rest, as a fresh system measures it", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  auto o = small(D == 2 ? 200 : 150, 42);
  o.packing_fraction = D == 2 ? 0.85 : 0.68;
  o.relaxation = prepare::relaxation_method::fire;
  const auto law = D == 2 ? table1 : contact::linear_spring_dashpot<double>(50.0, 0.002);
  const auto a = prepare::random_packing<double, D>(o, law);
  CHECK(a.warnings.empty());
  CHECK(a.relaxation == prepare::relaxation_method::fire);
  CHECK(std::abs(a.packing_fraction - o.packing_fraction) < 1e-3);
  CHECK(a.ekin_over_epot == 0.0);
  for (const auto& v : a.particles.velocities()) CHECK(v.norm() == 0.0);
  // a fresh system on the returned packing: the same pressure, and every particle's force below
  // the tolerance times the mean contact force (rattlers carry none)
  auto p = a.particles;
  granum::particle_system sys(law, boundary::periodic_box<D>(a.box_lengths),
                              neighbor::all_pairs{});
  sys.prepare(p);
  CHECK(a.pressure == doctest::Approx(observe::pressure<D>(observe::stress(sys, p))).epsilon(1e-9));
  double mean = 0, largest = 0;
  std::size_t contacts = 0;
  sys.for_each_contact(p, [&](const auto& c) {
    mean += std::abs(c.force);
    ++contacts;
  });
  REQUIRE(contacts > 0);
  mean /= double(contacts);
  for (const auto& f : p.forces()) largest = std::max(largest, double(f.norm()));
  CHECK(largest <= 1.01 * o.relaxation_tolerance * mean);
  // and the same packing again from the same seed
  const auto b = prepare::random_packing<double, D>(o, law);
  CHECK(b.particles.positions() == a.particles.positions());
}

TEST_CASE("size distributions stay in [r_min, r_max]; bidisperse has two sizes") {
  for (auto sizes : {prepare::size_distribution::uniform, prepare::size_distribution::bidisperse,
                     prepare::size_distribution::lognormal}) {
    auto o = small(120, 3);
    o.sizes = sizes;
    const auto p = prepare::random_packing<double, 2>(o, table1);
    for (double r : p.particles.radii()) CHECK((r >= o.min_radius && r <= o.max_radius));
    if (sizes == prepare::size_distribution::bidisperse) {
      for (double r : p.particles.radii()) CHECK((r == o.min_radius || r == o.max_radius));
    }
  }
}

TEST_CASE("out-of-reach or malformed preparation requests are refused") {
  auto o = small(100, 1);
  auto prepare2d = [&] { return prepare::random_packing<double, 2>(o, table1); };
  for (double phi : {0.0, -0.1, 1.0, 1.3}) {
    o.packing_fraction = phi;
    CHECK_THROWS_WITH_AS(prepare2d(), doctest::Contains("packing fraction"), invalid_input);
  }
  o = small(100, 1);
  o.min_radius = -1e-3;
  CHECK_THROWS_WITH_AS(prepare2d(), doctest::Contains("radius"), invalid_input);
  o = small(100, 1);
  o.max_radius = 1e-3;
  CHECK_THROWS_WITH_AS(prepare2d(), doctest::Contains("maximum radius"), invalid_input);
}

TEST_CASE("a packing below jamming relaxes, and says it has no pressure") {
  auto o = small(100, 8);
  o.packing_fraction = 0.5;
  const auto p = prepare::random_packing<double, 2>(o, table1);
  CHECK(p.relaxation_steps < o.max_relaxation_steps);
  CHECK(p.pressure < 1e-6);
  REQUIRE(!p.warnings.empty());
  CHECK(p.warnings.back().find("below jamming") != std::string::npos);
}

TEST_CASE("a packing fraction far above jamming is reported as a warning") {
  auto o = small(150, 5);
  o.packing_fraction = 0.97;
  const auto p = prepare::random_packing<double, 2>(o, table1);
  CHECK(p.mean_overlap > 0.05);
  REQUIRE(!p.warnings.empty());
  CHECK(p.warnings.back().find("overlap") != std::string::npos);
}

TEST_CASE_TEMPLATE("protocols: exact lengths at sample points, area conserved to round-off", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const vec<double, D> l0 = vec<double, D>::LinSpaced(0.3, 0.4);
  const double dt = 1.3e-5;
  const std::size_t steps_per_cycle = 8000, samples = 80;
  const double cycle = steps_per_cycle * dt;
  using one_sided = boundary::pure_shear<D, boundary::one_sided_cosine>;
  using symmetric = boundary::pure_shear<D, boundary::symmetric_sine>;
  using ramp = boundary::pure_shear<D, boundary::linear_ramp>;
  const double g = 0.01;
  boundary::periodic_box<D, one_sided> box1(one_sided(l0, {g, cycle / 2}));
  boundary::periodic_box<D, symmetric> box2(symmetric(l0, {g, cycle}));
  boundary::periodic_box<D, ramp> box3(ramp(l0, {g, cycle}));
  std::vector<vec<double, D>> none;
  for (std::size_t n = 1; n <= 3 * steps_per_cycle; ++n) {
    const double t = double(n) * dt;
    box1.advance_to(t, none);
    box2.advance_to(t, none);
    box3.advance_to(t, none);
    for (const auto* b : {&box1.lengths(), &box2.lengths(), &box3.lengths()}) {
      CHECK(b->prod() == doctest::Approx(l0.prod()).epsilon(1e-14));
      if constexpr (D == 3) CHECK((*b)[2] == l0[2]);  // plane strain
    }
    if (n % (steps_per_cycle / samples) == 0) {
      const double phase = std::fmod(t, cycle) / cycle;
      const double lambda1 = 1 + g * (1 - std::cos(2 * std::numbers::pi * phase));
      CHECK(box1.lengths()[0] == doctest::Approx(l0[0] * lambda1).epsilon(1e-14));
      CHECK(
          box2.lengths()[0] ==
          doctest::Approx(l0[0] * (1 + g * std::sin(2 * std::numbers::pi * phase))).epsilon(1e-14));
      CHECK(box3.lengths()[0] ==
            doctest::Approx(l0[0] * (1 + g * std::min(1.0, t / cycle))).epsilon(1e-14));
    }
  }
  // one cycle later the one-sided and symmetric boxes are back at their initial shape
  CHECK(box1.lengths()[0] == doctest::Approx(l0[0]).epsilon(1e-14));
  CHECK(box2.lengths()[0] == doctest::Approx(l0[0]).epsilon(1e-12));
  // the one-sided peak: γ = 2 ln(1 + 2g)
  box1.advance_to(3.5 * cycle, none);
  CHECK(observe::deviatoric_strain(box1) == doctest::Approx(2 * std::log1p(2 * g)).epsilon(1e-12));
}

TEST_CASE("preparation near jamming (φ = 0.84) and very dense (φ = 0.95): measured as returned") {
  // the seed's size distribution (uniform radii in [r_min, 2 r_min]) and Table 1's law; the
  // pressure and overlaps reported are those a fresh system measures on the returned packing
  for (double phi : {0.84, 0.95}) {
    auto o = small(200, 17);
    o.packing_fraction = phi;
    const auto a = prepare::random_packing<double, 2>(o, table1);
    auto p = a.particles;
    granum::particle_system sys(table1, boundary::periodic_box<2>(a.box_lengths),
                                neighbor::all_pairs{});
    sys.prepare(p);
    const double pressure = observe::pressure<2>(observe::stress(sys, p));
    std::string warnings;
    for (const auto& w : a.warnings) warnings += "; " + w;
    MESSAGE("φ = " << phi << ": φ reached " << a.packing_fraction << ", p = " << a.pressure
                   << " N/m (fresh system " << pressure << "), mean overlap " << a.mean_overlap
                   << ", E_kin/E_pot " << a.ekin_over_epot << ", " << a.relaxation_steps
                   << " relaxation steps" << warnings);
    CHECK(std::abs(a.packing_fraction - phi) < 1e-3);
    CHECK(a.pressure == doctest::Approx(pressure).epsilon(1e-9));
    CHECK(std::isfinite(a.ekin_over_epot));
    // jammed and relaxed, or a warning that names why not
    CHECK(((a.pressure > 0 && a.ekin_over_epot < o.relaxation_threshold) || !a.warnings.empty()));
    // and one cycle of the seed's pure shear (g = 0.001, 4000 steps of t_c/50) runs through,
    // with the stress finite at every sample
    using shear = boundary::pure_shear<2, boundary::one_sided_cosine>;
    const double dt = a.time_step, cycle = 4000 * dt;
    granum::particle_system sheared(
        table1, boundary::periodic_box<2, shear>(shear(a.box_lengths, {0.001, cycle})),
        neighbor::verlet_list<2>{}, damping::background_friction<double>(0.0294));
    auto q = a.particles;
    bool finite = true;
    const auto run = run_cycles(
        dynamics<>{dt, 4000, 20}, sheared, q, 1, [&](const auto& s, const auto& x, const step_info&) {
          finite = finite && std::isfinite(observe::pressure<2>(observe::stress(s, x)));
        });
    INFO(run.message);
    CHECK(run.status == run_status::completed);
    CHECK(run.steps == 4000);
    CHECK(finite);
  }
}

}  // namespace granum_test_prepare
