// The least-squares piece on problems with closed-form answers: a straight line (ordinary least
// squares: θ̂ = (XᵀX)⁻¹Xᵀy, Cov = s²(XᵀX)⁻¹ exactly), an exponential decay with known noise,
// fixed parameters, bounds and unidentifiable directions.

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <vector>

#include "granum/model/least_squares.hpp"

namespace granum_test_least_squares {

using namespace granum::model;

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

struct line_data {
  std::vector<double> t, y;
};

/// y = a + b t + noise at t = 0, 0.1, ..., printed seed.
line_data noisy_line(double a, double b, double noise, std::uint64_t seed, int n = 40) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, noise);
  line_data d;
  for (int k = 0; k < n; ++k) {
    d.t.push_back(0.1 * k);
    d.y.push_back(a + b * d.t.back() + normal(rng));
  }
  return d;
}

/// Residuals of the line, parameters (a, b).
auto line_residuals(const line_data& d) {
  return [&d](std::span<const double> v, Eigen::VectorXd& r) {
    for (std::size_t k = 0; k < d.t.size(); ++k) r[Eigen::Index(k)] = v[0] + v[1] * d.t[k] - d.y[k];
    return true;
  };
}

}  // namespace

TEST_CASE("least squares reproduces ordinary least squares and its covariance on a line") {
  const std::uint64_t seed = 314159;
  MESSAGE("noise seed ", seed);
  const line_data d = noisy_line(0.5, 2.0, 0.05, seed);
  const std::size_t n = d.t.size();
  Eigen::MatrixXd x(static_cast<Eigen::Index>(n), 2);
  Eigen::VectorXd y(static_cast<Eigen::Index>(n));
  for (std::size_t k = 0; k < n; ++k) {
    x(Eigen::Index(k), 0) = 1;
    x(Eigen::Index(k), 1) = d.t[k];
    y[Eigen::Index(k)] = d.y[k];
  }
  const Eigen::Matrix2d xtx = x.transpose() * x;
  const Eigen::Vector2d ols = xtx.ldlt().solve(x.transpose() * y);
  const double s2 = (x * ols - y).squaredNorm() / double(n - 2);
  const Eigen::Matrix2d cov = s2 * xtx.inverse();

  // The same problem in three parametrisations of b: the estimate and its covariance in θ must
  // not depend on the internal coordinate (the line is linear in θ, so D J_ϑ = J_θ exactly).
  for (const transform tb : {transform::identity, transform::log, transform::logit}) {
    CAPTURE(to_string(tb));
    fit_parameter b{"b", "1", 1.0, -inf, inf, tb};
    if (tb == transform::log) b.lower = 0;
    if (tb == transform::logit) b.lower = -10, b.upper = 10;
    const std::vector<fit_parameter> table = {{"a", "m", 0.0}, b};
    least_squares_options o;
    o.starts = 3;
    const auto r = least_squares(table, n, line_residuals(d), o);
    CHECK(r.converged);
    CHECK(r.parameters[0].value == doctest::Approx(ols[0]).epsilon(1e-7));
    CHECK(r.parameters[1].value == doctest::Approx(ols[1]).epsilon(1e-7));
    CHECK(r.reduced_chi2 == doctest::Approx(s2).epsilon(1e-9));
    REQUIRE(r.covariance.rows() == 2);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        CHECK(r.covariance(i, j) == doctest::Approx(cov(i, j)).epsilon(1e-5));
    CHECK(r.uncertainties[1] == doctest::Approx(std::sqrt(cov(1, 1))).epsilon(1e-5));
    CHECK(r.correlation(0, 1) ==
          doctest::Approx(cov(0, 1) / std::sqrt(cov(0, 0) * cov(1, 1))).epsilon(1e-5));
    CHECK(r.starts.size() == 3);
    for (const auto& s : r.starts) CHECK(s.chi2 >= r.chi2);
  }
}

TEST_CASE("a fixed parameter keeps its value and the others fit around it") {
  const line_data d = noisy_line(0.5, 2.0, 0.05, 2718);
  const std::vector<fit_parameter> table = {{"a", "m", 0.7, -inf, inf, transform::identity, true},
                                            {"b", "1", 1.0}};
  const auto r = least_squares(table, d.t.size(), line_residuals(d), {});
  CHECK(r.parameters[0].value == 0.7);  // bit for bit: never moved
  CHECK(r.uncertainties[0] == 0);
  REQUIRE(r.free.size() == 1);
  CHECK(r.free[0] == 1);
  // With a = 0.7 held, the slope is the one-parameter least squares b = Σ t (y − a) / Σ t².
  double num = 0, den = 0;
  for (std::size_t k = 0; k < d.t.size(); ++k)
    num += d.t[k] * (d.y[k] - 0.7), den += d.t[k] * d.t[k];
  CHECK(r.parameters[1].value == doctest::Approx(num / den).epsilon(1e-8));
  // Everything fixed: nothing to fit.
  std::vector<fit_parameter> all_fixed = table;
  all_fixed[1].fixed = true;
  CHECK_THROWS_WITH_AS(least_squares(all_fixed, d.t.size(), line_residuals(d), {}),
                       doctest::Contains("every fit parameter is fixed"), granum::invalid_input);
}

TEST_CASE("bounds are never crossed, even when the best value lies beyond them") {
  const line_data d = noisy_line(0.0, 2.0, 0.01, 1618);
  double low = inf, high = -inf;
  const auto residuals = [&](std::span<const double> v, Eigen::VectorXd& r) {
    low = std::min(low, v[1]), high = std::max(high, v[1]);
    return line_residuals(d)(v, r);
  };
  // The slope is 2, the bounds (0, 1): the estimate presses against the upper bound.
  const std::vector<fit_parameter> table = {{"a", "m", 0.0},
                                            {"b", "1", 0.5, 0, 1, transform::logit}};
  least_squares_options o;
  o.starts = 4;
  const auto r = least_squares(table, d.t.size(), residuals, o);
  MESSAGE("b seen in [", low, ", ", high, "], estimate ", r.parameters[1].value);
  CHECK(low > 0);
  CHECK(high < 1);
  CHECK(r.parameters[1].value > 0.99);
  CHECK(r.parameters[1].value < 1);
  // A log parameter stays above its lower bound, here a shifted one.
  low = inf;
  const std::vector<fit_parameter> shifted = {{"a", "m", 0.0},
                                              {"b", "1", 3.5, 3, inf, transform::log}};
  const auto s = least_squares(shifted, d.t.size(), residuals, o);
  CHECK(low > 3);
  CHECK(s.parameters[1].value > 3);
  CHECK(s.parameters[1].value < 3.01);
}

TEST_CASE("an exponential decay is recovered within the reported uncertainties") {
  const std::uint64_t seed = 1729;
  MESSAGE("noise seed ", seed);
  const double amplitude = 3, rate = 1.7, offset = 0.4, noise = 0.02;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, noise);
  std::vector<double> t, y;
  for (int k = 0; k < 200; ++k) {
    t.push_back(0.02 * k);
    y.push_back(amplitude * std::exp(-rate * t.back()) + offset + normal(rng));
  }
  const auto residuals = [&](std::span<const double> v, Eigen::VectorXd& r) {
    for (std::size_t k = 0; k < t.size(); ++k)
      r[Eigen::Index(k)] = (v[0] * std::exp(-v[1] * t[k]) + v[2] - y[k]) / noise;
    return true;
  };
  const std::vector<fit_parameter> table = {{"amplitude", "m", 1, 0, inf, transform::log},
                                            {"rate", "1/s", 0.5, 0, inf, transform::log},
                                            {"offset", "m", 0}};
  least_squares_options o;
  o.starts = 3;
  const auto r = least_squares(table, t.size(), residuals, o);
  CHECK(r.converged);
  // χ²/(n − p) of correctly weighted Gaussian residuals: 1 ± sqrt(2/(n − p)) ≈ 1 ± 0.1.
  CHECK(std::abs(r.reduced_chi2 - 1) < 0.3);
  const double truth[] = {amplitude, rate, offset};
  for (std::size_t i = 0; i < 3; ++i) {
    const double z = (r.parameters[i].value - truth[i]) / r.uncertainties[i];
    MESSAGE(r.parameters[i].name, " = ", r.parameters[i].value, " +- ", r.uncertainties[i],
            " (z = ", z, ")");
    CHECK(std::abs(z) < 4);
    CHECK(r.uncertainties[i] < 0.05 * truth[i]);
  }
}

TEST_CASE("parameters that enter only as a sum are reported unidentifiable") {
  const line_data d = noisy_line(0.0, 2.0, 0.01, 99);
  const auto residuals = [&](std::span<const double> v, Eigen::VectorXd& r) {
    for (std::size_t k = 0; k < d.t.size(); ++k)
      r[Eigen::Index(k)] = (v[0] + v[1]) * d.t[k] - d.y[k];
    return true;
  };
  const std::vector<fit_parameter> table = {{"b1", "1", 0.5}, {"b2", "1", 0.5}};
  const auto r = least_squares(table, d.t.size(), residuals, {});
  CHECK(r.parameters[0].value + r.parameters[1].value == doctest::Approx(2).epsilon(0.01));
  CHECK(r.unidentifiable.size() == 2);
  CHECK(std::isnan(r.uncertainties[0]));
  CHECK(std::isnan(r.uncertainties[1]));
}

TEST_CASE("a table whose transform does not match its bounds is refused with the name") {
  const line_data d = noisy_line(0.0, 2.0, 0.01, 5);
  CHECK_THROWS_WITH_AS(
      least_squares(
          std::vector<fit_parameter>{{"a", "m", 0.0}, {"b", "1", 1.0, -inf, inf, transform::log}},
          d.t.size(), line_residuals(d), {}),
      doctest::Contains("parameter b: transform log"), granum::invalid_input);
  CHECK_THROWS_WITH_AS(
      least_squares(
          std::vector<fit_parameter>{{"a", "m", 0.0}, {"b", "1", 1.5, 0, 1, transform::logit}},
          d.t.size(), line_residuals(d), {}),
      doctest::Contains("start value of b is 1.5"), granum::invalid_input);
  CHECK_THROWS_WITH_AS(least_squares(std::vector<fit_parameter>{{"a", "m", 0.0}, {"b", "1", 1.0}},
                                     2, line_residuals(d), {}),
                       doctest::Contains("2 residuals for 2 free parameters"),
                       granum::invalid_input);
}

}  // namespace granum_test_least_squares
