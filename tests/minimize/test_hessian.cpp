// The exact Hessian, matrix-free and assembled, against finite differences of the force; the
// two-disk eigenvalues (κ along the normal, −f/d across); the landscape's evaluation without
// curvature (the vectorised loop) against the one with it.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <random>

#include "support.hpp"

namespace granum_test_hessian {

namespace {
using namespace granum;
namespace gm = granum::minimize;

template <int D, class Law>
void check_hessian(const Law& law, std::uint64_t seed) {
  auto s = testing::random_disks<D>(D == 2 ? 40 : 30, D == 2 ? 0.95 : 0.7, seed);
  granum::particle_system sys(law, boundary::periodic_box<D>(s.lengths), neighbor::all_pairs{});
  sys.prepare(s.p);
  gm::landscape l(sys, s.p, true);
  l.evaluate();
  REQUIRE(l.state().contacts > std::size_t(s.p.size()));
  // the landscape's force is the system's force at rest
  sys.compute_forces(s.p);
  for (std::size_t i = 0; i < s.p.size(); ++i)
    CHECK((l.force().col(Eigen::Index(i)) - s.p.forces()[i]).norm() <= 1e-12 * l.max_force());
  {  // the evaluation without curvature (vectorised where the build allows) = the one with it
    gm::landscape lean(sys, s.p, false);
    lean.evaluate();
    const auto &a = l.state(), &b = lean.state();
    CHECK(b.contacts == a.contacts);
    CHECK((b.force - a.force).cwiseAbs().maxCoeff() <= 1e-12 * a.max_force);
    CHECK(b.energy == doctest::Approx(a.energy).epsilon(1e-13));
    CHECK(b.virial == doctest::Approx(a.virial).epsilon(1e-13));
    CHECK(b.mean_contact_force == doctest::Approx(a.mean_contact_force).epsilon(1e-13));
    CHECK(b.max_relative_overlap == doctest::Approx(a.max_relative_overlap).epsilon(1e-13));
  }

  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  const Eigen::Index n = Eigen::Index(s.p.size());
  gm::field<D> v(D, n);
  for (Eigen::Index k = 0; k < v.size(); ++k) v.data()[k] = normal(rng);
  gm::field<D> hv;
  l.hessian_vector(v, hv);
  // H v = −(F(x + h v) − F(x − h v)) / (2h)
  const double h = 1e-9;
  l.move(v, h);
  l.evaluate();
  const gm::field<D> plus = l.force();
  l.move(v, -2 * h);
  l.evaluate();
  const gm::field<D> minus = l.force();
  l.move(v, h);
  const gm::field<D> difference = -(plus - minus) / (2 * h);
  const double scale = hv.cwiseAbs().maxCoeff();
  CHECK((difference - hv).cwiseAbs().maxCoeff() <= 1e-5 * scale);
  // assembled = matrix-free
  const Eigen::SparseMatrix<double> H = gm::hessian_matrix(sys, s.p);
  CHECK(H.rows() == D * n);
  const Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(v.data(), D * n);
  const Eigen::VectorXd product = H * flat;
  CHECK((product - Eigen::Map<const Eigen::VectorXd>(hv.data(), D * n)).cwiseAbs().maxCoeff() <=
        1e-12 * scale);
  CHECK((Eigen::MatrixXd(H) - Eigen::MatrixXd(H).transpose()).cwiseAbs().maxCoeff() == 0.0);
  // translations are zero modes
  gm::field<D> shift = gm::field<D>::Zero(D, n);
  shift.row(0).setOnes();
  gm::field<D> h_shift;
  l.hessian_vector(shift, h_shift);
  CHECK(h_shift.cwiseAbs().maxCoeff() <= 1e-12 * scale);
  MESSAGE("D = " << D << ": |H v − FD|/|H v| = " << (difference - hv).cwiseAbs().maxCoeff() / scale
                 << " with " << l.state().contacts << " contacts");
}

template <int D, class Law>
void check_two_disks(const Law& law) {
  const double r = 5e-3, d = 9.7e-3;
  vec<double, D> direction = vec<double, D>::Zero();
  direction[0] = 0.6;
  direction[1] = 0.8;
  const vec<double, D> centre = vec<double, D>::Constant(0.05);
  particles<double, D> p;
  p.add_with_density(centre + 0.5 * d * direction, r, 20.0);
  p.add_with_density(centre - 0.5 * d * direction, r, 20.0);
  granum::particle_system sys(law, boundary::periodic_box<D>(vec<double, D>::Constant(0.1)),
                              neighbor::all_pairs{});
  sys.prepare(p);
  const contact::normal_contact<double> c{2 * r - d, 0.0, r, r};
  const double kappa = law.stiffness(c), f = law.elastic_force(c);
  // the block
  const mat<double, D> block = gm::contact_hessian_block<D>(direction, kappa, f, d);
  Eigen::SelfAdjointEigenSolver<mat<double, D>> eb(block);
  CHECK(eb.eigenvalues()[D - 1] == doctest::Approx(kappa));
  for (int a = 0; a < D - 1; ++a) CHECK(eb.eigenvalues()[a] == doctest::Approx(-f / d));
  CHECK((block * direction - kappa * direction).norm() <= 1e-9 * kappa);
  // the assembled two-particle Hessian: 2κ, −2f/d (D − 1 times) and D zero modes
  const Eigen::MatrixXd H(gm::hessian_matrix(sys, p));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eh(H);
  std::vector<double> ev(eh.eigenvalues().data(), eh.eigenvalues().data() + 2 * D);
  std::sort(ev.begin(), ev.end());
  for (int a = 0; a < D - 1; ++a) CHECK(ev[std::size_t(a)] == doctest::Approx(-2 * f / d));
  for (int a = D - 1; a < 2 * D - 1; ++a) CHECK(std::abs(ev[std::size_t(a)]) <= 1e-9 * kappa);
  CHECK(ev[2 * D - 1] == doctest::Approx(2 * kappa));
}
}  // namespace

TEST_CASE_TEMPLATE("Hessian-vector product and assembled Hessian = −∂F/∂x, harmonic", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_hessian<T::value>(contact::linear_spring_dashpot<double>(testing::stiffness, 0.3),
                          21 + T::value);
}

TEST_CASE_TEMPLATE("Hessian-vector product and assembled Hessian = −∂F/∂x, Hertz", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_hessian<T::value>(contact::hertz<double>(1e7, 0.1), 31 + T::value);
}

TEST_CASE_TEMPLATE("two disks: eigenvalues κ along the normal and −f/d across", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_two_disks<T::value>(contact::linear_spring_dashpot<double>(testing::stiffness, 0.3));
  check_two_disks<T::value>(contact::hertz<double>(1e7, 0.1));
}

}  // namespace granum_test_hessian
