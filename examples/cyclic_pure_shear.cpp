// cyclic_pure_shear: the seed study end to end (SPEC §1–3).
//
// Prepares a relaxed random packing of soft disks (or spheres) in a periodic box, cycles it in
// isochoric pure shear and records stress, fabric, coordination and energies: trace.csv (samples),
// cycles.csv (the state at the start of each cycle), the packings before and after, summary.json,
// and the plots of the seed's figures 2 and 3. The run is the library's: run_cycles over the
// dynamics or the quasi-static path, with the observers of granum/run/observers.hpp.
//
//   cyclic_pure_shear --particles 1000 --cycles 200 --output run    (--help: every flag)

#include <granum/granum.hpp>
#include <granum/io/moduli_json.hpp>
#include <granum/io/packing.hpp>
#include <granum/io/run_summary.hpp>
#include <granum/minimize/relaxed_moduli.hpp>
#include <granum/minimize/solver.hpp>
#include <granum/prepare/random_packing.hpp>
#include <granum/run/checkpoint.hpp>
#include <granum/run/cycles.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "common/cli.hpp"
#include "common/plotting.hpp"

namespace {

using namespace granum;

struct config {
  prepare::packing_options packing;  // particles, phi, radii, density, seed, threads ...
  int dimension = 2;
  std::size_t cycles = 200;
  double amplitude = 1e-3;
  std::string profile = "one-sided";
  std::size_t steps_per_cycle = 0;  // 0: from the inertial number
  double inertial_number = 1e-3, dt = 0;
  std::string input, output = "run", solver = "verlet", precision = "double", sizes = "uniform",
              relaxation = "dynamics";
  double stiffness = 0, normal_damping = -1, tolerance = 1e-10;
  /// the list's skin over the largest radius: thinner than the library's 0.25, since the slow
  /// shear and the minimisations move the particles little (README, "--skin")
  double skin = 0.05;
  std::size_t samples_per_cycle = 80, strain_steps_per_cycle = 80, vtk_every = 0,
              contacts_every = 0, checkpoint_every = 0;
  std::string restart, preconditioner = "block_jacobi", warm_start = "off", recall_cycles = "on";
  std::string fire_masses = "solver";  // FIRE's masses: the solver's default, uniform, physical
  // friction (--friction): μ < 0 is a frictionless run; k_t = ratio k_n, γ_t = ratio γ_n
  double friction = -1, tangential_stiffness_ratio = 2.0 / 7.0, tangential_damping_ratio = 1.0;
  std::string drive = "affine", friction_frame = "affine", dashpot = "full";
  std::string third_axis = "fixed";  // 3D pure shear: L_z fixed, or sharing L_y's compensation
  io::parameter_list flags;  // every flag's value but --restart's, for the checkpoint
  io::parameter_list flag_defaults;  // flags_keeping_older_runs at their defaults: one that
                                     // a checkpoint lacks resumes at its default
  bool moduli = false, quiet = false, untracked = false, no_plots = false, seed_study = false;
  std::vector<std::string> preset_overrides;  // flags given beside --seed-study
  bool statics() const { return solver != "verlet"; }
  bool frictional() const { return friction >= 0; }
};

/// --seed-study: the seed's full-size study (Krijgsman, Magnanimo and Luding 2013: 10 000 disks,
/// 200 cycles) at the setting that comes closest to its figure 3 in docs/fidelity.md (the wall-law
/// amplitude g = 0.01, the slides' 1 % law; granum's default rate I = 1e-3), checkpointed so that
/// the hours it takes can be run in pieces. Flags given beside it override its values.
struct seed_study_preset {
  std::size_t particles = 10000, cycles = 200, checkpoint_every = 1000000;
  double amplitude = 0.01, inertial_number = 1e-3;
  std::string profile = "one-sided";

  std::string text() const {
    return granum::detail::concat(particles, " disks, ", cycles, " cycles, --amplitude ", amplitude,
                                  " (", profile, "), --inertial-number ", inertial_number,
                                  ", --checkpoint-every ", checkpoint_every);
  }
  io::json description() const {
    return {{"particles", particles},   {"cycles", cycles},
            {"amplitude", amplitude},   {"inertial_number", inertial_number},
            {"profile", profile},       {"checkpoint_every", checkpoint_every}};
  }
};
/// Flags added after checkpoints existed whose defaults keep the older behaviour: frictionless,
/// L_z fixed in 3D (plane strain), no preset, the preparation's compression rate.
/// (--fire-masses: only where no FIRE minimisation runs; parse() says where it does.)
constexpr std::array<std::string_view, 8> flags_keeping_older_runs = {
    "--seed-study",
    "--friction",
    "--tangential-stiffness-ratio",
    "--tangential-damping-ratio",
    "--third-axis",
    "--compression-inertial-number",
    "--fire-masses",
    "--recall-cycles"};

/// The static solver of --solver, with --preconditioner and --fire-masses applied.
minimize::any_minimizer static_solver(const config& c) {
  auto solver = minimize::make_minimizer(c.solver, minimize::preconditioner_named(c.preconditioner));
  if (c.fire_masses != "solver")
    minimize::set_fire_masses(solver, minimize::fire_masses_named(c.fire_masses));
  return solver;
}

/// The flags whose values the preset sets; one given beside it is recorded as an override.
constexpr std::array<const char*, 7> seed_study_flags = {
    "--particles", "--cycles",  "--amplitude",       "--inertial-number",
    "--steps-per-cycle", "--profile", "--checkpoint-every"};

config parse(int argc, char** argv) {
  config c;
  auto& o = c.packing;
  o.threads = int(std::max(1u, std::thread::hardware_concurrency()));
  examples::command_line cl(
      "cyclic_pure_shear",
      "Prepares a packing, cycles it in isochoric pure shear and writes trace.csv, cycles.csv,\n"
      "packing_initial.csv, packing_final.csv, summary.json, cycle_loops.png, "
      "pressure_per_cycle.png.\n");
  constexpr long long many = 1000000000;  // a bound on counts that keeps products in range
  cl.integer("--particles", o.particles, "number of particles", 1, many);
  cl.number("--phi", o.packing_fraction, "packing fraction", "0.85 in 2D, 0.68 in 3D");
  cl.integer("--dimension", c.dimension, "dimension, 2 or 3", 2, 3);
  cl.integer("--cycles", c.cycles, "number of cycles", 1, many, "200, as the seed; 1 for ramp");
  cl.number("--amplitude", c.amplitude,
            "wall-law amplitude g; one-sided peak gamma = 2 ln(1 + 2g)");
  cl.choice("--profile", c.profile, {"one-sided", "symmetric", "ramp"}, "wall-law profile");
  cl.choice("--third-axis", c.third_axis, {"fixed", "shares"},
            "3D pure shear: L_z fixed (plane strain, gamma = 2 ln lambda) or sharing the "
            "compensation with L_y (L_y, L_z ~ lambda^-1/2, gamma = 1.5 ln lambda)");
  cl.integer("--steps-per-cycle", c.steps_per_cycle,
             "time steps per cycle, a multiple of --samples-per-cycle", 1, many * many,
             "from --inertial-number");
  cl.number("--inertial-number", c.inertial_number,
            "choose the steps per cycle from this peak inertial number at the start");
  cl.number("--dt", c.dt, "time step [s]", "t_c/50 of the lightest pair");
  cl.integer("--seed", o.seed, "random seed of the preparation", 0, LLONG_MAX);
  cl.text("--input", c.input,
          "start from a packing file (granum CSV or LAMMPS data, told apart by content) instead of "
          "preparing one",
          "none");
  cl.text("--output", c.output, "output directory");
  cl.integer("--threads", o.threads, "threads of the step (results do not depend on it)", 1, 4096,
             "all cores");
  cl.choice("--precision", c.precision, {"float", "double"},
            "scalar of forces and velocities; positions are always double");
  cl.choice("--size-distribution", c.sizes, {"uniform", "bidisperse", "lognormal"},
            "particle radii between --rmin and --rmax");
  cl.number("--rmin", o.min_radius, "smallest radius [m]");
  cl.number("--rmax", o.max_radius, "largest radius [m]");
  cl.number("--density", o.density, "particle density [kg/m^2 in 2D, kg/m^3 in 3D]");
  cl.number("--stiffness", c.stiffness, "normal stiffness [N/m]",
            "1e4 in 2D; 3D: from t_c and restitution");
  cl.number("--normal-damping", c.normal_damping, "normal dashpot [N s/m]",
            "0.2938 in 2D; 3D: from t_c and restitution");
  cl.number("--skin", c.skin,
            "neighbour-list skin as a fraction of the largest radius (cost only: the forces are "
            "the same to rounding)",
            "0.05: the slow shear and the minimisations move the particles little");
  cl.number("--background-damping", o.background_damping,
            "background friction [N s/m] on the velocity of --friction-frame");
  cl.choice("--drive", c.drive, {"affine", "images-only"},
            "how the box drives the packing: affine (every box change maps the positions "
            "affinely) or images-only (positions stay, the periodic images move: the walls drag "
            "the packing; dynamics, 2D, double precision)");
  cl.choice("--friction-frame", c.friction_frame, {"affine", "absolute"},
            "background friction of the shear acts on the velocity relative to the affine field "
            "(affine) or to the lab frame (absolute); the preparation keeps the affine frame");
  cl.choice("--dashpot-velocity", c.dashpot, {"full", "peculiar"},
            "the contact dashpot sees the full relative velocity (peculiar + affine) or, under "
            "--drive affine, the peculiar part only (LAMMPS's fix deform remap x)");
  cl.choice("--relaxation", c.relaxation, {"dynamics", "fire"},
            "how the preparation relaxes the compressed packing: damped dynamics until "
            "--relaxation-threshold (the seed's way), or FIRE to a force balance (faster; another "
            "packing, of higher pressure)");
  cl.number("--relaxation-threshold", o.relaxation_threshold,
            "dynamics relaxation: until E_kin/E_pot is below this");
  cl.number("--compression-inertial-number", o.compression_inertial_number,
            "the preparation's compression rate, as the inertial number of the shrinking box "
            "(the seed: 'slowly compressed')");
  cl.integer("--samples-per-cycle", c.samples_per_cycle, "trace rows per cycle", 1, many);
  cl.integer("--vtk-every", c.vtk_every, "a VTK snapshot every this many samples (0: none)", 0,
             many);
  cl.choice("--solver", c.solver,
            {"verlet", "fire", "fire2", "cg", "trust-region", "fire-newton", "gradient-descent",
             "lbfgs"},
            "verlet (dynamics) or a static solver (athermal quasi-static steps)");
  cl.choice("--preconditioner", c.preconditioner, {"none", "block_jacobi", "cholesky"},
            "static solvers with Newton steps: preconditioner of the inner CG");
  cl.choice("--warm-start", c.warm_start, {"on", "off"},
            "static solvers: start each strain step from the previous step's non-affine response");
  cl.choice("--recall-cycles", c.recall_cycles, {"on", "off"},
            "static solvers, frictionless: a strain step whose predecessor returned to its "
            "minimum of the last cycle starts from its own minimum of the last cycle (a limit "
            "cycle then costs next to nothing; docs/minimize.md)");
  cl.choice("--fire-masses", c.fire_masses, {"solver", "uniform", "physical"},
            "static solvers with FIRE steps (fire, fire2, fire-newton): the masses of FIRE's "
            "dynamics; solver: uniform for fire and fire-newton, the particles' for fire2 (as "
            "LAMMPS)");
  cl.integer("--strain-steps-per-cycle", c.strain_steps_per_cycle,
             "strain steps per cycle of a static solver; costs go to solver_steps.csv", 1, many);
  cl.number("--tolerance", c.tolerance,
            "static solvers: max particle force <= tolerance x mean contact force");
  cl.number("--friction", c.friction,
            "Coulomb friction coefficient mu: a frictional run (tangential spring-dashpot with "
            "history, particles that turn; one thread, double; dynamics, or quasi-static "
            "steps with --solver fire2)",
            "none: frictionless");
  cl.number("--tangential-stiffness-ratio", c.tangential_stiffness_ratio,
            "--friction: k_t / k_n");
  cl.number("--tangential-damping-ratio", c.tangential_damping_ratio,
            "--friction: gamma_t / gamma_n");
  cl.flag("--moduli", c.moduli, "write moduli.json: the athermal moduli B and G of the packing");
  cl.flag("--no-energy-tracking", c.untracked,
          "do not integrate the energy balance (dissipation, box work); summary.json says so");
  cl.flag("--no-plots", c.no_plots, "do not call the plotting script");
  cl.flag("--quiet", c.quiet, "no progress line");
  cl.integer("--contacts-every", c.contacts_every,
             "write every contact (ids, branch, normal, overlap, force) to contacts.csv every this "
             "many samples (0: none)",
             0, many);
  cl.integer("--checkpoint-every", c.checkpoint_every,
             "write OUTPUT/checkpoint.bin atomically every this many steps (statics: strain steps; "
             "0: only on SIGINT/SIGTERM, which write one and stop)", 0, many * many);
  cl.text("--restart", c.restart,
          "resume from this checkpoint, the outputs cut back to it; flags as the run's but "
          "--threads, --quiet, --no-plots, --checkpoint-every, --cycles", "none");
  const seed_study_preset preset;
  cl.flag("--seed-study", c.seed_study,
          "the seed's full-size study, the setting closest to its figure 3 (docs/fidelity.md): " +
              preset.text() + "; flags given beside it override these");
  // flags added since checkpoints were first written whose default is what the program did
  // before them: a checkpoint without one resumes at that default. Others (--preconditioner,
  // whose default block_jacobi is not what the trust region did before it) are refused.
  for (auto& [flag, value] : cl.defaults({"--restart"}))
    if (std::find(std::begin(flags_keeping_older_runs), std::end(flags_keeping_older_runs), flag) !=
        std::end(flags_keeping_older_runs))
      c.flag_defaults.emplace_back(flag, value);
  if (!cl.parse(argc, argv)) std::exit(0);
  // before --fire-masses, fire and fire-newton ran on the particles' masses: a checkpoint of
  // theirs without the flag resumes only with --fire-masses physical
  if (c.solver == "fire" || c.solver == "fire-newton")
    for (auto& [flag, value] : c.flag_defaults)
      if (flag == "--fire-masses") value = "physical";
  // before --recall-cycles, every strain step started from the affine map: a checkpoint without
  // the flag resumes only with --recall-cycles off
  for (auto& [flag, value] : c.flag_defaults)
    if (flag == "--recall-cycles") value = "off";
  if (c.seed_study) {  // before the flags are recorded, so that a restart checks the preset's
    for (const std::string flag : seed_study_flags)
      if (cl.given(flag)) c.preset_overrides.push_back(flag);
    if (!cl.given("--particles")) o.particles = preset.particles;
    if (!cl.given("--cycles")) c.cycles = preset.cycles;
    if (!cl.given("--amplitude")) c.amplitude = preset.amplitude;
    if (!cl.given("--inertial-number") && !cl.given("--steps-per-cycle"))
      c.inertial_number = preset.inertial_number;
    if (!cl.given("--profile")) c.profile = preset.profile;
    if (!cl.given("--checkpoint-every")) c.checkpoint_every = preset.checkpoint_every;
  }
  c.flags = cl.values({"--restart"});

  if (!cl.given("--phi")) o.packing_fraction = c.dimension == 2 ? 0.85 : 0.68;
  if (c.frictional() && !cl.given("--threads")) o.threads = 1;
  o.sizes = prepare::size_distribution_named(c.sizes);
  o.relaxation = c.relaxation == "fire" ? prepare::relaxation_method::fire
                                        : prepare::relaxation_method::dynamics;
  o.time_step = c.dt;
  if (!cl.given("--cycles") && c.profile == "ramp") c.cycles = 1;
  const bool spc = cl.given("--steps-per-cycle"), inertial = cl.given("--inertial-number");
  const std::pair<bool, std::string> refused[] = {
      {c.profile == "ramp" && c.cycles != 1, "--profile ramp runs once: --cycles must be 1"},
      {!(c.amplitude > 0 && c.amplitude < 0.5), "--amplitude must be in (0, 0.5)"},
      {spc && inertial, "give --steps-per-cycle or --inertial-number, not both"},
      {cl.given("--third-axis") && c.dimension != 3, "--third-axis applies to --dimension 3"},
      {spc && c.steps_per_cycle % c.samples_per_cycle != 0,
       "--steps-per-cycle " + std::to_string(c.steps_per_cycle) +
           " is not a multiple of --samples-per-cycle " + std::to_string(c.samples_per_cycle)},
      {!(c.inertial_number > 0), "--inertial-number must be positive"},
      {cl.given("--dt") && !(c.dt > 0), "--dt must be positive"},
      {cl.given("--stiffness") && !(c.stiffness > 0), "--stiffness must be positive"},
      {cl.given("--normal-damping") && c.normal_damping < 0,
       "--normal-damping must be non-negative"},
      {o.background_damping < 0, "--background-damping must be non-negative"},
      {c.skin < 0, "--skin must be non-negative"},
      {!(o.relaxation_threshold > 0), "--relaxation-threshold must be positive"},
      {!(o.compression_inertial_number > 0), "--compression-inertial-number must be positive"},
      {!(c.tolerance > 0), "--tolerance must be positive"},
      {c.statics() && c.precision == "float",
       "the static solvers run in double: drop --precision float"},
      {cl.given("--friction") && c.friction < 0, "--friction must be non-negative"},
      {c.frictional() && c.statics() && c.solver != "fire2",
       "--friction with a static solver takes --solver fire2: FIRE relaxes forces and torques "
       "with the tangential history held through each strain step; the other solvers need an "
       "energy, which friction has not"},
      {c.frictional() && c.warm_start == "on",
       "--friction starts each strain step cold: drop --warm-start on (a warm start moves the "
       "particles outside the step's held history)"},
      {c.frictional() && c.precision == "float", "--friction runs in double: drop --precision float"},
      {c.frictional() && cl.given("--threads") && o.threads > 1, "--friction runs on one thread"},
      {c.frictional() && c.moduli, "--moduli is of the frictionless packing: drop --friction"},
      {!(c.tangential_stiffness_ratio > 0), "--tangential-stiffness-ratio must be positive"},
      {c.tangential_damping_ratio < 0, "--tangential-damping-ratio must be non-negative"},
      {c.drive == "images-only" && c.dashpot == "peculiar",
       "--dashpot-velocity peculiar needs --drive affine: under images-only the dashpot of a pair "
       "across the moving seam always sees the images' velocity"},
      {c.drive == "images-only" && c.statics(),
       "the quasi-static path steps the box affinely: --drive images-only runs with --solver "
       "verlet only"},
      {c.drive == "images-only" && (c.dimension != 2 || c.precision != "double"),
       "--drive images-only is built for 2D in double precision (the seed's setting): drop "
       "--dimension 3 and --precision float"},
      {c.frictional() && c.drive == "images-only",
       "--friction runs with --drive affine (the frictional system is built for it)"},
      {c.statics() && (spc || inertial),
       "--solver " + c.solver +
           " takes --strain-steps-per-cycle, not --steps-per-cycle or --inertial-number"}};
  for (const auto& [bad, message] : refused)
    if (bad) throw examples::usage_error(message);
  return c;
}

/// Normal stiffness and damping: Table 1 in 2D; in 3D, from the 2D small-pair contact time
/// (6.53e-4 s) and restitution (0.8) for the lightest pair of spheres (SPEC §1, 3D caution).
std::pair<double, double> material(const config& c) {
  const double m = c.packing.density * ball_volume<3>(c.packing.min_radius);
  const auto [k, gamma] = c.dimension == 2 ? contact::spring_dashpot_parameters{1e4, 0.2938}
                                           : contact::parameters_from_collision(
                                                 6.53e-4, 0.8, contact::reduced_mass(m, m));
  return {c.stiffness > 0 ? c.stiffness : k, c.normal_damping >= 0 ? c.normal_damping : gamma};
}

/// "45 s", "12 min", "3.2 h", "2.1 days".
std::string duration_text(double seconds) {
  char text[32];
  if (seconds < 120)
    std::snprintf(text, sizeof text, "%.2g s", seconds);
  else if (seconds < 7200)
    std::snprintf(text, sizeof text, "%.0f min", seconds / 60);
  else if (seconds < 172800)
    std::snprintf(text, sizeof text, "%.1f h", seconds / 3600);
  else
    std::snprintf(text, sizeof text, "%.3g days", seconds / 86400);
  return text;
}

/// What the shear run will cost, from a rate timed before it starts on a copy of the system and
/// the particles (the run's own are not touched, so that a restart stays bit for bit).
struct cost_estimate {
  std::size_t steps = 0;        ///< steps left (statics: minimisations left)
  double particle_steps = 0;    ///< steps × particles
  std::size_t timed_steps = 0;  ///< steps (statics: strain steps) of the timed burst; 0: none
  double timed_seconds = 0;     ///< its wall time
  double seconds() const { return double(steps) * timed_seconds / double(timed_steps); }

  io::json description(bool statics, std::size_t particles) const {
    if (timed_steps == 0)
      return {{"steps", steps},
              {"particle_steps", particle_steps},
              {"method", granum::detail::concat("not timed: the run is ", steps,
                                        " minimisations, and timing one would add about 1/",
                                        steps, " of its cost")}};
    io::json j = {{"steps", steps},
                  {"particle_steps", particle_steps},
                  {"seconds", seconds()},
                  {"timed_steps", timed_steps},
                  {"timed_seconds", timed_seconds}};
    if (statics)
      j.update({{"seconds_per_strain_step", timed_seconds / double(timed_steps)},
                {"method",
                 "one strain step (affine step and minimisation) timed on a copy of "
                 "the system before the run"}});
    else
      j.update(
          {{"particle_steps_per_second", double(timed_steps) * double(particles) / timed_seconds},
           {"method",
            "a burst of time steps timed on a copy of the system before the run "
            "(the step alone: observers and output not included)"}});
    return j;
  }

  std::string text(bool statics, std::size_t particles) const {
    char line[256];
    if (timed_steps == 0)
      std::snprintf(line, sizeof line,
                    "cost estimate: not timed (%zu minimisations of %zu particles: timing one "
                    "would add about 1/%zu of the run)",
                    steps, particles, steps);
    else if (statics)
      std::snprintf(line, sizeof line,
                    "cost estimate: %zu minimisations of %zu particles, about %s at %.3g s each "
                    "(one strain step timed; steps recalled from a limit cycle cost far less)",
                    steps, particles, duration_text(seconds()).c_str(),
                    timed_seconds / double(timed_steps));
    else
      std::snprintf(line, sizeof line,
                    "cost estimate: %zu steps of %zu particles = %.3g particle-steps, about %s "
                    "at %.3g particle-steps/s (%zu steps timed)",
                    steps, particles, particle_steps, duration_text(seconds()).c_str(),
                    double(timed_steps) * double(particles) / timed_seconds, timed_steps);
    return line;
  }
};

/// Times velocity-Verlet steps of dt on `trial` (a copy of the run's system) and q (a copy of
/// its particles): bursts of doubling length until 0.2 s have passed or 1 % of `steps_left`
/// (at least 64 steps) are done, so that the estimate costs at most about 1 % of a short run;
/// an unstable step ends it (the run's own guard reports that).
template <class System, class Particles>
cost_estimate time_dynamics(System& trial, Particles q, double dt, std::size_t steps_left) {
  using clock = std::chrono::steady_clock;
  cost_estimate e;
  e.steps = steps_left;
  e.particle_steps = double(steps_left) * double(q.size());
  trial.prepare(q);  // the list's first build and the first forces, not timed
  const double t0 = trial.boundary().time();
  const auto start = clock::now();
  const std::size_t most = std::max<std::size_t>(steps_left / 100, 64);
  for (std::size_t burst = 4; e.timed_steps < most; burst *= 2) {
    bool stable = true;
    for (std::size_t k = 0; k < burst && stable; ++k, ++e.timed_steps)
      stable =
          std::isfinite(velocity_verlet{}.do_step(trial, q, t0 + double(e.timed_steps) * dt, dt));
    e.timed_seconds = std::chrono::duration<double>(clock::now() - start).count();
    if (!stable || e.timed_seconds > 0.2) break;
  }
  e.timed_seconds = std::max(e.timed_seconds, 1e-9);
  return e;
}

/// A static run of at most this many minimisations is not timed beforehand: one strain step on
/// a copy would add a fifth or more to its cost (the seed's 1e-5 step: half).
constexpr std::size_t untimed_minimisations = 4;

/// Times one strain step of the quasi-static protocol on copies, as time_dynamics does; not for
/// runs of untimed_minimisations or fewer (timed_steps = 0).
template <class System, class Particles, class Solver>
cost_estimate time_statics(System& trial, Particles q, const quasi_static<Solver>& protocol,
                           std::size_t minimisations_left) {
  cost_estimate e;
  e.steps = minimisations_left;
  e.particle_steps = double(minimisations_left) * double(q.size());
  if (minimisations_left <= untimed_minimisations) return e;
  trial.prepare(q);
  const auto start = std::chrono::steady_clock::now();
  trial.advance_to(trial.boundary().time() + trial.boundary().protocol().period() /
                                                 double(protocol.strain_steps_per_cycle),
                   q);
  for (auto& v : q.velocities()) v.setZero();
  trial.boundary().hold();
  minimize::minimize(trial, q, protocol.solver, protocol.criteria);
  e.timed_steps = 1;
  e.timed_seconds = std::max(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1e-9);
  return e;
}

/// The seed's quasi-static criterion: E_kin/E_pot below this throughout (SPEC §3).
constexpr double quasi_static_energy_ratio = 0.002;

template <Scalar S, int D, class Drive, bool Frictional = false>
int run(const config& c) {
  const auto wall_start = std::chrono::steady_clock::now();
  const auto& o = c.packing;
  const auto [k, gamma_n] = material(c);
  const contact::linear_spring_dashpot<S> law{S(k), S(gamma_n)};
  std::vector<std::string> warnings;
  io::json summary;

  std::optional<io::checkpoint> saved;  // a restart's, its flags checked before anything is written
  if (!c.restart.empty())
    saved = load_for_restart(
        c.restart, c.flags,
        {"--threads", "--quiet", "--no-plots", "--checkpoint-every", "--cycles"}, "flag",
        c.flag_defaults, {"--input", "--output"});

  // 1. the packing (a restart: the particles come with the system's state below); a frictional
  // run's particles turn
  using particles_type = std::conditional_t<Frictional, rotating_particles<S, D>, particles<S, D>>;
  const auto adopt = [](particles<S, D>&& q) {
    if constexpr (Frictional) {
      return rotating_particles<S, D>::from(q);
    } else {
      return std::move(q);
    }
  };
  particles_type p;
  vec<double, D> lengths;
  double dt = c.dt, p0 = 0, mean_diameter = 0;
  std::size_t steps_per_cycle = c.statics() ? c.strain_steps_per_cycle : c.steps_per_cycle;
  // the shear's seconds before this process (a restart), so that summary.json gives the run's
  // whole cost; a checkpoint written before they were recorded leaves them unknown
  double earlier_wall = 0, earlier_cpu = 0;
  bool earlier_known = true;
  if (saved) {
    const io::json j = io::json::parse(saved->text("run.program"));  // doubles round-trip
    summary = j.at("summary"), warnings = j.at("warnings"), steps_per_cycle = j.at("steps");
    if (const auto e = j.find("elapsed"); e != j.end()) {
      earlier_wall = e->at("shear_wall_seconds"), earlier_cpu = e->at("shear_cpu_seconds");
    } else {
      earlier_known = false;
    }
    const auto d = j.at("derived").get<std::array<double, 3 + D>>();
    dt = d[0], p0 = d[1], mean_diameter = d[2];
    for (int a = 0; a < D; ++a) lengths[a] = d[3 + a];
  } else if (!c.input.empty()) {
    auto file = io::read_any_packing<S, D>(c.input, o.density);
    p = adopt(std::move(file.particles));
    lengths = file.box_lengths;
    summary["packing"]["source"] = c.input;
  } else {
    if (c.seed_study)
      std::cerr << "seed study: " << o.particles << " disks, " << c.cycles << " cycles, g = "
                << c.amplitude << ", I = " << c.inertial_number
                << " (docs/fidelity.md); the cost estimate follows the preparation\n";
    if (!c.quiet)
      std::cerr << "preparing " << o.particles << " particles at φ = " << o.packing_fraction
                << " ...\n";
    auto packed = prepare::random_packing<S, D>(o, law);
    p = adopt(std::move(packed.particles));
    lengths = packed.box_lengths;
    summary["packing"] = io::preparation_description(packed);
    for (auto& w : packed.warnings) warnings.push_back("preparation: " + w);
  }
  const auto profile = boundary::stretch_profile_named(c.profile);
  // γ = ε_yy − ε_xx = 2 ln λ with L_z fixed (and in 2D), 1.5 ln λ when L_z shares the compensation
  const auto third = c.third_axis == "shares" ? boundary::third_axis::shares : boundary::third_axis::fixed;
  const double gamma_factor = third == boundary::third_axis::shares ? 0.75 : 1.0;
  if (!saved) {
    const double m = o.density * ball_volume<D>(double(p.min_radius()));
    if (dt <= 0) dt = contact::recommended_time_step(k, gamma_n, contact::reduced_mass(m, m));
    summary["packing"].update(
        {{"packing_fraction", p.solid_volume() / lengths.prod()}, {"particles", p.size()}});
    // 2. the protocol: steps per cycle given, or from the inertial number at the start
    mean_diameter = 2.0 * p.mean_radius();
    p0 = packing_pressure(law, lengths, p);
    if (steps_per_cycle == 0) {
      steps_per_cycle = steps_per_cycle_for(
          cycle_time_for_inertial_number(gamma_factor * boundary::peak_rate_factor(profile, c.amplitude),
                                         mean_diameter, p0, o.density, c.inertial_number),
          dt, c.samples_per_cycle);
    }
  }
  // statics: the protocol's time is a parameter of the box path (one unit per strain step)
  const double cycle_time = double(steps_per_cycle) * (c.statics() ? 1.0 : dt);
  using shear = boundary::pure_shear<D, boundary::any_stretch>;
  using box_type = boundary::periodic_box<D, shear, Drive>;
  const auto make_system = [&](const box_type& box) {
    const neighbor::verlet_list<D> list({.skin_fraction = c.skin});
    const damping::background_friction<S> background(
        S(o.background_damping), c.friction_frame == "absolute" ? damping::reference_frame::absolute
                                                                : damping::reference_frame::affine);
    const dashpot_velocity contacts =
        c.dashpot == "peculiar" ? dashpot_velocity::peculiar : dashpot_velocity::full;
    if constexpr (Frictional) {
      const contact::linear_coulomb_friction<S> tangential(
          S(c.tangential_stiffness_ratio * k), S(c.tangential_damping_ratio * gamma_n),
          S(c.friction));
      return granum::frictional_system(law, tangential, box, list, background,
                                       boundary::no_body_force{}, {}, contacts);
    } else {
      return granum::particle_system(
          law, box, list, background,
          system_options{.dashpot = contacts, .track_energy = !c.untracked, .threads = o.threads});
    }
  };
  auto sys = make_system(
      box_type(shear(lengths, boundary::make_stretch(profile, c.amplitude, cycle_time), third)));
  run_state state;
  if (saved) io::restore_system(*saved, sys, p), state = load_run_state(*saved);
  // a frictional system is relaxed by FIRE 2.0 alone (forces and torques; parse() checks it)
  const auto quasi_static_protocol = [&] {
    if constexpr (Frictional) {
      minimize::fire2 relax;
      if (c.fire_masses != "solver")
        relax.parameters.masses = minimize::fire_masses_named(c.fire_masses);
      return quasi_static<minimize::fire2>{steps_per_cycle, relax,
                                           convergence::relative(c.tolerance)};
    } else {
      return quasi_static<minimize::any_minimizer>{
          steps_per_cycle, static_solver(c),     convergence::relative(c.tolerance),
          false,           c.warm_start == "on", c.recall_cycles == "on"};
    }
  };

  // what the shear will cost, timed on copies before anything is written; a restored system is
  // copied with its list, since its particles may lie a skin's drift outside [0, L) until the
  // next rebuild wraps them
  {
    auto trial = sys;
    const std::size_t total = granum::detail::total_steps(steps_per_cycle, c.cycles),
                      left = total - std::min(total, saved ? state.step : 0);
    cost_estimate e;
    e = c.statics() ? time_statics(trial, p, quasi_static_protocol(), left + !saved)
                    : time_dynamics(trial, p, dt, left);
    summary["cost_estimate"] = e.description(c.statics(), p.size());
    if (!c.quiet || c.seed_study) std::cerr << e.text(c.statics(), p.size()) << '\n';
  }
  // the input and the protocol are valid: only now is anything written
  output_directory out = saved ? output_directory(c.output, load_output_lengths(*saved, c.output))
                               : output_directory(c.output);
  if constexpr (!Frictional) {
  if (c.moduli && !saved) {  // moduli.json: B and G (SPEC §3) at the packing's energy minimum
    const auto m = minimize::relaxed_moduli(contact::linear_spring_dashpot<double>{k, 0.0}, lengths,
                                            p, convergence::relative(c.tolerance));
    io::moduli_json(m).save(c.output + "/moduli.json");
    if (!c.quiet)
      std::cerr << "moduli: B = " << m.bulk_modulus_B << ", G = " << m.shear_modulus_G << '\n';
  }
  }
  if (!saved) io::write_packing(c.output + "/packing_initial.csv", p, sys.boundary());

  // 3. the run, with its observers; the checkpoint writer last
  trace_recorder<D> trace(out, {.mean_diameter = mean_diameter,
                                .density = o.density,
                                .inertial_target = c.inertial_number,
                                .energy_ratio_limit = quasi_static_energy_ratio});
  cycle_recorder cycles(out);
  energy_balance balance;
  vtk_series<D> vtk(c.output, c.vtk_every);
  contact_network<D> contacts(out, c.contacts_every);
  progress_line progress(!c.quiet);
  if (saved) restore_accumulated(*saved, trace, balance, vtk);
  const std::size_t first_step = saved ? state.step : 0;
  std::chrono::steady_clock::time_point run_start;
  std::clock_t cpu_start = 0;
  checkpoint_writer writer(
      c.output + "/checkpoint.bin", c.checkpoint_every, c.flags, state, out,
      [&](io::checkpoint& cp) {
        io::json j = {{"summary", summary}, {"warnings", warnings}, {"steps", steps_per_cycle}};
        j["derived"] = {dt, p0, mean_diameter};
        for (int a = 0; a < D; ++a) j["derived"].push_back(lengths[a]);
        if (earlier_known) {
          const double piece =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
          j["elapsed"] = {
              {"shear_wall_seconds", earlier_wall + piece},
              {"shear_cpu_seconds",
               earlier_cpu + double(std::clock() - cpu_start) / CLOCKS_PER_SEC}};
        }
        cp.put_text("run.program", j.dump());
        save_accumulated(cp, trace, balance, vtk);
      });
  install_stop_signals();
  run_start = std::chrono::steady_clock::now();
  cpu_start = std::clock();
  run_result result;
  if (!c.statics()) {
    result = run_cycles(dynamics<>{dt, steps_per_cycle, c.samples_per_cycle}, sys, p, c.cycles,
                        state, trace, cycles, balance, vtk, contacts, progress, writer);
  } else {
    solver_costs costs(out);
    const auto aqs = quasi_static_protocol();
    result = run_cycles(aqs, sys, p, c.cycles, state, costs, trace, cycles, vtk, contacts, progress,
                        writer);
  }
  out.close();
  warnings.insert(warnings.end(), result.warnings.begin(), result.warnings.end());
  if (const auto w = trace.quasi_static_warning(); !w.empty()) warnings.push_back(w);
  io::write_packing(c.output + "/packing_final.csv", p, sys.boundary());
  const auto now = std::chrono::steady_clock::now();
  const double wall = std::chrono::duration<double>(now - wall_start).count(),
               shear_wall = std::chrono::duration<double>(now - run_start).count();
  const double shear_cpu = double(std::clock() - cpu_start) / CLOCKS_PER_SEC;

  // 4. summary.json
  auto& params = summary["parameters"];
  params = {{"dimension", D},
            {"precision", c.precision},
            {"solver", c.solver},
            {"particles", p.size()},
            {"packing_fraction_target", o.packing_fraction},
            {"cycles", c.cycles},
            {"amplitude", c.amplitude},
            {"profile", c.profile},
            {"third_axis", D == 3 ? io::json(c.third_axis) : io::json("none")},
            {"peak_gamma", gamma_factor * boundary::peak_shear_strain(profile, c.amplitude)}};
  params[c.statics() ? "strain_steps_per_cycle" : "steps_per_cycle"] = steps_per_cycle;
  if (c.statics())
    params.update({{"tolerance", c.tolerance},
                   {"convergence", "max particle force <= tolerance x mean contact force"}});
  else
    params.update({{"inertial_number_target", c.inertial_number},
                   {"time_step", dt},
                   {"samples_per_cycle", c.samples_per_cycle}});
  params.update({{"seed", o.seed},
                 {"threads", o.threads},
                 {"size_distribution", c.sizes},
                 {"min_radius", o.min_radius},
                 {"max_radius", o.max_radius},
                 {"density", o.density},
                 {"normal_stiffness", k},
                 {"normal_damping", gamma_n},
                 {"background_damping", o.background_damping},
                 {"skin_fraction", c.skin},
                 {"drive", c.drive},
                 {"dashpot_velocity", c.dashpot},
                 {"background_friction_frame", c.friction_frame},
                 {"relaxation", c.relaxation},
                 {"friction", c.frictional() ? io::json(c.friction) : io::json("none")},
                 {"relaxation_threshold", o.relaxation_threshold},
                 {"compression_inertial_number", o.compression_inertial_number},
                 {"input", c.input}});
  if (c.statics()) {  // what the solver ran on (a frictional run's fire2 as its named one)
    auto solver = static_solver(c);
    const minimize::fire_parameters* fp = minimize::fire_parameters_of(solver);
    params["fire_masses"] = fp ? minimize::to_string(fp->masses) : "none";
    params["recall_cycles"] = c.frictional() ? "off" : c.recall_cycles;
  }
  if (c.seed_study)
    summary["preset"] = {{"name", "seed-study"},
                         {"values", seed_study_preset{}.description()},
                         {"overridden", c.preset_overrides}};
  summary["build"] = io::build_description();
  if (writer.signal) result.message = writer.interruption();
  // the run's whole shear when the earlier pieces' seconds are known, this process's otherwise
  // (then the speed is this process's steps over its seconds)
  run_result counted = result;
  if (!earlier_known) counted.steps = result.steps - std::min(result.steps, first_step);
  summary.update(io::run_outcome(counted, p.size(), earlier_wall + shear_wall, c.statics(),
                                 writer.signal ? "interrupted" : ""));
  summary["steps"] = result.steps;
  summary.update({{"shear_cpu_time_seconds", earlier_cpu + shear_cpu},  // every thread's
                  {"wall_time_seconds", wall},
                  {"initial_pressure", p0}});
  if (saved)
    summary["this_process"] = {
        {"first_step", first_step},
        {"steps", result.steps - std::min(result.steps, first_step)},
        {"shear_wall_time_seconds", shear_wall},
        {"shear_cpu_time_seconds", shear_cpu},
        {"shear_times",
         earlier_known ? "the whole run's: earlier processes' seconds from the checkpoint"
                       : "this process's only: the checkpoint predates the record of earlier "
                         "processes' seconds"}};
  if (!c.statics()) {
    const auto tracked = [&](double v) {
      return c.untracked ? io::json("not tracked (--no-energy-tracking)") : io::json(v);
    };
    summary.update(
        {{"max_inertial_number", trace.max_inertial_number},
         {"max_ekin_over_epot", trace.max_energy_ratio},
         {"quasi_static",
          {{"met", trace.quasi_static()},
           {"criterion",
            granum::detail::concat("E_kin/E_pot < ", quasi_static_energy_ratio,
                                   " at every sample after the first 1 % of the first cycle")}}},
         {"energy_tracked", !c.untracked},
         {"energy_balance_error", tracked(balance.relative_error())},
         {"energy_balance_error_joule", tracked(balance.error)}});
  }
  if constexpr (Frictional) {
    summary["parameters"].update({{"tangential_stiffness", c.tangential_stiffness_ratio * k},
                   {"tangential_damping", c.tangential_damping_ratio * gamma_n},
                   {"tangential_law", "Cundall-Strack linear spring-dashpot, Coulomb bound"}});
    summary["dissipated_friction"] = sys.ledger().dissipated_friction;
  }
  summary["neighbor_list_builds"] = sys.search().rebuild_count();
  summary["warnings"] = warnings;
  summary.save(c.output + "/summary.json");

  for (const auto& w : warnings) std::cerr << "warning: " << w << '\n';
  if (writer.signal) return std::cerr << "cyclic_pure_shear: " << result.message << '\n', 0;
  if (!result.ok()) {
    std::cerr << "cyclic_pure_shear: " << result.message << " (the samples so far are in "
              << c.output << "/trace.csv)\n";
    return 2;
  }
  if (!c.quiet)
    std::cerr << "done: " << result.steps << (c.statics() ? " strain steps" : " steps") << " of "
              << p.size() << " particles in " << shear_wall << " s; outputs in " << c.output
              << "\n";
  if (!c.no_plots) {
    examples::plot(std::string(GRANUM_SOURCE_DIR) + "/scripts/plot_cyclic_pure_shear.py",
                   examples::shell_quote(c.output),
                   c.output + "/cycle_loops.png, " + c.output + "/pressure_per_cycle.png", c.quiet);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return examples::run_program("cyclic_pure_shear", [&] {
    const config c = parse(argc, argv);
    // images-only is instantiated for 2D double only (parse refuses the rest): every
    // instantiation compiles the whole run
    using affine = boundary::affine_remap;
    if (c.drive == "images-only") return run<double, 2, boundary::images_only>(c);
    const bool single = c.precision == "float";
    if (c.frictional())
      return c.dimension == 2 ? run<double, 2, affine, true>(c) : run<double, 3, affine, true>(c);
    if (c.dimension == 2) return single ? run<float, 2, affine>(c) : run<double, 2, affine>(c);
    return single ? run<float, 3, affine>(c) : run<double, 3, affine>(c);
  });
}
