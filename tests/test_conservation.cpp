// Invariants: energy without damping, momentum, and the energy balance of a damped packing in a
// deforming box (SPEC §3).
#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <string>

#include <granum/run/observers.hpp>

#include "support.hpp"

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
  const int n = D == 2 ? 16 : 7;
  auto p = testing::lattice_packing<double, D>(n, r0, 0.02, 0.05, 0.05, 0.02, 9);
  const double side = n * 2 * r0 * 0.97;
  const double m = 20.0 * ball_volume<D>(0.95 * r0);
  const double mstar = contact::reduced_mass(m, m);
  // damping at a fifth of critical for the lightest pair, in 2D and 3D alike
  const double gamma_n = 0.4 * std::sqrt(k * mstar);
  const double tc = contact::collision_time(k, gamma_n, mstar);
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
