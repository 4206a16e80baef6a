// Float against double: the same packing sheared in both precisions gives the same stress to
// float-sized tolerances (positions are double in both).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <granum/core/convert.hpp>
#include <granum/prepare/random_packing.hpp>
#include "support.hpp"

namespace granum_test_precision {

using namespace granum;

namespace {
template <class S, int D>
std::vector<std::pair<double, double>> shear_stress(const particles<double, D>& start,
                                                    const vec<double, D>& lengths, double k,
                                                    double gamma_n) {
  auto p = scalar_cast<S>(start);
  using shear = boundary::pure_shear<D, boundary::one_sided_cosine>;
  const double dt = 1.3e-5;
  granum::particle_system sys(contact::linear_spring_dashpot<S>(S(k), S(gamma_n)),
                              boundary::periodic_box<D, shear>(shear(lengths, {0.002, 2000 * dt})),
                              neighbor::verlet_list<D>{},
                              damping::background_friction<S>(S(0.0294)));
  std::vector<std::pair<double, double>> out;
  auto record = [&](const auto& s, const auto& q, const step_info&) {
    const auto sigma = observe::stress(s, q);
    out.emplace_back(observe::pressure<D>(sigma), observe::deviatoric_stress<D>(sigma));
  };
  REQUIRE(integrate_steps(velocity_verlet{}, sys, p, dt, 4000, every(400, record)).ok());
  return out;
}
}  // namespace

TEST_CASE_TEMPLATE("float and double agree on the stress of a sheared packing", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  prepare::packing_options o;
  o.particles = D == 2 ? 300 : 250;
  o.packing_fraction = D == 2 ? 0.85 : 0.68;
  o.seed = 21;
  MESSAGE("preparation seed " << o.seed);
  const double k = D == 2 ? 1e4 : 50.0, gamma_n = D == 2 ? 0.2938 : 0.002;
  const auto pk =
      prepare::random_packing<double, D>(o, contact::linear_spring_dashpot<double>(k, gamma_n));
  const auto in_double = shear_stress<double, D>(pk.particles, pk.box_lengths, k, gamma_n);
  const auto in_float = shear_stress<float, D>(pk.particles, pk.box_lengths, k, gamma_n);
  REQUIRE(in_double.size() == in_float.size());
  double worst_p = 0, worst_tau = 0, tau_scale = 0;
  std::vector<double> p_differences;
  for (std::size_t i = 0; i < in_double.size(); ++i) {
    p_differences.push_back(std::abs(in_float[i].first / in_double[i].first - 1));
    worst_p = std::max(worst_p, p_differences.back());
    worst_tau = std::max(worst_tau, std::abs(in_float[i].second - in_double[i].second));
    tau_scale = std::max(tau_scale, std::abs(in_double[i].second));
  }
  std::sort(p_differences.begin(), p_differences.end());
  const double median_p = p_differences[p_differences.size() / 2];
  MESSAGE("D = " << D << ": float vs double, relative p difference median " << median_p
                 << ", max " << worst_p << "; max τ difference " << worst_tau / in_double[0].first
                 << " of p");
  // the trajectories are chaotic: a rearrangement happens a little earlier or later in one
  // precision, and the samples near it differ by more than float's rounding (1.2e-4 in p at one
  // sample of the 2D packing, where the others differ by 1e-7)
  CHECK(median_p < 1e-5);
  CHECK(worst_p < 1e-3);
  CHECK(worst_tau < 1e-3 * in_double[0].first);
  CHECK(tau_scale > 10 * worst_tau);  // the shear signal is well above the precision difference
}

}  // namespace granum_test_precision
