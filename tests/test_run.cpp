// The cyclic drivers and their observers (granum/run): a run stopped, its outputs cut back to a
// checkpoint's lengths and resumed from its progress value writes bit for bit what an
// uninterrupted run writes; the contact network's rows give back the contact stress; the steps
// per cycle chosen for an inertial number give that inertial number; a shear that breaks the
// minimum image stops at the analytic limit with its reason.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <granum/run/checkpoint.hpp>
#include <granum/run/dynamics.hpp>
#include <granum/run/observers.hpp>
#include <granum/run/output.hpp>
#include <granum/minimize/fire.hpp>
#include <granum/run/protocol.hpp>
#include <granum/run/quasi_static.hpp>

#include "support.hpp"

namespace granum_test_run {

namespace {
using namespace granum;
namespace fs = std::filesystem;
constexpr double r0 = 5e-3;

template <int D>
auto sheared_system(const vec<double, D>& lengths, double cycle) {
  using shear = boundary::pure_shear<D, boundary::any_stretch>;
  const auto stretch = boundary::make_stretch(boundary::stretch_profile::one_sided, 0.01, cycle);
  return granum::particle_system(contact::linear_spring_dashpot<double>(1e4, 0.2),
                                 boundary::periodic_box<D, shear>(shear(lengths, stretch)),
                                 neighbor::verlet_list<D>{},
                                 damping::background_friction<double>(0.02));
}

/// 100 disks on a jittered lattice in a box a little smaller than the lattice (in contact).
auto small_lattice(unsigned seed) {
  return testing::lattice_packing<double, 2>(10, r0, 0.02, 0.05, 0.05, 0.02, seed);
}
const vec<double, 2> small_box = testing::cube<2>(10 * 2 * r0 * 0.98);

fs::path scratch(const std::string& name) {
  const auto dir = fs::temp_directory_path() / ("granum_test_run_" + name);
  fs::remove_all(dir);
  return dir;
}

std::string contents(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST_CASE("a cyclic run resumed from its state and cut-back outputs writes what a whole run does") {
  constexpr int D = 2;
  const auto start = small_lattice(11);
  const vec<double, D> lengths = small_box;
  const double dt = 1e-5;
  const std::size_t per_cycle = 400, cycles = 2;
  const dynamics<> protocol{dt, per_cycle, 20};
  const trace_options options{2 * r0, 20.0};

  const auto whole = scratch("whole");
  auto p_whole = start;
  auto sys_whole = sheared_system<D>(lengths, double(per_cycle) * dt);
  energy_balance balance_whole;
  {
    output_directory out(whole);
    trace_recorder<D> trace(out, options);
    cycle_recorder cycle_rows(out);
    const auto r =
        run_cycles(protocol, sys_whole, p_whole, cycles, trace, cycle_rows, balance_whole);
    REQUIRE(r.status == run_status::completed);
    CHECK(r.steps == per_cycle * cycles);
    out.close();
  }

  // a checkpoint at step 500 (the system, the particles, the progress value, the output lengths
  // and the balance); the run goes on to step 620 and stops, as an interrupted run would
  const auto part = scratch("part");
  auto p = start;
  auto sys = sheared_system<D>(lengths, double(per_cycle) * dt);
  std::optional<decltype(sys)> saved_system;
  std::optional<particles<double, D>> saved_particles;
  run_state state, saved_state;
  std::vector<output_length> saved_lengths;
  energy_balance balance, saved_balance;
  {
    output_directory out(part);
    trace_recorder<D> trace(out, options);
    cycle_recorder cycle_rows(out);
    auto checkpoint = [&](const auto& s, const auto& q, const step_info& info) {
      if (info.step == 500) {
        saved_system.emplace(s);
        saved_particles.emplace(q);
        saved_state = state;
        saved_lengths = out.lengths();
        saved_balance = balance;
      }
      return info.step == 620 ? observer_action::stop : observer_action::proceed;
    };
    const auto r =
        run_cycles(protocol, sys, p, cycles, state, trace, cycle_rows, balance, checkpoint);
    CHECK(r.status == run_status::stopped);
    CHECK(state.phase == run_phase::cycling);
    CHECK(state.step == 620);
    out.close();
  }
  REQUIRE(saved_system);
  CHECK(saved_state.step == 500);
  CHECK(saved_state.cycle == 1);
  CHECK(saved_state.samples == 500 / 20 + 1);
  REQUIRE(saved_lengths.size() == 2);
  CHECK(saved_lengths[0].bytes < fs::file_size(part / "trace.csv"));

  // the restart: files cut back to the checkpoint's lengths, the run continued from its state
  {
    output_directory out(part, saved_lengths);
    trace_recorder<D> trace(out, options);
    cycle_recorder cycle_rows(out);
    const auto r = run_cycles(protocol, *saved_system, *saved_particles, cycles, saved_state, trace,
                              cycle_rows, saved_balance);
    REQUIRE(r.status == run_status::completed);
    CHECK(r.steps == per_cycle * cycles);
    CHECK(r.time == doctest::Approx(double(per_cycle * cycles) * dt));
    CHECK(saved_state.phase == run_phase::finished);
    out.close();
  }
  CHECK(contents(part / "trace.csv") == contents(whole / "trace.csv"));
  CHECK(contents(part / "cycles.csv") == contents(whole / "cycles.csv"));
  double moved = 0;
  for (std::size_t i = 0; i < p_whole.size(); ++i)
    moved = std::max(moved, (saved_particles->positions()[i] - p_whole.positions()[i]).norm());
  CHECK(moved == 0);
  CHECK(saved_balance.error == balance_whole.error);
  CHECK(saved_balance.relative_error() < 1e-2);

  // a file shorter than its recorded length cannot be resumed
  std::vector<output_length> too_long = saved_lengths;
  too_long[0].bytes = fs::file_size(part / "trace.csv") + 1;
  output_directory out(part, too_long);
  CHECK_THROWS_WITH_AS(out.open("trace.csv"), doctest::Contains("fewer than the"), run_error);
  CHECK_THROWS_WITH_AS(out.open("other.csv"), doctest::Contains("no recorded length"), run_error);
}

TEST_CASE("a run resumed from a checkpoint file written between samples ends as a whole run") {
  const std::size_t per_cycle = 400, cycles = 1;
  const double dt = 1e-5;
  constexpr int D = 2;
  const auto start = small_lattice(5);
  const dynamics<> protocol{dt, per_cycle, 20};  // a sample every 20 steps
  const trace_options options{2 * r0, 20.0};
  const io::parameter_list parameters{{"dt", "1e-5"}, {"cycles", "1"}};
  auto whole_run = [&](const fs::path& dir, std::size_t every) {
    auto p = start;
    auto sys = sheared_system<D>(small_box, double(per_cycle) * dt);
    output_directory out(dir);
    trace_recorder<D> trace(out, options);
    energy_balance balance;
    run_state state;
    checkpoint_writer writer((dir / "checkpoint.bin").string(), every, parameters, state, out,
                             [&](io::checkpoint& c) { save_accumulated(c, trace, balance); });
    auto stop = [&](const auto&, const auto&, const step_info& info) {
      return every && info.step == 300 ? observer_action::stop : observer_action::proceed;
    };
    const auto r = run_cycles(protocol, sys, p, cycles, state, trace, balance, stop, writer);
    out.close();
    return std::pair{r, writer.written};
  };
  const auto whole = scratch("file_whole"), part = scratch("file_part");
  CHECK(whole_run(whole, 0).first.status == run_status::completed);
  // every 190 steps: one checkpoint, at step 190, between the samples of steps 180 and 200; the
  // run goes on to step 300 and stops
  const auto [stopped, written] = whole_run(part, 190);
  CHECK(stopped.status == run_status::stopped);
  CHECK(written == 1);

  const auto c = io::checkpoint::load((part / "checkpoint.bin").string());
  io::check_parameters(c.parameters("run.parameters"), parameters);
  auto sys = sheared_system<D>(small_box, double(per_cycle) * dt);
  particles<double, D> p;
  io::restore_system(c, sys, p);
  run_state state = load_run_state(c);
  CHECK(state.step == 190);
  CHECK(state.samples == 190 / 20 + 1);
  {
    CHECK_THROWS_WITH_AS(load_output_lengths(c, part / "elsewhere"),
                         doctest::Contains("cannot be resumed"), invalid_input);
    output_directory out(part, load_output_lengths(c, part));
    trace_recorder<D> trace(out, options);
    energy_balance balance;
    restore_accumulated(c, trace, balance);
    const auto r = run_cycles(protocol, sys, p, cycles, state, trace, balance);
    CHECK(r.status == run_status::completed);
    CHECK(r.steps == per_cycle);
    out.close();
  }
  CHECK(contents(part / "trace.csv") == contents(whole / "trace.csv"));

  // a phase the driver does not know and an output name that leaves the directory are refused
  io::checkpoint bad;
  bad.put_array<std::uint64_t>("run.state.counters", {7, 0, 0, 0, 0, 0, 0, 0});
  bad.put_strings("run.outputs.names", {"../trace.csv"});
  bad.put_array<std::uint64_t>("run.outputs.bytes", {10});
  CHECK_THROWS_WITH_AS(load_run_state(bad), doctest::Contains("unknown run phase 7"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(load_output_lengths(bad), doctest::Contains("not a file name"),
                       invalid_input);
}

TEST_CASE_TEMPLATE("the contact network's rows give back the contact stress", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const int n = D == 2 ? 8 : 4;
  auto p = testing::lattice_packing<double, D>(n, r0, 0.03, 0.05, 0.05, 0.0, 21);
  const vec<double, D> lengths = testing::cube<D>(n * 2 * r0 * 0.97);
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.0),
                              boundary::periodic_box<D>(lengths), neighbor::verlet_list<D>{});
  sys.prepare(p);
  const auto dir = scratch("contacts" + std::to_string(D));
  {
    output_directory out(dir);
    contact_network<D> network(out, 1);
    network(sys, p, step_info{0, 0.0, 0.0});
    out.close();
  }
  std::map<std::int64_t, double> radius;
  for (std::size_t i = 0; i < p.size(); ++i) radius[p.ids()[i]] = double(p.radii()[i]);
  std::ifstream in(dir / "contacts.csv");
  std::string line;
  std::getline(in, line);
  CHECK(line + "\n" == contact_network<D>::header());
  mat<double, D> sigma = mat<double, D>::Zero();
  std::size_t rows = 0;
  double worst_geometry = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) v.push_back(std::stod(cell));
    REQUIRE(v.size() == std::size_t(4 + 2 * D + 2));
    vec<double, D> branch, normal;
    for (int a = 0; a < D; ++a) branch[a] = v[4 + a], normal[a] = v[4 + D + a];
    const double overlap = v[4 + 2 * D], force = v[5 + 2 * D];
    // n = l/|l| and δ = r_i + r_j − |l|, from the particles the ids name
    worst_geometry = std::max({worst_geometry, (normal - branch / branch.norm()).norm(),
                               std::abs(radius[std::int64_t(v[2])] + radius[std::int64_t(v[3])] -
                                        branch.norm() - overlap) /
                                   r0});
    sigma += force * normal * branch.transpose();
    ++rows;
  }
  sigma /= lengths.prod();
  const auto expected = observe::stress(sys, p, false);
  MESSAGE(rows << " contacts; p = " << observe::pressure<D>(expected));
  CHECK(rows == observe::fabric(sys, p).contacts);
  CHECK(rows > 0);
  CHECK(worst_geometry < 1e-12);
  CHECK((sigma - expected).norm() <= 1e-12 * expected.norm());
}

TEST_CASE("the steps per cycle chosen for an inertial number give that peak inertial number") {
  const double g = 1e-3, diameter = 1.1e-2, pressure = 28.5, density = 20, target = 1e-3;
  for (auto profile : {boundary::stretch_profile::one_sided, boundary::stretch_profile::symmetric,
                       boundary::stretch_profile::ramp}) {
    const double cycle = cycle_time_for_inertial_number(boundary::peak_rate_factor(profile, g),
                                                        diameter, pressure, density, target);
    const auto stretch = boundary::make_stretch(profile, g, cycle);
    CHECK(stretch.period() == cycle);
    // the largest |dγ/dt| = |2 d ln λ/dt| over one period, by central differences
    const double h = cycle * 1e-6;
    double peak = 0;
    for (int k = 1; k < 2000; ++k) {
      const double t = cycle * k / 2000.0;
      peak = std::max(
          peak, std::abs(2 * (std::log(stretch.stretch(t + h)) - std::log(stretch.stretch(t - h))) /
                         (2 * h)));
    }
    const double inertial = peak * diameter / std::sqrt(pressure / density);
    MESSAGE(std::string(boundary::to_string(profile))
            << ": T = " << cycle << " s, peak I = " << inertial);
    // the rate factor neglects λ in 2λ'/λ: the peak is within the amplitude, relatively
    CHECK(std::abs(inertial - target) <= 3 * g * target);
    const double dt = 1e-5;
    const std::size_t steps = steps_per_cycle_for(cycle, dt, 80);
    CHECK(steps % 80 == 0);
    CHECK(double(steps) * dt >= cycle);
    CHECK(double(steps) * dt < cycle + 80 * dt);
  }
  CHECK_THROWS_WITH_AS(cycle_time_for_inertial_number(1.0, diameter, 0.0, density, target),
                       doctest::Contains("no pressure"), invalid_input);
  CHECK_THROWS_AS(boundary::stretch_profile_named("zigzag"), invalid_input);
}

TEST_CASE("a stretch chosen at run time is the typed stretch, bit for bit") {
  const double g = 0.004, cycle = 0.37;
  const auto one_sided = boundary::make_stretch(boundary::stretch_profile::one_sided, g, cycle);
  const auto symmetric = boundary::make_stretch(boundary::stretch_profile::symmetric, g, cycle);
  const auto ramp = boundary::make_stretch(boundary::stretch_profile::ramp, g, cycle);
  for (int k = 0; k <= 100; ++k) {
    const double t = 1.3 * cycle * k / 100;
    CHECK(one_sided.stretch(t) == boundary::one_sided_cosine{g, 0.5 * cycle}.stretch(t));
    CHECK(symmetric.stretch(t) == boundary::symmetric_sine{g, cycle}.stretch(t));
    CHECK(ramp.stretch(t) == boundary::linear_ramp{g, cycle}.stretch(t));
  }
  CHECK(one_sided.period() == cycle);
}

TEST_CASE("cyclic pure shear that reaches the minimum-image limit stops with the reason and time") {
  // four disks 4 r apart in a box of 8 r: they never touch (λ ≤ 1 + 2g < 2), so the box alone
  // decides. L_y = L_y0/λ, λ = 1 + g (1 − cos(π t/T_half)); the minimum image holds while
  // L_y > 2 r_list, r_list = 2 r + skin (skin r/4): it fails at λ* = L_y0/(2 r_list).
  const double r = 0.01, side = 8 * r, g = 0.45, cycle = 1.0, dt = 1e-3;
  particles<double, 2> p;
  for (double x : {2 * r, 6 * r})
    for (double y : {2 * r, 6 * r}) p.add_with_density(vec<double, 2>{x, y}, r, 20.0);
  using shear = boundary::pure_shear<2, boundary::any_stretch>;
  granum::particle_system sys(
      contact::linear_spring_dashpot<double>(1e4, 0.0),
      boundary::periodic_box<2, shear>(
          shear(testing::cube<2>(side),
                boundary::make_stretch(boundary::stretch_profile::one_sided, g, cycle))),
      neighbor::verlet_list<2>{});
  const double range = 2 * r + 0.25 * r, limit = side / (2 * range);
  const double t_limit = 0.5 * cycle / std::numbers::pi * std::acos(1 - (limit - 1) / g);
  REQUIRE(limit < 1 + 2 * g);
  const auto result = run_cycles(dynamics<>{dt, 1000, 100}, sys, p, 1);
  const std::string message = result.message;
  INFO(message);
  CHECK(result.status == run_status::diverged);
  CHECK(message.find("the run stopped at step " + std::to_string(result.steps + 1)) !=
        std::string::npos);
  REQUIRE(message.find("minimum image became invalid at t = ") != std::string::npos);
  CHECK(message.find("the deformation is too large for this box") != std::string::npos);
  const double t = std::stod(message.substr(message.find("invalid at t = ") + 14));
  // refused at the first step that ends beyond the limit
  CHECK(t >= t_limit);
  CHECK(t < t_limit + dt * (1 + 1e-9));
  CHECK(sys.boundary().lengths()[1] <= 2 * range);
  // the quasi-static driver stops at the strain step that would break it, with the reason
  particles<double, 2> q;
  for (double x : {2 * r, 6 * r})
    for (double y : {2 * r, 6 * r}) q.add_with_density(vec<double, 2>{x, y}, r, 20.0);
  const std::size_t per_cycle = 80;  // the protocol's time: one unit per strain step
  granum::particle_system statics(
      contact::linear_spring_dashpot<double>(1e4, 0.0),
      boundary::periodic_box<2, shear>(
          shear(testing::cube<2>(side), boundary::make_stretch(boundary::stretch_profile::one_sided,
                                                               g, double(per_cycle)))),
      neighbor::verlet_list<2>{});
  const auto aqs = run_cycles(
      quasi_static<minimize::fire>{per_cycle, {}, convergence::relative(1e-10)}, statics, q, 1);
  INFO(aqs.message);
  CHECK(aqs.status == run_status::diverged);
  REQUIRE(aqs.message.find("minimum image became invalid") != std::string::npos);
  const double k = std::stod(aqs.message.substr(aqs.message.find("strain step ") + 12));
  const double k_limit = double(per_cycle) * t_limit / cycle;  // the limit in strain steps
  CHECK(k >= k_limit);
  CHECK(k < k_limit + 1);
}

}  // namespace granum_test_run
