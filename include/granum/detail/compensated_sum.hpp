#pragma once
// Neumaier's compensated summation (Neumaier, ZAMM 54, 39 (1974)): the energy sums of the
// statics, whose changes near convergence are ~1e-16 of the total.

#include <cmath>

#include "granum/core/contact_geometry.hpp"  // GRANUM_ALWAYS_INLINE

namespace granum::detail {

/// sum + e with Neumaier's compensation: the lost low-order part goes to `compensation` (the
/// compensated total is sum + compensation).
GRANUM_ALWAYS_INLINE void add_compensated(double& sum, double& compensation, double e) noexcept {
  const double t = sum + e;
  compensation += std::abs(sum) >= std::abs(e) ? (sum - t) + e : (e - t) + sum;
  sum = t;
}

}  // namespace granum::detail
