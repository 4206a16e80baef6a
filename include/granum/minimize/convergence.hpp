#pragma once
// The minimisers' convergence criteria and result, core/convergence.hpp, under granum::minimize.

#include "granum/core/convergence.hpp"

namespace granum::minimize {
using granum::convergence;
using granum::criterion;
using granum::minimize_result;
using granum::to_string;
}  // namespace granum::minimize
