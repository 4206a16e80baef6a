#pragma once
// Errors. Every refusal names the quantity, the value and the limit it broke.

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace granum {

/// Thrown for invalid input: bad parameters, malformed files, impossible requests.
class invalid_input : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Thrown when a valid run cannot continue (minimum image broken by the deformation, ...).
/// Input that contradicts a saved run: a restart whose parameters differ from its checkpoint's.
class parameter_conflict : public invalid_input {
 public:
  using invalid_input::invalid_input;
};

class run_error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {

template <class... Parts>
std::string concat(const Parts&... parts) {
  std::ostringstream out;
  out.precision(17);
  (out << ... << parts);
  return out.str();
}

}  // namespace detail

/// Refuses a value that is not finite and strictly positive.
template <class T>
void require_positive(const char* what, T value) {
  if (!std::isfinite(static_cast<double>(value)) || !(value > T(0))) {
    throw invalid_input(detail::concat(what, " must be finite and positive, got ", value));
  }
}

/// Refuses a value that is not finite and non-negative.
template <class T>
void require_non_negative(const char* what, T value) {
  if (!std::isfinite(static_cast<double>(value)) || !(value >= T(0))) {
    throw invalid_input(detail::concat(what, " must be finite and non-negative, got ", value));
  }
}

/// Refuses a non-finite value.
template <class T>
void require_finite(const char* what, T value) {
  if (!std::isfinite(static_cast<double>(value))) {
    throw invalid_input(detail::concat(what, " must be finite, got ", value));
  }
}

}  // namespace granum
