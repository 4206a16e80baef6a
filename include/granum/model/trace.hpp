#pragma once
// Reading what the particle simulation wrote, for the calibration (fit.hpp):
//   read_trace      trace.csv of cyclic_pure_shear, columns read by name: cycle, gamma, p, tau
//                   (required), step, eps_xx, eps_yy (optional; the strains check isochory)
//   read_flat_json  a flat JSON object's numeric members, e.g. moduli.json with "bulk_modulus_B"
//                   and "shear_modulus_G" from the static solvers (SPEC §4)

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/model/convention.hpp"

namespace granum::model {

/// One particle run's recorded cycle, in granum's convention (SPEC §3).
struct trace_data {
  std::string source;                     ///< the file it was read from
  std::vector<double> step;               ///< empty if the file has no step column
  std::vector<int> cycle;                 ///< floor(step / steps per cycle)
  std::vector<double> shear_strain;       ///< γ = ε_yy − ε_xx
  std::vector<double> pressure;           ///< p = σ^h
  std::vector<double> shear_stress;       ///< τ = (σ_yy − σ_xx)/2
  std::vector<double> volumetric_strain;  ///< ε_xx + ε_yy when the file has both, else empty
  std::size_t size() const { return shear_strain.size(); }
};

namespace detail {

inline std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

inline double parse_number(const std::string& text, const std::string& where) {
  if (text.empty()) throw invalid_input(concat(where, ": empty field where a number belongs"));
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(begin, &end);
  if (end == begin || *end != '\0' || errno == ERANGE) {
    throw invalid_input(concat(where, ": '", text, "' is not a number"));
  }
  return value;
}

}  // namespace detail

/// Reads a trace.csv. Throws invalid_input naming the file, line and column on malformed input.
inline trace_data read_trace(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw invalid_input(detail::concat("cannot open trace file '", file, "'"));
  std::string line;
  if (!std::getline(in, line))
    throw invalid_input(detail::concat("trace file '", file, "' is empty"));
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const std::vector<std::string> header = detail::split_csv_line(line);
  const auto column = [&](const char* name) -> long {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<long>(i);
    return -1;
  };
  const long c_cycle = column("cycle"), c_gamma = column("gamma"), c_p = column("p"),
             c_tau = column("tau"), c_step = column("step"), c_exx = column("eps_xx"),
             c_eyy = column("eps_yy");
  for (const auto& [index, name] : {std::pair{c_cycle, "cycle"}, std::pair{c_gamma, "gamma"},
                                    std::pair{c_p, "p"}, std::pair{c_tau, "tau"}}) {
    if (index < 0) {
      throw invalid_input(detail::concat("trace file '", file, "' has no column '", name,
                                         "' (header: ", line, ")"));
    }
  }
  trace_data t;
  t.source = file;
  std::size_t line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (detail::trim(line).empty()) continue;
    const std::vector<std::string> f = detail::split_csv_line(line);
    if (f.size() != header.size()) {
      throw invalid_input(detail::concat("trace file '", file, "' line ", line_number, " has ",
                                         f.size(), " fields, the header has ", header.size()));
    }
    const auto number = [&](long c) {
      return detail::parse_number(f[static_cast<std::size_t>(c)],
                                  detail::concat(file, " line ", line_number, " column ",
                                                 header[static_cast<std::size_t>(c)]));
    };
    const double cycle = number(c_cycle);
    if (cycle != std::floor(cycle) || cycle < 0) {
      throw invalid_input(detail::concat("trace file '", file, "' line ", line_number,
                                         ": cycle must be a non-negative integer, got ", cycle));
    }
    t.cycle.push_back(static_cast<int>(cycle));
    t.shear_strain.push_back(number(c_gamma));
    t.pressure.push_back(number(c_p));
    t.shear_stress.push_back(number(c_tau));
    if (c_step >= 0) t.step.push_back(number(c_step));
    if (c_exx >= 0 && c_eyy >= 0) t.volumetric_strain.push_back(number(c_exx) + number(c_eyy));
  }
  if (t.size() < 2) {
    throw invalid_input(detail::concat("trace file '", file, "' has ", t.size(),
                                       " data rows; a fit needs at least two"));
  }
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (t.cycle[i] < t.cycle[i - 1]) {
      throw invalid_input(detail::concat("trace file '", file, "': the cycle column decreases at ",
                                         "data row ", i, " (", t.cycle[i - 1], " then ", t.cycle[i],
                                         ")"));
    }
  }
  return t;
}

/// The numeric members of a flat JSON object ({"name": number, ...}). Members whose values are
/// strings, booleans, null, arrays or objects are skipped; malformed JSON is refused.
inline std::map<std::string, double> read_flat_json(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw invalid_input(detail::concat("cannot open JSON file '", file, "'"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  std::size_t i = 0;
  const auto fail = [&](const char* what) {
    return invalid_input(detail::concat("JSON file '", file, "': ", what, " at character ", i));
  };
  const auto skip_space = [&] {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  };
  const auto read_string = [&]() {
    if (i >= text.size() || text[i] != '"') throw fail("expected a string");
    ++i;
    std::string s;
    while (i < text.size() && text[i] != '"') {
      if (text[i] == '\\') {
        ++i;
        if (i >= text.size()) break;
      }
      s.push_back(text[i++]);
    }
    if (i >= text.size()) throw fail("unterminated string");
    ++i;
    return s;
  };
  // Skips any JSON value; returns true and sets `number` if it was a number.
  const auto skip_value = [&](auto&& self, double& number) -> bool {
    skip_space();
    if (i >= text.size()) throw fail("expected a value");
    const char c = text[i];
    if (c == '"') {
      read_string();
      return false;
    }
    if (c == '{' || c == '[') {
      const char close = c == '{' ? '}' : ']';
      ++i;
      skip_space();
      if (i < text.size() && text[i] == close) {
        ++i;
        return false;
      }
      while (true) {
        double ignored;
        if (close == '}') {
          skip_space();
          read_string();
          skip_space();
          if (i >= text.size() || text[i] != ':') throw fail("expected ':'");
          ++i;
        }
        self(self, ignored);
        skip_space();
        if (i < text.size() && text[i] == ',') {
          ++i;
          continue;
        }
        if (i < text.size() && text[i] == close) {
          ++i;
          return false;
        }
        throw fail("expected ',' or the end of a container");
      }
    }
    for (const char* word : {"true", "false", "null"}) {
      const std::string w(word);
      if (text.compare(i, w.size(), w) == 0) {
        i += w.size();
        return false;
      }
    }
    const char* begin = text.c_str() + i;
    char* end = nullptr;
    number = std::strtod(begin, &end);
    if (end == begin) throw fail("expected a value");
    i += static_cast<std::size_t>(end - begin);
    return true;
  };
  std::map<std::string, double> out;
  skip_space();
  if (i >= text.size() || text[i] != '{') throw fail("expected a JSON object");
  ++i;
  skip_space();
  if (i < text.size() && text[i] == '}') return out;
  while (true) {
    skip_space();
    const std::string key = read_string();
    skip_space();
    if (i >= text.size() || text[i] != ':') throw fail("expected ':'");
    ++i;
    double value = 0;
    if (skip_value(skip_value, value)) out[key] = value;
    skip_space();
    if (i < text.size() && text[i] == ',') {
      ++i;
      continue;
    }
    if (i < text.size() && text[i] == '}') break;
    throw fail("expected ',' or '}'");
  }
  return out;
}

}  // namespace granum::model
