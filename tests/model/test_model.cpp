// The constitutive model against the closed forms of the seed paper (eqs. 6, 10–12), its variants'
// long-run behaviour, the control modes, the conventions of reference §B3 and the integrator's
// order of convergence.

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "granum/model/odeint.hpp"
#include "granum/model/variants.hpp"

namespace granum_test_model {

using namespace granum::model;

namespace {

/// A monotonic isochoric segment from γ = 0 to γ_end (negative for δγ < 0), observed at n points.
load_path segment(double gamma_end, int n) {
  load_path path;
  for (int i = 0; i <= n; ++i) path.add(0.0, gamma_end * i / n);
  return path;
}

integration_options tight() {
  return {stepping::adaptive, 1e-12, 1e-12, 1e-5};
}

/// A parameter set for the closed-form tests: S from σ^h_steady, β_p = 0.
parameter_set closed_form_set() {
  parameter_set p;
  p.shear_modulus = 40;
  p.max_stress_ratio = 0.1;
  p.max_anisotropy = 500;
  p.anisotropy_rate = 120;
  p.steady_pressure = 8;
  p.initial = {10, 0.2, 150};
  return p;
}

}  // namespace

TEST_CASE("eq. 6: A on a monotonic segment relaxes exponentially to sign(dgamma) A_max") {
  for (const double direction : {1.0, -1.0}) {
    const parameter_set p = closed_form_set();
    const original_model<steady_pressure> model(p);
    const double gamma_end = direction * 0.05;
    const auto points = integrate(model, segment(gamma_end, 50), tight());
    REQUIRE(points.size() == 51);
    double worst = 0;
    for (const model_point& x : points) {
      const double decay = std::exp(-p.anisotropy_rate * std::abs(x.shear_strain));
      const double expected =
          direction * p.max_anisotropy * (1 - decay) + p.initial.anisotropy * decay;
      worst = std::max(worst, std::abs(x.anisotropy - expected) / p.max_anisotropy);
    }
    CHECK(worst < 1e-10);
  }
}

TEST_CASE("eq. 11: tau with S from sigma_steady and beta_p = 0 saturates at sigma_steady s_max") {
  parameter_set p = closed_form_set();
  const original_model<steady_pressure> model(p);
  const double xi = p.saturation_rate();
  const double scale = p.steady_pressure * p.max_stress_ratio;
  const double c2 = 1 - p.initial.shear_stress / scale;  // eq. 11 with sigma_steady (not sigma_0)
  const auto points = integrate(model, segment(0.1, 40), tight());
  double worst = 0;
  for (const model_point& x : points) {
    const double expected = scale * (1 - c2 * std::exp(-xi * x.shear_strain));
    worst = std::max(worst, std::abs(x.shear_stress - expected) / scale);
  }
  CHECK(worst < 1e-10);
  // The prefactor the seed prints (sigma_0 s_max) is wrong unless sigma_0 = sigma_steady.
  CHECK(std::abs(points.back().shear_stress - p.initial.pressure * p.max_stress_ratio) >
        0.1 * scale);
}

TEST_CASE("eq. 10: sigma_h after a saturated reversal (A_0 = -A_max, C_2 = 2)") {
  parameter_set p = closed_form_set();
  const double scale = p.steady_pressure * p.max_stress_ratio;
  p.initial.anisotropy = -p.max_anisotropy;
  p.initial.shear_stress = -scale;  // C_2 = 1 − τ_0/(σ_steady s_max) = 2
  const original_model<steady_pressure> model(p);
  const double xi = p.saturation_rate(), beta = p.anisotropy_rate, a_max = p.max_anisotropy;
  const auto shape = [&](double g) {
    return a_max * (4 / (xi + beta) * std::exp(-(xi + beta) * g) - 2 / xi * std::exp(-xi * g));
  };
  const double c1 = p.initial.pressure - shape(0);
  const auto points = integrate(model, segment(0.08, 40), tight());
  double worst = 0;
  for (const model_point& x : points) {
    worst = std::max(worst, std::abs(x.pressure - (c1 + shape(x.shear_strain))));
  }
  CHECK(worst < 1e-9 * p.initial.pressure);
}

TEST_CASE("eq. 12: sigma_h returns to its start after a long half-cycle exactly when beta_A = xi") {
  parameter_set p = closed_form_set();
  const double scale = p.steady_pressure * p.max_stress_ratio;
  p.initial.anisotropy = -p.max_anisotropy;
  p.initial.shear_stress = -scale;
  const double xi = p.saturation_rate();
  const double long_strain = 60 / xi;  // e^{-60}: infinitely long for double precision
  SUBCASE("beta_A = xi: the improved model's tie, with beta_p = 0") {
    p.pressure_rate = 0;
    const improved_model<steady_pressure> model(p);
    CHECK(model.parameters().anisotropy_rate == doctest::Approx(xi).epsilon(1e-15));
    const auto points = integrate(model, segment(long_strain, 10), tight());
    CHECK(std::abs(points.back().pressure - p.initial.pressure) < 1e-9 * p.initial.pressure);
    CHECK(points.back().shear_stress == doctest::Approx(scale).epsilon(1e-9));  // τ(∞) = −τ(0)
  }
  SUBCASE("beta_A = 2 xi: sigma_h(inf) − sigma_h(0) = 2 A_max/(3 xi) − as eq. 10 predicts") {
    p.anisotropy_rate = 2 * xi;
    const original_model<steady_pressure> model(p);
    const auto points = integrate(model, segment(long_strain, 10), tight());
    const double predicted = -p.max_anisotropy * (4 / (3 * xi) - 2 / xi);
    CHECK(points.back().pressure - p.initial.pressure == doctest::Approx(predicted).epsilon(1e-9));
    CHECK(predicted > 0.1);
  }
}

TEST_CASE("the improved model reaches a limit cycle, the original one drifts") {
  // The seed's protocol (one-sided, g = 0.001) and Table 2; K = 8 is enough for the cycle starts.
  const load_path path = make_path(cyclic_shear{0.001, cycle_profile::one_sided, 2000, 8});
  const auto start_of = [](const std::vector<model_point>& x, int c) { return x[8 * c]; };
  SUBCASE("improved: the state at the start of a cycle converges geometrically") {
    const improved_model<> model(seed_table2_improved());
    const auto x = integrate(model, path);
    const double early = std::abs(start_of(x, 11).pressure - start_of(x, 10).pressure);
    const double late = std::abs(start_of(x, 2000).pressure - start_of(x, 1999).pressure);
    MESSAGE("improved: p at cycle 0, 100, 200, 2000 = ", start_of(x, 0).pressure, ", ",
            start_of(x, 100).pressure, ", ", start_of(x, 200).pressure, ", ",
            start_of(x, 2000).pressure, "; per-cycle change ", early, " -> ", late);
    CHECK(late < 1e-8 * early);
    CHECK(std::abs(start_of(x, 2000).shear_stress - start_of(x, 1999).shear_stress) < 1e-10);
    CHECK(std::abs(start_of(x, 2000).anisotropy - start_of(x, 1999).anisotropy) < 1e-8);
    // Falls from 25 toward sigma_steady = 6.3, and the limit cycle is an attractor that forgets
    // the start: from sigma_h_0 = sigma_steady (tau_0 = A_0 = 0), the other side of the limit,
    // the cycle-start state converges to the same (sigma_h, tau, A).
    CHECK(start_of(x, 200).pressure < 8);
    parameter_set other = seed_table2_improved();
    other.initial = {other.steady_pressure, 0, 0};
    const auto y = integrate(improved_model<>(other), path);
    MESSAGE("limit from 25: ", start_of(x, 2000).pressure,
            ", from 6.3: ", start_of(y, 2000).pressure, " N/m");
    CHECK(start_of(y, 1).pressure > other.steady_pressure);       // approached from below...
    CHECK(start_of(x, 1).pressure > start_of(x, 2000).pressure);  // ...and from above
    CHECK(start_of(y, 2000).pressure == doctest::Approx(start_of(x, 2000).pressure).epsilon(1e-8));
    CHECK(start_of(y, 2000).shear_stress ==
          doctest::Approx(start_of(x, 2000).shear_stress).scale(1).epsilon(1e-8));
    CHECK(start_of(y, 2000).anisotropy ==
          doctest::Approx(start_of(x, 2000).anisotropy).scale(1).epsilon(1e-6));
    // One more cycle from the limit state, sampled 500 times finer, returns to it.
    parameter_set limit = seed_table2_improved();
    limit.initial = {start_of(x, 2000).pressure, start_of(x, 2000).shear_stress,
                     start_of(x, 2000).anisotropy};
    const auto cycle = integrate(improved_model<>(limit),
                                 make_path(cyclic_shear{0.001, cycle_profile::one_sided, 1, 4000}));
    CHECK(cycle.back().pressure == doctest::Approx(cycle.front().pressure).epsilon(1e-9));
    CHECK(cycle.back().anisotropy == doctest::Approx(cycle.front().anisotropy).epsilon(1e-7));
  }
  SUBCASE("original: the cycle-start pressure keeps drifting at a steady rate") {
    const original_model<> model(seed_table2_original());
    const auto x =
        integrate(model, make_path(cyclic_shear{0.001, cycle_profile::one_sided, 300, 8}));
    const double first = start_of(x, 200).pressure - start_of(x, 100).pressure;
    const double second = start_of(x, 300).pressure - start_of(x, 200).pressure;
    MESSAGE("original: p at cycle 0, 100, 200, 300 = ", start_of(x, 0).pressure, ", ",
            start_of(x, 100).pressure, ", ", start_of(x, 200).pressure, ", ",
            start_of(x, 300).pressure);
    CHECK(std::abs(first) > 5);
    CHECK(second / first > 0.8);  // no decay: a drift, not a transient
  }
}

TEST_CASE("the protocol path: peaks, reversals between samples, observed rows") {
  const double g = 0.001;
  const load_path one = make_path(cyclic_shear{g, cycle_profile::one_sided, 3, 80});
  std::size_t observed = 0;
  double peak = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    observed += one.observed[i] ? 1 : 0;
    peak = std::max(peak, one.second[i]);
  }
  CHECK(observed == 3 * 80 + 1);
  CHECK(one.size() == observed);  // K = 80: the reversal at phase 1/2 is a sample
  CHECK(peak == doctest::Approx(2 * std::log1p(2 * g)).epsilon(1e-14));
  const load_path odd = make_path(cyclic_shear{g, cycle_profile::symmetric, 2, 7});
  double lo = 0, hi = 0;
  std::size_t seen = 0;
  for (std::size_t i = 0; i < odd.size(); ++i) {
    seen += odd.observed[i] ? 1 : 0;
    lo = std::min(lo, odd.second[i]);
    hi = std::max(hi, odd.second[i]);
  }
  CHECK(seen == 2 * 7 + 1);
  CHECK(odd.size() == seen + 2 * 2);  // two unobserved reversal nodes per cycle
  CHECK(hi == doctest::Approx(2 * std::log1p(g)).epsilon(1e-14));
  CHECK(lo == doctest::Approx(2 * std::log1p(-g)).epsilon(1e-14));
}

TEST_CASE("isobaric control: sigma_h stays put and eps_v follows from the 2x2 system") {
  parameter_set p = seed_table2_improved();
  p.bulk_modulus = 300;
  const improved_model<> model(p);
  load_path path;
  path.control = isobaric();
  for (int i = 0; i <= 20; ++i) path.add(0.0, 0.004 * i / 20);
  const auto points = integrate(model, path, tight());
  for (const model_point& x : points) CHECK(x.pressure == doctest::Approx(p.initial.pressure));
  // At the first point: δε_v = −(A S + β_p(σ_s − σ)) δγ/(2B), δτ = A δε_v + 2G S δγ.
  const state s0 = p.initial;
  const increment d = respond(model, s0, isobaric(), 0.0, 1.0);
  const tangent t = model.tangent(s0, 1);
  const double dev = -(t.anisotropy * t.stress_anisotropy + t.pressure_drift) / t.bulk;
  CHECK(d.volumetric_strain == doctest::Approx(dev));
  CHECK(d.shear_stress == doctest::Approx(t.anisotropy * dev + t.shear * t.stress_anisotropy));
  CHECK(d.pressure == doctest::Approx(0).scale(1));
  // Along the whole path: ε_v(γ) = −∫ (A S + β_p (σ_s − σ^h)) dγ / (2B) at σ^h = σ^h_0, the
  // integrand from the model's own A and τ at the nodes (S = 1 − τ/(σ_s s_max), δγ > 0),
  // trapezoidal rule over 20 steps: error ~ (β_A Δγ)²/12 ≈ 1e-4 relative.
  double expected = 0;
  const auto rate = [&](const model_point& x) {
    const double s = 1 - x.shear_stress / (p.steady_pressure * p.max_stress_ratio);
    return -(x.anisotropy * s + p.pressure_rate * (p.steady_pressure - x.pressure)) /
           (2 * *p.bulk_modulus);
  };
  for (std::size_t i = 1; i < points.size(); ++i) {
    expected += 0.5 * (rate(points[i - 1]) + rate(points[i])) *
                (points[i].shear_strain - points[i - 1].shear_strain);
  }
  MESSAGE("isobaric: eps_v = ", points.back().volumetric_strain, ", quadrature ", expected);
  CHECK(points.back().volumetric_strain == doctest::Approx(expected).epsilon(1e-3));
}

TEST_CASE("stress control inverts strain control, in both loading directions") {
  parameter_set p = seed_table2_improved();
  p.bulk_modulus = 250;
  const improved_model<> model(p);
  const state x{12, 0.3, 120};
  for (const double dgamma : {1e-4, -1e-4}) {
    const increment forward = respond(
        model, x, control{quantity::volumetric_strain, quantity::shear_strain}, 2e-5, dgamma);
    const increment back = respond(model, x, control{quantity::pressure, quantity::shear_stress},
                                   forward.pressure, forward.shear_stress);
    CHECK(back.volumetric_strain == doctest::Approx(2e-5).epsilon(1e-10));
    CHECK(back.shear_strain == doctest::Approx(dgamma).epsilon(1e-10));
    CHECK(back.anisotropy == doctest::Approx(forward.anisotropy).epsilon(1e-10));
  }
}

TEST_CASE("B is needed only where the volume changes") {
  const improved_model<> model(seed_table2_improved());  // no B
  CHECK_NOTHROW(respond(model, model.parameters().initial, isochoric(), 0.0, 1e-4));
  CHECK_THROWS_AS(respond(model, model.parameters().initial, isobaric(), 0.0, 1e-4),
                  granum::invalid_input);
}

TEST_CASE("conventions of reference B3: the isotropic elastic check and invariance of the model") {
  SUBCASE("2B = K, 2G = mu in granum's convention; 2K, 2 mu in the other two rows") {
    const double bulk_2d = 300, mu = 120;  // K = λ + μ
    parameter_set p = seed_table2_improved();
    p.bulk_modulus = bulk_2d / 2;
    p.shear_modulus = mu / 2;
    for (const convention& c : {half_strain_convention(), sum_convention()}) {
      const parameter_set q = convert(p, c);
      CHECK(2 * *q.bulk_modulus == doctest::Approx(2 * bulk_2d));
      CHECK(2 * q.shear_modulus == doctest::Approx(2 * mu));
      CHECK(q.max_stress_ratio == p.max_stress_ratio);
      const parameter_set back = convert(q, granum_convention());
      CHECK(back.shear_modulus == doctest::Approx(p.shear_modulus));
      CHECK(back.max_anisotropy == doctest::Approx(p.max_anisotropy));
      CHECK(back.pressure_rate == doctest::Approx(p.pressure_rate));
      CHECK(back.convention == granum_convention());
    }
  }
  SUBCASE("the same material on the same box path gives the same stresses in any convention") {
    parameter_set p = seed_table2_original();
    p.bulk_modulus = 200;
    p.initial = {10, 0.3, 80};
    convention other{1.0, 0.5, false};  // stresses doubled, strains halved, axes swapped
    const parameter_set q = convert(p, other);
    const double a = 2.0, c = 0.5;
    // A mixed path (δε_v = 0.2 δγ, so B enters) with a reversal, in each convention.
    load_path mine, theirs;
    for (int i = 0; i <= 40; ++i) {
      const double gamma = 0.004 * std::sin(3.14159 * i / 20);
      mine.add(0.2 * gamma, gamma);
      theirs.add(c * 0.2 * gamma, -c * gamma);
    }
    const auto x = integrate(original_model<>(p), mine, tight());
    const auto y = integrate(original_model<>(q), theirs, tight());
    REQUIRE(x.size() == y.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      CHECK(y[i].pressure == doctest::Approx(a * x[i].pressure).epsilon(1e-8));
      CHECK(y[i].shear_stress == doctest::Approx(-a * x[i].shear_stress).epsilon(1e-8));
      CHECK(y[i].anisotropy == doctest::Approx(-a / c * x[i].anisotropy).epsilon(1e-8));
    }
  }
}

TEST_CASE("fixed-step RK4 converges at fourth order to eq. 11") {
  const parameter_set p = closed_form_set();
  const original_model<steady_pressure> model(p);
  const double xi = p.saturation_rate(), scale = p.steady_pressure * p.max_stress_ratio;
  const double c2 = 1 - p.initial.shear_stress / scale;
  const auto error = [&](double h) {
    integration_options o;
    o.method = stepping::fixed;
    o.fixed_step = h;
    const auto x = integrate(model, segment(0.04, 1), o);
    return std::abs(x.back().shear_stress - scale * (1 - c2 * std::exp(-xi * 0.04)));
  };
  const double e1 = error(0.004), e2 = error(0.002);
  const double order = std::log2(e1 / e2);
  MESSAGE("RK4 errors ", e1, " and ", e2, ": order ", order);
  CHECK(order == doctest::Approx(4).epsilon(0.1));
}

TEST_CASE("refusals name the problem") {
  parameter_set p = seed_table2_improved();
  CHECK_THROWS_WITH_AS(original_model<>{p}, doctest::Contains("beta_p must be 0"),
                       granum::invalid_input);
  p.max_stress_ratio = -1;
  CHECK_THROWS_WITH_AS(improved_model<>{p}, doctest::Contains("s_max"), granum::invalid_input);
  CHECK_THROWS_AS(make_path(cyclic_shear{0.001, cycle_profile::one_sided, 0, 80}),
                  granum::invalid_input);
  // A path that drives the pressure to zero stops with a run_error, not silently.
  parameter_set weak = seed_table2_original();
  weak.initial = {0.5, 0, 5000};  // δσ^h = A S δγ < 0 for A > 0 and δγ < 0
  CHECK_THROWS_AS(integrate(original_model<>(weak), segment(-0.02, 10)), granum::run_error);
  // A stiff model (rates far beyond the path's scale, as a fitter's trial step may ask for:
  // s_max = 1e-14 ties beta_A to ~1e16) stops at the step bound with a run_error instead of
  // taking ~1e14 steps.
  parameter_set stiff = seed_table2_improved();
  stiff.max_stress_ratio = 1e-14;
  integration_options bounded;
  bounded.max_steps_per_node = 1000;
  CHECK_THROWS_WITH_AS(integrate(improved_model<>(stiff), segment(0.01, 4), bounded),
                       doctest::Contains("ODE stepper failed"), granum::run_error);
  bounded.max_steps_per_node = 0;
  CHECK_THROWS_WITH_AS(integrate(original_model<>(weak),
                                 segment(0.01, 4), bounded),
                       doctest::Contains("steps per node"), granum::invalid_input);
}

}  // namespace granum_test_model
