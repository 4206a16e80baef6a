// The calibration: reading traces and moduli, and recovering known parameters from synthetic
// particle-like data (the model plus noise) within the uncertainties the fit reports.

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "granum/model/fit.hpp"

namespace granum_test_fit {

using namespace granum::model;

namespace {

const char* trace_header =
    "step,time,cycle,gamma,eps_xx,eps_yy,Lx,Ly,sigma_xx,sigma_yy,sigma_xy,p,tau,tau_over_p,"
    "fabric_xx,fabric_yy,fabric_xy,coordination,ekin,epot,ekin_over_epot,inertial_number";

std::filesystem::path scratch(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("granum_model_tests_" + name);
}

/// The model along the seed's protocol with Gaussian noise on p and τ: a stand-in for a
/// cyclic_pure_shear trace (rows at n S/K, cycle = floor(n/K)).
trace_data synthetic_trace(const parameter_set& truth, const cyclic_shear& protocol, double noise_p,
                           double noise_tau, std::uint64_t seed) {
  const improved_model<> model(truth);
  const auto points = integrate(model, make_path(protocol));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  trace_data t;
  t.source = "synthetic";
  for (std::size_t i = 0; i < points.size(); ++i) {
    t.cycle.push_back(static_cast<int>(i / static_cast<std::size_t>(protocol.points_per_cycle)));
    t.shear_strain.push_back(points[i].shear_strain);
    t.pressure.push_back(points[i].pressure + noise_p * normal(rng));
    t.shear_stress.push_back(points[i].shear_stress + noise_tau * normal(rng));
  }
  return t;
}

}  // namespace

TEST_CASE("read_trace reads cyclic_pure_shear's columns by name") {
  const auto file = scratch("trace.csv");
  {
    std::ofstream out(file);
    out << trace_header << "\n";
    out.precision(17);
    for (int n = 0; n <= 8; ++n) {
      const double gamma = 0.001 * n, exx = -gamma / 2, eyy = gamma / 2;
      out << n * 10 << "," << n * 0.1 << "," << n / 4 << "," << gamma << "," << exx << "," << eyy
          << ",1,1,0,0,0," << 20 - n << "," << 0.1 * n << ",0,0,0,0,4,0,0,0,0\n";
    }
  }
  const trace_data t = read_trace(file.string());
  REQUIRE(t.size() == 9);
  CHECK(t.cycle[8] == 2);
  CHECK(t.shear_strain[3] == doctest::Approx(0.003));
  CHECK(t.pressure[2] == 18);
  CHECK(t.shear_stress[5] == doctest::Approx(0.5));
  REQUIRE(t.volumetric_strain.size() == 9);
  CHECK(std::abs(t.volumetric_strain[7]) < 1e-18);
  {
    std::ofstream out(file);
    out << "step,cycle,gamma,tau\n0,0,0,0\n";
  }
  CHECK_THROWS_WITH_AS(read_trace(file.string()), doctest::Contains("no column 'p'"),
                       granum::invalid_input);
  {
    std::ofstream out(file);
    out << "cycle,gamma,p,tau\n0,0,20,0\n0,0.001,abc,0\n";
  }
  CHECK_THROWS_WITH_AS(read_trace(file.string()), doctest::Contains("line 3"),
                       granum::invalid_input);
  std::filesystem::remove(file);
}

TEST_CASE("read_flat_json keeps the numeric members of moduli.json") {
  const auto file = scratch("moduli.json");
  {
    std::ofstream out(file);
    out << R"({ "bulk_modulus_B": 1.25e3, "shear_modulus_G": 48.5, "note": "from \"H\"",)"
        << R"( "ok": true, "samples": [1, 2, {"x": 3}], "nested": {"a": 1}, "n": -7 })";
  }
  const auto values = read_flat_json(file.string());
  CHECK(values.at("bulk_modulus_B") == 1250);
  CHECK(values.at("shear_modulus_G") == 48.5);
  CHECK(values.at("n") == -7);
  CHECK(values.count("note") == 0);
  CHECK(values.count("a") == 0);
  {
    std::ofstream out(file);
    out << R"({"bulk_modulus_B": })";
  }
  CHECK_THROWS_AS(read_flat_json(file.string()), granum::invalid_input);
  {
    std::ofstream out(file);
    out << "{\n  \"bulk_modulus_B\": 12,\n  \"shear_modulus_G\": 4x\n}\n";
  }
  CHECK_THROWS_WITH_AS(read_flat_json(file.string()), doctest::Contains("line 3, column"),
                       granum::invalid_input);
  {
    std::ofstream out(file);
    out << "[1, 2]";
  }
  CHECK_THROWS_WITH_AS(read_flat_json(file.string()), doctest::Contains("not an object"),
                       granum::invalid_input);
  std::filesystem::remove(file);
}

TEST_CASE("the fit recovers the parameters of noisy synthetic data within its uncertainties") {
  const std::uint64_t seed = 20240611;
  MESSAGE("noise seed ", seed);
  const parameter_set truth = seed_table2_improved();
  // Twice the paper's amplitude and 50 cycles: the transient and the loops in a short test.
  const cyclic_shear protocol{0.002, cycle_profile::one_sided, 50, 40};
  const double noise_p = 0.02, noise_tau = 0.005;
  const trace_data data = synthetic_trace(truth, protocol, noise_p, noise_tau, seed);
  fit_options options;
  options.points_per_cycle = 40;
  options.starts = 2;
  const fit_result r = fit<improved_model<>>({data}, options);
  MESSAGE("fit: ", r.status, ", chi2/(n-p) = ", r.reduced_chi2, ", weights from ",
          std::string(to_string(r.weighting_used)), " (noise p ", r.noise_pressure, ", tau ",
          r.noise_shear_stress, "), rms p ", r.rms_pressure, ", rms tau ", r.rms_shear_stress);
  CHECK(r.converged);
  CHECK(r.weighting_used == weighting::cycles);
  CHECK(r.noise_pressure == doctest::Approx(noise_p).epsilon(0.25));
  CHECK(r.noise_shear_stress == doctest::Approx(noise_tau).epsilon(0.25));
  CHECK(r.reduced_chi2 == doctest::Approx(1).epsilon(0.2));
  CHECK(r.unidentifiable.empty());
  const improved_model<> reference(truth);
  for (std::size_t i = 0; i < r.names.size(); ++i) {
    if (!r.free[i] && !r.tied[i]) continue;
    const double expected = parameter_fields()[i].get(reference.parameters());
    const double z = (r.values[i] - expected) / r.uncertainties[i];
    MESSAGE(r.names[i], " = ", r.values[i], " +- ", r.uncertainties[i], " (true ", expected,
            ", z = ", z, ")");
    CHECK(std::abs(z) < 4);
    if (r.names[i] != "tau0" && r.names[i] != "A0") {
      CHECK(r.uncertainties[i] < 0.05 * std::abs(expected));  // the recovery means something
    }
  }
  CHECK(!r.bulk_modulus);
  CHECK(r.bulk_modulus_note.find("not identifiable") != std::string::npos);
  // A range of cycles and a coarser K: the late cycles alone still pin the loop.
  options.first_cycle = 30;
  options.points_per_cycle = 20;
  options.starts = 1;
  options.bulk_modulus = 300;
  const fit_result late = fit<improved_model<>>({data}, options);
  CHECK(late.converged);
  CHECK(late.bulk_modulus == 300);
  CHECK(late.value("s_max") == doctest::Approx(truth.max_stress_ratio).epsilon(0.05));
}

TEST_CASE("a fixed model parameter stays fixed and the variant's absent ones stay out") {
  const parameter_set truth = seed_table2_improved();
  const trace_data data = synthetic_trace(
      truth, cyclic_shear{0.002, cycle_profile::one_sided, 20, 40}, 0.02, 0.005, 77);
  fit_options options;
  options.points_per_cycle = 40;
  options.starts = 1;
  options.start["sigma0"] = 24.5;  // off the truth (25): held there, the rest must compensate
  options.fixed = {"sigma0"};
  const fit_result r = fit<improved_model<>>({data}, options);
  CHECK(r.value("sigma0") == 24.5);
  CHECK(r.parameters.initial.pressure == 24.5);
  CHECK(!r.is_free("sigma0"));
  CHECK(r.uncertainty("sigma0") == 0);
  CHECK(std::find(r.free_names.begin(), r.free_names.end(), "sigma0") == r.free_names.end());
  CHECK(r.free_names.size() == 7);
  // The tie of eq. 12 holds for the reported β_A.
  CHECK(r.is_tied("beta_A"));
  CHECK(r.value("beta_A") ==
        doctest::Approx(2 * r.value("G") / (r.value("sigma_steady") * r.value("s_max"))));
  // The original model has no β_p: it is held at 0, and a start for the tied β_A is refused.
  options.fixed.clear();
  options.start.clear();
  const fit_result o = fit<original_model<>>({data}, options);
  CHECK(o.value("beta_p") == 0);
  CHECK(!o.is_free("beta_p"));
  CHECK(o.is_free("beta_A"));
  options.start["beta_A"] = 100;
  CHECK_THROWS_WITH_AS(fit<improved_model<>>({data}, options), doctest::Contains("beta_A is tied"),
                       granum::invalid_input);
}

TEST_CASE("a fit from a start where the model is stiff or flat ends, and says what it could not fix") {
  // From beta_p = 1e-19 the trial steps reach tied beta_A ~ 1e17 (stiff for the explicit
  // stepper: the step bound turns those trials away) and beta_p's gradient vanishes.
  const parameter_set truth = seed_table2_improved();
  const trace_data data = synthetic_trace(
      truth, cyclic_shear{0.002, cycle_profile::one_sided, 20, 40}, 0.02, 0.005, 77);
  fit_options options;
  options.points_per_cycle = 40;
  options.starts = 1;
  options.start["beta_p"] = 1e-19;
  const fit_result r = fit<improved_model<>>({data}, options);
  MESSAGE("status: ", r.status, ", evaluations ", r.evaluations, ", beta_p ", r.value("beta_p"));
  const bool recovered =
      r.value("beta_p") == doctest::Approx(truth.pressure_rate).epsilon(0.1);
  const bool flagged = std::find(r.unidentifiable.begin(), r.unidentifiable.end(), "beta_p") !=
                       r.unidentifiable.end();
  CHECK((recovered || flagged));
}

TEST_CASE("fit refuses a K that does not divide the samples per cycle") {
  const trace_data data = synthetic_trace(
      seed_table2_improved(), cyclic_shear{0.002, cycle_profile::one_sided, 3, 40}, 0.0, 0.0, 1);
  fit_options options;
  options.points_per_cycle = 30;
  CHECK_THROWS_WITH_AS(fit<improved_model<>>({data}, options), doctest::Contains("must divide"),
                       granum::invalid_input);
}

}  // namespace granum_test_fit
