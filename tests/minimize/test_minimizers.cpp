// Every minimiser finds the known minimum of small problems; descent methods never raise the
// energy; Steihaug handles negative curvature and the boundary; a system without a Hessian is
// refused at compile time; the minimisers run on an analytic landscape without particles.
#include <doctest/doctest.h>

#include <Eigen/LU>
#include <limits>
#include <string>

#include "support.hpp"

namespace {
using namespace granum;
namespace gm = granum::minimize;

template <int D>
auto make_system(const vec<double, D>& lengths) {
  return granum::particle_system(contact::linear_spring_dashpot<double>(testing::stiffness, 0.2938),
                                 boundary::periodic_box<D>(lengths), neighbor::verlet_list<D>{});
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
