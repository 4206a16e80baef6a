#pragma once
// Command-line flags for the example programs: --name value and --switch, with errors that name
// the flag. Unknown flags, missing values and malformed numbers are refused.

#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace examples {

class usage_error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class flags {
 public:
  /// `valued` flags take a value, `switches` do not.
  flags(int argc, char** argv, std::set<std::string> valued, std::set<std::string> switches) {
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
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
        values_[name] = "1";
      } else if (valued.count(name)) {
        if (!has_value) {
          if (i + 1 >= argc) throw usage_error("--" + name + " needs a value");
          value = argv[++i];
        }
        values_[name] = value;
      } else {
        throw usage_error("unknown flag --" + name + " (see --help)");
      }
    }
  }

  bool has(const std::string& name) const { return values_.count(name) > 0; }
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
    char* end = nullptr;
    const long long v = std::strtoll(it->second.c_str(), &end, 10);
    if (it->second.empty() || *end != '\0') {
      throw usage_error("--" + name + " expects an integer, got '" + it->second + "'");
    }
    return v;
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
  std::map<std::string, std::string> values_;
};

}  // namespace examples
