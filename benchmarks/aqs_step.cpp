// One athermal quasi-static step of the seed's scene, per minimiser: 10 000 disks (radii uniform
// in [3.7, 7.4] mm, k = 1e4 N/m) at φ = 0.85, pure-shear increment λ = 1 + 1e-5 (LAMMPS: x scale
// 1.00001, y volume), relative tolerance 1e-10. Prints a table and, with --lammps DIR, writes the
// relaxed packing as a LAMMPS data file (io::write_lammps_data) for the side-by-side run
// (benchmarks/lammps/). It also times the sparse Cholesky factorisation of the relaxed packing's
// Hessian (Eigen's, and CHOLMOD's where CMake found it).
// With --cycles C it also runs C cycles of the seed protocol (80 steps per cycle, g = 0.001,
// one-sided cosine) with --protocol-solver and prints the per-cycle cost.
//
//   aqs_step [--particles N] [--lammps DIR] [--solvers a,b,...] [--cycles C] [--protocol-solver S]

#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/SparseCholesky>
#if GRANUM_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include <granum/granum.hpp>
#include <granum/io/lammps_data.hpp>
#include <granum/minimize/minimize.hpp>

using namespace granum;
namespace gm = granum::minimize;
using clock_type = std::chrono::steady_clock;

namespace {
double seconds_since(clock_type::time_point t0) {
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

struct scene {
  particles<double, 2> p;
  vec<double, 2> lengths;
};

scene random_scene(std::size_t n, double phi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> radius(n);
  double solid = 0;
  for (auto& r : radius) {
    r = 3.7e-3 + 3.7e-3 * u(rng);
    solid += ball_volume<2>(r);
  }
  const double side = std::sqrt(solid / phi);
  scene s;
  s.lengths = vec<double, 2>::Constant(side);
  for (std::size_t i = 0; i < n; ++i)
    s.p.add_with_density(vec<double, 2>(side * u(rng), side * u(rng)), radius[i], 20.0);
  return s;
}

using protocol = boundary::pure_shear<2, boundary::linear_ramp>;
auto make_system(const vec<double, 2>& lengths, double amplitude) {
  return granum::particle_system(
      contact::linear_spring_dashpot<double>(1e4, 0.2938),
      boundary::periodic_box<2, protocol>(protocol(lengths, boundary::linear_ramp{amplitude, 1.0})),
      neighbor::verlet_list<2>{}, granum::damping::no_background_friction{},
      system_options{dashpot_velocity::full, false, 1});
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 10000;
  std::string lammps_dir, solvers = "fire2,fire,cg,trust-region,lbfgs,gradient-descent",
                          protocol_solver = "";
  std::size_t cycles = 0;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    auto next = [&] { return std::string(a + 1 < argc ? argv[++a] : ""); };
    if (arg == "--particles")
      n = std::stoul(next());
    else if (arg == "--lammps")
      lammps_dir = next();
    else if (arg == "--solvers")
      solvers = next();
    else if (arg == "--cycles")
      cycles = std::stoul(next());
    else if (arg == "--protocol-solver")
      protocol_solver = next();
  }
  const double increment = 1e-5, tolerance = 1e-10;
  auto s = random_scene(n, 0.85, 2024);
  auto t0 = clock_type::now();
  {
    auto sys = make_system(s.lengths, increment);
    const auto r = gm::minimize(sys, s.p, gm::fire2{}, gm::convergence::relative(tolerance));
    std::printf(
        "preparation: random insertion + FIRE 2.0 at fixed box: %s, %zu iterations, %.2f s, p = "
        "%.4g N/m\n",
        to_string(r.status), r.iterations, seconds_since(t0),
        observe::pressure<2>(observe::stress(sys, s.p, false)));
    // one force evaluation of the fast loop
    gm::landscape l(sys, s.p, false);
    const int reps = 200;
    t0 = clock_type::now();
    for (int k = 0; k < reps; ++k) l.evaluate();
    const double eval = seconds_since(t0) / reps;
    gm::landscape lc(sys, s.p, true);
    lc.evaluate();
    gm::field<2> v = lc.force(), hv;
    t0 = clock_type::now();
    for (int k = 0; k < reps; ++k) lc.hessian_vector(v, hv);
    const double hvp = seconds_since(t0) / reps;
    t0 = clock_type::now();
    for (int k = 0; k < reps; ++k) sys.compute_forces(s.p);
    const double core = seconds_since(t0) / reps;
    std::printf(
        "force evaluation (landscape, with energy): %.3f ms; with curvature kept: see HVP; "
        "Hessian-vector product: %.3f ms; system::compute_forces: %.3f ms; contacts %zu\n",
        1e3 * eval, 1e3 * hvp, 1e3 * core, l.state().contacts);
    // what a sparse direct preconditioner would cost: the assembled Hessian shifted by 1e-4 of
    // the mean contact stiffness (the translations and rattlers' zero modes), Eigen's simplicial
    // Cholesky with AMD ordering and, where it was found, CHOLMOD's
    {
      Eigen::SparseMatrix<double> h = gm::hessian_matrix(sys, s.p);
      double mean_stiffness = 0;
      for (const auto& c : lc.curvature()) mean_stiffness += c.stiffness;
      mean_stiffness /= double(std::max<std::size_t>(1, lc.curvature().size()));
      for (Eigen::Index k = 0; k < h.rows(); ++k) h.coeffRef(k, k) += 1e-4 * mean_stiffness;
      const Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(v.data(), v.size());
      // analysis, factorisation and one solve of a sparse Cholesky solver, minima of 5 trials
      auto time_factor = [&](const char* what, auto& solver, auto nnz) {
        const int trials = 5;
        double analyse = 1e30, factorise = 1e30, solve = 1e30;
        Eigen::VectorXd x;
        for (int k = 0; k < trials; ++k) {
          t0 = clock_type::now();
          solver.analyzePattern(h);
          analyse = std::min(analyse, seconds_since(t0));
          t0 = clock_type::now();
          solver.factorize(h);
          factorise = std::min(factorise, seconds_since(t0));
          t0 = clock_type::now();
          x = solver.solve(b);
          solve = std::min(solve, seconds_since(t0));
        }
        std::printf(
            "sparse Cholesky of H + 1e-4 mean(k) I (%s; min of %d): %s, analysis %.1f ms, "
            "factorisation %.1f ms, solve %.2f ms (= %.0f HVPs), nnz(L) %ld for %ld unknowns, "
            "|Hx - b|/|b| %.1e\n",
            what, trials, solver.info() == Eigen::Success ? "ok" : "failed", 1e3 * analyse,
            1e3 * factorise, 1e3 * solve, solve / hvp, long(nnz(solver)), long(h.rows()),
            (h * x - b).norm() / b.norm());
      };
      Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> llt;
      time_factor("Eigen SimplicialLLT, AMD", llt, [](const auto& f) {
        return Eigen::SparseMatrix<double>(f.matrixL()).nonZeros();
      });
#if GRANUM_HAVE_CHOLMOD
      // CHOLMOD's supernodal factor (its dense blocks through the BLAS that libblas.so.3 is) and
      // its simplicial LDLᵀ, CHOLMOD's own choice of ordering
      Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> supernodal;
      time_factor("CHOLMOD supernodal LLT", supernodal,
                  [](auto& f) { return Eigen::Index(f.cholmod().lnz); });
      Eigen::CholmodSimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> simplicial;
      time_factor("CHOLMOD simplicial LDLT", simplicial,
                  [](auto& f) { return Eigen::Index(f.cholmod().lnz); });
#else
      std::printf("CHOLMOD: not built (libsuitesparse-dev not found when configured)\n");
#endif
    }
    if (!lammps_dir.empty())
      io::write_lammps_data(lammps_dir + "/packing.data", s.p, sys.boundary());
  }
  std::printf("\none AQS step, N = %zu, phi = 0.85, lambda = 1 + %.0e, relative tolerance %.0e\n",
              n, increment, tolerance);
  std::printf("%-18s %-14s %10s %10s %10s %10s %12s %12s\n", "solver", "status", "time[s]", "iter",
              "forces", "HVPs", "max|F|/fbar", "|F|_2 [N]");
  std::stringstream list(solvers);
  std::string name;
  while (std::getline(list, name, ',')) {
    auto p = s.p;
    auto sys = make_system(s.lengths, increment);
    sys.prepare(p);
    sys.advance_to(1.0, p);
    gm::convergence c = gm::convergence::relative(tolerance);
    if (name == "gradient-descent") c.max_iterations = 20000;
    t0 = clock_type::now();
    const auto r = gm::minimize(sys, p, gm::make_minimizer(name), c);
    const double dt = seconds_since(t0);
    double norm2 = 0;
    for (const auto& f : p.forces()) norm2 += f.squaredNorm();
    std::printf("%-18s %-14s %10.3f %10zu %10zu %10zu %12.3g %12.3g\n", name.c_str(),
                to_string(r.status), dt, r.iterations, r.force_evaluations,
                r.hessian_vector_products, r.residual, std::sqrt(norm2));
    if (!r.converged()) std::printf("    %s\n", r.message.c_str());
    std::fflush(stdout);
  }
  if (cycles > 0 && !protocol_solver.empty()) {
    using cosine = boundary::pure_shear<2, boundary::one_sided_cosine>;
    auto p = s.p;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.2938),
                                boundary::periodic_box<2, cosine>(
                                    cosine(s.lengths, boundary::one_sided_cosine{0.001, 0.5})),
                                neighbor::verlet_list<2>{},
                                granum::damping::no_background_friction{},
                                system_options{dashpot_velocity::full, false, 1});
    std::printf("\nseed protocol with %s: 80 strain steps per cycle, g = 0.001\n",
                protocol_solver.c_str());
    std::printf("%6s %10s %12s %12s %10s %10s\n", "cycle", "time[s]", "s/step", "forces/step",
                "failed", "p[N/m]");
    const auto solver = gm::make_minimizer(protocol_solver);
    auto start = clock_type::now();
    std::size_t forces = 0, failed = 0;
    double total = 0;
    for (std::size_t cycle = 1; cycle <= cycles; ++cycle) {
      forces = failed = 0;
      auto observer = [&](const auto&, const auto&, const step_info& info) {
        const gm::minimize_result& r = *info.relaxation;
        if (info.step > 0) forces += r.force_evaluations, failed += !r.converged();
      };
      start = clock_type::now();
      gm::aqs(sys, p, 80, 1, solver, gm::convergence::relative(tolerance), observer);
      const double dt = seconds_since(start);
      total += dt;
      std::printf("%6zu %10.2f %12.4f %12.1f %10zu %10.4g\n", cycle, dt, dt / 80,
                  double(forces) / 80, failed,
                  observe::pressure<2>(observe::stress(sys, p, false)));
      std::fflush(stdout);
    }
    std::printf("extrapolated full seed protocol (200 cycles x 80 steps): %.1f min\n",
                total / double(cycles) * 200 / 60);
  }
}
