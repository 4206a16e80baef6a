// fit_constitutive_model: calibrate the anisotropy model against cyclic_pure_shear's trace.csv.
//
//   fit_constitutive_model --trace run/trace.csv                 all cycles, K = 80, improved model
//   fit_constitutive_model --trace a/trace.csv --trace b/trace.csv   replicas: weights from their
//                                                                    scatter
//   fit_constitutive_model --trace run/trace.csv --cycles 150:199 --variant original
//   fit_constitutive_model --trace run/trace.csv --moduli run/moduli.json   B and a starting G
//
// Writes fit.json (parameters, 1-sigma uncertainties, correlation matrix, residual, convention),
// fit_curve.csv (data and model at every row of the first trace) and, when a Python with
// matplotlib is found ($GRANUM_PYTHON, /usr/bin/python3, python3), the overlay plots
// fit_cycle.png (loops of the last cycles, as the seed's figure 2) and fit_pressure_per_cycle.png
// (pressure at the start of each cycle, as figure 3). See docs/model.md.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "granum/model/fit.hpp"

namespace gm = granum::model;
namespace fs = std::filesystem;

namespace {

const char* usage =
    "usage: fit_constitutive_model --trace DIR/trace.csv [--trace ...] [options]\n"
    "  --trace FILE                    trace.csv of cyclic_pure_shear (repeat for replicas)\n"
    "  --cycles FIRST:LAST             cycle range to fit (default: all cycles)\n"
    "  --points-per-cycle K            compared points per cycle, dividing the trace's (80)\n"
    "  --variant original|improved     model variant (improved)\n"
    "  --stress-ratio current|steady   pressure in S (default: steady for improved, current for\n"
    "                                  original)\n"
    "  --weights auto|replicas|cycles|range   weighting of p and tau (auto)\n"
    "  --moduli FILE                   JSON with bulk_modulus_B and shear_modulus_G of the "
    "packing:\n"
    "                                  B is carried into fit.json, G starts the fit\n"
    "  --G --s-max --A-max --beta-A --beta-p --sigma-steady --sigma0 --tau0 --A0 VALUE\n"
    "                                  start values (default: estimated from the data)\n"
    "  --fix NAME[,NAME...]            hold parameters at their start values\n"
    "  --starts N                      number of starts (4)\n"
    "  --seed S                        seed of the perturbed starts (20130701)\n"
    "  --max-evaluations N             residual evaluations per start (400)\n"
    "  --tolerance TOL                 Dormand-Prince tolerance (1e-10)\n"
    "  --output DIR                    where the results go (default: the first trace's "
    "directory)\n"
    "  --plot-script FILE              scripts/plot_model.py (default: the source tree's)\n"
    "  --no-plot                       write no PNGs\n";

#ifndef GRANUM_PLOT_SCRIPT
#define GRANUM_PLOT_SCRIPT "scripts/plot_model.py"
#endif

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

long parse_int(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < 0) {
    throw usage_error(flag + " needs a non-negative integer, got '" + text + "'");
  }
  return v;
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string parameters_json(const gm::parameter_set& p, const std::string& indent) {
  std::ostringstream o;
  o << "{\n"
    << indent << "  \"G\": " << json_number(p.shear_modulus) << ",\n"
    << indent << "  \"s_max\": " << json_number(p.max_stress_ratio) << ",\n"
    << indent << "  \"A_max\": " << json_number(p.max_anisotropy) << ",\n"
    << indent << "  \"beta_A\": " << json_number(p.anisotropy_rate) << ",\n"
    << indent << "  \"beta_p\": " << json_number(p.pressure_rate) << ",\n"
    << indent << "  \"sigma_steady\": " << json_number(p.steady_pressure) << ",\n"
    << indent << "  \"sigma0\": " << json_number(p.initial.pressure) << ",\n"
    << indent << "  \"tau0\": " << json_number(p.initial.shear_stress) << ",\n"
    << indent << "  \"A0\": " << json_number(p.initial.anisotropy) << ",\n"
    << indent << "  \"B\": " << (p.bulk_modulus ? json_number(*p.bulk_modulus) : "null") << "\n"
    << indent << "}";
  return o.str();
}

std::string convention_json(const gm::convention& c, const std::string& name) {
  std::ostringstream o;
  o << "{\"name\": " << json_string(name) << ", \"stress_factor\": " << json_number(c.stress_factor)
    << ", \"strain_factor\": " << json_number(c.strain_factor)
    << ", \"y_minus_x\": " << (c.y_minus_x ? "true" : "false")
    << ", \"definition\": " << json_string(c.describe()) << "}";
  return o.str();
}

/// Writes `text` to `file` through a temporary, so a failure leaves no partial file.
void write_file(const fs::path& file, const std::string& text) {
  const fs::path partial = file.string() + ".partial";
  {
    std::ofstream out(partial);
    if (!out) throw granum::invalid_input("cannot write " + partial.string());
    out << text;
    if (!out) throw granum::run_error("writing " + partial.string() + " failed");
  }
  fs::rename(partial, file);
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

/// The first interpreter among $GRANUM_PYTHON, /usr/bin/python3, python3 that imports matplotlib.
std::string find_python() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("GRANUM_PYTHON"); env && *env) candidates.emplace_back(env);
  candidates.emplace_back("/usr/bin/python3");
  candidates.emplace_back("python3");
  for (const auto& python : candidates) {
    const std::string probe = shell_quote(python) + " -c 'import matplotlib' > /dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) return python;
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> trace_files;
    std::map<std::string, std::string> flags;
    bool plot = true;
    const std::vector<std::string> known = {"--cycles",
                                            "--points-per-cycle",
                                            "--variant",
                                            "--stress-ratio",
                                            "--weights",
                                            "--moduli",
                                            "--G",
                                            "--s-max",
                                            "--A-max",
                                            "--beta-A",
                                            "--beta-p",
                                            "--sigma-steady",
                                            "--sigma0",
                                            "--tau0",
                                            "--A0",
                                            "--fix",
                                            "--starts",
                                            "--seed",
                                            "--max-evaluations",
                                            "--tolerance",
                                            "--output",
                                            "--plot-script"};
    for (int i = 1; i < argc; ++i) {
      const std::string flag = argv[i];
      if (flag == "--help" || flag == "-h") {
        std::cout << usage;
        return 0;
      }
      if (flag == "--no-plot") {
        plot = false;
        continue;
      }
      const bool is_trace = flag == "--trace";
      if (!is_trace && std::find(known.begin(), known.end(), flag) == known.end()) {
        throw usage_error("unknown option '" + flag + "'");
      }
      if (i + 1 >= argc) throw usage_error(flag + " needs a value");
      if (is_trace) {
        trace_files.emplace_back(argv[++i]);
        continue;
      }
      if (flags.count(flag)) throw usage_error(flag + " given twice");
      flags[flag] = argv[++i];
    }
    if (trace_files.empty()) throw usage_error("--trace is required");
    const auto has = [&](const char* f) { return flags.count(f) > 0; };

    gm::fit_options options;
    const std::string variant = has("--variant") ? flags["--variant"] : "improved";
    if (variant == "improved")
      options.model.variant = gm::variant_kind::improved;
    else if (variant == "original")
      options.model.variant = gm::variant_kind::original;
    else
      throw usage_error("--variant must be original or improved, got '" + variant + "'");
    const bool improved = options.model.variant == gm::variant_kind::improved;
    const std::string ratio =
        has("--stress-ratio") ? flags["--stress-ratio"] : (improved ? "steady" : "current");
    if (ratio == "steady")
      options.model.ratio = gm::ratio_kind::steady;
    else if (ratio == "current")
      options.model.ratio = gm::ratio_kind::current;
    else
      throw usage_error("--stress-ratio must be current or steady, got '" + ratio + "'");
    if (improved && has("--beta-A")) {
      throw usage_error(
          "the improved model ties beta_A = 2G/(sigma_steady s_max); --beta-A "
          "applies to --variant original");
    }
    if (!improved && has("--beta-p")) {
      throw usage_error("the original model has no pressure stabilisation (beta_p = 0)");
    }
    if (has("--cycles")) {
      const std::string range = flags["--cycles"];
      const auto colon = range.find(':');
      if (colon == std::string::npos)
        throw usage_error("--cycles needs FIRST:LAST, got '" + range + "'");
      options.first_cycle = static_cast<int>(parse_int("--cycles", range.substr(0, colon)));
      const std::string last = range.substr(colon + 1);
      options.last_cycle = last.empty() ? -1 : static_cast<int>(parse_int("--cycles", last));
      if (options.last_cycle >= 0 && options.last_cycle < options.first_cycle) {
        throw usage_error("--cycles range " + range + " is empty");
      }
    }
    if (has("--points-per-cycle")) {
      options.points_per_cycle =
          static_cast<int>(parse_int("--points-per-cycle", flags["--points-per-cycle"]));
      if (options.points_per_cycle < 1) throw usage_error("--points-per-cycle must be positive");
    }
    if (has("--weights")) {
      const std::string w = flags["--weights"];
      if (w == "auto")
        options.weights = gm::weighting::automatic;
      else if (w == "replicas")
        options.weights = gm::weighting::replicas;
      else if (w == "cycles")
        options.weights = gm::weighting::cycles;
      else if (w == "range")
        options.weights = gm::weighting::range;
      else
        throw usage_error("--weights must be auto, replicas, cycles or range, got '" + w + "'");
    }
    if (has("--starts")) {
      options.starts = static_cast<int>(parse_int("--starts", flags["--starts"]));
      if (options.starts < 1) throw usage_error("--starts must be at least 1");
    }
    if (has("--seed"))
      options.seed = static_cast<std::uint64_t>(parse_int("--seed", flags["--seed"]));
    if (has("--max-evaluations")) {
      options.max_evaluations =
          static_cast<int>(parse_int("--max-evaluations", flags["--max-evaluations"]));
    }
    if (has("--tolerance")) {
      options.integration.relative_tolerance = parse_double("--tolerance", flags["--tolerance"]);
      options.integration.absolute_tolerance = options.integration.relative_tolerance;
    }
    const std::map<std::string, std::string> start_flags = {
        {"--G", "G"},           {"--s-max", "s_max"},   {"--A-max", "A_max"},
        {"--beta-A", "beta_A"}, {"--beta-p", "beta_p"}, {"--sigma-steady", "sigma_steady"},
        {"--sigma0", "sigma0"}, {"--tau0", "tau0"},     {"--A0", "A0"}};
    for (const auto& [flag, name] : start_flags) {
      if (has(flag.c_str())) options.start[name] = parse_double(flag, flags[flag]);
    }
    if (has("--fix")) {
      std::stringstream list(flags["--fix"]);
      std::string name;
      while (std::getline(list, name, ',')) {
        gm::detail::parameter_index(name);  // refuses unknown names
        options.fixed.push_back(name);
      }
    }
    std::string moduli_note;
    if (has("--moduli")) {
      const auto moduli = gm::read_flat_json(flags["--moduli"]);
      if (auto b = moduli.find("bulk_modulus_B"); b != moduli.end()) {
        granum::require_positive("bulk_modulus_B of the moduli file", b->second);
        options.bulk_modulus = b->second;
      }
      if (auto g = moduli.find("shear_modulus_G"); g != moduli.end() && !has("--G")) {
        granum::require_positive("shear_modulus_G of the moduli file", g->second);
        options.start["G"] = g->second;
        moduli_note = "G started from the moduli file";
      }
      if (!options.bulk_modulus && moduli_note.empty()) {
        throw granum::invalid_input("moduli file '" + flags["--moduli"] +
                                    "' has neither bulk_modulus_B nor shear_modulus_G");
      }
    }

    std::vector<gm::trace_data> traces;
    for (const auto& f : trace_files) traces.push_back(gm::read_trace(f));
    const fs::path output = has("--output") ? fs::path(flags["--output"])
                                            : fs::absolute(trace_files.front()).parent_path();

    const gm::fit_result r = gm::fit(traces, options);

    // fit.json
    std::ostringstream j;
    j << "{\n  \"model\": " << json_string(gm::describe(r.model)) << ",\n";
    j << "  \"variant\": " << json_string(improved ? "improved" : "original")
      << ",\n  \"stress_ratio\": " << json_string(ratio) << ",\n";
    j << "  \"convention\": " << convention_json(r.parameters.convention, "granum") << ",\n";
    j << "  \"traces\": [";
    for (std::size_t i = 0; i < trace_files.size(); ++i)
      j << (i ? ", " : "") << json_string(trace_files[i]);
    j << "],\n  \"cycles\": [" << r.first_cycle << ", " << r.last_cycle << "],\n";
    j << "  \"points_per_cycle\": " << r.points_per_cycle
      << ",\n  \"samples_per_cycle\": " << r.samples_per_cycle << ",\n";
    j << "  \"parameters\": " << parameters_json(r.parameters, "  ") << ",\n";
    j << "  \"uncertainties\": {";
    for (std::size_t i = 0; i < r.names.size(); ++i) {
      j << (i ? ", " : "") << json_string(r.names[i]) << ": "
        << (r.free[i] || (improved && r.names[i] == "beta_A") ? json_number(r.uncertainties[i])
                                                              : "0");
    }
    j << "},\n  \"fitted\": [";
    for (std::size_t i = 0; i < r.free_names.size(); ++i)
      j << (i ? ", " : "") << json_string(r.free_names[i]);
    j << "],\n  \"held\": [";
    bool first = true;
    for (std::size_t i = 0; i < r.names.size(); ++i) {
      if (r.free[i] || (improved && r.names[i] == "beta_A")) continue;  // tied, not held
      j << (first ? "" : ", ") << json_string(r.names[i]);
      first = false;
    }
    j << "],\n";
    if (improved) j << "  \"tied\": {\"beta_A\": \"2 G / (sigma_steady s_max), eq. 12\"},\n";
    j << "  \"unidentifiable\": [";
    for (std::size_t i = 0; i < r.unidentifiable.size(); ++i)
      j << (i ? ", " : "") << json_string(r.unidentifiable[i]);
    j << "],\n  \"correlation\": {\"names\": [";
    for (std::size_t i = 0; i < r.free_names.size(); ++i)
      j << (i ? ", " : "") << json_string(r.free_names[i]);
    j << "], \"matrix\": [";
    for (Eigen::Index a = 0; a < r.correlation.rows(); ++a) {
      j << (a ? ",\n      " : "\n      ") << "[";
      for (Eigen::Index b = 0; b < r.correlation.cols(); ++b) {
        j << (b ? ", " : "") << json_number(r.correlation(a, b));
      }
      j << "]";
    }
    j << "]},\n";
    j << "  \"B\": {\"value\": " << (r.bulk_modulus ? json_number(*r.bulk_modulus) : "null")
      << ", \"note\": " << json_string(r.bulk_modulus_note) << "},\n";
    if (!moduli_note.empty()) j << "  \"moduli\": " << json_string(moduli_note) << ",\n";
    j << "  \"residual\": {\"chi2\": " << json_number(r.chi2)
      << ", \"reduced_chi2\": " << json_number(r.reduced_chi2)
      << ", \"rms_p\": " << json_number(r.rms_pressure)
      << ", \"rms_tau\": " << json_number(r.rms_shear_stress) << ", \"residuals\": " << r.residuals
      << ", \"parameters_fitted\": " << r.free_names.size() << "},\n";
    j << "  \"weights\": {\"method\": " << json_string(gm::to_string(r.weighting_used))
      << ", \"noise_p\": " << json_number(r.noise_pressure)
      << ", \"noise_tau\": " << json_number(r.noise_shear_stress) << "},\n";
    j << "  \"converged\": " << (r.converged ? "true" : "false")
      << ",\n  \"status\": " << json_string(r.status) << ",\n  \"evaluations\": " << r.evaluations
      << ",\n  \"seed\": " << options.seed << ",\n  \"starts\": [";
    for (std::size_t i = 0; i < r.starts.size(); ++i) {
      j << (i ? ",\n    " : "\n    ") << "{\"chi2\": " << json_number(r.starts[i].chi2)
        << ", \"status\": " << json_string(r.starts[i].status)
        << ", \"evaluations\": " << r.starts[i].evaluations << "}";
    }
    j << "],\n  \"other_conventions\": {\n    \"half_strain\": {\"convention\": "
      << convention_json(gm::half_strain_convention(), "half_strain") << ", \"parameters\": "
      << parameters_json(gm::convert(r.parameters, gm::half_strain_convention()), "    ")
      << "},\n    \"sum\": {\"convention\": " << convention_json(gm::sum_convention(), "sum")
      << ", \"parameters\": "
      << parameters_json(gm::convert(r.parameters, gm::sum_convention()), "    ") << "}\n  }\n}\n";

    // fit_curve.csv: the first trace and the model at every row of the range.
    std::ostringstream c;
    c.precision(17);
    c << "row,cycle,gamma,p_data,tau_data,p_model,tau_model,A_model,S_model,compared\n";
    const gm::fit_series& s = r.series.front();
    std::vector<char> compared(s.shear_strain.size(), 0);
    for (std::size_t k : s.compared) compared[k] = 1;
    for (std::size_t k = 0; k < s.shear_strain.size(); ++k) {
      const gm::model_point& m = r.model_curves.front()[k];
      c << k << ',' << s.cycle[k] << ',' << s.shear_strain[k] << ',' << s.pressure[k] << ','
        << s.shear_stress[k] << ',' << m.pressure << ',' << m.shear_stress << ',' << m.anisotropy
        << ',' << m.stress_anisotropy << ',' << int(compared[k]) << '\n';
    }

    fs::create_directories(output);
    write_file(output / "fit.json", j.str());
    write_file(output / "fit_curve.csv", c.str());

    std::printf("model: %s, cycles %d to %d, K = %d of %d samples per cycle, %zu trace(s)\n",
                gm::describe(r.model).c_str(), r.first_cycle, r.last_cycle, r.points_per_cycle,
                r.samples_per_cycle, traces.size());
    std::printf("%s after %d evaluations (%zu starts): %s\n",
                r.converged ? "converged" : "NOT converged", r.evaluations, r.starts.size(),
                r.status.c_str());
    for (std::size_t i = 0; i < r.names.size(); ++i) {
      const bool shown = r.free[i] || (improved && r.names[i] == "beta_A");
      std::printf("  %-13s %14.7g", r.names[i].c_str(), r.values[i]);
      if (shown)
        std::printf(" +- %.3g%s", r.uncertainties[i],
                    improved && r.names[i] == "beta_A" ? "  (tied, eq. 12)" : "");
      else
        std::printf("  (held)");
      std::printf("\n");
    }
    std::printf("  %-13s %s\n", "B",
                r.bulk_modulus ? json_number(*r.bulk_modulus).c_str()
                               : "not identifiable from isochoric data");
    std::printf(
        "residual: chi2 = %.6g, chi2/(n-p) = %.4g, rms p = %.4g N/m, rms tau = %.4g N/m "
        "(weights: %s, noise p %.3g, tau %.3g)\n",
        r.chi2, r.reduced_chi2, r.rms_pressure, r.rms_shear_stress, gm::to_string(r.weighting_used),
        r.noise_pressure, r.noise_shear_stress);
    std::printf("wrote %s and %s\n", (output / "fit.json").string().c_str(),
                (output / "fit_curve.csv").string().c_str());

    if (plot) {
      std::string script = has("--plot-script") ? flags["--plot-script"] : "";
      if (script.empty()) {
        if (const char* env = std::getenv("GRANUM_PLOT_SCRIPT"); env && *env)
          script = env;
        else
          script = GRANUM_PLOT_SCRIPT;
      }
      const std::string python = find_python();
      if (python.empty()) {
        std::printf(
            "no Python with matplotlib found ($GRANUM_PYTHON, /usr/bin/python3, python3): "
            "no plots; fit.json and fit_curve.csv are written\n");
      } else if (!fs::exists(script)) {
        std::printf("plot script %s not found (use --plot-script): no plots\n", script.c_str());
      } else {
        const std::string command = shell_quote(python) + " " + shell_quote(script) + " " +
                                    shell_quote((output / "fit_curve.csv").string()) + " " +
                                    shell_quote(output.string());
        if (std::system(command.c_str()) != 0) {
          std::printf("the plot script failed; fit.json and fit_curve.csv are written\n");
        } else {
          std::printf("wrote %s and %s\n", (output / "fit_cycle.png").string().c_str(),
                      (output / "fit_pressure_per_cycle.png").string().c_str());
        }
      }
    }
    return r.converged ? 0 : 3;
  } catch (const usage_error& e) {
    std::cerr << "fit_constitutive_model: " << e.what() << "\n" << usage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "fit_constitutive_model: " << e.what() << "\n";
    return 1;
  }
}
