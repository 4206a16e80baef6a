#pragma once
// A run's outcome and provenance as JSON, for the summary.json of a program (needs
// nlohmann-json, as granum/io/json.hpp):
//   run_outcome(result, particles, seconds, statics)   status, message, steps, simulated time,
//                                                      wall time and speed; statics: the costs
//   build_description()                                granum's version, the compiler, flags
//   preparation_description(packing)                  what a prepare::random_packing did

#include <algorithm>
#include <cstddef>
#include <string>

#include "granum/core/run_result.hpp"
#include "granum/io/json.hpp"
#include "granum/version.hpp"

namespace granum::io {

/// The outcome of `result`, a run of `particles` particles that took `seconds` of wall time;
/// `status` replaces the result's (e.g. "interrupted") when not empty.
inline json run_outcome(const run_result& result, std::size_t particles, double seconds,
                        bool statics, const std::string& status = {}) {
  json j = {{"status", status.empty() ? to_string(result.status) : status.c_str()},
            {"message", result.message},
            {"steps", result.steps},
            {"simulated_time", result.time},
            {"shear_wall_time_seconds", seconds},
            {"particle_steps_per_second", double(result.steps) * double(particles) / seconds}};
  if (statics) {
    j.update({{"iterations", result.iterations},
              {"force_evaluations", result.force_evaluations},
              {"hessian_vector_products", result.hessian_vector_products},
              {"failed_strain_steps", result.failed_steps},
              {"seconds_per_strain_step",
               seconds / double(std::max<std::size_t>(1, result.steps))}});
  }
  return j;
}

/// granum's version, the compiler and, when built with granum's CMake, the build type and flags.
inline json build_description() {
  json j = {{"granum_version", granum::version}, {"compiler", granum::compiler}};
  if (granum::build_flags)
    j.update({{"build_type", granum::build_type}, {"flags", granum::build_flags}});
  else
    j["flags"] = "not recorded (built without granum's CMake)";
  return j;
}

/// The preparation of a prepare::random_packing result: its steps and final state.
template <class Prepared>
json preparation_description(const Prepared& packed) {
  const bool fire = packed.relaxation == decltype(packed.relaxation)::fire;
  return {{"source", "prepared"},
          {"compression_steps", packed.compression_steps},
          {"relaxation", fire ? "fire" : "dynamics"},
          {fire ? "relaxation_iterations" : "relaxation_steps", packed.relaxation_steps},
          {"ekin_over_epot", packed.ekin_over_epot},
          {"mean_overlap_over_mean_radius", packed.mean_overlap}};
}

}  // namespace granum::io
