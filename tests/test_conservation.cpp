// Invariants: energy without damping, momentum, and the energy balance of a damped packing in a
// deforming box (SPEC §3).
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <granum/run/observers.hpp>

#include "support.hpp"

namespace granum_test_conservation {

namespace {
using namespace granum;

constexpr double k = 1e4;
constexpr double r0 = 5e-3;

template <class S, int D>
void check_undamped(std::uint64_t seed, double energy_bound, double momentum_bound) {
  const int n = D == 2 ? 16 : 7;
  auto p = testing::lattice_packing<S, D>(n, r0, 0.01, 0.05, 0.05, 0.05, seed);
  const double side = n * 2 * r0 * 0.98;
  granum::particle_system sys(contact::linear_spring_dashpot<S>(S(k), S(0)),
                              boundary::periodic_box<D>(testing::cube<D>(side)),
                              neighbor::verlet_list<D>{});
  const double m = 20.0 * ball_volume<D>(0.8 * r0);
  const double dt = contact::collision_time(k, 0, contact::reduced_mass(m, m)) / 50;
  double e0 = 0, worst = 0, momentum_scale = 0;
  vec<double, D> p0;
  auto watch = [&](const auto& s, const auto& q, const step_info& info) {
    const double e = s.stored_kinetic_energy(q) + s.potential_energy(q);
    if (info.step == 0) {
      e0 = e;
      p0 = q.momentum();
      for (std::size_t i = 0; i < q.size(); ++i)
        momentum_scale += double(q.masses()[i]) * double(q.velocities()[i].norm());
    }
    worst = std::max(worst, std::abs(e - e0) / e0);
  };
  const std::size_t steps = 100'000;
  auto result = integrate_steps(velocity_verlet{}, sys, p, dt, steps, every(100, watch));
  REQUIRE(result.ok());
  const double drift = (p.momentum() - p0).norm() / momentum_scale;
  MESSAGE("D = " << D << ", " << std::string(sizeof(S) == 4 ? "float" : "double")
                 << ": max |ΔE|/E over " << steps << " steps = " << worst << ", |ΔP|/Σm|v| = "
                 << drift << ", list rebuilds " << sys.search().rebuild_count());
  CHECK(worst < energy_bound);
  CHECK(drift < momentum_bound);
}
}  // namespace

TEST_CASE("undamped dense packing: energy bounded and momentum conserved over 1e5 steps") {
  check_undamped<double, 2>(5, 2e-3, 1e-12);
  check_undamped<float, 2>(5, 2e-3, 1e-3);
  check_undamped<double, 3>(6, 2e-3, 1e-12);
  check_undamped<float, 3>(6, 2e-3, 1e-3);
}

namespace {
// Largest balance error over one pure-shear cycle, relative to the largest energy term.
template <int D>
double balance_error(double steps_per_contact) {
  const testing::balance_packing<D> scene(D == 2 ? 16 : 7, k, r0);
  auto p = scene.particles_of(r0);
  const double side = scene.side, gamma_n = scene.gamma_n, tc = scene.collision_time;
  const double dt = tc / steps_per_contact;
  using protocol = boundary::pure_shear<D, boundary::one_sided_cosine>;
  boundary::periodic_box<D, protocol> box(
      protocol(testing::cube<D>(side), boundary::one_sided_cosine{0.02, 60 * tc}));
  granum::particle_system sys(contact::linear_spring_dashpot<double>(k, gamma_n), box,
                              neighbor::verlet_list<D>{},
                              damping::background_friction<double>(0.1 * gamma_n));
  energy_balance balance;
  const std::size_t steps = std::size_t(std::llround(120 * tc / dt));  // one full cycle
  auto result = integrate_steps(velocity_verlet{}, sys, p, dt, steps, every(10, std::ref(balance)));
  REQUIRE(result.ok());
  const auto e = observe::energies(sys, p);
  MESSAGE("D = " << D << ", dt = t_c/" << steps_per_contact << ": " << steps << " steps, work "
                 << e.work << " J, dissipated " << e.dissipated_dashpot << " + "
                 << e.dissipated_background << " J, max balance error " << balance.error
                 << " J = " << balance.relative_error() << " of the largest term");
  CHECK(e.work != 0);
  CHECK(e.dissipated_dashpot > 0);
  CHECK(e.dissipated_background > 0);
  return balance.relative_error();
}
}  // namespace

TEST_CASE_TEMPLATE("energy balance with dashpot and background friction in a deforming box", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  // The dashpot sees the half-step velocity, so the balance closes at first order in Δt.
  const double coarse = balance_error<T::value>(50);
  const double fine = balance_error<T::value>(100);
  CHECK(coarse < 5e-3);
  CHECK(fine < 0.6 * coarse);
}

namespace {
struct energy_record {
  double worst = 0;                 ///< max |E − E₀|/E₀ over the run
  std::array<double, 10> tenths{};  ///< the same over each tenth of the steps
};

/// An undamped 8 × 8 packing in a fixed box at Δt = t_c/divisions (t_c of the lightest pair).
energy_record undamped_energy(double divisions, std::size_t steps) {
  auto p = testing::lattice_packing<double, 2>(8, r0, 0.01, 0.05, 0.05, 0.05, 71);
  const double side = 8 * 2 * r0 * 0.98;
  granum::particle_system sys(contact::linear_spring_dashpot<double>(k, 0.0),
                              boundary::periodic_box<2>(testing::cube<2>(side)),
                              neighbor::verlet_list<2>{});
  const double m = 20.0 * ball_volume<2>(0.95 * r0);
  const double dt = contact::collision_time(k, 0, contact::reduced_mass(m, m)) / divisions;
  energy_record out;
  double e0 = 0;
  auto watch = [&](const auto& s, const auto& q, const step_info& info) {
    const double e = s.stored_kinetic_energy(q) + s.potential_energy(q);
    if (info.step == 0) e0 = e;
    const double error = std::abs(e - e0) / e0;
    out.worst = std::max(out.worst, error);
    auto& tenth = out.tenths[std::min<std::size_t>(9, 10 * info.step / steps)];
    tenth = std::max(tenth, error);
  };
  const auto result = integrate_steps(velocity_verlet{}, sys, p, dt, steps, every(10, watch));
  REQUIRE(result.ok());
  return out;
}
}  // namespace

// Velocity Verlet conserves a shadow energy within O(Δt²) of E for smooth potentials; the
// harmonic contact's potential is only C¹ where contacts open and close (its stiffness jumps
// from k to 0), where that argument fails, so the scaling is measured, not assumed. Each Δt
// follows its own (chaotic) trajectory, so single errors scatter about the trend (t_c/200 sits
// above it): the order is fitted over a factor 32 in Δt.
TEST_CASE("undamped packing: the energy error scales as Δt² over a fixed time") {
  std::vector<double> steps, errors;
  for (double divisions : {25.0, 50.0, 100.0, 200.0, 400.0, 800.0}) {
    const auto e = undamped_energy(divisions, std::size_t(400 * divisions));
    steps.push_back(1 / divisions);
    errors.push_back(e.worst);
    MESSAGE("undamped 64 disks, 400 t_c at dt = t_c/" << divisions << ": max |ΔE|/E = " << e.worst);
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = double(steps.size());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const double x = std::log(steps[i]), y = std::log(errors[i]);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double order = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double intercept = (sy - order * sx) / n;
  const double trend_50 = std::exp(intercept + order * std::log(1.0 / 50));
  MESSAGE("energy error order " << order << ", the fitted error at t_c/50 " << trend_50);
  CHECK(order > 1.7);
  CHECK(order < 2.5);
  // one pair's relative energy oscillation at t_c/50 is (ω₀Δt)²/4 = (π/50)²/4 ≈ 1e-3: the trend
  // lies below it, and the single (chaotic) trajectory within a factor 2 of it
  CHECK(trend_50 < 1e-3);
  CHECK(errors[1] < 2e-3);
}

// Over long runs the error is not an oscillation of fixed size: each contact event adds a kick,
// and |ΔE|/E wanders (measured: 1.7e-3 over the first 1e5 steps, up to 9.1e-3 near 5e5, 2.5e-3
// over the last 1e5). The bound asserted is that wander's, with a factor of two to spare.
TEST_CASE("undamped packing over 1e6 steps: energy error bounded") {
  const auto e = undamped_energy(50, 1'000'000);
  std::string tenths;
  for (double t : e.tenths) tenths += detail::concat(" ", t);
  MESSAGE("undamped 64 disks, 1e6 steps at t_c/50: max |ΔE|/E = " << e.worst
                                                                  << "; per tenth:" << tenths);
  CHECK(e.worst < 2e-2);
}

}  // namespace granum_test_conservation
