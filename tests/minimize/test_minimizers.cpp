// Every minimiser finds the known minimum of small problems; descent methods never raise the
// energy; Steihaug handles negative curvature and the boundary; a system without a Hessian is
// refused at compile time; the minimisers run on an analytic landscape without particles.
#include <doctest/doctest.h>
#include <random>

#include <Eigen/LU>
#include <limits>
#include <string>

#include "support.hpp"

namespace granum_test_minimizers {

namespace {
using namespace granum;
namespace gm = granum::minimize;

template <int D>
auto make_system(const vec<double, D>& lengths) {
  return testing::periodic_system<D>(lengths, 0.2938);
}

// A law with forces only: no energy, no stiffness.
struct force_only_law {
  using scalar_type = double;
  using history_type = contact::no_history;
  static constexpr bool is_dissipative = false;
  double normal_force(const contact::normal_contact<double>& c) const { return 1e4 * c.overlap; }
  double elastic_force(const contact::normal_contact<double>& c) const { return 1e4 * c.overlap; }
};
using force_only_system =
    granum::particle_system<force_only_law, boundary::periodic_box<2>, neighbor::verlet_list<2>>;
using harmonic_system =
    granum::particle_system<contact::linear_spring_dashpot<double>, boundary::periodic_box<2>,
                            neighbor::verlet_list<2>>;
static_assert(ForceSystem<force_only_system> && !EnergySystem<force_only_system>);
static_assert(HessianSystem<harmonic_system>);
static_assert(Minimizer<gm::fire2, force_only_system> && Minimizer<gm::fire, force_only_system>);
static_assert(!Minimizer<gm::trust_region, force_only_system>);
static_assert(!Minimizer<gm::gradient_descent, force_only_system>);
static_assert(!Minimizer<gm::nonlinear_cg, force_only_system>);
static_assert(Minimizer<gm::trust_region, harmonic_system> &&
              Minimizer<gm::gradient_descent, harmonic_system>);
static_assert(Minimizer<gm::nonlinear_cg, harmonic_system> &&
              Minimizer<gm::fire2, harmonic_system>);
// the particle landscape models the landscape concepts the minimisers are constrained on
static_assert(HessianLandscape<gm::landscape<harmonic_system>>);
static_assert(Landscape<gm::landscape<force_only_system>> &&
              !EnergyLandscape<gm::landscape<force_only_system>>);
#if GRANUM_HAS_LBFGSPP
static_assert(Minimizer<gm::lbfgs, harmonic_system> && !Minimizer<gm::lbfgs, force_only_system>);
#endif

template <class Solver>
void check_crystal(const Solver& solver) {
  const double r = 5e-3, a = 9.9e-3, overlap = 2 * r - a;
  auto s = testing::triangular_crystal(8, 8, r, a);
  const double expected = 3.0 * double(s.p.size()) * 0.5 * testing::stiffness * overlap * overlap;
  auto sys = make_system<2>(s.lengths);
  sys.prepare(s.p);
  CHECK(gm::detail::max_norm<2>([&] {
          gm::landscape l(sys, s.p, false);
          l.evaluate();
          return l.force();
        }()) <= 1e-12 * testing::stiffness * overlap);
  testing::jitter<2>(s.p, s.lengths, 0.3 * overlap, 3);
  const auto result = gm::minimize(sys, s.p, solver, gm::convergence::relative(1e-10));
  MESSAGE(std::string(Solver::name)
          << ": crystal " << std::string(to_string(result.status)) << " in " << result.iterations
          << " iterations, " << result.force_evaluations << " forces, "
          << result.hessian_vector_products << " Hessian products, residual " << result.residual);
  REQUIRE(result.converged());
  CHECK(result.residual <= 1e-10);
  CHECK(result.contacts == 3 * s.p.size());
  CHECK(result.energy == doctest::Approx(expected).epsilon(1e-9));
  CHECK(result.mean_contact_force == doctest::Approx(testing::stiffness * overlap).epsilon(1e-8));
  for (const auto& v : s.p.velocities()) CHECK(v.norm() == 0.0);
}

template <class Solver>
void check_random_packing(const Solver& solver, std::size_t max_iterations) {
  auto s = testing::random_disks<2>(120, 0.88, 41);
  auto sys = make_system<2>(s.lengths);
  gm::convergence c = gm::convergence::relative(1e-10);
  c.max_iterations = max_iterations;
  const auto result = gm::minimize(sys, s.p, solver, c);
  MESSAGE(std::string(Solver::name)
          << ": random packing " << std::string(to_string(result.status)) << " in "
          << result.iterations << " iterations, " << result.force_evaluations << " forces, "
          << result.hessian_vector_products << " Hessian products, residual " << result.residual
          << ", E = " << result.energy << " J, list rebuilds " << sys.search().rebuild_count()
          << std::string(result.message.empty() ? "" : ", ") << result.message);
  REQUIRE(result.converged());
  CHECK(result.residual <= 1e-10);
  // the result is what the particles hold: recompute
  gm::landscape l(sys, s.p, false);
  l.evaluate();
  CHECK(l.max_force() <= 1.0001e-10 * l.mean_contact_force());
  CHECK(l.energy() == doctest::Approx(result.energy).epsilon(1e-12));
}

template <class Solver>
void check_monotone(const Solver& solver) {
  auto s = testing::random_disks<2>(80, 0.9, 43);
  auto sys = make_system<2>(s.lengths);
  sys.prepare(s.p);
  gm::landscape l(sys, s.p, gm::detail::uses_curvature<Solver>());
  double last = std::numeric_limits<double>::infinity();
  std::size_t rises = 0, count = 0;
  l.set_monitor([&](std::size_t, const auto& state) {
    const double allowed = gm::detail::roundoff_factor * std::numeric_limits<double>::epsilon() *
                           (std::abs(state.energy) + state.virial);
    if (state.energy > last + allowed) ++rises;
    last = state.energy;
    ++count;
  });
  const auto result = solver.run(l, gm::convergence::relative(1e-10));
  MESSAGE(std::string(Solver::name)
          << ": " << count << " iterations observed, energy rose " << rises << " times");
  CHECK(result.converged());
  CHECK(count > 10);
  CHECK(rises == 0);
}
}  // namespace

TEST_CASE("every minimiser relaxes a jittered compressed crystal to zero net force") {
  check_crystal(gm::fire{});
  check_crystal(gm::fire2{});
  check_crystal(gm::nonlinear_cg{});
  check_crystal(gm::trust_region{});
  gm::trust_region nw;
  nw.parameters.rules = gm::trust_region_rules::nocedal_wright;
  check_crystal(nw);
  check_crystal(gm::gradient_descent{});
#if GRANUM_HAS_LBFGSPP
  check_crystal(gm::lbfgs{});
#endif
}

TEST_CASE("every minimiser brings a random packing to a relative residual of 1e-10") {
  check_random_packing(gm::fire{}, 200000);
  check_random_packing(gm::fire2{}, 200000);
  check_random_packing(gm::nonlinear_cg{}, 200000);
  check_random_packing(gm::trust_region{}, 20000);
  gm::trust_region nw;
  nw.parameters.rules = gm::trust_region_rules::nocedal_wright;
  check_random_packing(nw, 20000);
  check_random_packing(gm::gradient_descent{}, 2000000);
#if GRANUM_HAS_LBFGSPP
  check_random_packing(gm::lbfgs{}, 200000);
#endif
}

TEST_CASE("FIRE below the floor of rounding stops as stalled, long before max_iterations") {
  for (int variant = 0; variant < 2; ++variant) {
    auto s = testing::random_disks<2>(120, 0.88, 41);
    auto sys = make_system<2>(s.lengths);
    gm::convergence c = gm::convergence::relative(1e-19);  // below ε_mach: unreachable
    c.max_iterations = 1'000'000;
    auto run = [&](auto solver) {
      solver.parameters.stall_iterations = 5000;
      return gm::minimize(sys, s.p, solver, c);
    };
    const auto result = variant == 0 ? run(gm::fire{}) : run(gm::fire2{});
    MESSAGE(result.solver, ": ", std::string(to_string(result.status)), " after ",
            result.iterations, " iterations, residual ", result.residual, ": ", result.message);
    CHECK(result.status == run_status::not_converged);
    CHECK(result.message.find("stalled") != std::string::npos);
    CHECK(result.residual < 1e-12);  // it did get to the floor first
    CHECK(result.iterations < 100'000);
  }
}

TEST_CASE("descent methods never raise the energy") {
  check_monotone(gm::gradient_descent{});
  check_monotone(gm::nonlinear_cg{});
  check_monotone(gm::trust_region{});
}

TEST_CASE("all minimisers reach the same energy on a stable packing") {
  auto s = testing::random_disks<2>(150, 0.88, 47);
  auto sys = make_system<2>(s.lengths);
  REQUIRE(gm::minimize(sys, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  const auto start = s.p;
  const double reference = sys.potential_energy(s.p);
  auto run = [&](const gm::any_minimizer& solver) {
    auto p = start;
    testing::jitter<2>(p, sys.boundary().lengths(), 1e-3 * testing::min_radius, 5);
    auto local = make_system<2>(sys.boundary().lengths());
    const auto r = gm::minimize(local, p, solver, gm::convergence::relative(1e-10));
    REQUIRE(r.converged());
    MESSAGE(std::string(gm::name(solver))
            << ": E − E_ref = " << r.energy - reference << " J (E_ref = " << reference << " J) in "
            << r.force_evaluations << " forces");
    CHECK(r.energy == doctest::Approx(reference).epsilon(1e-10));
  };
  for (const char* name : {"fire", "fire2", "cg", "trust-region", "gradient-descent"})
    run(gm::make_minimizer(name));
#if GRANUM_HAS_LBFGSPP
  run(gm::make_minimizer("lbfgs"));
#endif
  CHECK_THROWS_AS(gm::make_minimizer("newton"), invalid_input);
}

TEST_CASE("FIRE's masses are a metric: uniform and physical masses reach one minimum") {
  // fire defaults to uniform masses, fire2 to the particles' (as LAMMPS); both choices relax a
  // jittered stable packing to the same minimum, the choice only changes the path
  CHECK(gm::fire{}.parameters.masses == gm::fire_masses::uniform);
  CHECK(gm::fire2{}.parameters.masses == gm::fire_masses::physical);
  CHECK(gm::fire_masses_named("physical") == gm::fire_masses::physical);
  CHECK_THROWS_WITH_AS(gm::fire_masses_named("heavy"),
                       doctest::Contains("unknown FIRE masses 'heavy'"), invalid_input);
  auto hybrid = gm::make_minimizer("fire-newton");
  gm::set_fire_masses(hybrid, gm::fire_masses::physical);
  CHECK(std::get<gm::fire_newton>(hybrid).through.parameters.masses == gm::fire_masses::physical);

  auto s = testing::random_disks<2>(150, 0.88, 53);
  auto sys = make_system<2>(s.lengths);
  REQUIRE(gm::minimize(sys, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  const double reference = sys.potential_energy(s.p);
  testing::jitter<2>(s.p, s.lengths, 1e-3 * testing::min_radius, 7);
  std::size_t iterations[2][2] = {};  // [masses][variant]: the masses change the path
  for (auto masses : {gm::fire_masses::uniform, gm::fire_masses::physical}) {
    for (int variant = 0; variant < 2; ++variant) {
      auto p = s.p;
      auto local = make_system<2>(s.lengths);
      gm::fire f;
      gm::fire2 f2;
      f.parameters.masses = f2.parameters.masses = masses;
      const auto r = variant == 0 ? gm::minimize(local, p, f, gm::convergence::relative(1e-10))
                                  : gm::minimize(local, p, f2, gm::convergence::relative(1e-10));
      REQUIRE(r.converged());
      MESSAGE(std::string(r.solver), " on ", std::string(gm::to_string(masses)),
              " masses: ", r.iterations, " iterations");
      CHECK(r.energy == doctest::Approx(reference).epsilon(1e-10));
      iterations[masses == gm::fire_masses::physical][variant] = r.iterations;
    }
  }
  CHECK(iterations[0][0] != iterations[1][0]);
  CHECK(iterations[0][1] != iterations[1][1]);
  CHECK(gm::fire_parameters_of(hybrid) == &std::get<gm::fire_newton>(hybrid).through.parameters);
  auto newton = gm::make_minimizer("trust-region");
  CHECK(gm::fire_parameters_of(newton) == nullptr);
}

TEST_CASE("an energy left pending is summed on demand, to the bit; FIRE leaves it pending") {
  auto s = testing::random_disks<2>(300, 0.88, 29);
  auto sys = make_system<2>(s.lengths);
  gm::landscape<decltype(sys)> l(sys, s.p, false);
  CHECK(l.tracks_energy());
  l.evaluate();
  REQUIRE(l.energy_known());
  const double tracked = l.energy();
  const gm::field<2> tracked_force = l.force();
  const double tracked_max = l.max_force();
  REQUIRE(tracked > 0);
  l.track_energy(false);
  l.evaluate();
  CHECK_FALSE(l.energy_known());
  CHECK(l.force() == tracked_force);  // the forces do not depend on the switch
  CHECK(l.max_force() == tracked_max);
  CHECK(l.energy() == tracked);  // summed now, in the evaluation's order
  CHECK(l.energy_known());
  CHECK(l.energy() == doctest::Approx(sys.potential_energy(s.p)).epsilon(1e-12));

  // FIRE runs with the energy pending and sums it once, for its result; the landscape's own
  // setting is restored when it returns
  testing::jitter<2>(s.p, s.lengths, 1e-3 * testing::min_radius, 11);
  l.track_energy(true);
  int iterations_seen = 0, pending_seen = 0;
  l.set_monitor([&](std::size_t, const gm::landscape_state<2>& st) {
    ++iterations_seen;
    pending_seen += st.energy_pending;
  });
  const auto r = gm::fire{}.run(l, gm::convergence::relative(1e-10));
  REQUIRE(r.converged());
  REQUIRE(iterations_seen > 0);
  CHECK(pending_seen == iterations_seen);  // no iteration summed the energy
  CHECK(l.tracks_energy());
  CHECK(std::isfinite(r.energy));
  CHECK(r.energy == l.energy());
  gm::landscape<decltype(sys)> fresh(sys, s.p, false);
  fresh.evaluate();
  CHECK(r.energy == fresh.energy());
  // the energy criterion keeps it summed at every evaluation
  testing::jitter<2>(s.p, s.lengths, 1e-3 * testing::min_radius, 12);
  gm::landscape<decltype(sys)> by_energy(sys, s.p, false);
  by_energy.track_energy(false);
  int seen = 0, pending = 0;
  by_energy.set_monitor([&](std::size_t, const gm::landscape_state<2>& st) {
    ++seen;
    pending += st.energy_pending;
  });
  CHECK(gm::fire{}.run(by_energy, gm::convergence::energy_change(1e-14)).converged());
  REQUIRE(seen > 0);
  CHECK(pending == 0);
  CHECK_FALSE(by_energy.tracks_energy());
}

/// The landscape's evaluation through the kernel (particle_system::static_forces) on 1, 2 and 3
/// threads, and a FIRE run on each: the same bits; the forces and energy those of the scalar
/// loop (curvature kept) to rounding.
template <int D>
void check_threaded_statics(double phi) {
  // enough particles for threads to engage (particle_system::min_particles_per_thread)
  const std::size_t n = 3 * decltype(make_system<D>({}))::min_particles_per_thread + 100;
  const auto s = testing::random_disks<D>(n, phi, 41);
  struct outcome {
    gm::field<D> force, after;
    double energy, max_force, mean_force;
    std::size_t contacts, iterations;
  };
  auto run = [&](int threads) {
    auto p = s.p;
    auto sys = make_system<D>(s.lengths);
    sys.set_threads(threads);
    gm::landscape<decltype(sys)> l(sys, p, false);
    l.evaluate();
    outcome o{l.force(),          {}, l.energy(), l.max_force(), l.mean_contact_force(),
              l.state().contacts, 0};
    gm::convergence c = gm::convergence::relative(1e-10);
    c.max_iterations = 200;
    o.iterations = gm::fire{}.run(l, c).iterations;
    o.after = l.force();
    return o;
  };
  const outcome one = run(1);
  REQUIRE(one.contacts > n);
  for (int threads : {2, 3}) {
    const outcome other = run(threads);
    CHECK(other.force == one.force);
    CHECK(other.energy == one.energy);
    CHECK(other.max_force == one.max_force);
    CHECK(other.mean_force == one.mean_force);
    CHECK(other.iterations == one.iterations);
    CHECK(other.after == one.after);
  }
  // against the scalar loop of the curvature evaluations (pair order)
  auto p = s.p;
  auto sys = make_system<D>(s.lengths);
  gm::landscape<decltype(sys)> scalar(sys, p, true);
  scalar.evaluate();
  CHECK(scalar.state().contacts == one.contacts);
  CHECK((scalar.force() - one.force).cwiseAbs().maxCoeff() <= 1e-12 * one.max_force);
  CHECK(scalar.energy() == doctest::Approx(one.energy).epsilon(1e-13));
  CHECK(scalar.mean_contact_force() == doctest::Approx(one.mean_force).epsilon(1e-13));
}

#if GRANUM_VECTOR_PAIRS
TEST_CASE("the explicit AVX2 statics pass gives the compiler's forces, energy and sums") {
  // a compressed random packing (overlaps up to a few %) and a box at a strain: images in use
  const auto s = testing::random_disks<2>(700, 0.9, 43);
  struct outcome {
    std::vector<double> force;
    decltype(make_system<2>({}))::static_sums sums;
    double energy_alone;
    gm::minimize_result relaxed;
    double relaxed_energy;
  };
  // a start for FIRE near a minimum, so that both forms relax into the same basin
  auto near_minimum = s.p;
  {
    auto sys = testing::periodic_system<2>(s.lengths);
    REQUIRE(
        gm::minimize(sys, near_minimum, gm::fire{}, gm::convergence::relative(1e-10)).converged());
    testing::jitter<2>(near_minimum, s.lengths, 1e-5 * testing::min_radius, 5);
  }
  auto run = [&](bool simd) {
    system_options o;
    o.explicit_simd = simd;
    auto sys = testing::periodic_system<2>(s.lengths, 0.0, o);
    auto p = s.p;
    sys.prepare(p);
    outcome out;
    out.force.assign(2 * p.size(), 0.0);
    out.sums = sys.template static_forces<true>(p, out.force.data());
    out.energy_alone = sys.static_energy(p);
    auto q = near_minimum;
    auto relaxing = testing::periodic_system<2>(s.lengths, 0.0, o);
    out.relaxed = gm::minimize(relaxing, q, gm::fire{}, gm::convergence::relative(1e-10));
    gm::landscape<decltype(relaxing)> l(relaxing, q, false);
    l.evaluate();
    out.relaxed_energy = l.energy();
    return out;
  };
  using sys_type = decltype(make_system<2>({}));
  MESSAGE("explicit AVX2 statics pass in this build: " << std::string(sys_type::avx2_pairs ? "yes"
                                                                                           : "no"));
  const outcome simd = run(true), plain = run(false);
  REQUIRE(plain.sums.contacts > 700);
  CHECK(simd.sums.contacts == plain.sums.contacts);
  double largest = 0, difference = 0;
  for (std::size_t m = 0; m < plain.force.size(); ++m) {
    largest = std::max(largest, std::abs(plain.force[m]));
    difference = std::max(difference, std::abs(simd.force[m] - plain.force[m]));
  }
  REQUIRE(largest > 0);
  CHECK(difference <= 1e-12 * largest);
  CHECK(simd.sums.energy == doctest::Approx(plain.sums.energy).epsilon(1e-13));
  CHECK(simd.sums.force_sum == doctest::Approx(plain.sums.force_sum).epsilon(1e-13));
  CHECK(simd.sums.virial == doctest::Approx(plain.sums.virial).epsilon(1e-13));
  CHECK(simd.sums.relative_overlap == doctest::Approx(plain.sums.relative_overlap).epsilon(1e-13));
  CHECK(plain.sums.relative_overlap > 0.01);
  // the energy without the forces is the same bits as with them, in either form
  CHECK(simd.energy_alone == simd.sums.energy);
  CHECK(plain.energy_alone == plain.sums.energy);
  // FIRE through either form reaches the same minimum
  CHECK(simd.relaxed.converged());
  CHECK(plain.relaxed.converged());
  CHECK(simd.relaxed_energy == doctest::Approx(plain.relaxed_energy).epsilon(1e-12));
}
#endif

TEST_CASE("statics through the kernel: the same bits on 1, 2 and 3 threads, 2D and 3D") {
  check_threaded_statics<2>(0.88);
  check_threaded_statics<3>(0.68);
}

TEST_CASE("a landscape checks its neighbour list only once its moves could have left the skin") {
  // moves of every size, from far below the skin to past it: after each, the forces are those of
  // a fresh landscape at the same positions (its own list check), the same contacts
  auto s = testing::random_disks<2>(400, 0.86, 43);
  auto sys = make_system<2>(s.lengths);
  gm::landscape<decltype(sys)> l(sys, s.p, false);
  l.evaluate();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  const std::size_t builds_before = sys.search().rebuild_count();
  for (int move = 0; move < 60; ++move) {
    gm::field<2> step(2, Eigen::Index(s.p.size()));
    for (Eigen::Index k = 0; k < step.size(); ++k) step.data()[k] = normal(rng);
    const double size = testing::min_radius * (move % 3 == 0 ? 2e-2 : 1e-6);
    if (move % 2 == 0) {
      l.move(step, size);
    } else {
      const double largest = step.cwiseAbs().maxCoeff();
      l.move(step, size, largest, true);
    }
    l.evaluate();
    auto q = s.p;
    auto fresh_system = make_system<2>(s.lengths);
    gm::landscape<decltype(fresh_system)> fresh(fresh_system, q, false);
    fresh.evaluate();
    REQUIRE(fresh.state().contacts == l.state().contacts);
    CHECK((fresh.force() - l.force()).cwiseAbs().maxCoeff() <= 1e-12 * l.max_force());
  }
  CHECK(sys.search().rebuild_count() > builds_before);  // the large moves rebuilt it
}

TEST_CASE("Steihaug CG: interior Newton step, boundary, negative curvature") {
  using F = gm::field<2>;
  auto with = [](const Eigen::Matrix2d& h) { return [h](const F& v, F& out) { out = h * v; }; };
  gm::steihaug_workspace<2> w;
  F s;
  F g(2, 1);
  g << 1.0, -2.0;
  {  // positive definite, large radius: the Newton step −H⁻¹g
    Eigen::Matrix2d h;
    h << 3, 1, 1, 2;
    const auto r = gm::steihaug<2>(with(h), g, 10.0, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::converged);
    CHECK((s - F(-h.inverse() * g)).norm() <= 1e-12);
    CHECK(r.predicted == doctest::Approx(-0.5 * g.col(0).dot(h.inverse() * g.col(0))));
  }
  {  // small radius: the boundary, along the first CG direction (steepest descent)
    Eigen::Matrix2d h;
    h << 3, 1, 1, 2;
    const auto r = gm::steihaug<2>(with(h), g, 1e-3, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::boundary);
    CHECK(s.norm() == doctest::Approx(1e-3));
    CHECK((s / s.norm() + g / g.norm()).norm() <= 1e-12);
  }
  {  // indefinite: negative curvature found, step on the boundary with a model decrease
    Eigen::Matrix2d h;
    h << 1, 0, 0, -1;
    F g2(2, 1);
    g2 << 1e-3, 1.0;
    const auto r = gm::steihaug<2>(with(h), g2, 0.5, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::negative_curvature);
    CHECK(s.norm() == doctest::Approx(0.5));
    CHECK(r.predicted < 0);
    const double model = g2.col(0).dot(s.col(0)) + 0.5 * s.col(0).dot(h * s.col(0));
    CHECK(r.predicted == doctest::Approx(model));
  }
  {  // zero curvature along the gradient (an exact zero mode): boundary, no division by zero
    Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
    const auto r = gm::steihaug<2>(with(h), g, 0.25, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::negative_curvature);
    CHECK(s.norm() == doctest::Approx(0.25));
    CHECK(r.predicted == doctest::Approx(-0.25 * g.norm()));
  }
}

TEST_CASE("a minimiser that needs an energy is refused at run time by the solver choice") {
  auto s = testing::random_disks<2>(40, 0.85, 49);
  force_only_system sys(force_only_law{}, boundary::periodic_box<2>(s.lengths),
                        neighbor::verlet_list<2>{});
  CHECK_THROWS_AS(gm::minimize(sys, s.p, gm::make_minimizer("trust-region")), invalid_input);
  const auto r =
      gm::minimize(sys, s.p, gm::make_minimizer("fire2"), gm::convergence::relative(1e-10));
  CHECK(r.converged());
  CHECK(std::isnan(r.energy));
  CHECK_THROWS_AS(gm::minimize(sys, s.p, gm::fire2{}, gm::convergence::energy_change(1e-12)),
                  invalid_input);
}

namespace {
/// Rosenbrock's valley in every column k of a 2×N field, E = Σ_k (a − x_k)² + b (y_k − x_k²)²,
/// a landscape without particles: its minimum is (a, a²) in every column, E = 0.
struct rosenbrock_landscape {
  static constexpr int dimension = 2;
  static constexpr bool has_energy = true;
  static constexpr bool has_hessian = true;
  using field_type = Eigen::Matrix<double, 2, Eigen::Dynamic>;
  struct state_type {
    field_type force;
    double energy = 0, virial = 0;
    std::size_t contacts = 0;
  };
  double a = 1, b = 10;
  field_type x;
  Eigen::VectorXd unit_mass;
  state_type states[2];
  int active = 0, before = 0;
  std::size_t evaluations = 0, products = 0;

  explicit rosenbrock_landscape(field_type start) : x(std::move(start)) {
    unit_mass = Eigen::VectorXd::Ones(x.cols());
  }
  std::size_t size() const { return std::size_t(x.cols()); }
  void evaluate() {
    auto& s = states[active];
    s.force.resize(2, x.cols());
    s.energy = s.virial = 0;
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      const double u = x(0, k), w = x(1, k), valley = w - u * u;
      s.energy += (a - u) * (a - u) + b * valley * valley;
      s.virial += (a - u) * (a - u) + b * valley * valley;
      s.force(0, k) = 2 * (a - u) + 4 * b * u * valley;
      s.force(1, k) = -2 * b * valley;
    }
    s.contacts = size();
    ++evaluations;
  }
  const state_type& state() const { return states[active]; }
  const state_type& previous_state() const { return states[before]; }
  const field_type& force() const { return state().force; }
  double energy() const { return state().energy; }
  double max_force() const { return std::sqrt(force().colwise().squaredNorm().maxCoeff()); }
  double force_norm() const { return force().norm(); }
  double mean_contact_force() const { return 1.0; }
  void move(const field_type& s, double alpha) { x += alpha * s; }
  void trial(const field_type& s, double alpha) {
    move(s, alpha);
    before = active;
    active = 1 - active;
    evaluate();
  }
  void reject(const field_type& s, double alpha) {
    move(s, -alpha);
    active = before;
  }
  void iteration_done(std::size_t) const {}
  std::size_t force_evaluations() const { return evaluations; }
  std::size_t hessian_vector_products() const { return products; }
  const Eigen::VectorXd& inverse_masses() const { return unit_mass; }
  double min_radius() const { return 1.0; }
  /// A bound on the Hessian's eigenvalues (Gershgorin) over the columns.
  double max_contact_stiffness() const {
    double bound = 0;
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      const double u = x(0, k), w = x(1, k);
      const double hxx = 2 - 4 * b * (w - u * u) + 8 * b * u * u, hxy = -4 * b * u, hyy = 2 * b;
      bound = std::max({bound, std::abs(hxx) + std::abs(hxy), std::abs(hxy) + std::abs(hyy)});
    }
    return bound;
  }
  /// out = H v, the Hessian at the current point.
  void hessian_vector(const field_type& v, field_type& out) {
    out.resize(2, x.cols());
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      const double u = x(0, k), w = x(1, k);
      const double hxx = 2 - 4 * b * (w - u * u) + 8 * b * u * u, hxy = -4 * b * u, hyy = 2 * b;
      out(0, k) = hxx * v(0, k) + hxy * v(1, k);
      out(1, k) = hxy * v(0, k) + hyy * v(1, k);
    }
    ++products;
  }
};
static_assert(HessianLandscape<rosenbrock_landscape>);

template <class Solver>
void minimises_rosenbrock(const Solver& solver) {
  rosenbrock_landscape::field_type start(2, 3);
  start << -1.2, 0.5, 1.6, 1.0, -0.4, 2.1;  // columns (x, y): (−1.2, 1), (0.5, −0.4), (1.6, 2.1)
  rosenbrock_landscape l(start);
  const auto r = solver.run(l, gm::convergence::absolute(1e-9));
  MESSAGE(std::string(Solver::name)
          << ": " << std::string(to_string(r.status)) << " after " << r.iterations
          << " iterations, " << r.force_evaluations << " evaluations, E = " << r.energy);
  CHECK(r.converged());
  CHECK(r.force_evaluations == l.evaluations);
  // at the minimum (a, a²) = (1, 1): |F| ≤ 1e-9 puts x within |H⁻¹| 1e-9 of it
  CHECK((l.x - rosenbrock_landscape::field_type::Ones(2, 3)).cwiseAbs().maxCoeff() < 1e-6);
  CHECK(r.energy < 1e-14);
}
}  // namespace

TEST_CASE("the minimisers find Rosenbrock's minimum on an analytic landscape without particles") {
  minimises_rosenbrock(gm::fire2{});
  minimises_rosenbrock(gm::fire{});
  minimises_rosenbrock(gm::nonlinear_cg{});
  minimises_rosenbrock(gm::trust_region{});
#if GRANUM_HAS_LBFGSPP
  minimises_rosenbrock(gm::lbfgs{});
#endif
}

TEST_CASE("minimize leaves the particles in the box: a relaxed packing is valid input elsewhere") {
  // disk 0 sits just inside x = 0 and overlaps disk 1 on its right: relaxation pushes it across
  // the boundary, and the relaxed packing must still lie in [0, L) for a new system to take it
  const double r = 5e-3;
  const vec<double, 2> lengths{10 * r, 10 * r};
  for (const std::string name : {"fire2", "cg", "trust-region"}) {
    particles<double, 2> p;
    p.add_with_density(vec<double, 2>{1e-3 * r, 5 * r}, r, 20.0);
    p.add_with_density(vec<double, 2>{1.9 * r, 5 * r}, r, 20.0);  // moves of 0.05 r: no rebuild
    auto sys = make_system<2>(lengths);
    const auto result =
        gm::minimize(sys, p, gm::make_minimizer(name), gm::convergence::relative(1e-10));
    CAPTURE(name);
    CHECK(result.status != run_status::diverged);
    for (std::size_t i = 0; i < p.size(); ++i) {
      CHECK(sys.boundary().contains(p.positions()[i]));
      // the pushed disk crossed x = 0 and was wrapped to the far side
      if (p.ids()[i] == 0) CHECK(p.positions()[i][0] > 5 * r);
    }
    auto other = make_system<2>(lengths);
    CHECK_NOTHROW(other.prepare(p));
    CHECK(other.potential_energy(p) == doctest::Approx(sys.potential_energy(p)).scale(1e-30));
  }
}

// Degenerate problems: every solver converges or ends with a named status and a message, and
// never returns a non-finite state.
namespace {

const std::vector<std::string> every_solver = {"gradient-descent", "cg", "lbfgs", "fire", "fire2",
                                               "trust-region"};

template <class S>
void check_finite(const particles<S, 2>& p, const gm::minimize_result& r) {
  CHECK(r.status != run_status::diverged);
  CHECK((r.converged() || !r.message.empty()));
  CHECK(std::isfinite(r.energy));
  CHECK(std::isfinite(r.max_force));
  for (const auto& x : p.positions()) CHECK(x.allFinite());
}

}  // namespace

TEST_CASE("below jamming: every minimiser reaches E = 0 to round-off or names why it stopped") {
  // polydisperse disks at φ = 0.6, far below jamming: the minimum is E = 0; descent methods
  // approach it by shrinking overlaps, with max|F|/f̄ of order one, until the overlaps are at
  // the resolution of the positions (converged as unjammed)
  const auto s = testing::random_disks<2>(100, 0.6, 47);
  for (const auto& name : every_solver) {
    if (name == "lbfgs" && !gm::lbfgs_available) continue;
    auto p = s.p;
    auto sys = make_system<2>(s.lengths);
    sys.prepare(p);
    const double start = sys.potential_energy(p);
    gm::convergence c = gm::convergence::relative(1e-10);
    c.max_iterations = 100000;
    const auto r = gm::minimize(sys, p, gm::make_minimizer(name), c);
    MESSAGE(name << ": " << std::string(to_string(r.status)) << " in " << r.iterations
                 << " iterations, E " << start << " -> " << r.energy << " J, " << r.contacts
                 << " contacts; " << r.message);
    CAPTURE(name);
    check_finite(p, r);
    CHECK(r.energy >= 0);
    CHECK(r.energy <= 1e-20 * start);
    if (name != "trust-region") CHECK(r.converged());  // its radius collapses at round-off
  }
}

TEST_CASE("no contacts at all: every minimiser converges at once") {
  // a 5 × 4 square lattice of disks at spacing 3r: E = 0 and F = 0 identically (every
  // displacement small enough is a zero mode)
  const double r = 5e-3;
  particles<double, 2> p0;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j)
      p0.add_with_density(vec<double, 2>{(i + 0.5) * 3 * r, (j + 0.5) * 3 * r}, r, 20.0);
  const vec<double, 2> lengths{15 * r, 12 * r};
  for (const auto& name : every_solver) {
    if (name == "lbfgs" && !gm::lbfgs_available) continue;
    auto p = p0;
    auto sys = make_system<2>(lengths);
    const auto res =
        gm::minimize(sys, p, gm::make_minimizer(name), gm::convergence::relative(1e-10));
    CAPTURE(name);
    check_finite(p, res);
    CHECK(res.converged());
    CHECK(res.iterations == 0);
    CHECK(res.energy == 0);
    CHECK(res.residual == 0);
    CHECK(res.contacts == 0);
  }
}

TEST_CASE("a crystal with a vacancy and a rattler in it: one minimum for every minimiser") {
  // exact zero modes: the crystal's two translations and the rattler's own two
  const double r = 5e-3, a = 9.9e-3;
  auto s = testing::triangular_crystal(8, 8, r, a);
  particles<double, 2> p0;
  const std::size_t hole = 27;
  for (std::size_t i = 0; i < s.p.size(); ++i)
    if (i != hole) p0.add_with_density(s.p.positions()[i], r, 20.0);
  const vec<double, 2> centre = s.p.positions()[hole];
  p0.add_with_density(centre, 0.5 * r, 20.0);  // 0.5r + r < a: touches nobody
  testing::jitter<2>(p0, s.lengths, 0.05 * (2 * r - a), 59);
  p0.positions().back() = centre;
  double first = -1;
  for (const auto& name : every_solver) {
    if (name == "lbfgs" && !gm::lbfgs_available) continue;
    auto p = p0;
    auto sys = make_system<2>(s.lengths);
    gm::convergence c = gm::convergence::relative(1e-10);
    c.max_iterations = 200000;
    const auto res = gm::minimize(sys, p, gm::make_minimizer(name), c);
    MESSAGE(name << ": " << std::string(to_string(res.status)) << " in " << res.iterations
                 << " iterations, E = " << res.energy << " J; " << res.message);
    CAPTURE(name);
    check_finite(p, res);
    REQUIRE(res.converged());
    CHECK(res.message.empty());
    const observe::fabric_measure<2> f = observe::fabric(sys, p);
    CHECK(f.rattlers == 1);
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.ids()[i] == std::int64_t(p.size() - 1)) CHECK(p.positions()[i] == centre);
    if (first < 0) first = res.energy;
    CHECK(res.energy == doctest::Approx(first).epsilon(1e-8));
  }
}

TEST_CASE("float forces: the minimisers reach a relative residual of 1e-5 on a crystal, CG 2e-4") {
  // positions stay double; forces and the law are float, whose sums carry noise of order
  // 1e-7 f̄ √z: 1e-5 is in reach and the energy is the crystal's to float accuracy, except for
  // CG, whose steps stall near 1e-4 (docs/minimize.md): it must end not converged, with its
  // message, at max_iterations
  const double r = 5e-3, a = 9.9e-3, overlap = 2 * r - a;
  const auto s = testing::triangular_crystal(8, 8, r, a);
  const double expected = 3.0 * double(s.p.size()) * 0.5 * testing::stiffness * overlap * overlap;
  for (const auto& name : every_solver) {
    if (name == "lbfgs" && !gm::lbfgs_available) continue;
    particles<float, 2> p;
    for (std::size_t i = 0; i < s.p.size(); ++i)
      p.add_with_density(s.p.positions()[i], float(r), 20.0f);
    auto q = s.p;
    testing::jitter<2>(q, s.lengths, 0.3 * overlap, 61);
    for (std::size_t i = 0; i < p.size(); ++i) p.positions()[i] = q.positions()[i];
    granum::particle_system sys(
        contact::linear_spring_dashpot<float>(float(testing::stiffness), 0.0f),
        boundary::periodic_box<2>(s.lengths), neighbor::verlet_list<2>{});
    gm::convergence c = gm::convergence::relative(1e-5);
    c.max_iterations = 2000;  // the others converge within 150
    const auto res = gm::minimize(sys, p, gm::make_minimizer(name), c);
    MESSAGE(name << " (float): " << std::string(to_string(res.status)) << " in " << res.iterations
                 << " iterations, residual " << res.residual << ", E " << res.energy
                 << " J (crystal " << expected << "); " << res.message);
    CAPTURE(name);
    check_finite(p, res);
    if (name == "cg") {
      CHECK(res.residual <= 2e-4);
    } else {
      CHECK(res.converged());
    }
    CHECK(res.energy == doctest::Approx(expected).epsilon(1e-5));
  }
}

}  // namespace granum_test_minimizers
