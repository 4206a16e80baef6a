// constitutive_model: integrate the Magnanimo–Luding anisotropy model along the strain path of
// cyclic_pure_shear and write model.csv (gamma,sigma_h,tau,A,S), one row per sample, the first row
// the initial state.
//
//   constitutive_model                                 improved model, Table 2, 200 cycles
//   constitutive_model --variant original              the original model (pressure drifts)
//   constitutive_model --stress-ratio current          S from the current pressure (eq. 4)
//   constitutive_model --amplitude 0.01 --cycles 50 --output run1
//
// Every sample n of a cycle of K samples sits at phase n/K, like the rows of trace.csv, so the two
// files line up row by row. See docs/model.md for the model, the flags and the conventions.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "granum/model/fit.hpp"  // model_choice, with_model
#include "granum/model/odeint.hpp"

namespace gm = granum::model;

namespace {

const char* usage =
    "usage: constitutive_model [options]\n"
    "  --variant original|improved     model variant (improved)\n"
    "  --stress-ratio current|steady   pressure in S: current (eq. 4) or sigma_steady (eq. 9)\n"
    "                                  (default: steady for improved, current for original)\n"
    "  --G --s-max --A-max --beta-A --beta-p --sigma-steady --sigma0 --tau0 --A0 --B VALUE\n"
    "                                  parameters (Table 2 of the seed; G = 48.6 N/m from eq. 12;\n"
    "                                  beta_A is tied in the improved model, beta_p = 0 in the\n"
    "                                  original one)\n"
    "  --amplitude g                   wall-law amplitude of cyclic_pure_shear (0.001)\n"
    "  --cycles C                      number of cycles (200)\n"
    "  --profile one-sided|symmetric   wall-law profile (one-sided)\n"
    "  --points-per-cycle K            samples per cycle (80)\n"
    "  --tolerance TOL                 absolute and relative tolerance of Dormand-Prince (1e-10)\n"
    "  --stepper adaptive|fixed        Dormand-Prince 5(4) with step control, or fixed-step RK4\n"
    "  --step H                        RK4 step in gamma for --stepper fixed (1e-5)\n"
    "  --output DIR                    where model.csv goes (.)\n";

struct usage_error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

double parse_double(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v)) {
    throw usage_error(flag + " needs a number, got '" + text + "'");
  }
  return v;
}

int parse_int(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < 0 || v > 100000000) {
    throw usage_error(flag + " needs a non-negative integer, got '" + text + "'");
  }
  return static_cast<int>(v);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::map<std::string, std::string> flags;
    const std::vector<std::string> known = {
        "--variant",   "--stress-ratio", "--G",       "--s-max",
        "--A-max",     "--beta-A",       "--beta-p",  "--sigma-steady",
        "--sigma0",    "--tau0",         "--A0",      "--B",
        "--amplitude", "--cycles",       "--profile", "--points-per-cycle",
        "--tolerance", "--stepper",      "--step",    "--output"};
    for (int i = 1; i < argc; ++i) {
      const std::string flag = argv[i];
      if (flag == "--help" || flag == "-h") {
        std::cout << usage;
        return 0;
      }
      if (std::find(known.begin(), known.end(), flag) == known.end()) {
        throw usage_error("unknown option '" + flag + "'");
      }
      if (i + 1 >= argc) throw usage_error(flag + " needs a value");
      if (flags.count(flag)) throw usage_error(flag + " given twice");
      flags[flag] = argv[++i];
    }
    const auto has = [&](const char* f) { return flags.count(f) > 0; };
    const auto number = [&](const char* f, double fallback) {
      return has(f) ? parse_double(f, flags[f]) : fallback;
    };

    // The model.
    gm::model_choice choice;
    const std::string variant = has("--variant") ? flags["--variant"] : "improved";
    if (variant == "improved")
      choice.variant = gm::variant_kind::improved;
    else if (variant == "original")
      choice.variant = gm::variant_kind::original;
    else
      throw usage_error("--variant must be original or improved, got '" + variant + "'");
    const bool improved = choice.variant == gm::variant_kind::improved;
    const std::string ratio =
        has("--stress-ratio") ? flags["--stress-ratio"] : (improved ? "steady" : "current");
    if (ratio == "steady")
      choice.ratio = gm::ratio_kind::steady;
    else if (ratio == "current")
      choice.ratio = gm::ratio_kind::current;
    else
      throw usage_error("--stress-ratio must be current or steady, got '" + ratio + "'");
    if (improved && has("--beta-A")) {
      throw usage_error(
          "the improved model ties beta_A = 2G/(sigma_steady s_max) (eq. 12); "
          "--beta-A applies to --variant original");
    }
    gm::parameter_set p = improved ? gm::seed_table2_improved() : gm::seed_table2_original();
    p.shear_modulus = number("--G", p.shear_modulus);
    p.max_stress_ratio = number("--s-max", p.max_stress_ratio);
    p.max_anisotropy = number("--A-max", p.max_anisotropy);
    p.anisotropy_rate = number("--beta-A", p.anisotropy_rate);
    p.pressure_rate = number("--beta-p", p.pressure_rate);
    p.steady_pressure = number("--sigma-steady", p.steady_pressure);
    p.initial.pressure = number("--sigma0", p.initial.pressure);
    p.initial.shear_stress = number("--tau0", p.initial.shear_stress);
    p.initial.anisotropy = number("--A0", p.initial.anisotropy);
    if (has("--B")) p.bulk_modulus = number("--B", 0);

    // The protocol of cyclic_pure_shear.
    gm::cyclic_shear protocol;
    protocol.amplitude = number("--amplitude", protocol.amplitude);
    protocol.cycles = has("--cycles") ? parse_int("--cycles", flags["--cycles"]) : protocol.cycles;
    protocol.points_per_cycle = has("--points-per-cycle")
                                    ? parse_int("--points-per-cycle", flags["--points-per-cycle"])
                                    : protocol.points_per_cycle;
    const std::string profile = has("--profile") ? flags["--profile"] : "one-sided";
    if (profile == "one-sided")
      protocol.profile = gm::cycle_profile::one_sided;
    else if (profile == "symmetric")
      protocol.profile = gm::cycle_profile::symmetric;
    else
      throw usage_error("--profile must be one-sided or symmetric, got '" + profile + "'");

    gm::integration_options integration;
    const std::string stepper = has("--stepper") ? flags["--stepper"] : "adaptive";
    if (stepper == "fixed")
      integration.method = gm::stepping::fixed;
    else if (stepper != "adaptive")
      throw usage_error("--stepper must be adaptive or fixed");
    integration.absolute_tolerance = integration.relative_tolerance =
        number("--tolerance", integration.relative_tolerance);
    integration.fixed_step = number("--step", integration.fixed_step);

    const std::filesystem::path output = has("--output") ? flags["--output"] : ".";
    const gm::load_path path = gm::make_path(protocol);  // validates the protocol

    // Integrate (this also validates the parameters) before anything is written.
    std::vector<gm::model_point> points;
    gm::integration_result run;
    std::string name;
    gm::parameter_set used;
    const auto t0 = std::chrono::steady_clock::now();
    gm::with_model(choice, p, [&](const auto& model) {
      name = model.name();
      used = model.parameters();
      run = gm::integrate(
          model, path, [&](std::size_t, const gm::model_point& x) { points.push_back(x); },
          integration);
    });
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    std::filesystem::create_directories(output);
    const std::filesystem::path file = output / "model.csv";
    const std::filesystem::path partial = output / "model.csv.partial";
    {
      std::ofstream out(partial);
      if (!out) throw granum::invalid_input("cannot write " + partial.string());
      out.precision(17);
      out << "gamma,sigma_h,tau,A,S\n";
      for (const gm::model_point& x : points) {
        out << x.shear_strain << ',' << x.pressure << ',' << x.shear_stress << ',' << x.anisotropy
            << ',' << x.stress_anisotropy << '\n';
      }
      if (!out) throw granum::run_error("writing " + partial.string() + " failed");
    }
    std::filesystem::rename(partial, file);

    std::printf("model: %s\n", name.c_str());
    std::printf(
        "parameters (granum convention, SPEC 3): G = %.6g, s_max = %.6g, A_max = %.6g, "
        "beta_A = %.6g, beta_p = %.6g, sigma_steady = %.6g; start sigma_h = %.6g, "
        "tau = %.6g, A = %.6g\n",
        used.shear_modulus, used.max_stress_ratio, used.max_anisotropy, used.anisotropy_rate,
        used.pressure_rate, used.steady_pressure, used.initial.pressure, used.initial.shear_stress,
        used.initial.anisotropy);
    std::printf("path: %s, g = %g (gamma up to %.6g), %d cycles x %d samples\n",
                gm::to_string(protocol.profile), protocol.amplitude,
                protocol.profile == gm::cycle_profile::one_sided
                    ? 2 * std::log1p(2 * protocol.amplitude)
                    : 2 * std::log1p(protocol.amplitude),
                protocol.cycles, protocol.points_per_cycle);
    std::printf("integration: %zu steps over %zu pieces in %.3f s\n", run.steps, run.pieces,
                seconds);
    std::printf("pressure at the start of cycle:");
    for (int c : {0, 1, 2, 5, 10, 20, 50, 100, 150, 200, 500, 1000}) {
      if (c > protocol.cycles) break;
      std::printf(
          " %d: %.4g", c,
          points[static_cast<std::size_t>(c) * static_cast<std::size_t>(protocol.points_per_cycle)]
              .pressure);
    }
    if (protocol.cycles != 200 && protocol.cycles != 1000) {
      std::printf(" %d: %.4g", protocol.cycles, points.back().pressure);
    }
    std::printf("\nwrote %s (%zu rows)\n", file.string().c_str(), points.size());
    return 0;
  } catch (const usage_error& e) {
    std::cerr << "constitutive_model: " << e.what() << "\n" << usage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "constitutive_model: " << e.what() << "\n";
    return 1;
  }
}
