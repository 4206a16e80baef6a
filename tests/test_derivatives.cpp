// Force = −∂E/∂x and σ_αα = −(1/V) ∂E/∂ln L_α (fixed reduced coordinates), by central finite
// differences on random overlapping packings, 2D and 3D, in double.
#include <doctest/doctest.h>

#include <cmath>

#include "support.hpp"

namespace granum_test_derivatives {

namespace {
using namespace granum;

template <int D, class Law>
auto make_system(const Law& law, const vec<double, D>& lengths) {
  return granum::particle_system(law, boundary::periodic_box<D>(lengths), neighbor::all_pairs{});
}

template <int D, class Law>
void check_force_and_stress(const Law& law, std::uint64_t seed) {
  const int n = D == 2 ? 6 : 4;
  const double r0 = 0.01;
  auto p = testing::lattice_packing<double, D>(n, r0, 0.03, 0.15, 0.08, 0.0, seed);
  vec<double, D> lengths;
  for (int a = 0; a < D; ++a) lengths[a] = n * 2 * r0 * (1 - 0.03) * (1.0 + 0.01 * a);
  auto sys = make_system<D>(law, lengths);
  sys.prepare(p);
  const double energy = sys.potential_energy(p);
  REQUIRE(energy > 0);
  const auto forces = p.forces();
  // force
  double max_force = 0;
  for (const auto& f : forces) max_force = std::max(max_force, f.norm());
  for (std::size_t i = 0; i < p.size(); i += 3) {
    for (int a = 0; a < D; ++a) {
      const double h = 1e-7;
      auto q = p;
      q.positions()[i][a] += h;
      auto sp = make_system<D>(law, lengths);
      sp.prepare(q);
      const double ep = sp.potential_energy(q);
      q.positions()[i][a] -= 2 * h;
      auto sm = make_system<D>(law, lengths);
      sm.prepare(q);
      const double em = sm.potential_energy(q);
      CHECK(forces[i][a] == doctest::Approx(-(ep - em) / (2 * h)).scale(max_force).epsilon(1e-6));
    }
  }
  // stress
  const auto sigma = observe::stress(sys, p, false);
  for (int a = 0; a < D; ++a) {
    const double h = 1e-6;
    auto energy_at = [&](double log_stretch) {
      vec<double, D> l = lengths;
      l[a] *= std::exp(log_stretch);
      auto q = p;
      for (auto& x : q.positions()) x[a] *= std::exp(log_stretch);
      auto s = make_system<D>(law, l);
      s.prepare(q);
      return s.potential_energy(q);
    };
    const double derivative = (energy_at(h) - energy_at(-h)) / (2 * h);
    const double volume = lengths.prod();
    CHECK(sigma(a, a) == doctest::Approx(-derivative / volume).epsilon(1e-6));
  }
  // the contact stress is symmetric
  CHECK((sigma - sigma.transpose()).norm() <= 1e-12 * sigma.norm());
}
}  // namespace

TEST_CASE_TEMPLATE("force = −∂E/∂x and σ = −(1/V) ∂E/∂ln L, linear law", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_force_and_stress<T::value>(contact::linear_spring_dashpot<double>(1e4, 0.3), 11 + T::value);
}

TEST_CASE_TEMPLATE("force = −∂E/∂x and σ = −(1/V) ∂E/∂ln L, Hertz law", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  check_force_and_stress<T::value>(contact::hertz<double>(1e7, 0.1), 17 + T::value);
}

}  // namespace granum_test_derivatives
