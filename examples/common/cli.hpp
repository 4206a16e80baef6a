#pragma once
// Command-line flags for the example programs: --name value and --switch, with errors that name
// the flag. Unknown flags, missing values and malformed numbers are refused.

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace examples {

class usage_error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How `flags` treats repeated flags and --help. The default keeps the last value of a flag
/// given twice and parses --help like any other switch.
struct flag_rules {
  std::set<std::string> repeatable;  ///< valued flags that may be repeated (see flags::values)
  bool refuse_repeats = false;       ///< another valued flag given twice is a usage error
  bool help_first = false;           ///< --help or -h ends the parsing; has("help") is then true
};

/// A FIRST:LAST range of non-negative integers; `last` is empty for "FIRST:" (to the end).
struct index_range {
  long long first = 0;
  std::optional<long long> last;
};

/// The flag that spells the identifier `name`: underscores become dashes (s_max: s-max).
inline std::string flag_for(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

class flags {
 public:
  /// `valued` flags take a value, `switches` do not.
  flags(int argc, char** argv, std::set<std::string> valued, std::set<std::string> switches,
        flag_rules rules = {}) {
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (rules.help_first && (arg == "--help" || arg == "-h")) {
        values_.emplace("help", "1");
        return;
      }
      if (arg.rfind("--", 0) != 0) throw usage_error("unexpected argument '" + arg + "'");
      std::string name = arg.substr(2), value;
      const auto eq = name.find('=');
      bool has_value = false;
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      if (switches.count(name)) {
        if (has_value) throw usage_error("--" + name + " takes no value");
        values_[name].assign(1, '1');  // (= "1"; spelled so GCC 12 -Wrestrict stays quiet)
      } else if (valued.count(name)) {
        if (!has_value) {
          if (i + 1 >= argc) throw usage_error("--" + name + " needs a value");
          value = argv[++i];
        }
        if (rules.refuse_repeats && values_.count(name) && !rules.repeatable.count(name)) {
          throw usage_error("--" + name + " given twice");
        }
        values_[name] = value;
        all_[name].push_back(value);
      } else {
        throw usage_error("unknown flag --" + name + " (see --help)");
      }
    }
  }

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  /// Every value of a valued flag, in the order given (for flag_rules::repeatable flags).
  std::vector<std::string> values(const std::string& name) const {
    const auto it = all_.find(name);
    return it == all_.end() ? std::vector<std::string>{} : it->second;
  }
  std::string text(const std::string& name, const std::string& fallback) const {
    const auto it = values_.find(name);
    return it == values_.end() ? fallback : it->second;
  }
  double number(const std::string& name, double fallback) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return fallback;
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    if (it->second.empty() || *end != '\0' || !std::isfinite(v)) {
      throw usage_error("--" + name + " expects a number, got '" + it->second + "'");
    }
    return v;
  }
  long long integer(const std::string& name, long long fallback) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return fallback;
    const auto v = to_integer(it->second);
    if (!v) throw usage_error("--" + name + " expects an integer, got '" + it->second + "'");
    return *v;
  }
  /// An integer in [0, max].
  long long non_negative(const std::string& name, long long fallback,
                         long long max = LLONG_MAX) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return fallback;
    return non_negative_value(name, it->second, max);
  }
  /// `--name FIRST:LAST` or `--name FIRST:` with FIRST <= LAST in [0, max]; empty if not given.
  std::optional<index_range> range(const std::string& name, long long max = LLONG_MAX) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return std::nullopt;
    const std::string& text = it->second;
    const auto colon = text.find(':');
    if (colon == std::string::npos) {
      throw usage_error("--" + name + " expects FIRST:LAST, got '" + text + "'");
    }
    index_range r;
    r.first = non_negative_value(name, text.substr(0, colon), max);
    if (colon + 1 < text.size()) r.last = non_negative_value(name, text.substr(colon + 1), max);
    if (r.last && *r.last < r.first)
      throw usage_error("--" + name + " range " + text + " is empty");
    return r;
  }
  std::string choice(const std::string& name, const std::string& fallback,
                     const std::vector<std::string>& allowed) const {
    const std::string v = text(name, fallback);
    for (const auto& a : allowed)
      if (a == v) return v;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : "|") + a;
    throw usage_error("--" + name + " must be one of " + list + ", got '" + v + "'");
  }

 private:
  static std::optional<long long> to_integer(const std::string& text) {
    char* end = nullptr;
    const long long v = std::strtoll(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0') return std::nullopt;
    return v;
  }
  static long long non_negative_value(const std::string& name, const std::string& text,
                                      long long max) {
    const auto v = to_integer(text);
    if (!v || *v < 0) {
      throw usage_error("--" + name + " expects a non-negative integer, got '" + text + "'");
    }
    if (*v > max) {
      throw usage_error("--" + name + " must be at most " + std::to_string(max) + ", got " + text);
    }
    return *v;
  }

  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> all_;
};

/// The body of a program's main: returns body()'s status; a usage_error prints
/// "program: message" and the usage text and returns 2, any other exception prints
/// "program: message" and returns 1.
template <class Body>
int run_program(const char* program, const char* usage, Body&& body) {
  try {
    return body();
  } catch (const usage_error& e) {
    std::cerr << program << ": " << e.what() << "\n" << usage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace examples
