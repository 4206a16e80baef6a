// The static solvers, AQS and the elastic moduli in 3D, against a face-centred cubic crystal of
// equal spheres (every sphere an inversion centre: forces vanish, the energy and the affine
// moduli follow from its 12 bonds, and no relaxation lowers the moduli) and against invariants
// of random packings (energy decrease, one basin for every solver, the work of the box).
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "support.hpp"

namespace granum_test_3d {

namespace {
using namespace granum;
namespace gm = granum::minimize;

auto make_system(const vec<double, 3>& lengths) {
  return granum::particle_system(contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
                                 boundary::periodic_box<3>(lengths), neighbor::verlet_list<3>{});
}

/// n³ cubic cells of an fcc crystal of spheres of radius r at nearest-neighbour distance d < 2r.
testing::scene<3> fcc_crystal(int n, double r, double d) {
  const double cell = std::sqrt(2.0) * d;
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  testing::scene<3> s;
  s.lengths = vec<double, 3>::Constant(n * cell);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis)
          s.p.add_with_density(vec<double, 3>((i + b[0] + 0.25) * cell, (j + b[1] + 0.25) * cell,
                                              (k + b[2] + 0.25) * cell),
                               r, 2500.0);
  return s;
}

/// The six bonds per sphere of the fcc lattice (each of the 12 neighbours counted once).
std::array<vec<double, 3>, 6> fcc_bonds(double d) {
  const double h = d / std::sqrt(2.0);
  return {vec<double, 3>{h, h, 0}, {h, -h, 0}, {h, 0, h}, {h, 0, -h}, {0, h, h}, {0, h, -h}};
}

/// Stress of the fcc crystal under the affine stretch diag(λ) (no relaxation: none happens),
/// σ = (N/V) Σ_bonds f(ℓ) ℓ ⊗ ℓ / |ℓ|, f = k (2r − |ℓ|), compression positive.
mat<double, 3> fcc_stress(double r, double d, const vec<double, 3>& stretch) {
  const double cell = std::sqrt(2.0) * d;
  const double density = 4 / (cell * cell * cell * stretch.prod());  // spheres per volume
  mat<double, 3> sigma = mat<double, 3>::Zero();
  for (const auto& b : fcc_bonds(d)) {
    const vec<double, 3> l = stretch.cwiseProduct(b);
    const double f = testing::stiffness * (2 * r - l.norm());
    sigma += density * f * l * l.transpose() / l.norm();
  }
  return sigma;
}

template <class Solver>
void check_fcc(const Solver& solver) {
  const double r = 5e-3, d = 9.9e-3, overlap = 2 * r - d;
  auto s = fcc_crystal(3, r, d);
  auto sys = make_system(s.lengths);
  const double expected = 6.0 * double(s.p.size()) * 0.5 * testing::stiffness * overlap * overlap;
  sys.prepare(s.p);
  CHECK(sys.potential_energy(s.p) == doctest::Approx(expected).epsilon(1e-12));
  testing::jitter<3>(s.p, s.lengths, 0.3 * overlap, 5);
  const double jittered = sys.potential_energy(s.p);
  const auto result = gm::minimize(sys, s.p, solver, gm::convergence::relative(1e-10));
  MESSAGE(std::string(Solver::name)
          << ": fcc " << std::string(to_string(result.status)) << " in " << result.iterations
          << " iterations, energy " << jittered << " -> " << result.energy << " J (crystal "
          << expected << ")");
  REQUIRE(result.converged());
  CHECK(jittered > expected);
  CHECK(result.contacts == 6 * s.p.size());
  CHECK(result.energy == doctest::Approx(expected).epsilon(1e-9));
  CHECK(result.mean_contact_force == doctest::Approx(testing::stiffness * overlap).epsilon(1e-8));
}

}  // namespace

TEST_CASE("every minimiser relaxes a jittered compressed fcc crystal to its lattice energy") {
  check_fcc(gm::trust_region{});
  check_fcc(gm::fire2{});
  check_fcc(gm::nonlinear_cg{});
  check_fcc(gm::gradient_descent{});
}

namespace {

struct fcc_moduli {
  gm::elastic_moduli_result<3> measured;
  double bulk, shear, pressure;  // from the bond sum
};

/// The moduli of the fcc crystal from the Hessian, and from central differences of its bond
/// sum in the log strains of SPEC §3 (compression positive): pure shear ε_xx = −γ/2,
/// ε_yy = γ/2 (stretch e^{−ε}); isotropic ε_αα = ε_v/3.
fcc_moduli measure_fcc() {
  const double r = 5e-3, d = 9.9e-3;
  auto s = fcc_crystal(3, r, d);
  auto sys = make_system(s.lengths);
  sys.prepare(s.p);
  fcc_moduli out{gm::elastic_moduli(sys, s.p), 0, 0, 0};
  const double h = 1e-5;
  const auto shear = [&](double gamma) {
    const auto sigma =
        fcc_stress(r, d, vec<double, 3>{std::exp(gamma / 2), std::exp(-gamma / 2), 1});
    return (sigma(1, 1) - sigma(0, 0)) / 2;
  };
  const auto pressure = [&](double ev) {
    return fcc_stress(r, d, vec<double, 3>::Constant(std::exp(-ev / 3))).trace() / 3;
  };
  out.shear = 0.5 * (shear(h) - shear(-h)) / (2 * h);
  out.bulk = 0.5 * (pressure(h) - pressure(-h)) / (2 * h);
  out.pressure = pressure(0);
  const auto& m = out.measured;
  MESSAGE("fcc: B = " << m.bulk_modulus_B << " Pa (affine " << m.affine_bulk_modulus_B << ", bonds "
                      << out.bulk << "), G = " << m.shear_modulus_G << " Pa (affine "
                      << m.affine_shear_modulus_G << ", bonds " << out.shear
                      << "), p = " << m.pressure << " Pa (bonds " << out.pressure << ")");
  return out;
}

}  // namespace

TEST_CASE("fcc: the affine (Born) moduli and the pressure = those of its bonds") {
  const fcc_moduli f = measure_fcc();
  const auto& m = f.measured;
  CHECK(m.contacts == 6 * 4 * 27);
  CHECK(m.pressure == doctest::Approx(f.pressure).epsilon(1e-10));
  CHECK(m.affine_bulk_modulus_B == doctest::Approx(f.bulk).epsilon(1e-7));
  CHECK(m.affine_shear_modulus_G == doctest::Approx(f.shear).epsilon(1e-7));
}

// Every sphere of a Bravais crystal is an inversion centre: Ξ = 0 and no relaxation lowers the
// moduli, so the relaxed moduli equal the affine ones, which have closed forms for nearest-
// neighbour springs (bond length d, overlap δ = 2r − d, one sphere per volume d³/√2):
//   p = 2√2 k δ/d²,   B = ½ dp/dε_v = (√2 k/(3d)) (1 + 2δ/d),   G = ½ dτ/dγ = (√2 k/(4d²)) (r −
//   4δ),
// and dp/dγ = dτ/dε_v = 0 by cubic symmetry. Ξ is zero only to rounding, and H is singular
// along the translations: this guards the projection of the translations out of the solve.
TEST_CASE("fcc: the relaxed moduli = the crystal's analytic moduli (translations projected out)") {
  const double r = 5e-3, d = 9.9e-3, delta = 2 * r - d, k = testing::stiffness;
  const double pressure = 2 * std::sqrt(2.0) * k * delta / (d * d);
  const double bulk = std::sqrt(2.0) * k / (3 * d) * (1 + 2 * delta / d);
  const double shear = std::sqrt(2.0) * k / (4 * d * d) * (r - 4 * delta);
  const fcc_moduli f = measure_fcc();
  const auto& m = f.measured;
  CHECK(m.converged);
  CHECK(std::isfinite(m.relative_residual));
  CHECK(m.pressure == doctest::Approx(pressure).epsilon(1e-10));
  CHECK(f.bulk == doctest::Approx(bulk).epsilon(1e-7));  // the bond sum agrees with the forms
  CHECK(f.shear == doctest::Approx(shear).epsilon(1e-7));
  CHECK(m.bulk_modulus_B == doctest::Approx(bulk).epsilon(1e-9));
  CHECK(m.shear_modulus_G == doctest::Approx(shear).epsilon(1e-9));
  CHECK(m.dpressure_dshear == doctest::Approx(0).scale(m.shear_modulus_G));
  CHECK(m.dtau_dvolumetric == doctest::Approx(0).scale(m.shear_modulus_G));
}

TEST_CASE("3D random packing: energy falls, and every minimiser finds the same basin") {
  auto s = testing::random_disks<3>(150, 0.66, 83);
  auto sys = make_system(s.lengths);
  sys.prepare(s.p);
  const double start = sys.potential_energy(s.p);
  auto relaxed = s.p;
  const auto first =
      gm::minimize(sys, relaxed, gm::trust_region{}, gm::convergence::relative(1e-12));
  REQUIRE(first.converged());
  CHECK(first.energy < 1e-2 * start);
  // A small jitter stays in the basin: each solver must return to the same energy.
  const double mean_overlap = first.mean_contact_force / testing::stiffness;
  for (const std::string name : {"trust-region", "fire2", "fire", "cg", "lbfgs"}) {
    if (name == "lbfgs" && !gm::lbfgs_available) continue;
    auto p = relaxed;
    testing::jitter<3>(p, s.lengths, 0.01 * mean_overlap, 89);
    const double jittered = sys.potential_energy(p);
    const auto r = gm::minimize(sys, p, gm::make_minimizer(name), gm::convergence::relative(1e-10));
    CAPTURE(name);
    REQUIRE(r.converged());
    CHECK(r.energy < jittered);
    CHECK(r.energy == doctest::Approx(first.energy).epsilon(1e-8));
  }
}

TEST_CASE("3D AQS: the box's work equals the energy change of a stable crystal; G from a step") {
  // fcc: affine at every step, so E(γ) − E(0) = V ∫ τ dγ (isochoric: Σ σ_αα dε_αα = τ dγ).
  const double r = 5e-3, d = 9.9e-3;
  const auto crystal = fcc_crystal(3, r, d);
  using protocol = boundary::pure_shear<3, boundary::linear_ramp>;
  const double amplitude = 2e-3;
  std::vector<double> energy, tau, gamma;
  const auto record = [&](const auto& sy, const auto& q, const step_info& info) {
    const gm::minimize_result& m = *info.relaxation;
    CHECK(m.converged());
    energy.push_back(m.energy);
    tau.push_back(observe::deviatoric_stress<3>(observe::stress(sy, q, false)));
    gamma.push_back(observe::deviatoric_strain(sy.boundary()));
  };
  {
    auto p = crystal.p;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
                                boundary::periodic_box<3, protocol>(protocol(
                                    crystal.lengths, boundary::linear_ramp{amplitude, 1.0})),
                                neighbor::verlet_list<3>{});
    const auto run =
        gm::aqs(sys, p, 40, 1, gm::trust_region{}, gm::convergence::relative(1e-10), record);
    REQUIRE(run.status == run_status::completed);
  }
  REQUIRE(energy.size() == 41);
  const double volume = crystal.lengths.prod();
  double work = 0;
  for (std::size_t k = 1; k < energy.size(); ++k)
    work += volume * 0.5 * (tau[k] + tau[k - 1]) * (gamma[k] - gamma[k - 1]);
  MESSAGE("fcc AQS: gamma " << gamma.back() << ", energy change " << energy.back() - energy.front()
                            << " J, work " << work << " J");
  CHECK(gamma.back() == doctest::Approx(2 * std::log1p(amplitude)).epsilon(1e-12));
  CHECK(energy.back() - energy.front() == doctest::Approx(work).epsilon(1e-4));
  CHECK(tau.back() > tau.front());

  // random packing: G of the moduli = ½ Δτ/Δγ of one small AQS step
  auto s = testing::random_disks<3>(150, 0.66, 97);
  auto sys0 = make_system(s.lengths);
  REQUIRE(
      gm::minimize(sys0, s.p, gm::trust_region{}, gm::convergence::relative(1e-12)).converged());
  const auto moduli = gm::elastic_moduli(sys0, s.p);
  REQUIRE(moduli.converged);
  tau.clear(), gamma.clear(), energy.clear();
  auto p = s.p;
  granum::particle_system sys(
      contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
      boundary::periodic_box<3, protocol>(protocol(s.lengths, boundary::linear_ramp{1e-7, 1.0})),
      neighbor::verlet_list<3>{});
  gm::aqs(sys, p, 1, 1, gm::trust_region{}, gm::convergence::relative(1e-12), record);
  REQUIRE(tau.size() == 2);
  const double g_step = 0.5 * (tau[1] - tau[0]) / (gamma[1] - gamma[0]);
  MESSAGE("3D random packing: G = " << moduli.shear_modulus_G << " Pa (affine "
                                    << moduli.affine_shear_modulus_G << "), AQS step " << g_step);
  CHECK(moduli.shear_modulus_G > 0);
  CHECK(moduli.shear_modulus_G < moduli.affine_shear_modulus_G);
  CHECK(moduli.shear_modulus_G == doctest::Approx(g_step).epsilon(2e-3));
}

}  // namespace granum_test_3d
