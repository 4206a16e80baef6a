#pragma once
// aqs(sys, p, K, cycles, solver, criteria, observers...): athermal quasi-static deformation,
// `cycles` cycles of K strain steps of the box's protocol, each minimised with solver to the
// criteria. Shorthand for run_cycles(quasi_static{K, solver, criteria}, ...), where
// the method, the observers (the drivers' one signature; step_info::relaxation is the step's
// minimize_result) and the resumable progress value are described.

#include <cstddef>
#include <utility>

#include "granum/core/convergence.hpp"
#include "granum/core/run_result.hpp"
#include "granum/run/quasi_static.hpp"

namespace granum::minimize {

template <class System, class Particles, class Solver, class... Observers>
run_result aqs(System& sys, Particles& p, std::size_t strain_steps_per_cycle, std::size_t cycles,
               const Solver& solver, const convergence& criteria = {}, Observers&&... observers) {
  return run_cycles(quasi_static<Solver>{strain_steps_per_cycle, solver, criteria}, sys, p, cycles,
                    std::forward<Observers>(observers)...);
}

}  // namespace granum::minimize
