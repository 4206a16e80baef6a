#pragma once
// Command-line flags of the example programs, on CLI11 (https://github.com/CLIUtils/CLI11;
// Debian libcli11-dev): `--name value`, `--name=value` and switches, a --help that lists every
// flag with its meaning and default, and errors that name the flag.
//
// On top of CLI11's grammar every value is checked before it is converted, so hostile input is
// a usage error, never a wrapped or non-finite value: numbers must be finite and wholly numeric
// ("1e", "abc", "12abc", "nan", "inf" and "" are refused), integers must be integers inside the
// flag's range (so "--particles 1e30" and "--particles -5" are refused instead of wrapping), and
// text values must not be empty. An unknown flag is reported as "unknown flag --name". A usage
// error leaves the program with exit status 64 (EX_USAGE of sysexits.h).

#include <CLI/CLI.hpp>
#include <granum/core/error.hpp>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <concepts>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace examples {

/// The exit status of a usage error (sysexits.h EX_USAGE).
inline constexpr int usage_exit_code = 64;

class usage_error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The flag that spells the identifier `name`: underscores become dashes (s_max: s-max).
inline std::string flag_for(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

namespace detail {

/// A finite floating-point number spelled in full, or the reason it is not one.
inline std::string check_number(const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == text.c_str() || *end != '\0')
    return "expects a number, got '" + text + "'";
  if (!std::isfinite(v) || errno == ERANGE) return "expects a finite number, got '" + text + "'";
  return "";
}

/// An integer in [min, max] spelled in decimal digits, or the reason it is not one.
inline std::string check_integer(const std::string& text, long long min, long long max) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  const std::string range = "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (text.empty() || end == text.c_str() || *end != '\0')
    return "expects an integer in " + range + ", got '" + text + "'";
  if (errno == ERANGE || v < min || v > max)
    return "must be an integer in " + range + ", got " + text;
  return "";
}

}  // namespace detail

/// A FIRST:LAST range of non-negative integers; `last` is empty for "FIRST:" (to the end).
struct index_range {
  long long first = 0;
  std::optional<long long> last;
};

/// The value of `flag` as FIRST:LAST or FIRST:, with FIRST <= LAST in [0, max].
inline index_range parse_range(const std::string& flag, const std::string& text, long long max) {
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    throw usage_error(flag + " expects FIRST:LAST, got '" + text + "'");
  const auto bound = [&](const std::string& part) {
    if (const std::string e = detail::check_integer(part, 0, max); !e.empty())
      throw usage_error(flag + ": " + e);
    return std::stoll(part);
  };
  index_range r;
  r.first = bound(text.substr(0, colon));
  if (colon + 1 < text.size()) r.last = bound(text.substr(colon + 1));
  if (r.last && *r.last < r.first) throw usage_error(flag + " range " + text + " is empty");
  return r;
}

/// One program's flags. Bind each flag to the variable that holds its default, then parse.
class command_line {
 public:
  /// `repeats_refused`: a flag given twice is an error (otherwise the last value counts).
  command_line(const std::string& program, const std::string& description,
               bool repeats_refused = false)
      : app_(description, program), repeats_refused_(repeats_refused) {
    app_.get_formatter()->column_width(34);
    app_.set_help_flag("-h,--help", "this text");
  }

  /// A finite number. The default shown is `value`'s, or `default_text` if given (for defaults
  /// that depend on other flags).
  CLI::Option* number(const std::string& flag, double& value, const std::string& help,
                      const std::string& default_text = "") {
    return finish(app_.add_option(flag, value, help)
                      ->type_name("X")
                      ->check(CLI::Validator(detail::check_number, "", "number")),
                  default_text);
  }

  /// An integer in [min, max].
  template <std::integral T>
  CLI::Option* integer(const std::string& flag, T& value, const std::string& help, long long min,
                       long long max, const std::string& default_text = "") {
    max = std::min<long long>(max, static_cast<long long>(std::min<unsigned long long>(
                                       std::numeric_limits<T>::max(), LLONG_MAX)));
    min = std::max<long long>(min, static_cast<long long>(std::numeric_limits<T>::lowest()));
    const auto check = [min, max](const std::string& text) {
      return detail::check_integer(text, min, max);
    };
    return finish(app_.add_option(flag, value, help)
                      ->type_name("N")
                      ->check(CLI::Validator(check, "", "integer")),
                  default_text);
  }

  /// A non-empty text.
  CLI::Option* text(const std::string& flag, std::string& value, const std::string& help,
                    const std::string& default_text = "") {
    const auto check = [](const std::string& s) {
      return s.empty() ? std::string("expects a non-empty value") : std::string();
    };
    return finish(app_.add_option(flag, value, help)
                      ->type_name("TEXT")
                      ->check(CLI::Validator(check, "", "text")),
                  default_text);
  }

  /// One of `allowed`.
  CLI::Option* choice(const std::string& flag, std::string& value,
                      const std::vector<std::string>& allowed, const std::string& help,
                      const std::string& default_text = "") {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : "|") + a;
    const auto check = [allowed, list](const std::string& s) {
      return std::find(allowed.begin(), allowed.end(), s) != allowed.end()
                 ? std::string()
                 : "must be one of " + list + ", got '" + s + "'";
    };
    return finish(app_.add_option(flag, value, help)
                      ->type_name(list)
                      ->check(CLI::Validator(check, "", "choice")),
                  default_text);
  }

  /// A text flag that may be repeated; every value, in order.
  CLI::Option* texts(const std::string& flag, std::vector<std::string>& values,
                     const std::string& help) {
    const auto check = [](const std::string& s) {
      return s.empty() ? std::string("expects a non-empty value") : std::string();
    };
    return app_.add_option(flag, values, help)
        ->type_name("TEXT")
        ->type_size(1)
        ->expected(1, INT_MAX)
        ->allow_extra_args(false)
        ->check(CLI::Validator(check, "", "text"));
  }

  /// A switch without a value.
  CLI::Option* flag(const std::string& flag, bool& value, const std::string& help) {
    return app_.add_flag(flag, value, help)->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  }

  /// Parses the command line: false after --help was printed (the program then exits 0); a
  /// usage_error naming the flag otherwise.
  bool parse(int argc, char** argv) {
    try {
      app_.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      std::cout << app_.help();
      return false;
    } catch (const CLI::ExtrasError& e) {
      throw usage_error(extras_message(e.what()));
    } catch (const CLI::ParseError& e) {
      throw usage_error(e.what());
    }
    return true;
  }

  /// Whether `flag` (as "--name") was given.
  bool given(const std::string& flag) const { return app_.count(flag) > 0; }

  /// Every flag but --help and those in `skip`, as (flag, value) texts: a given flag's last value
  /// as given, otherwise its default (the bound variable's value now); a switch "true"/"false".
  std::vector<std::pair<std::string, std::string>> values(
      const std::vector<std::string>& skip = {}) {
    return recorded(skip, true);
  }
  /// Every flag but --help and those in `skip`, with its default as values() writes it: call it
  /// before parse(), while the bound variables still hold their defaults.
  std::vector<std::pair<std::string, std::string>> defaults(
      const std::vector<std::string>& skip = {}) {
    return recorded(skip, false);
  }

  std::string help() const { return app_.help(); }
  CLI::App& app() { return app_; }

 private:
  std::vector<std::pair<std::string, std::string>> recorded(const std::vector<std::string>& skip,
                                                            bool given) {
    std::vector<std::pair<std::string, std::string>> out;
    for (CLI::Option* o : app_.get_options()) {
      const std::string name = o->get_name();
      if (name == "--help" || std::find(skip.begin(), skip.end(), name) != skip.end()) continue;
      std::string value;
      if (o->get_type_size() == 0)
        value = given && o->count() > 0 ? "true" : "false";
      else if (given && o->count() > 0)
        value = o->results().back();
      else
        value = o->capture_default_str()->get_default_str();
      out.emplace_back(name, value);
    }
    return out;
  }

  /// Appends "(default: ...)" to the flag's help: `default_text`, or the bound value's.
  CLI::Option* finish(CLI::Option* o, const std::string& default_text) {
    std::string shown = default_text;
    if (shown.empty()) {
      o->capture_default_str();
      shown = o->get_default_str();
      o->default_str("");
    }
    if (!shown.empty()) o->description(o->get_description() + " (default: " + shown + ")");
    if (repeats_refused_)
      o->multi_option_policy(CLI::MultiOptionPolicy::Throw);
    else
      o->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    return o;
  }

  /// "The following arguments were not expected: --bogus x" -> "unknown flag --bogus (see
  /// --help)", or "unexpected argument 'x'" for a word that is not a flag.
  static std::string extras_message(const std::string& what) {
    const auto colon = what.find(": ");
    const std::string first = colon == std::string::npos
                                  ? what
                                  : what.substr(colon + 2, what.find(' ', colon + 2) - colon - 2);
    if (first.rfind("-", 0) == 0) return "unknown flag " + first;
    return "unexpected argument '" + first + "'";
  }

  CLI::App app_;
  bool repeats_refused_;
};

/// The body of a program's main: returns body()'s status; a usage_error or a
/// granum::parameter_conflict prints "program: message" and returns 64, any other exception
/// prints "program: message" and returns 1.
template <class Body>
int run_program(const char* program, Body&& body) {
  try {
    return body();
  } catch (const usage_error& e) {
    std::cerr << program << ": " << e.what() << " (see --help)\n";
    return usage_exit_code;
  } catch (const granum::parameter_conflict& e) {  // flags that contradict a restart's checkpoint
    std::cerr << program << ": " << e.what() << "\n";
    return usage_exit_code;
  } catch (const std::exception& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace examples
