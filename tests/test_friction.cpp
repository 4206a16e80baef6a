// The frictional system: a particle on a flat wall against the analytic answers of rigid-body
// mechanics with Coulomb friction, the history through rebuilds, reorders and wraps, the
// frictionless limit against particle_system, and the energy balance of a sheared frictional
// packing.
#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <type_traits>

#include <granum/run/observers.hpp>

#include "support.hpp"

namespace granum_test_friction {

namespace {
using namespace granum;

// A frictionless scene carries nothing of friction or rotation.
template <class P>
concept turns = requires(P& p) {
  p.angular_velocities();
  p.torques();
};
template <class C>
concept has_tangential_force = requires(const C& c) { c.tangential; };
static_assert(!turns<particles<double, 2>> && !turns<particles<float, 3>>);
static_assert(turns<rotating_particles<double, 2>> && turns<rotating_particles<float, 3>>);
static_assert(sizeof(rotating_particles<double, 2>) ==
              sizeof(particles<double, 2>) + 3 * sizeof(std::vector<double>));
static_assert(HistoryFreeContactLaw<contact::linear_spring_dashpot<double>>);
static_assert(!has_tangential_force<contact_view<2>> && has_tangential_force<frictional_contact_view<2>>);
// A frictional scene without rolling resistance stores no rolling spring.
using plain_frictional = frictional_system<contact::linear_spring_dashpot<double>,
                                           contact::linear_coulomb_friction<double>,
                                           boundary::periodic_box<2>, neighbor::verlet_list<2>>;
static_assert(!plain_frictional::resists_rolling &&
              sizeof(plain_frictional::contact_state) ==
                  sizeof(contact::tangential_spring<double, 2>) + sizeof(vec<double, 2>));

// The wall scene: one particle of radius 1 m and mass 1 kg resting on the wall y = 5 m under
// the body force m g with g = (F/m, −1 m/s²) (normal load N = 1 N, horizontal pull F), μ = 0.5.
constexpr double radius = 1, mass = 1, kn = 1e5, gamma_n = 200, kt = 2e4, gamma_t = 20, mu = 0.5;
constexpr double dt = 1e-4, wall_height = 5;

/// Velocity Verlet steps of dt from t until end.
template <class System, class Particles>
void run_verlet_until(System& sys, Particles& p, double& t, double end) {
  const velocity_verlet stepper;
  while (t < end - 0.5 * dt) {
    stepper.do_step(sys, p, t, dt);
    t += dt;
  }
}

template <int D>
struct wall_scene {
  using law = contact::linear_spring_dashpot<double>;
  using friction = contact::linear_coulomb_friction<double>;
  using box = boundary::periodic_box<D>;
  using system = frictional_system<law, friction, box, neighbor::verlet_list<D>,
                                   damping::no_background_friction, boundary::gravity<D>>;

  system sys;
  rotating_particles<double, D> p;
  double t = 0;

  wall_scene(double pull, vec<double, D> v0, typename rotating_particles<double, D>::angular_type
                                                 omega0, bool locked)
      : sys(law(kn, gamma_n), friction(kt, gamma_t, mu),
            box(boundary::fixed_shape<D>{vec<double, D>::Constant(40.0)}), {}, {},
            boundary::gravity<D>(unit(0) * (pull / mass) - unit(1)),
            {boundary::flat_wall<D>(unit(1), wall_height)}) {
    vec<double, D> x = vec<double, D>::Constant(20.0);
    x[1] = wall_height + radius - mass / kn;  // at rest under the load
    p.add(x, radius, mass, v0, omega0);
    if (locked) p.lock_rotation(0);
    sys.prepare(p);
  }
  static vec<double, D> unit(int a) { return vec<double, D>::Unit(a); }
  void run_until(double end) { run_verlet_until(sys, p, t, end); }
  double vx() const { return p.velocities()[0][0]; }
  /// The velocity of the contact point's material along x: v_x + (ω × (−a ŷ))_x = v_x + ω_z a.
  double contact_point_vx() const {
    const double arm = p.positions()[0][1] - wall_height;
    if constexpr (D == 2) {
      return vx() + p.angular_velocities()[0] * arm;
    } else {
      return vx() + p.angular_velocities()[0][2] * arm;
    }
  }
  /// dv_x/dt between t1 and t2.
  double acceleration(double t1, double t2) {
    run_until(t1);
    const double v1 = vx();
    run_until(t2);
    return (vx() - v1) / (t2 - t1);
  }
};

template <int D>
typename rotating_particles<double, D>::angular_type spin_about_z(double w) {
  if constexpr (D == 2) {
    return w;
  } else {
    return vec<double, 3>(0, 0, w);
  }
}

// I/(m r²): rolling without slipping under a pull F at the centre gives a = F/(m(1 + κ)), with
// the friction F κ/(1 + κ) it needs, so rolling holds while F < μN (1 + κ)/κ (3 μN for a disk,
// 3.5 μN for a sphere).
template <int D>
constexpr double kappa = inertia_factor<D>();

template <int D>
void check_pulled(double pull, bool locked, double expected) {
  wall_scene<D> s(pull, vec<double, D>::Zero(), spin_about_z<D>(0), locked);
  const double a = s.acceleration(0.5, 1.0);
  MESSAGE("D = " << D << ", F = " << pull << " N, rotation " << std::string(locked ? "locked" : "free")
                 << ": a = " << a << " m/s², expected " << expected);
  CHECK(a == doctest::Approx(expected).epsilon(5e-3).scale(1.0));
}
}  // namespace

TEST_CASE_TEMPLATE("a particle pulled on a frictional wall: sticks, rolls and slides as rigid-body "
                   "mechanics says",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const double normal = mass * 1.0;  // N = m g
  SUBCASE("rotation locked: at rest below μN, a = (F − μN)/m above") {
    wall_scene<D> s(0.8 * mu * normal, vec<double, D>::Zero(), spin_about_z<D>(0), true);
    const auto x0 = s.p.positions()[0];
    s.run_until(1.0);
    MESSAGE("D = " << D << ", F = 0.8 μN, locked: |Δx| = " << (s.p.positions()[0] - x0).norm()
                   << " m, v_x = " << s.vx());
    CHECK((s.p.positions()[0] - x0).norm() < 1e-4);  // the spring's stretch F/k_t = 2e-5 m
    CHECK(std::abs(s.vx()) < 1e-4);
    // at rest the wall carries the weight and the pull: the force on it is m g
    const auto on_wall = s.sys.wall_forces()[0];
    CHECK(on_wall[0] == doctest::Approx(0.8 * mu * normal).epsilon(1e-3));
    CHECK(on_wall[1] == doctest::Approx(-normal).epsilon(1e-6));
    check_pulled<D>(1.6 * mu * normal, true, (1.6 * mu * normal - mu * normal) / mass);
  }
  SUBCASE("rotation free: rolls with a = F/(m(1 + κ)) below μN(1 + κ)/κ, slides above") {
    const double limit = mu * normal * (1 + kappa<D>) / kappa<D>;
    const double rolling = 0.8 * limit;
    check_pulled<D>(rolling, false, rolling / (mass * (1 + kappa<D>)));
    const double sliding = 1.2 * limit;
    check_pulled<D>(sliding, false, (sliding - mu * normal) / mass);
    // and rolling means the contact point is at rest
    wall_scene<D> s(rolling, vec<double, D>::Zero(), spin_about_z<D>(0), false);
    s.run_until(1.0);
    CHECK(std::abs(s.contact_point_vx()) < 1e-3 * std::abs(s.vx()));
  }
}

TEST_CASE_TEMPLATE("a spinning or sliding particle on a frictional wall ends rolling at the "
                   "speed angular momentum about the contact gives, whatever μ",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  // angular momentum about the contact point is conserved: m v a + I ω is the same before and
  // after, and rolling has v = −ω a
  const double k = kappa<D>;
  SUBCASE("spinning at ω₀ from rest: |v| = κ ω₀ r/(1 + κ) (ω₀r/3, 2ω₀r/7)") {
    const double omega0 = 2;
    wall_scene<D> s(0, vec<double, D>::Zero(), spin_about_z<D>(omega0), false);
    s.run_until(3.0);
    const double expected = -k * omega0 * radius / (1 + k);
    MESSAGE("D = " << D << ": v = " << s.vx() << " m/s, expected " << expected);
    CHECK(s.vx() == doctest::Approx(expected).epsilon(2e-3));
    CHECK(std::abs(s.contact_point_vx()) < 1e-3 * std::abs(s.vx()));
  }
  SUBCASE("sliding at v₀ without spin: v = v₀/(1 + κ) (2v₀/3, 5v₀/7)") {
    const double v0 = 1;
    wall_scene<D> s(0, v0 * vec<double, D>::Unit(0), spin_about_z<D>(0), false);
    s.run_until(2.0);
    MESSAGE("D = " << D << ": v = " << s.vx() << " m/s, expected " << v0 / (1 + k));
    CHECK(s.vx() == doctest::Approx(v0 / (1 + k)).epsilon(2e-3));
    CHECK(std::abs(s.contact_point_vx()) < 1e-3 * std::abs(s.vx()));
  }
}

TEST_CASE_TEMPLATE("an oblique impact that slides throughout: the tangential impulse is μ times "
                   "the normal one, and the spin follows from it",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  // An elastic normal law (γ_n = 0: f_n ≥ 0, restitution 1, J_n = 2 m v_n). While the contact
  // point slides throughout, |J_t| = μ J_n: the centre's tangential velocity falls by 2 μ v_n and
  // ω changes by −J_t r/I; it slides throughout while v_t > 2 μ v_n (1 + 1/κ) (Brach; Maw et al.).
  using law = contact::linear_spring_dashpot<double>;
  using friction = contact::linear_coulomb_friction<double>;
  using box = boundary::periodic_box<D>;
  const double vn = 0.1, vt = 1.0, mu_impact = 0.3;
  REQUIRE(vt > 2 * mu_impact * vn * (1 + 1 / kappa<D>));
  frictional_system sys(law(kn, 0.0), friction(kt, gamma_t, mu_impact),
                        box(boundary::fixed_shape<D>{vec<double, D>::Constant(40.0)}),
                        neighbor::verlet_list<D>{}, damping::no_background_friction{},
                        boundary::no_body_force{}, {boundary::flat_wall<D>(vec<double, D>::Unit(1), wall_height)});
  rotating_particles<double, D> p;
  vec<double, D> x = vec<double, D>::Constant(20.0), v = vec<double, D>::Zero();
  x[1] = wall_height + radius + 1e-3;
  v[0] = vt;
  v[1] = -vn;
  p.add(x, radius, mass, v);
  sys.prepare(p);
  const velocity_verlet stepper;
  double t = 0;
  bool touched = false;
  for (int step = 0; step < 100000; ++step) {
    stepper.do_step(sys, p, t, dt);
    t += dt;
    const double gap = p.positions()[0][1] - wall_height - radius;
    touched |= gap < 0;
    if (touched && gap > 1e-3) break;
  }
  REQUIRE(touched);
  double omega = 0;  // about z
  if constexpr (D == 2) {
    omega = p.angular_velocities()[0];
  } else {
    omega = p.angular_velocities()[0][2];
  }
  const double expected_vt = vt - 2 * mu_impact * vn;
  const double expected_omega = -2 * mu_impact * mass * vn * radius / (kappa<D> * mass * radius * radius);  // −J_t r/I
  MESSAGE("D = " << D << ": after the impact v = (" << p.velocities()[0][0] << ", "
                 << p.velocities()[0][1] << ") m/s, ω = " << omega << " rad/s; expected v_t = "
                 << expected_vt << ", v_n = " << vn << ", ω = " << expected_omega);
  CHECK(p.velocities()[0][0] == doctest::Approx(expected_vt).epsilon(1e-4));
  CHECK(p.velocities()[0][1] == doctest::Approx(vn).epsilon(1e-4));
  CHECK(omega == doctest::Approx(expected_omega).epsilon(1e-3));
}

TEST_CASE_TEMPLATE("rolling resistance: a ball rolling on a wall decelerates at μ_r g/(1 + κ) and "
                   "comes to rest",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  // Rolling without slipping (v = −ω r) against the resisting torque μ_r r f_n (R* = r at a
  // wall, f_n = m g): m v̇ = F, I ω̇ = r F + μ_r r m g, v̇ = −ω̇ r give v̇ = −μ_r g/(1 + κ).
  using law = contact::linear_spring_dashpot<double>;
  using friction = contact::linear_coulomb_friction<double>;
  using rolling = contact::rolling_resistance<double>;
  using box = boundary::periodic_box<D>;
  const double mu_r = 0.1, v0 = 0.2, g = 1;
  frictional_system sys(law(kn, gamma_n), friction(kt, gamma_t, mu),
                        box(boundary::fixed_shape<D>{vec<double, D>::Constant(40.0)}),
                        neighbor::verlet_list<D>{}, damping::no_background_friction{},
                        boundary::gravity<D>(-g * vec<double, D>::Unit(1)),
                        {boundary::flat_wall<D>(vec<double, D>::Unit(1), wall_height)},
                        dashpot_velocity::full, rolling(kt, gamma_t, mu_r));
  static_assert(decltype(sys)::resists_rolling);
  rotating_particles<double, D> p;
  vec<double, D> x = vec<double, D>::Constant(20.0);
  x[1] = wall_height + radius - mass * g / kn;
  p.add(x, radius, mass, v0 * vec<double, D>::Unit(0), spin_about_z<D>(-v0 / radius));
  sys.prepare(p);
  double t = 0;
  auto run_until = [&](double end) { run_verlet_until(sys, p, t, end); };
  run_until(0.5);
  const double v1 = p.velocities()[0][0];
  run_until(1.5);
  const double a = (p.velocities()[0][0] - v1) / 1.0;
  const double expected = -mu_r * g / (1 + kappa<D>);
  run_until(v0 / -expected + 2.0);  // past the stop
  MESSAGE("D = " << D << ": a = " << a << " m/s² (expected " << expected << "), at t = " << t
                 << " s v = " << p.velocities()[0][0] << " m/s");
  CHECK(a == doctest::Approx(expected).epsilon(2e-3));
  CHECK(std::abs(p.velocities()[0][0]) < 1e-3 * v0);
}

TEST_CASE_TEMPLATE("a belt wall drags a resting particle at μg until it moves with it; half the "
                   "wall's work is dissipated",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  using system = typename wall_scene<D>::system;
  const double belt = 0.5;  // the wall's surface speed [m/s]; μ g = 0.5 m/s²: sticks at t = 1 s
  system sys(contact::linear_spring_dashpot<double>(kn, gamma_n),
             contact::linear_coulomb_friction<double>(kt, gamma_t, mu),
             boundary::periodic_box<D>(boundary::fixed_shape<D>{vec<double, D>::Constant(40.0)}),
             {}, {}, boundary::gravity<D>(-vec<double, D>::Unit(1)),
             {boundary::flat_wall<D>(vec<double, D>::Unit(1), wall_height, 0.0,
                                     belt * vec<double, D>::Unit(0))});
  rotating_particles<double, D> p;
  vec<double, D> x = vec<double, D>::Constant(20.0);
  x[1] = wall_height + radius - mass / kn;
  p.add(x, radius, mass);
  p.lock_rotation(0);  // sliding only
  sys.prepare(p);
  // the contact slides from the start, so its spring already holds the dashpot's share
  // (γ_t |v_t| + μN)/k_t: energy that the run releases into the friction's ledger
  const auto start = observe::energies(sys, p);
  double t = 0;
  auto run_until = [&](double end) { run_verlet_until(sys, p, t, end); };
  run_until(0.5);
  const double v_half = p.velocities()[0][0];
  run_until(2.0);
  const double v_end = p.velocities()[0][0];
  const auto e = observe::energies(sys, p);
  const auto& ledger = sys.ledger();
  MESSAGE("D = " << D << ": v(0.5 s) = " << v_half << ", v(2 s) = " << v_end << " m/s; wall work "
                 << ledger.work_walls << " J, friction " << e.dissipated_friction << " J, dashpot "
                 << e.dissipated_dashpot << " J, body " << ledger.work_body << " J, kinetic "
                 << e.kinetic << " J, potential " << start.potential << " -> " << e.potential
                 << " J, balance " << start.balance << " -> " << e.balance << " J");
  CHECK(v_half == doctest::Approx(mu * 1.0 * 0.5).epsilon(2e-3));
  CHECK(v_end == doctest::Approx(belt).epsilon(1e-3));
  // the wall works μ m g · belt over the sliding time belt/(μ g): m belt², half of it kinetic
  CHECK(ledger.work_walls == doctest::Approx(mass * belt * belt).epsilon(5e-3));
  CHECK(std::abs(e.dissipated_friction -
                 (0.5 * mass * belt * belt + start.potential - e.potential)) < 1e-4 * ledger.work);
  CHECK(std::abs(e.balance - start.balance) < 1e-4 * ledger.work);
}

TEST_CASE("frictional history survives a rebuild, a reorder and a wrap across the boundary") {
  constexpr int D = 2;
  using friction = contact::linear_coulomb_friction<double>;
  const double r = 0.5, k_t = 1e3;
  frictional_system sys(contact::linear_spring_dashpot<double>(1e4, 0), friction(k_t, 0, 10),
                        boundary::periodic_box<D>(testing::cube<D>(20)),
                        neighbor::verlet_list<D>{});
  rotating_particles<double, D> p;
  // the pair: a at the right edge, b on top of it (overlap 0.01 m); then spectators apart
  p.add({19.5, 10.0}, r, 1.0, {1.0, 0.0});
  p.add({19.5, 10.99}, r, 1.0);
  for (int k = 0; k < 12; ++k) p.add({1.5 + 1.4 * k, 2.0 + (k % 3)}, r, 1.0);
  for (int k = 0; k < 3; ++k) p.add({5.0 + 4.0 * k, 10.0}, r, 1.0);  // in the pair's row of cells
  sys.prepare(p);
  const double step = 1e-3;
  sys.compute_forces(p, step);  // ξ = v_t Δt = 1e-3 m along x for the pair (a relative to b)
  auto index_of = [&](std::int64_t id) {
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.ids()[i] == id) return i;
    FAIL("no particle with id " << id);
    return std::size_t(0);
  };
  const double expected = -k_t * 1e-3;  // f_t on a
  CHECK(p.forces()[index_of(0)][0] == doctest::Approx(expected).epsilon(1e-12));
  for (auto& v : p.velocities()) v.setZero();
  const std::size_t builds = sys.search().rebuild_count();
  const std::size_t reorders = sys.search().reorder_count();
  const std::size_t a_before = index_of(0);
  // a rigid shift of everything by (1.0, 0.3) m: the pair crosses x = L and is wrapped
  for (auto& x : p.positions()) x += vec<double, D>(1.0, 0.3);
  sys.update_neighbors(p);
  sys.compute_forces(p);
  CHECK(sys.search().rebuild_count() > builds);
  CHECK(sys.search().reorder_count() > reorders);
  CHECK(index_of(0) != a_before);                // reordered
  CHECK(p.positions()[index_of(0)][0] < 1.0);    // wrapped
  CHECK(p.forces()[index_of(0)][0] == doctest::Approx(expected).epsilon(1e-12));
  CHECK(p.forces()[index_of(1)][0] == doctest::Approx(-expected).epsilon(1e-12));
  // torques: both (−a n) × f_t, with arms 0.495 m, n along y and f_t along x on a
  CHECK(p.torques()[index_of(0)] == doctest::Approx(p.torques()[index_of(1)]).epsilon(1e-12));
  CHECK(std::abs(p.torques()[index_of(0)]) == doctest::Approx(0.495 * k_t * 1e-3).epsilon(1e-9));
  // a contact that opens forgets its spring
  p.positions()[index_of(1)][1] += 0.2;
  sys.compute_forces(p);
  p.positions()[index_of(1)][1] -= 0.2;
  sys.compute_forces(p);
  CHECK(std::abs(p.forces()[index_of(0)][0]) < 1e-15);
}

TEST_CASE_TEMPLATE("without friction the frictional system gives particle_system's forces", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const int n = D == 2 ? 12 : 6;
  const double r0 = 5e-3;
  auto plain = testing::lattice_packing<double, D>(n, r0, 0.02, 0.05, 0.05, 0.05, 21);
  auto spinning = rotating_particles<double, D>::from(plain);
  const double side = n * 2 * r0 * 0.98;
  using protocol = boundary::pure_shear<D, boundary::one_sided_cosine>;
  auto box = [&] {
    return boundary::periodic_box<D, protocol>(
        protocol(testing::cube<D>(side), boundary::one_sided_cosine{0.01, 1.0}));
  };
  const contact::linear_spring_dashpot<double> law(1e4, 0.3);
  granum::particle_system reference(law, box(), neighbor::verlet_list<D>{});
  // μ = 0: no tangential force and an empty spring
  frictional_system sys(law, contact::linear_coulomb_friction<double>(3e3, 0.1, 0.0), box(),
                        neighbor::verlet_list<D>{});
  reference.prepare(plain);
  sys.prepare(spinning);
  reference.advance_to(0.05, plain);  // a deforming box: the affine velocity enters the dashpot
  reference.compute_forces(plain);
  sys.advance_to(0.05, spinning);
  sys.compute_forces(spinning, 1e-5);
  REQUIRE(plain.ids() == spinning.ids());
  double worst = 0, scale = 0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    worst = std::max(worst, (plain.forces()[i] - spinning.forces()[i]).norm());
    scale = std::max(scale, plain.forces()[i].norm());
  }
  MESSAGE("D = " << D << ": max |ΔF| = " << worst << " N of forces up to " << scale << " N");
  CHECK(scale > 0);
  CHECK(worst < 1e-12 * scale);
  const auto a = observe::stress(reference, plain);
  const auto b = observe::stress(sys, spinning);
  CHECK((a - b).norm() < 1e-12 * a.norm());
  CHECK(observe::energies(reference, plain).potential ==
        doctest::Approx(observe::energies(sys, spinning).potential).epsilon(1e-12));
}

namespace {
// A dense frictional packing sheared through one cycle: the largest balance error relative to
// the largest energy term, and the energies booked.
// Hertzian: Hertz contacts with Mindlin's friction, as stiff as the linear law at δ = 0.01 r0.
template <int D, bool Hertzian = false>
double frictional_balance_error(double steps_per_contact, double friction_coefficient,
                                dashpot_velocity contacts = dashpot_velocity::full) {
  const double r0 = 5e-3, k = 1e4;
  const testing::balance_packing<D> scene(D == 2 ? 12 : 6, k, r0);
  auto p = rotating_particles<double, D>::from(scene.particles_of(r0));
  const double side = scene.side, gamma_n = scene.gamma_n, tc = scene.collision_time;
  const double dt = tc / steps_per_contact;
  using protocol = boundary::pure_shear<D, boundary::one_sided_cosine>;
  boundary::periodic_box<D, protocol> box(
      protocol(testing::cube<D>(side), boundary::one_sided_cosine{0.02, 60 * tc}));
  auto laws = [&] {
    if constexpr (Hertzian) {
      const double delta = 0.01 * r0, a = std::sqrt(0.5 * r0 * delta);  // R* = r0/2
      return std::pair(contact::hertz<double>(k / (1.5 * std::sqrt(delta)),
                                              gamma_n / std::sqrt(delta)),
                       contact::mindlin_coulomb_friction<double>(2.0 / 7.0 * k / (8 * a),
                                                                 0.5 * gamma_n,
                                                                 friction_coefficient));
    } else {
      return std::pair(contact::linear_spring_dashpot<double>(k, gamma_n),
                       contact::linear_coulomb_friction<double>(2.0 / 7.0 * k, 0.5 * gamma_n,
                                                                friction_coefficient));
    }
  }();
  frictional_system sys(laws.first, laws.second, box, neighbor::verlet_list<D>{},
                        damping::background_friction<double>(0.1 * gamma_n),
                        boundary::no_body_force{}, {}, contacts);
  energy_balance balance;
  const std::size_t steps = std::size_t(std::llround(120 * tc / dt));
  auto result = integrate_steps(velocity_verlet{}, sys, p, dt, steps, every(10, std::ref(balance)));
  REQUIRE(result.ok());
  const auto e = observe::energies(sys, p);
  MESSAGE("D = " << D << std::string(Hertzian ? ", Hertz-Mindlin" : ", linear") << ", μ = "
                 << friction_coefficient << ", dt = t_c/" << steps_per_contact
                 << ": work " << e.work << " J, dissipated " << e.dissipated_dashpot << " + "
                 << e.dissipated_background << " + friction " << e.dissipated_friction
                 << " J, rotational " << p.rotational_energy() << " J, max balance error "
                 << balance.error << " J = " << balance.relative_error() << " of the largest term");
  CHECK(e.work != 0);
  if (friction_coefficient > 0) {
    CHECK(e.dissipated_friction > 0);
    CHECK(p.rotational_energy() > 0);
  } else {  // nothing tangential at all
    CHECK(e.dissipated_friction == 0);
    CHECK(p.rotational_energy() == 0);
  }
  return balance.relative_error();
}
}  // namespace

TEST_CASE_TEMPLATE("energy balance of a sheared frictional packing closes, at first order in Δt",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const double coarse = frictional_balance_error<D>(50, 0.5);
  const double fine = frictional_balance_error<D>(100, 0.5);
  CHECK(coarse < 5e-3);
  CHECK(fine < 0.6 * coarse);
  // the contacts on the peculiar velocity (LAMMPS's fix deform remap x): the box then works on
  // the elastic normal forces alone, and the balance closes as well
  CHECK(frictional_balance_error<D>(50, 0.5, dashpot_velocity::peculiar) < 5e-3);
  // Hertz contacts with Mindlin's k_t = 8 G* a, which rescales the stored force as contacts
  // unload: the balance closes as well, friction adding no error of its own to the Hertzian
  // dashpot's first-order term (about 1e-2 at t_c/50 with μ = 0)
  const double hertz_coarse = frictional_balance_error<D, true>(50, 0.5);
  const double hertz_frictionless = frictional_balance_error<D, true>(50, 0.0);
  const double hertz_fine = frictional_balance_error<D, true>(100, 0.5);
  CHECK(hertz_coarse < 2e-2);
  CHECK(hertz_coarse < 1.2 * hertz_frictionless);
  CHECK(hertz_fine < 0.6 * hertz_coarse);
}

TEST_CASE("a time step above the tangential spring's limit is refused, naming it") {
  using friction = contact::linear_coulomb_friction<double>;
  // normal ω₀ = sqrt(k/m*) = 141 rad/s; tangential ω_t = sqrt(6 k_t/m) = 245 rad/s for disks
  frictional_system sys(contact::linear_spring_dashpot<double>(1e4, 0), friction(1e4, 0, 0.5),
                        boundary::periodic_box<2>(testing::cube<2>(20)),
                        neighbor::verlet_list<2>{});
  rotating_particles<double, 2> p;
  p.add({5, 5}, 0.5, 1.0);
  p.add({5, 5.99}, 0.5, 1.0);
  CHECK_NOTHROW(check_system_time_step(sys, p, 1e-3));
  const double limit = 2.0 / std::sqrt(6e4);  // 8.2e-3 s; the normal limit is 2/141 = 1.4e-2 s
  CHECK_THROWS_WITH_AS(check_system_time_step(sys, p, 1.05 * limit),
                       doctest::Contains("tangential spring"), invalid_input);
  CHECK_NOTHROW(check_system_time_step(sys, p, 0.95 * limit));
}

TEST_CASE("walls refuse bad input and a particle that passes through them") {
  CHECK_THROWS_WITH_AS(boundary::flat_wall<2>(vec<double, 2>::Zero(), 0.0),
                       doctest::Contains("normal must not be zero"), invalid_input);
  CHECK_THROWS_WITH_AS(boundary::flat_wall<2>({0, 1}, 0.0, 0.0, {0, 1}),
                       doctest::Contains("in its plane"), invalid_input);
  using friction = contact::linear_coulomb_friction<double>;
  using protocol = boundary::pure_shear<2, boundary::one_sided_cosine>;
  CHECK_THROWS_WITH_AS(
      frictional_system(contact::linear_spring_dashpot<double>(1e4, 0), friction(1e3, 0, 0.5),
                        boundary::periodic_box<2, protocol>(
                            protocol(testing::cube<2>(20), boundary::one_sided_cosine{0.01, 1})),
                        neighbor::verlet_list<2>{}, damping::no_background_friction{},
                        boundary::no_body_force{}, {boundary::flat_wall<2>({0, 1}, 1.0)}),
      doctest::Contains("fixed shape"), invalid_input);
  frictional_system sys(contact::linear_spring_dashpot<double>(1e4, 0), friction(1e3, 0, 0.5),
                        boundary::periodic_box<2>(testing::cube<2>(20)),
                        neighbor::verlet_list<2>{}, damping::no_background_friction{},
                        boundary::no_body_force{}, {boundary::flat_wall<2>({0, 1}, 1.0)});
  rotating_particles<double, 2> p;
  p.add({5, 0.5}, 0.4, 1.0);
  CHECK_THROWS_WITH_AS(sys.prepare(p), doctest::Contains("behind wall 0"), invalid_input);
  p.positions()[0][1] = 1.3;
  sys.prepare(p);
  p.positions()[0][1] = 0.9;
  CHECK_THROWS_WITH_AS(sys.compute_forces(p), doctest::Contains("passed through wall 0"),
                       run_error);
}

}  // namespace granum_test_friction
