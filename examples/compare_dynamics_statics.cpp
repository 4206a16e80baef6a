// Dynamics and statics on the same packing and protocol: one cycle of the seed's one-sided
// cosine pure shear, run once with velocity Verlet (damped, as the seed's DPM) and once as
// athermal quasi-static steps (trust-region Newton), written to compare.csv and plotted as the
// p–γ and τ/p–γ curves of both (scripts/plot_compare.py, the seed's "compare the two").
//
//   compare_dynamics_statics [--particles N] [--amplitude g] [--half-cycle-steps N_t]
//                            [--strain-steps K] [--solver NAME] [--output DIR]

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <granum/granum.hpp>
#include <granum/minimize/minimize.hpp>

using namespace granum;
namespace gm = granum::minimize;

int main(int argc, char** argv) {
  std::size_t n = 400, half_cycle_steps = 50000, strain_steps = 80;
  double amplitude = 0.001;
  std::string solver_name = "trust-region", output = ".";
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    auto next = [&] { return std::string(a + 1 < argc ? argv[++a] : ""); };
    if (arg == "--particles")
      n = std::stoul(next());
    else if (arg == "--amplitude")
      amplitude = std::stod(next());
    else if (arg == "--half-cycle-steps")
      half_cycle_steps = std::stoul(next());
    else if (arg == "--strain-steps")
      strain_steps = std::stoul(next());
    else if (arg == "--solver")
      solver_name = next();
    else if (arg == "--output")
      output = next();
  }
  // 1. a packing: random disks (SPEC §1 radii and density) at φ = 0.85, relaxed by FIRE 2.0
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  particles<double, 2> p;
  std::vector<double> radius(n);
  double solid = 0;
  for (auto& r : radius) solid += ball_volume<2>(r = 3.7e-3 * (1 + u(rng)));
  const double side = std::sqrt(solid / 0.85);
  for (std::size_t i = 0; i < n; ++i)
    p.add_with_density(vec<double, 2>(side * u(rng), side * u(rng)), radius[i], 20.0);
  const vec<double, 2> lengths = vec<double, 2>::Constant(side);
  const contact::linear_spring_dashpot<double> law(1e4, 0.2938);
  {
    granum::system sys(law, boundary::periodic_box<2>(lengths), neighbor::verlet_list<2>{});
    const auto r = gm::minimize(sys, p, gm::fire2{}, gm::convergence::relative(1e-10));
    std::printf("packing: %zu disks, %s in %zu FIRE 2.0 iterations\n", n, to_string(r.status),
                r.iterations);
  }
  // 2. the protocol: one cycle of the one-sided cosine, half-cycle N_t Δt
  const double dt = 1.3e-5;
  using protocol = boundary::pure_shear<2, boundary::one_sided_cosine>;
  const protocol shear(lengths,
                       boundary::one_sided_cosine{amplitude, double(half_cycle_steps) * dt});
  struct row {
    double gamma, p, tau;
  };
  std::vector<row> dynamic_rows, static_rows;
  // 3. dynamics (velocity Verlet with the seed's dashpot and background friction)
  {
    auto q = p;
    granum::system sys(law, boundary::periodic_box<2, protocol>(shear), neighbor::verlet_list<2>{},
                       damping::background_friction<double>(0.0294));
    const std::size_t steps = 2 * half_cycle_steps, sample = steps / (4 * strain_steps);
    auto watch = every(sample, [&](const auto& s, const auto& state, const step_info&) {
      const auto sigma = observe::stress(s, state);
      dynamic_rows.push_back({observe::deviatoric_strain(s.boundary()), observe::pressure<2>(sigma),
                              observe::deviatoric_stress<2>(sigma)});
    });
    const auto r = integrate_steps(velocity_verlet{}, sys, q, dt, steps, watch);
    std::printf("dynamics: %s, %zu steps\n", to_string(r.status), r.steps);
  }
  // 4. statics: K AQS steps of the same protocol
  {
    auto q = p;
    granum::system sys(law, boundary::periodic_box<2, protocol>(shear), neighbor::verlet_list<2>{},
                       damping::background_friction<double>(0.0294));
    auto observer = [&](const auto& s, const auto& state, std::size_t, const gm::minimize_result&) {
      const auto sigma = observe::stress(s, state);
      static_rows.push_back({observe::deviatoric_strain(s.boundary()), observe::pressure<2>(sigma),
                             observe::deviatoric_stress<2>(sigma)});
    };
    const auto r = gm::aqs(sys, q, strain_steps, 1, gm::make_minimizer(solver_name),
                           gm::convergence::relative(1e-10), observer);
    std::printf("statics (%s): %s, %zu strain steps, %zu force evaluations, %zu Hessian products\n",
                solver_name.c_str(), to_string(r.status), r.steps, r.force_evaluations,
                r.hessian_vector_products);
  }
  const std::string csv = output + "/compare.csv";
  std::ofstream out(csv);
  out.precision(12);
  out << "method,gamma,p,tau,tau_over_p\n";
  for (const auto& r : dynamic_rows)
    out << "dynamics," << r.gamma << "," << r.p << "," << r.tau << "," << r.tau / r.p << "\n";
  for (const auto& r : static_rows)
    out << "statics," << r.gamma << "," << r.p << "," << r.tau << "," << r.tau / r.p << "\n";
  out.close();
  std::printf("wrote %s\n", csv.c_str());
  // 5. the plot, with an interpreter that has matplotlib
  const char* env = std::getenv("GRANUM_PYTHON");
  const std::string script = std::string(GRANUM_SOURCE_DIR) + "/scripts/plot_compare.py";
  for (const std::string& python :
       {std::string(env ? env : ""), std::string("/usr/bin/python3"), std::string("python3")}) {
    if (python.empty()) continue;
    const std::string command = python + " -c 'import matplotlib' 2>/dev/null && " + python + " " +
                                script + " " + csv + " " + output + "/compare.png";
    if (std::system(command.c_str()) == 0) return 0;
  }
  std::printf("no python3 with matplotlib found: plot %s with scripts/plot_compare.py\n",
              csv.c_str());
  return 0;
}
