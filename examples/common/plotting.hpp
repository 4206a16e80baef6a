#pragma once
// Runs a plotting script of the repository with a Python interpreter that has matplotlib:
// $GRANUM_PYTHON, then Debian's /usr/bin/python3, then python3 on PATH.

#include <cstdlib>
#include <iostream>
#include <string>

namespace examples {

/// `s` as one word of a POSIX shell command line, in single quotes.
inline std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

inline std::string python_with_matplotlib() {
  std::string candidates[3];
  if (const char* env = std::getenv("GRANUM_PYTHON")) candidates[0] = env;
  candidates[1] = "/usr/bin/python3";
  candidates[2] = "python3";
  for (const auto& c : candidates) {
    if (c.empty()) continue;
    const std::string probe = shell_quote(c) + " -c 'import matplotlib, numpy' >/dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) return c;
  }
  return {};
}

/// Runs `python script args` (`args` already quoted for the shell); returns an empty string on
/// success or the reason it did not plot.
inline std::string run_python_script(const std::string& python, const std::string& script,
                                     const std::string& args) {
  const std::string command = shell_quote(python) + " " + shell_quote(script) + " " + args;
  if (std::system(command.c_str()) != 0) return "the plotting script failed: " + command;
  return {};
}

/// Runs `script args`; returns an empty string on success or the reason it did not plot.
inline std::string run_plot_script(const std::string& script, const std::string& args) {
  const std::string python = python_with_matplotlib();
  if (python.empty()) {
    return "no Python interpreter with matplotlib and numpy found (tried $GRANUM_PYTHON, "
           "/usr/bin/python3, python3); install python3-matplotlib or set GRANUM_PYTHON";
  }
  return run_python_script(python, script, args);
}

/// Runs `script args` and says on stderr what it made (`made`, unless quiet) or why it did not.
inline void plot(const std::string& script, const std::string& args, const std::string& made,
                 bool quiet) {
  const std::string problem = run_plot_script(script, args);
  if (!problem.empty())
    std::cerr << "plots not made: " << problem << '\n';
  else if (!quiet)
    std::cerr << "plots: " << made << '\n';
}

}  // namespace examples
