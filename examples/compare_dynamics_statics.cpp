// Dynamics and statics on the same packing and protocol (the seed's "compare the two"): one cycle
// of the one-sided cosine pure shear, run once with velocity Verlet (damped, as the seed's DPM)
// and once as athermal quasi-static steps (a minimiser at every strain step). Writes compare.csv
// (method, γ, p, τ, τ/p) and compare.png with the p–γ and τ/p–γ curves of both.
//
//   compare_dynamics_statics --particles 400 --solver trust-region --output compare

#include <granum/granum.hpp>
#include <granum/io/packing_csv.hpp>
#include <granum/minimize/minimize.hpp>
#include <granum/prepare/random_packing.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "common/plotting.hpp"

namespace {

using namespace granum;
namespace gm = granum::minimize;

struct sample {
  double gamma, p, tau;
};

template <class System, class Particles>
sample measure(const System& s, const Particles& q) {
  const auto sigma = observe::stress(s, q);
  return {observe::deviatoric_strain(s.boundary()), observe::pressure<2>(sigma),
          observe::deviatoric_stress<2>(sigma)};
}

int run(int argc, char** argv) {
  examples::command_line cl("compare_dynamics_statics",
                            "One cycle of pure shear of one packing, by dynamics and by a static "
                            "solver: compare.csv, compare.png.\n");
  std::size_t n = 400, half_cycle_steps = 50000, strain_steps = 80;
  double amplitude = 0.001, tolerance = 1e-10;
  std::string solver_name = "trust-region", output = "compare";
  std::uint64_t seed = 7;
  constexpr long long many = 1000000000;
  cl.integer("--particles", n, "disks of the packing", 1, many);
  cl.number("--amplitude", amplitude, "wall-law amplitude g");
  cl.integer("--half-cycle-steps", half_cycle_steps,
             "dynamics: time steps per half cycle (inertial number ~1e-5)", 1, many);
  cl.integer("--strain-steps", strain_steps, "statics: strain steps per cycle", 1, many);
  cl.choice("--solver", solver_name,
            {"fire", "fire2", "cg", "trust-region", "gradient-descent", "lbfgs"},
            "the static solver");
  cl.number("--tolerance", tolerance,
            "statics: max particle force <= tolerance x mean contact force");
  cl.integer("--seed", seed, "preparation seed", 0, LLONG_MAX);
  cl.text("--output", output, "where compare.csv and compare.png go");
  if (!cl.parse(argc, argv)) return 0;
  if (!(amplitude > 0 && amplitude < 0.5))
    throw examples::usage_error("--amplitude must be in (0, 0.5)");
  if (!(tolerance > 0)) throw examples::usage_error("--tolerance must be positive");
  const auto solver = gm::make_minimizer(solver_name);

  // 1. a packing of the seed's disks at φ = 0.85 (Table 1 law), relaxed
  const contact::linear_spring_dashpot<double> law{1e4, 0.2938};
  prepare::packing_options o;
  o.particles = n;
  o.seed = seed;
  auto packing = prepare::random_packing<double, 2>(o, law);

  // 2. one cycle of the one-sided cosine, half-cycle N_t Δt
  const double dt = 1.3e-5;
  using protocol = boundary::pure_shear<2, boundary::one_sided_cosine>;
  const protocol shear(packing.box_lengths,
                       boundary::one_sided_cosine{amplitude, double(half_cycle_steps) * dt});
  auto make_system = [&] {
    return granum::particle_system(law, boundary::periodic_box<2, protocol>(shear),
                                   neighbor::verlet_list<2>{},
                                   damping::background_friction<double>(0.0294));
  };
  std::vector<sample> dynamic_rows, static_rows;

  // 3. dynamics: velocity Verlet with the seed's dashpot and background friction
  auto q = packing.particles;
  auto dynamic = make_system();
  const std::size_t steps = 2 * half_cycle_steps;
  const auto record = [&](const auto& s, const auto& state, const step_info&) {
    dynamic_rows.push_back(measure(s, state));
  };
  const auto dynamics =
      integrate_steps(velocity_verlet{}, dynamic, q, dt, steps,
                      every(std::max<std::size_t>(1, steps / (4 * strain_steps)), record));
  std::printf("dynamics: %s, %zu steps\n", to_string(dynamics.status), dynamics.steps);
  if (!dynamics.ok()) throw run_error("the dynamics failed: " + dynamics.message);

  // 4. statics: K athermal quasi-static steps of the same protocol
  auto r = packing.particles;
  auto quasi_static = make_system();
  const auto statics =
      gm::aqs(quasi_static, r, strain_steps, 1, solver, gm::convergence::relative(tolerance),
              [&](const auto& s, const auto& state, const step_info&) {
                static_rows.push_back(measure(s, state));
              });
  std::printf("statics (%s): %s, %zu strain steps, %zu force evaluations, %zu Hessian products\n",
              solver_name.c_str(), to_string(statics.status), statics.steps,
              statics.force_evaluations, statics.hessian_vector_products);

  // 5. compare.csv and the plot
  std::filesystem::create_directories(output);
  const std::string csv = output + "/compare.csv";
  {
    std::ofstream out(csv);
    out << "method,gamma,p,tau,tau_over_p\n";
    auto write = [&](const char* method, const std::vector<sample>& rows) {
      for (const auto& s : rows)
        out << method << ',' << io::detail::exact(s.gamma) << ',' << io::detail::exact(s.p) << ','
            << io::detail::exact(s.tau) << ',' << io::detail::exact(s.tau / s.p) << '\n';
    };
    write("dynamics", dynamic_rows);
    write("statics", static_rows);
    if (!out) throw run_error("writing " + csv + " failed");
  }
  std::printf("wrote %s\n", csv.c_str());
  const std::string script = std::string(GRANUM_SOURCE_DIR) + "/scripts/plot_compare.py";
  const std::string problem = examples::run_plot_script(
      script, examples::shell_quote(csv) + " " + examples::shell_quote(output + "/compare.png"));
  if (problem.empty())
    std::printf("wrote %s/compare.png\n", output.c_str());
  else
    std::printf("plot not made: %s\n", problem.c_str());
  return statics.ok() ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  return examples::run_program("compare_dynamics_statics", [&] { return run(argc, argv); });
}
