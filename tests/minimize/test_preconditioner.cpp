// The trust region's preconditioned inner solve and the warm start of quasi-static steps: the
// block-Jacobi preconditioner is symmetric positive definite where the Hessian's diagonal blocks
// are singular (rattlers) or indefinite; the preconditioned Steihaug–Toint CG keeps the step in
// the M-norm ball; preconditioned and plain trust regions, warm and cold quasi-static steps, reach
// the same minimum on elastic steps (contact set unchanged), in 2D and 3D.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <granum/minimize/hessian.hpp>
#include <granum/minimize/preconditioner.hpp>
#include <granum/run/quasi_static.hpp>

#include "support.hpp"

namespace granum_test_preconditioner {

namespace {
using namespace granum;
namespace gm = granum::minimize;

template <int D>
using shear_protocol = boundary::pure_shear<D, boundary::linear_ramp>;

template <int D>
auto make_shear_system(const vec<double, D>& lengths, double amplitude) {
  return granum::particle_system(contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
                                 boundary::periodic_box<D, shear_protocol<D>>(shear_protocol<D>(
                                     lengths, boundary::linear_ramp{amplitude, 1.0})),
                                 neighbor::verlet_list<D>{});
}

/// A packing relaxed to a relative residual of 1e-12 (random start at packing fraction phi).
template <int D>
testing::scene<D> relaxed(std::size_t n, double phi, std::uint64_t seed) {
  auto s = testing::random_disks<D>(n, phi, seed);
  auto sys = testing::periodic_system<D>(s.lengths);
  REQUIRE(gm::minimize(sys, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  return s;
}

/// Contacts per particle of the landscape's last evaluation.
template <class L>
std::vector<int> contact_counts(const L& l) {
  std::vector<int> z(l.size(), 0);
  for (const auto& c : l.curvature()) ++z[c.i], ++z[c.j];
  return z;
}

/// Positions by particle id.
template <int D>
std::map<std::int64_t, vec<double, D>> by_id(const particles<double, D>& p) {
  std::map<std::int64_t, vec<double, D>> out;
  for (std::size_t k = 0; k < p.size(); ++k) out[p.ids()[k]] = p.positions()[k];
  return out;
}

/// Particle ids of the non-rattlers: those left after removing, until none is left, every
/// particle with fewer than D + 1 contacts among the remaining ones (observe::fabric's rule).
template <class System, int D>
std::vector<std::int64_t> non_rattlers(System& sys, particles<double, D>& p) {
  gm::landscape<System> l(sys, p, true);
  l.evaluate();
  std::vector<bool> gone(p.size(), false);
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<int> z(p.size(), 0);
    for (const auto& c : l.curvature())
      if (!gone[c.i] && !gone[c.j]) ++z[c.i], ++z[c.j];
    for (std::size_t k = 0; k < p.size(); ++k)
      if (!gone[k] && z[k] < D + 1) gone[k] = changed = true;
  }
  std::vector<std::int64_t> out;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (!gone[k]) out.push_back(p.ids()[k]);
  return out;
}

/// max over the given ids of |(x_a − x_b) − mean(x_a − x_b)| (minimum image in `box`, the box
/// both are in), the mean translation removed.
template <int D, class Box>
double max_relative_displacement(const std::map<std::int64_t, vec<double, D>>& a,
                                 const std::map<std::int64_t, vec<double, D>>& b,
                                 const std::vector<std::int64_t>& ids, const Box& box) {
  vec<double, D> mean = vec<double, D>::Zero();
  std::vector<vec<double, D>> d;
  for (auto id : ids) d.push_back(box.minimum_image((a.at(id) - b.at(id)).eval()));
  for (const auto& v : d) mean += v / double(d.size());
  double worst = 0;
  for (const auto& v : d) worst = std::max(worst, (v - mean).norm());
  return worst;
}

template <int D>
void check_block_jacobi(std::size_t n, double phi, std::uint64_t seed) {
  const auto s = relaxed<D>(n, phi, seed);
  auto p = s.p;
  auto sys = testing::periodic_system<D>(s.lengths);
  gm::landscape<decltype(sys)> l(sys, p, true);
  l.evaluate();
  // the diagonal blocks = those of the assembled Hessian
  std::vector<mat<double, D>> blocks;
  l.diagonal_blocks(blocks);
  const Eigen::MatrixXd h = Eigen::MatrixXd(gm::hessian_matrix(sys, p));
  double block_error = 0, block_scale = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Eigen::MatrixXd hk = h.block(D * Eigen::Index(k), D * Eigen::Index(k), D, D);
    block_error = std::max(block_error, (hk - blocks[k]).cwiseAbs().maxCoeff());
    block_scale = std::max(block_scale, hk.cwiseAbs().maxCoeff());
  }
  CHECK(block_error <= 1e-12 * block_scale);
  const auto z = contact_counts(l);
  std::size_t isolated = 0;
  for (int c : z) isolated += c == 0;
  MESSAGE(D << "D: " << isolated << " of " << p.size() << " particles without contacts");
  REQUIRE(isolated > 0);  // singular blocks present
  // an indefinite block: a particle pushed by two contacts along one line (the transverse
  // −(f/d)(I − nnᵀ) terms alone): added by hand to the blocks
  mat<double, D> pinched = mat<double, D>::Zero();
  vec<double, D> axis = vec<double, D>::Zero();
  axis[0] = 1;
  pinched = -2 * 6.0 * (mat<double, D>::Identity() - axis * axis.transpose()) +
            2 * testing::stiffness * 1e-4 * axis * axis.transpose();
  blocks.push_back(pinched);
  REQUIRE(Eigen::SelfAdjointEigenSolver<mat<double, D>>(pinched).eigenvalues().minCoeff() < 0);
  for (double floor : {0.1, 1e-3}) {
    gm::block_jacobi_preconditioner<D> m(floor);
    m.update(blocks);
    CHECK(m.regularised_blocks() >= isolated + 1);
    double min_eigenvalue = std::numeric_limits<double>::infinity(), asymmetry = 0;
    for (std::size_t k = 0; k < m.size(); ++k) {
      const mat<double, D> b = m.block(k), inv = m.inverse_block(k);
      asymmetry = std::max({asymmetry, (b - b.transpose()).norm() / b.norm(),
                            (inv - inv.transpose()).norm() / inv.norm()});
      const auto values = Eigen::SelfAdjointEigenSolver<mat<double, D>>(b).eigenvalues();
      min_eigenvalue = std::min(min_eigenvalue, values.minCoeff());
      CHECK((b * inv - mat<double, D>::Identity()).norm() <= 1e-10);
      if (k < z.size() && z[k] == 0)
        CHECK((b - floor * mat<double, D>::Identity()).norm() <= 1e-12 * floor);
    }
    CHECK(asymmetry <= 1e-14);
    CHECK(min_eigenvalue >= floor * (1 - 1e-12));
    // z = M⁻¹ r is a positive definite form: rᵀ M⁻¹ r > 0 for a random r
    gm::field<D> r = gm::field<D>::Random(D, Eigen::Index(m.size())), out;
    m.apply(r, out);
    CHECK(gm::detail::dot<D>(r, out) > 0);
  }
  // the Cholesky factor of the shifted Hessian, on the same packing (rattlers: singular H)
  for (double shift : {1e-4, 1e-2}) {
    gm::cholesky_preconditioner<D> m(shift);
    m.rebuild(l);
    CHECK(m.shift() == shift);
    CHECK(m.scale() > 0);
    const Eigen::Index rows = h.rows();
    const gm::field<D> a = gm::field<D>::Random(D, Eigen::Index(p.size()));
    const gm::field<D> b = gm::field<D>::Random(D, Eigen::Index(p.size()));
    gm::field<D> ma, mb;
    m.apply(a, ma);
    m.apply(b, mb);
    // symmetric and positive definite
    const double ab = gm::detail::dot<D>(b, ma), ba = gm::detail::dot<D>(a, mb);
    CHECK(std::abs(ab - ba) <= 1e-9 * std::abs(ab));
    CHECK(gm::detail::dot<D>(a, ma) > 0);
    // M⁻¹ inverts (H + σ λ̄ I)/λ̄: applied to that matrix times a, it gives a back
    const Eigen::Map<const Eigen::VectorXd> av(a.data(), rows);
    const Eigen::VectorXd shifted = (h * av + shift * m.scale() * av) / m.scale();
    gm::field<D> back;
    m.apply(gm::field<D>(Eigen::Map<const gm::field<D>>(shifted.data(), D, a.cols())), back);
    CHECK((back - a).norm() <= 1e-6 * a.norm());
    // the rattlers' zero blocks are held by the shift alone: M⁻¹ scales their r by 1/σ
    for (std::size_t k = 0; k < z.size(); ++k) {
      if (z[k] != 0) continue;
      gm::field<D> e = gm::field<D>::Zero(D, Eigen::Index(p.size())), out;
      e(0, Eigen::Index(k)) = 1;
      m.apply(e, out);
      CHECK(out(0, Eigen::Index(k)) == doctest::Approx(1 / shift).epsilon(1e-9));
      break;
    }
  }
}

/// Contacts between the particles `kept` (ids) that overlap by more than 1e-9 of their contact
/// distance: a pair left touching to round-off (|δ| ~ 1e-16 d, no force to speak of) may count
/// in one minimum and not in another that agrees with it to the tolerance, depending on the last
/// bits of the arithmetic; and a rattler, which no force holds, may touch in one and not in the
/// other.
template <class System, class Particles>
std::size_t firm_contacts(const System& sys, const Particles& p,
                          const std::vector<std::int64_t>& kept) {
  const std::set<std::int64_t> ids(kept.begin(), kept.end());
  std::size_t n = 0;
  sys.for_each_contact(p, [&](const auto& c) {
    n += ids.count(p.ids()[c.i]) && ids.count(p.ids()[c.j]) &&
         c.overlap > 1e-9 * (c.distance + c.overlap);
  });
  return n;
}

/// One small isochoric step of a relaxed packing, minimised by the plain and the preconditioned
/// trust region: the same contacts, energy and non-rattler positions.
template <int D>
void check_same_minimum(std::size_t n, double phi, std::uint64_t seed) {
  const auto s = relaxed<D>(n, phi, seed);
  const double tolerance = 1e-12;
  struct outcome {
    gm::minimize_result r;
    particles<double, D> p;
  };
  auto solve = [&](gm::preconditioner_kind kind) {
    auto p = s.p;
    auto sys = make_shear_system<D>(s.lengths, 1e-6);
    sys.prepare(p);
    sys.advance_to(1.0, p);
    sys.boundary().hold();
    gm::trust_region t;
    t.parameters.preconditioner = kind;
    const auto r = gm::minimize(sys, p, t, gm::convergence::relative(tolerance));
    REQUIRE(r.converged());
    return outcome{r, p};
  };
  const outcome plain = solve(gm::preconditioner_kind::none);
  for (auto kind : {gm::preconditioner_kind::block_jacobi, gm::preconditioner_kind::cholesky}) {
    const outcome jacobi = solve(kind);
    MESSAGE(D << "D step: plain " << plain.r.iterations << " iterations, "
              << plain.r.hessian_vector_products << " HVPs; " << std::string(gm::to_string(kind))
              << " " << jacobi.r.iterations << " iterations, " << jacobi.r.hessian_vector_products
              << " HVPs");
    auto after = make_shear_system<D>(s.lengths, 1e-6);
    auto q = plain.p;
    after.prepare(q);
    after.advance_to(1.0, q);
    auto other = make_shear_system<D>(s.lengths, 1e-6);
    auto qj = jacobi.p;
    other.prepare(qj);
    other.advance_to(1.0, qj);
    const auto ids = non_rattlers(after, q);
    REQUIRE(firm_contacts(after, q, ids) == firm_contacts(other, qj, ids));
    CHECK(jacobi.r.energy == doctest::Approx(plain.r.energy).epsilon(1e-12));
    // displacement error ~ residual force / the smallest stiffness of the non-rattlers' network:
    // bounded by the tolerance in units of the mean overlap f̄/k, times a floppiness margin 1e3
    const double bound = 1e3 * tolerance * plain.r.mean_contact_force / testing::stiffness;
    const double worst =
        max_relative_displacement<D>(by_id(plain.p), by_id(jacobi.p), ids, after.boundary());
    MESSAGE("max non-rattler position difference " << worst << " m (bound " << bound << " m)");
    CHECK(worst <= bound);
  }
}

/// A few elastic strain steps, warm-started and cold, with the given solver.
template <int D>
std::pair<std::size_t, std::size_t> check_warm_start(const gm::any_minimizer& solver, std::size_t n,
                                                     double phi, std::uint64_t seed) {
  const auto s = relaxed<D>(n, phi, seed);
  struct run {
    std::vector<double> energy;
    std::vector<std::size_t> contacts;  // firm ones between non-rattlers (firm_contacts)
    std::vector<std::map<std::int64_t, vec<double, D>>> positions;
    std::vector<double> mean_force;
    std::vector<vec<double, D>> lengths;  // the box of each step
    std::vector<std::vector<std::int64_t>> non_rattlers;
    std::size_t iterations = 0;
  };
  auto go = [&](bool warm) {
    auto p = s.p;
    auto sys = make_shear_system<D>(s.lengths, 4e-6);
    quasi_static<gm::any_minimizer> aqs{4, solver, gm::convergence::relative(1e-12)};
    aqs.warm_start = warm;
    run out;
    const auto result =
        run_cycles(aqs, sys, p, 1, [&](const auto& sy, const auto& q, const step_info& info) {
          REQUIRE(info.relaxation->converged());
          out.energy.push_back(info.relaxation->energy);
          auto copy = q;
          auto fixed = testing::periodic_system<D>(sy.boundary().lengths());
          out.non_rattlers.push_back(non_rattlers(fixed, copy));
          out.contacts.push_back(firm_contacts(sy, q, out.non_rattlers.back()));
          out.positions.push_back(by_id(q));
          out.mean_force.push_back(info.relaxation->mean_contact_force);
          out.lengths.push_back(sy.boundary().lengths());
          if (info.step > 1) out.iterations += info.relaxation->iterations;
        });
    REQUIRE(result.status == run_status::completed);
    return out;
  };
  const run cold = go(false), warm = go(true);
  MESSAGE(D << "D " << std::string(gm::name(solver)) << ": iterations of steps 2-4 cold "
            << cold.iterations << ", warm " << warm.iterations);
  REQUIRE(cold.energy.size() == 5);
  for (std::size_t k = 0; k < cold.energy.size(); ++k) {
    CAPTURE(k);
    REQUIRE(cold.contacts[k] == cold.contacts[0]);  // elastic steps
    REQUIRE(warm.contacts[k] == cold.contacts[k]);
    CHECK(warm.energy[k] == doctest::Approx(cold.energy[k]).epsilon(1e-12));
    // the same non-rattler positions, as in the test above (a rattler that slid off its last
    // contact in step 1 is a zero mode: the warm start carries its slide on, at no energy),
    // compared in the box of step k (the preconditioned steps move the packing along its
    // translation zero mode, by about 2e-5 m here, so a particle near the edge may lie across
    // it in one run and not in the other)
    const double bound = 1e3 * 1e-12 * cold.mean_force[k] / testing::stiffness;
    const auto box = testing::periodic_system<D>(cold.lengths[k]);
    CHECK(max_relative_displacement<D>(warm.positions[k], cold.positions[k], cold.non_rattlers[k],
                                       box.boundary()) <= bound);
  }
  return std::pair{cold.iterations, warm.iterations};
}
/// A stable packing jittered within its basin: fire-newton returns to the trust region's minimum,
/// and its Newton phase ran.
template <int D>
void check_hybrid(std::size_t n, double phi, std::uint64_t seed) {
  const auto s = relaxed<D>(n, phi, seed);
  auto sys = testing::periodic_system<D>(s.lengths);
  auto reference = s.p;
  const auto tr =
      gm::minimize(sys, reference, gm::trust_region{}, gm::convergence::relative(1e-12));
  REQUIRE(tr.converged());
  auto p = s.p;
  testing::jitter<D>(p, s.lengths, 1e-3 * testing::min_radius, seed + 1);
  const auto r =
      gm::minimize(sys, p, gm::make_minimizer("fire-newton"), gm::convergence::relative(1e-10));
  MESSAGE(D << "D fire-newton: " << r.iterations << " iterations, " << r.hessian_vector_products
            << " HVPs");
  REQUIRE(r.converged());
  CHECK(r.residual <= 1e-10);
  CHECK(r.hessian_vector_products > 0);
  CHECK(r.energy == doctest::Approx(tr.energy).epsilon(1e-10));
}
}  // namespace

TEST_CASE("preconditioned Steihaug-Toint CG: Newton step inside, the M-norm ball's boundary") {
  using F = gm::field<2>;
  Eigen::Matrix2d h;
  h << 30, 1, 1, 2;
  const auto hvp = [&](const F& v, F& out) { out = h * v; };
  struct diagonal {
    Eigen::Matrix2d m;
    void apply(const F& r, F& z) const { z = m.inverse() * r; }
  } jacobi{Eigen::Vector2d(30, 2).asDiagonal()};
  F g(2, 1), s;
  g << 1.0, -2.0;
  gm::steihaug_workspace<2> w;
  {
    const auto r = gm::steihaug<2>(hvp, jacobi, g, 10.0, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::converged);
    CHECK((s - F(-h.inverse() * g)).norm() <= 1e-12);
    CHECK(r.predicted == doctest::Approx(-0.5 * g.col(0).dot(h.inverse() * g.col(0))));
    const double m_norm = std::sqrt(s.col(0).dot(jacobi.m * s.col(0)));
    CHECK(r.step_norm == doctest::Approx(m_norm));
  }
  {  // the first step is along −M⁻¹g, cut at ‖s‖_M = Δ
    const double radius = 1e-3;
    const auto r = gm::steihaug<2>(hvp, jacobi, g, radius, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::boundary);
    CHECK(std::sqrt(s.col(0).dot(jacobi.m * s.col(0))) == doctest::Approx(radius));
    const Eigen::Vector2d first = -(jacobi.m.inverse() * g.col(0));
    CHECK((s.col(0).normalized() - first.normalized()).norm() <= 1e-12);
  }
  {  // indefinite: negative curvature, on the M-norm boundary with a model decrease
    Eigen::Matrix2d hi;
    hi << 1, 0, 0, -1;
    const auto hvp_i = [&](const F& v, F& out) { out = hi * v; };
    const diagonal m{Eigen::Vector2d(4, 1).asDiagonal()};
    F g2(2, 1);
    g2 << 1e-3, 1.0;
    const auto r = gm::steihaug<2>(hvp_i, m, g2, 0.5, 1e-14, 10, s, w);
    CHECK(r.exit == gm::steihaug_exit::negative_curvature);
    CHECK(std::sqrt(s.col(0).dot(m.m * s.col(0))) == doctest::Approx(0.5));
    CHECK(r.predicted < 0);
    CHECK(r.predicted ==
          doctest::Approx(g2.col(0).dot(s.col(0)) + 0.5 * s.col(0).dot(hi * s.col(0))));
  }
}

TEST_CASE(
    "block-Jacobi and Cholesky preconditioners: symmetric positive definite with rattlers, 2D and "
    "3D") {
  check_block_jacobi<2>(200, 0.85, 101);
  check_block_jacobi<3>(150, 0.655, 103);
}

TEST_CASE("elastic step: the preconditioned and plain trust regions reach one minimum, 2D/3D") {
  check_same_minimum<2>(200, 0.86, 107);
  check_same_minimum<3>(150, 0.67, 109);
}

TEST_CASE("elastic steps: warm-started and cold quasi-static steps agree, 2D and 3D") {
  check_warm_start<2>(gm::make_minimizer("trust-region"), 200, 0.9, 113);
  check_warm_start<3>(gm::make_minimizer("trust-region"), 150, 0.67, 127);
  // FIRE's linear convergence gains from the closer start
  const auto [cold, warm] = check_warm_start<2>(gm::make_minimizer("fire"), 200, 0.86, 113);
  CHECK(warm < cold);
}

TEST_CASE("warm start: the last step's non-affine displacement extrapolated, without its mean") {
  // a hand-made "relaxation": every particle moved by a common translation t plus its own w_k;
  // the next step starts from its affine map plus ratio·(w_k − mean w), ratio = e₂·e₁/e₁·e₁ of
  // the logarithmic strain increments
  constexpr int D = 2;
  auto s = testing::random_disks<D>(60, 0.8, 157);
  auto sys = make_shear_system<D>(s.lengths, 1e-3);
  auto p = s.p;
  sys.prepare(p);
  granum::detail::warm_start_state<D> warm;
  const vec<double, D> l0 = sys.boundary().lengths();
  sys.advance_to(0.3, p);
  warm.start_step(sys, p, l0);  // the first step starts cold: nothing added
  const vec<double, D> l1 = sys.boundary().lengths();
  std::mt19937_64 rng(159);
  std::uniform_real_distribution<double> u(-1e-5, 1e-5);
  const vec<double, D> t(3e-4, -2e-4);
  std::map<std::int64_t, vec<double, D>> w;
  vec<double, D> mean = vec<double, D>::Zero();
  for (std::size_t k = 0; k < p.size(); ++k) {
    const vec<double, D> wk(u(rng), u(rng));
    w[p.ids()[k]] = wk;
    mean += wk / double(p.size());
    p.positions()[k] = sys.boundary().wrap((p.positions()[k] + t + wk).eval());
  }
  sys.update_neighbors(p);
  warm.end_step(sys, p);
  sys.advance_to(1.0, p);
  const auto affine = by_id(p);  // the map of the relaxed positions, before the warm start
  const vec<double, D> l2 = sys.boundary().lengths();
  vec<double, D> e1, e2;
  for (int a = 0; a < D; ++a) e1[a] = std::log(l1[a] / l0[a]), e2[a] = std::log(l2[a] / l1[a]);
  const double ratio = e2.dot(e1) / e1.squaredNorm();
  REQUIRE(ratio > 2);  // the second strain increment is the larger
  warm.start_step(sys, p, l1);
  double worst = 0;
  for (const auto& [id, x] : by_id(p)) {
    const vec<double, D> moved = sys.boundary().minimum_image((x - affine.at(id)).eval());
    worst = std::max(worst, (moved - ratio * (w.at(id) - mean)).norm());
  }
  CHECK(worst <= 1e-15);
}

TEST_CASE("fire-newton: the trust region's minimum of a jittered packing, 2D and 3D") {
  check_hybrid<2>(200, 0.86, 131);
  check_hybrid<3>(150, 0.67, 139);
  {  // bad parameters are refused by name
    gm::fire_newton h;
    h.retry_factor = 1.5;
    auto s = testing::random_disks<2>(20, 0.9, 151);
    auto sys = testing::periodic_system<2>(s.lengths);
    CHECK_THROWS_WITH_AS(gm::minimize(sys, s.p, h, {}),
                         doctest::Contains("fire-newton retry factor"), invalid_input);
  }
}

}  // namespace granum_test_preconditioner
