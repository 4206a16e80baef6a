// FIRE on frictional systems (minimize/frictional_landscape.hpp): a particle squeezed between two
// frictional walls against the analytic static answer and Coulomb's limit, and a sheared
// frictional packing against invariants of a static frictional state (force and torque balance,
// Coulomb's bound, a symmetric stress, a committed state that is its own minimum, one answer for
// both FIRE variants on an elastic step, elastic reversibility), and μ = 0 against the
// frictionless landscape.
#include <doctest/doctest.h>

#include <cmath>
#include <tuple>
#include <type_traits>

#include <granum/frictional_system.hpp>
#include <granum/run/observers.hpp>

#include "support.hpp"

namespace granum_test_friction_statics {

namespace {
using namespace granum;
namespace gm = granum::minimize;

// A particle of radius 1 m and mass 1 kg between the walls y = 5 m (normal +y) and
// y = 5 + 2r − 2δ (normal −y), each overlapping it by δ = 1e-3 m (f_n = k_n δ = 100 N), loaded
// sideways by the body force m g along x. Friction holds it while m g < 2 μ f_n = 100 N, with each
// wall's spring stretched by u: m g = 2 k_t u. With rotation free, the two contact points' slips
// u + θ d and u − θ d give the torque −2 k_t d² θ: θ = 0.
constexpr double kn = 1e5, kt = 2e4, mu = 0.5, overlap = 1e-3, bottom = 5;

template <int D>
struct squeezed {
  using law = contact::linear_spring_dashpot<double>;
  using friction = contact::linear_coulomb_friction<double>;
  using system = frictional_system<law, friction, boundary::periodic_box<D>,
                                   neighbor::verlet_list<D>, damping::no_background_friction,
                                   boundary::gravity<D>>;
  system sys;
  rotating_particles<double, D> p;
  vec<double, D> start;

  squeezed(double load, bool locked)
      : sys(law(kn, 50.0), friction(kt, 10.0, mu),
            boundary::periodic_box<D>(boundary::fixed_shape<D>{vec<double, D>::Constant(40.0)}),
            {}, {}, boundary::gravity<D>(load * vec<double, D>::Unit(0)),
            {boundary::flat_wall<D>(vec<double, D>::Unit(1), bottom),
             boundary::flat_wall<D>(-vec<double, D>::Unit(1), -(bottom + 2 - 2 * overlap))}) {
    start = vec<double, D>::Constant(20.0);
    start[1] = bottom + 1 - overlap;
    p.add(start, 1.0, 1.0);
    if (locked) p.lock_rotation(0);
  }
  double torque_norm() const {
    if constexpr (D == 2) {
      return std::abs(double(p.torques()[0]));
    } else {
      return p.torques()[0].norm();
    }
  }
};

template <int D>
void check_squeezed(bool locked) {
  const double load = 40;  // N, below 2 μ f_n = 100 N
  squeezed<D> s(load, locked);
  gm::convergence c;
  c.tolerance = 1e-12;
  const auto r = gm::minimize(s.sys, s.p, gm::fire2{}, c);
  REQUIRE(r.converged());
  const double u = s.p.positions()[0][0] - s.start[0];
  const double expected = load / (2 * kt);
  MESSAGE("D = " << D << ", rotation " << std::string(locked ? "locked" : "free") << ": u = " << u
                 << " m (m g/(2 k_t) = " << expected << "), " << r.iterations
                 << " FIRE iterations, wall forces " << s.sys.wall_forces()[0].transpose()
                 << " / " << s.sys.wall_forces()[1].transpose());
  CHECK(u == doctest::Approx(expected).epsilon(1e-8));
  CHECK(std::abs(s.p.positions()[0][1] - s.start[1]) < 1e-12);
  for (int w = 0; w < 2; ++w) {
    CHECK(s.sys.wall_forces()[w][0] == doctest::Approx(load / 2).epsilon(1e-8));
    CHECK(std::abs(s.sys.wall_forces()[w][1]) == doctest::Approx(kn * overlap).epsilon(1e-8));
    // the committed spring holds k_t u
    const auto& contact = s.sys.wall_contact(std::size_t(w), 0);
    CHECK(contact.tangential[0] == doctest::Approx(-load / 2).epsilon(1e-8));
    CHECK(contact.history.displacement.norm() == doctest::Approx(expected).epsilon(1e-8));
  }
  // at rest in force and torque
  CHECK(s.p.forces()[0].norm() < 1e-9 * load);
  CHECK(s.torque_norm() < 1e-9 * load);
  // the committed state is its own minimum: a second increment starts converged
  const auto again = gm::minimize(s.sys, s.p, gm::fire2{}, c);
  CHECK(again.converged());
  CHECK(again.iterations == 0);
}

template <int D>
void check_slides(bool locked) {
  const double load = 120;  // N, above 2 μ f_n = 100 N: no static state exists
  squeezed<D> s(load, locked);
  gm::convergence c;
  c.tolerance = 1e-10;
  c.max_iterations = 20000;
  const auto r = gm::minimize(s.sys, s.p, gm::fire{}, c);
  const double u = s.p.positions()[0][0] - s.start[0];
  MESSAGE("D = " << D << ", load 120 N: " << r.message << "; u = " << u << " m");
  CHECK(!r.converged());
  CHECK(std::abs(u) > 100 * load / (2 * kt));
  // both springs at Coulomb's bound after the slide
  for (int w = 0; w < 2; ++w)
    CHECK(s.sys.wall_contact(std::size_t(w), 0).tangential.norm() ==
          doctest::Approx(mu * kn * overlap).epsilon(1e-6));
}
}  // namespace

TEST_CASE_TEMPLATE("FIRE holds a particle squeezed between frictional walls at u = m g/(2 k_t), "
                   "with rotation locked or free",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_squeezed<T::value>(true);
  check_squeezed<T::value>(false);
}

TEST_CASE_TEMPLATE("FIRE finds no static state for a load above Coulomb's limit", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_slides<T::value>(false);
}

TEST_CASE_TEMPLATE("rolling resistance holds a ball on an incline while tan θ ≤ μ_r, and only then",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  // On the wall y = 5 under g = (sin θ, −cos θ) (1 m/s²), rotation free: friction holds the
  // contact point with F_t = m g sin θ, whose torque about the centre the rolling spring must
  // balance, R* |f_r| ≤ μ_r R* m g cos θ (R* = r): at rest iff tan θ ≤ μ_r (< μ), to O(δ/r).
  using law = contact::linear_spring_dashpot<double>;
  using friction = contact::linear_coulomb_friction<double>;
  using rolling = contact::rolling_resistance<double>;
  const double mu_r = 0.1;
  auto relax = [&](double tan_theta) {
    const double theta = std::atan(tan_theta);
    vec<double, D> gravity = vec<double, D>::Zero();
    gravity[0] = std::sin(theta);
    gravity[1] = -std::cos(theta);
    frictional_system sys(law(kn, 0.0), friction(kt, 0.0, mu),
                          boundary::periodic_box<D>(
                              boundary::fixed_shape<D>{vec<double, D>::Constant(40.0)}),
                          neighbor::verlet_list<D>{}, damping::no_background_friction{},
                          boundary::gravity<D>(gravity),
                          {boundary::flat_wall<D>(vec<double, D>::Unit(1), bottom)},
                          dashpot_velocity::full, rolling(kt, 0.0, mu_r));
    rotating_particles<double, D> p;
    vec<double, D> x = vec<double, D>::Constant(20.0);
    x[1] = bottom + 1 - std::cos(theta) / kn;
    p.add(x, 1.0, 1.0);
    gm::convergence c;
    c.tolerance = 1e-10;
    c.max_iterations = 100000;
    const auto r = gm::minimize(sys, p, gm::fire2{}, c);
    const auto& contact = sys.wall_contact(0, 0);
    MESSAGE("D = " << D << ", tan θ = " << tan_theta << ": " << (r.converged() ? "at rest" : r.message)
                   << ", |f_t| = " << contact.tangential.norm() << " N, |f_r| = "
                   << contact.rolling.force.norm() << " N (m g sin θ = " << std::sin(theta) << ")");
    return std::tuple(r.converged(), contact.tangential.norm(), contact.rolling.force.norm(),
                      std::sin(theta));
  };
  const auto [held, ft, fr, load] = relax(0.05);
  CHECK(held);
  CHECK(ft == doctest::Approx(load).epsilon(1e-8));
  // the torques balance about the centre: the tangential force acts at the plane, d = r − δ from
  // it, the rolling torque at R* = r: r |f_r| = (r − δ) |f_t|, δ = m g cos θ/k_n
  CHECK(fr == doctest::Approx(load * (1 - std::cos(std::atan(0.05)) / kn)).epsilon(1e-8));
  const auto [rolls_away, ft2, fr2, load2] = relax(0.15);
  CHECK(!rolls_away);
  CHECK(fr2 == doctest::Approx(mu_r * std::cos(std::atan(0.15))).epsilon(1e-6));
}

namespace {
/// A jammed frictionless packing (FIRE from random positions), as rotating particles.
template <int D>
auto frictional_packing(std::size_t n, double phi, std::uint64_t seed) {
  auto scene = testing::random_disks<D>(n, phi, seed);
  auto plain = testing::periodic_system<D>(scene.lengths);
  gm::convergence c;
  c.tolerance = 1e-12;
  const auto r = gm::minimize(plain, scene.p, gm::fire2{}, c);
  REQUIRE(r.converged());
  return std::pair(scene.lengths, rotating_particles<double, D>::from(scene.p));
}

template <int D>
auto sheared_system(const vec<double, D>& lengths, double friction_coefficient) {
  using protocol = boundary::pure_shear<D, boundary::linear_ramp>;
  return frictional_system(
      contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
      contact::linear_coulomb_friction<double>(2.0 / 7.0 * testing::stiffness, 0.0,
                                               friction_coefficient),
      boundary::periodic_box<D, protocol>(protocol(lengths, boundary::linear_ramp{1.0, 1.0})),
      neighbor::verlet_list<D>{});
}

/// The full contact stress (Love–Weber, no kinetic part): asymmetric unless torques balance.
template <class System, class P>
mat<double, System::dimension> full_stress(const System& sys, const P& p) {
  return observe::stress(sys, p, false);
}

/// The largest |f_t|/(μ f_n) over the committed contacts.
template <class System, class P>
double coulomb_ratio(const System& sys, const P& p, double friction_coefficient) {
  double worst = 0;
  sys.for_each_contact(p, [&](const auto& c) {
    worst = std::max(worst, c.tangential.norm() / (friction_coefficient * c.elastic_force));
  });
  return worst;
}
}  // namespace

TEST_CASE_TEMPLATE("a frictional packing after a strain step: force and torque balance, Coulomb's "
                   "bound, a symmetric stress, and the committed state its own minimum",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  auto [lengths, p] = frictional_packing<D>(D == 2 ? 200 : 150, D == 2 ? 0.86 : 0.66, 5);
  auto sys = sheared_system<D>(lengths, mu);
  gm::convergence c;
  c.tolerance = 1e-10;
  sys.prepare(p);
  const auto stress0 = full_stress(sys, p);
  sys.advance_to(2e-3, p);  // λ = 1.002: a strain step with sliding contacts
  CHECK(sys.static_box_ratio()[0] == doctest::Approx(1.002));
  const auto r = gm::minimize(sys, p, gm::fire2{}, c);
  REQUIRE(r.converged());
  CHECK(sys.static_box_ratio() == vec<double, D>::Ones());
  const auto stress = full_stress(sys, p);
  const double asymmetry = (stress - stress.transpose()).norm() / stress.norm();
  const double coulomb = coulomb_ratio(sys, p, mu);
  std::size_t sliding = 0, contacts = 0;
  sys.for_each_contact(p, [&](const auto& k) {
    ++contacts;
    sliding += k.tangential.norm() > (1 - 1e-9) * mu * k.elastic_force ? 1 : 0;
  });
  MESSAGE("D = " << D << ": " << r.iterations << " FIRE iterations, residual " << r.residual
                 << ", " << contacts << " contacts, " << sliding << " at Coulomb's bound, max |f_t|/(μ f_n) = "
                 << coulomb << ", stress asymmetry " << asymmetry << ", σ_xx " << stress0(0, 0)
                 << " → " << stress(0, 0));
  CHECK(sliding > 0);
  CHECK(coulomb <= 1 + 1e-12);
  CHECK(asymmetry < 1e-8);
  for (std::size_t i = 0; i < p.size(); ++i) {
    CHECK(p.velocities()[i].norm() == 0);
    CHECK(p.forces()[i].norm() <= 1e-9 * r.mean_contact_force);
  }
  // the committed histories and positions are the state's own minimum
  const auto again = gm::minimize(sys, p, gm::fire2{}, c);
  CHECK(again.converged());
  CHECK(again.iterations == 0);
  CHECK((full_stress(sys, p) - stress).norm() <= 1e-12 * stress.norm());
}

TEST_CASE_TEMPLATE("an elastic frictional strain step: both FIRE variants reach one state, and "
                   "the step and its reverse return to the start",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  auto [lengths, start] = frictional_packing<D>(D == 2 ? 200 : 150, D == 2 ? 0.86 : 0.66, 6);
  const double sticky = 100;  // nothing slides at a step this small
  gm::convergence c;
  c.tolerance = 1e-11;
  auto relax = [&](const auto& solver, double t, auto& sys, auto& p) {
    sys.advance_to(t, p);
    const auto r = gm::minimize(sys, p, solver, c);
    REQUIRE(r.converged());
    return full_stress(sys, p);
  };
  auto sys_a = sheared_system<D>(lengths, sticky);
  auto sys_b = sheared_system<D>(lengths, sticky);
  auto pa = start, pb = start;
  sys_a.prepare(pa);
  sys_b.prepare(pb);
  const auto stress0 = full_stress(sys_a, pa);
  const auto sa = relax(gm::fire{}, 1e-6, sys_a, pa);
  const auto sb = relax(gm::fire2{}, 1e-6, sys_b, pb);
  const double change = (sa - stress0).norm();
  MESSAGE("D = " << D << ": stress change of the step " << change << ", fire against fire2 "
                 << (sa - sb).norm() << ", Coulomb ratio " << coulomb_ratio(sys_a, pa, sticky));
  CHECK(change > 1e-6 * stress0.norm());
  CHECK((sa - sb).norm() < 1e-4 * change);
  // back to the start: the springs unload along the path they loaded
  const auto back = relax(gm::fire2{}, 0.0, sys_a, pa);
  MESSAGE("D = " << D << ": after the reverse step |σ − σ₀| = " << (back - stress0).norm());
  CHECK((back - stress0).norm() < 1e-3 * change);
}

TEST_CASE("a frictional system with μ = 0 relaxes to the frictionless landscape's state") {
  constexpr int D = 2;
  auto [lengths, p] = frictional_packing<D>(200, 0.86, 7);
  auto sys = sheared_system<D>(lengths, 0.0);
  particles<double, D> plain;
  for (std::size_t i = 0; i < p.size(); ++i)
    plain.add(p.positions()[i], p.radii()[i], p.masses()[i], vec<double, D>::Zero(), p.ids()[i]);
  using protocol = boundary::pure_shear<D, boundary::linear_ramp>;
  granum::particle_system reference(
      contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
      boundary::periodic_box<D, protocol>(protocol(lengths, boundary::linear_ramp{1.0, 1.0})),
      neighbor::verlet_list<D>{});
  gm::convergence c;
  c.tolerance = 1e-11;
  sys.prepare(p);
  reference.prepare(plain);
  sys.advance_to(2e-3, p);
  reference.advance_to(2e-3, plain);
  REQUIRE(gm::minimize(sys, p, gm::fire2{}, c).converged());
  REQUIRE(gm::minimize(reference, plain, gm::fire2{}, c).converged());
  const auto a = full_stress(sys, p);
  const auto b = observe::stress(reference, plain);
  const double ea = observe::energies(sys, p).potential;
  const double eb = observe::energies(reference, plain).potential;
  MESSAGE("μ = 0: σ " << a(0, 0) << ", " << a(1, 1) << " against " << b(0, 0) << ", " << b(1, 1)
                      << "; E_pot " << ea << " against " << eb);
  CHECK((a - b).norm() < 1e-6 * b.norm());
  CHECK(ea == doctest::Approx(eb).epsilon(1e-6));
}

namespace {
/// One symmetric cycle of K quasi-static strain steps (amplitude g) of a frictional packing,
/// checked at every step (converged, torque balance, Coulomb's bound); returns the work the box
/// did on the packing over the cycle and the sum of its steps' magnitudes (its scale).
template <int D>
std::pair<double, double> cycle_work(double friction_coefficient, double amplitude,
                                     std::size_t steps) {
  auto [lengths, p] = frictional_packing<D>(D == 2 ? 200 : 150, D == 2 ? 0.86 : 0.66, 8);
  using protocol = boundary::pure_shear<D, boundary::symmetric_sine>;
  frictional_system sys(
      contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
      contact::linear_coulomb_friction<double>(2.0 / 7.0 * testing::stiffness, 0.0,
                                               friction_coefficient),
      boundary::periodic_box<D, protocol>(protocol(lengths, boundary::symmetric_sine{amplitude, 1.0})),
      neighbor::verlet_list<D>{});
  gm::convergence c;
  c.tolerance = 1e-10;
  // the work of the box on the particles over a step: W = Σ_a V σ_aa (−Δ ln L_a) (σ compression
  // positive: compressing an axis, Δ ln L < 0, takes work in), trapezoid between the step's ends
  double work = 0, scale = 0, asymmetry = 0, coulomb = 0;
  std::size_t failed = 0;
  mat<double, D> previous_stress;
  vec<double, D> previous_lengths;
  bool first = true;
  const auto observer = [&](const auto& s, const auto& q, const step_info& info) {
    failed += info.relaxation->converged() ? 0 : 1;
    const mat<double, D> sigma = full_stress(s, q);
    const vec<double, D> l = s.boundary().lengths();
    asymmetry = std::max(asymmetry, (sigma - sigma.transpose()).norm() / sigma.norm());
    coulomb = std::max(coulomb, coulomb_ratio(s, q, friction_coefficient));
    if (!first) {
      for (int a = 0; a < D; ++a) {
        const double term = -0.5 * (sigma(a, a) * l.prod() + previous_stress(a, a) * previous_lengths.prod()) *
                            std::log(l[a] / previous_lengths[a]);
        work += term;
        scale += std::abs(term);
      }
    }
    first = false;
    previous_stress = sigma;
    previous_lengths = l;
  };
  const auto r = gm::aqs(sys, p, steps, 1, gm::fire2{}, c, observer);
  MESSAGE("D = " << D << ", μ = " << friction_coefficient << ", g = " << amplitude << ", " << steps
                 << " steps: " << r.message << "; W = " << work << " J of Σ|ΔW| " << scale
                 << ", stress asymmetry ≤ " << asymmetry << ", max |f_t|/(μ f_n) " << coulomb);
  CHECK(r.ok());
  CHECK(failed == 0);
  CHECK(asymmetry < 1e-8);
  CHECK(coulomb <= 1 + 1e-12);
  return {work, scale};
}
}  // namespace

TEST_CASE_TEMPLATE("a quasi-static strain cycle of a frictional packing: reversible while it "
                   "sticks, dissipating when it slides",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  // a cycle of amplitude 1e-5 with μ = 100: no contact slides, the loop encloses no work (the
  // trapezoid rule's error aside)
  const auto [w_stick, s_stick] = cycle_work<D>(100.0, 1e-5, 16);
  CHECK(std::abs(w_stick) < 1e-5 * s_stick);
  // amplitude 1e-3 with μ = 0.3: contacts slide, and the box's net work is dissipated
  const auto [w_slide, s_slide] = cycle_work<D>(0.3, 1e-3, 16);
  CHECK(w_slide > 1e-4 * s_slide);
}

}  // namespace granum_test_friction_statics
