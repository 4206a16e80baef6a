// Exact restart: a cyclic-pure-shear run stopped after k steps, written to a checkpoint file,
// read back into a freshly constructed system and continued ends bit-identical (positions,
// velocities, forces, ledger, box, neighbour list) to the run that was never stopped, for 2D and
// 3D, float and double, across a strain reversal and with another thread count. The reader
// refuses every truncation and every flipped byte; a write that fails at any stage, or a writer
// killed mid-write, leaves the previous checkpoint intact.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <granum/frictional_system.hpp>
#include <granum/io/checkpoint.hpp>

#include "support.hpp"

namespace granum_test_checkpoint {

using namespace granum;
namespace fs = std::filesystem;

namespace {

/// A directory of this process's files, removed at exit.
struct scratch_directory {
  fs::path dir = fs::temp_directory_path() / ("granum-checkpoint-" + std::to_string(::getpid()));
  ~scratch_directory() {
    std::error_code ignored;
    fs::remove_all(dir, ignored);
  }
};
fs::path scratch(const std::string& name) {
  static const scratch_directory directory;
  fs::create_directories(directory.dir);
  return directory.dir / name;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

/// The example's dynamics: linear spring-dashpot, background friction on the peculiar velocity,
/// one-sided cosine pure shear under the affine drive, a sorting Verlet list.
template <class S, int D, class Search = neighbor::verlet_list<D>>
struct shear_scene {
  using protocol = boundary::pure_shear<D, boundary::one_sided_cosine>;
  using system =
      particle_system<contact::linear_spring_dashpot<S>, boundary::periodic_box<D, protocol>,
                      Search, damping::background_friction<S>>;
  int n;
  double dt = 1e-5;
  double half_period_steps;
  double side;

  shear_scene(int lattice, double half_steps)
      : n(lattice), half_period_steps(half_steps), side(lattice * 2 * 5e-3 * 0.98) {}

  particles<S, D> packing() const {
    return testing::lattice_packing<S, D>(n, 5e-3, 0.02, 0.1, 0.05, 0.5, 7);
  }
  system make(int threads) const {
    system_options o;
    o.threads = threads;
    return system(contact::linear_spring_dashpot<S>(S(1e4), S(0.2938)),
                  boundary::periodic_box<D, protocol>(
                      protocol(testing::cube<D>(side), {0.02, half_period_steps * dt})),
                  Search{}, damping::background_friction<S>(S(0.0294)), o);
  }
};

struct run_state {
  std::vector<double> x;
  std::vector<double> v, f;  // as double bits of S (S = double) or widened (S = float: exact)
  std::vector<std::int64_t> ids;
  energy_ledger ledger;
  double time = 0;
  std::size_t builds = 0;
};

template <class System, class Particles>
run_state snapshot(const System& sys, const Particles& p) {
  run_state s;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (int a = 0; a < Particles::dimension; ++a) {
      s.x.push_back(p.positions()[i][a]);
      s.v.push_back(double(p.velocities()[i][a]));
      s.f.push_back(double(p.forces()[i][a]));
    }
  s.ids = p.ids();
  s.ledger = sys.ledger();
  s.time = sys.boundary().time();
  if constexpr (requires { sys.search().rebuild_count(); }) s.builds = sys.search().rebuild_count();
  return s;
}

/// Particles whose position, velocity or force differ in any bit; prints the count.
std::size_t differing(const run_state& a, const run_state& b, int dimension) {
  REQUIRE(a.ids == b.ids);
  std::size_t count = 0;
  for (std::size_t i = 0; i < a.ids.size(); ++i) {
    const std::size_t k = i * std::size_t(dimension);
    count += std::memcmp(&a.x[k], &b.x[k], sizeof(double) * dimension) != 0 ||
             std::memcmp(&a.v[k], &b.v[k], sizeof(double) * dimension) != 0 ||
             std::memcmp(&a.f[k], &b.f[k], sizeof(double) * dimension) != 0;
  }
  return count;
}

/// Runs `total` steps at once and as k steps, checkpoint file, restore into a fresh system
/// (threads_after threads), total − k steps; checks both end in the same bits.
template <class S, int D, class Search = neighbor::verlet_list<D>>
void check_restart(const shear_scene<S, D, Search>& scene, std::size_t total, std::size_t k,
                   int threads_before, int threads_after, bool expect_reversal) {
  CAPTURE(D);
  CAPTURE(sizeof(S));
  CAPTURE(k);
  auto p = scene.packing();
  auto whole = scene.make(threads_before);
  REQUIRE(integrate_steps(velocity_verlet{}, whole, p, scene.dt, total).ok());
  const run_state expected = snapshot(whole, p);

  auto q = scene.packing();
  auto first = scene.make(threads_before);
  REQUIRE(integrate_steps(velocity_verlet{}, first, q, scene.dt, k).ok());
  const double rate_at_checkpoint = first.boundary().strain_rate()[0];
  const std::size_t builds_at_checkpoint = snapshot(first, q).builds;
  io::checkpoint c;
  io::save_system(c, first, q);
  c.put_value<std::uint64_t>("run.step", k);
  c.put_value<double>("run.origin", 0.0);
  const fs::path file = scratch("restart.bin");
  c.save(file.string());

  const auto back = io::checkpoint::load(file.string());
  auto resumed = scene.make(threads_after);
  typename shear_scene<S, D, Search>::system::particles_type r;
  io::restore_system(back, resumed, r);
  step_clock clock{back.value<double>("run.origin"), scene.dt,
                   back.value<std::uint64_t>("run.step")};
  REQUIRE(continue_steps(velocity_verlet{}, resumed, r, clock, total - k).ok());
  const run_state got = snapshot(resumed, r);
  CHECK(resumed.threads_for(r.size()) == threads_after);  // the threads did engage

  const std::size_t differ = differing(expected, got, D);
  MESSAGE(D << "D, " << sizeof(S) * 8 << "-bit, " << total << " steps, checkpoint at " << k
            << ", threads " << threads_before << " -> " << threads_after << ": " << differ << " of "
            << expected.ids.size() << " particles differ in any bit; list builds "
            << builds_at_checkpoint << " at the checkpoint, " << got.builds << " at the end");
  CHECK(differ == 0);
  CHECK(std::memcmp(&expected.ledger, &got.ledger, sizeof(energy_ledger)) == 0);
  CHECK(std::memcmp(&expected.time, &got.time, sizeof(double)) == 0);
  CHECK(expected.builds == got.builds);
  CHECK(expected.ledger.dissipated_dashpot > 0);
  CHECK(expected.ledger.dissipated_background > 0);
  if constexpr (std::same_as<Search, neighbor::verlet_list<D>>) {
    CHECK(got.builds > builds_at_checkpoint);  // the resumed part rebuilt its list
  }
  if (expect_reversal) {
    CHECK(rate_at_checkpoint > 0);
    CHECK(resumed.boundary().strain_rate()[0] < 0);
  }
}

}  // namespace

TEST_CASE("a run restored from a checkpoint file ends bit-identical to the uninterrupted run") {
  // reversal of the one-sided cosine at step 200; checkpoints before, at and after it
  const shear_scene<double, 2> scene(12, 200);
  for (std::size_t k : {1u, 150u, 200u, 333u}) check_restart(scene, 400, k, 1, 1, k < 200);
}

namespace {
/// A frictional run: every particle's position, velocity, angular velocity, force and torque,
/// the whole ledger and the walls' forces as bits.
template <class System, class P>
std::vector<double> frictional_bits(const System& sys, const P& p) {
  std::vector<double> out;
  constexpr int D = System::dimension;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (int a = 0; a < D; ++a) {
      out.push_back(p.positions()[i][a]);
      out.push_back(p.velocities()[i][a]);
      out.push_back(p.forces()[i][a]);
    }
    if constexpr (D == 2) {
      out.push_back(p.angular_velocities()[i]);
      out.push_back(p.torques()[i]);
    } else {
      for (int a = 0; a < 3; ++a) {
        out.push_back(p.angular_velocities()[i][a]);
        out.push_back(p.torques()[i][a]);
      }
    }
  }
  const auto& l = sys.ledger();
  out.insert(out.end(), {l.dissipated_dashpot, l.dissipated_background, l.dissipated_friction,
                         l.work, l.work_box, l.work_walls, l.work_body});
  for (const auto& f : sys.wall_forces())
    for (int a = 0; a < D; ++a) out.push_back(f[a]);
  return out;
}

/// make() builds the system, packing() the particles; `total` steps at once against k steps,
/// a checkpoint file, a fresh system and total − k steps.
template <class Make, class Packing>
void check_frictional_restart(const Make& make, const Packing& packing, double dt,
                              std::size_t total, std::size_t k, const char* what) {
  auto p = packing();
  auto whole = make();
  REQUIRE(integrate_steps(velocity_verlet{}, whole, p, dt, total).ok());
  const auto expected = frictional_bits(whole, p);
  auto q = packing();
  auto first = make();
  REQUIRE(integrate_steps(velocity_verlet{}, first, q, dt, k).ok());
  const std::size_t builds_at_checkpoint = first.search().rebuild_count();
  io::checkpoint c;
  io::save_system(c, first, q);
  const fs::path file = scratch("frictional.bin");
  c.save(file.string());
  const auto back = io::checkpoint::load(file.string());
  auto resumed = make();
  decltype(q) r;
  io::restore_system(back, resumed, r);
  step_clock clock{0.0, dt, k};
  REQUIRE(continue_steps(velocity_verlet{}, resumed, r, clock, total - k).ok());
  const auto got = frictional_bits(resumed, r);
  REQUIRE(p.ids() == r.ids());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < expected.size(); ++i)
    differ += std::memcmp(&expected[i], &got[i], sizeof(double)) != 0;
  MESSAGE(std::string(what) << ", checkpoint at " << k << " of " << total << ": " << differ
                            << " of " << expected.size() << " numbers differ in any bit; list builds "
                            << builds_at_checkpoint << " at the checkpoint, "
                            << resumed.search().rebuild_count() << " at the end; friction dissipated "
                            << resumed.ledger().dissipated_friction << " J");
  CHECK(differ == 0);
  CHECK(resumed.search().rebuild_count() == whole.search().rebuild_count());
  CHECK(resumed.search().rebuild_count() > builds_at_checkpoint);  // histories carried after it
  CHECK(resumed.ledger().dissipated_friction > 0);
}
}  // namespace

TEST_CASE_TEMPLATE("a frictional run restored from a checkpoint ends bit-identical: a sheared "
                   "packing with rolling resistance, and spheres settling on walls",
                   T, std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const int n = D == 2 ? 10 : 5;
  const double r0 = 5e-3, dt = D == 2 ? 1e-5 : 2e-6;  // the tangential limit of light spheres
  using protocol = boundary::pure_shear<D, boundary::one_sided_cosine>;
  const double side = n * 2 * r0 * 0.98;
  auto sheared = [&] {
    return frictional_system(
        contact::linear_spring_dashpot<double>(1e4, 0.2938),
        contact::linear_coulomb_friction<double>(2.0 / 7.0 * 1e4, 0.2938, 0.5),
        boundary::periodic_box<D, protocol>(protocol(testing::cube<D>(side), {0.05, 150 * dt})),
        neighbor::verlet_list<D>{}, damping::background_friction<double>(0.0294),
        boundary::no_body_force{}, {}, dashpot_velocity::full,
        contact::rolling_resistance<double>(1e3, 0.01, 0.1));
  };
  auto lattice = [&] {
    return rotating_particles<double, D>::from(
        testing::lattice_packing<double, D>(n, r0, 0.02, 0.1, 0.05, 0.5, 7));
  };
  for (std::size_t k : {1u, 130u, 200u}) check_frictional_restart(sheared, lattice, dt, 300, k, "sheared");
  // particles dropped onto a floor and against a side wall under gravity
  const double height = 0.2;
  auto walled = [&] {
    return frictional_system(
        contact::linear_spring_dashpot<double>(1e4, 0.2938),
        contact::mindlin_coulomb_friction<double>(1e6, 0.1, 0.5),
        boundary::periodic_box<D>(boundary::fixed_shape<D>{vec<double, D>::Constant(height)}),
        neighbor::verlet_list<D>{}, damping::no_background_friction{},
        boundary::gravity<D>(-9.81 * vec<double, D>::Unit(1)),
        {boundary::flat_wall<D>(vec<double, D>::Unit(1), 0.01),
         boundary::flat_wall<D>(vec<double, D>::Unit(0), 0.01)});
  };
  auto drop = [&] {
    rotating_particles<double, D> p;
    for (int i = 0; i < 4; ++i) {
      vec<double, D> x = vec<double, D>::Constant(0.05);
      x[0] = 0.0149 + 0.0101 * i;
      x[1] = 0.0149 + 0.002 * i;
      p.add_with_density(x, r0, 20.0, vec<double, D>::Zero(),
                         rotating_particles<double, D>::zero_angular());
    }
    return p;
  };
  check_frictional_restart(walled, drop, dt, 3000, 1700, "walls and gravity");
}

TEST_CASE("exact restart in 3D and in float, and with the all-pairs search") {
  check_restart(shear_scene<float, 2>(12, 100), 180, 80, 1, 1, true);
  check_restart(shear_scene<double, 3>(6, 100), 200, 70, 1, 1, true);
  check_restart(shear_scene<float, 3>(6, 100), 200, 130, 1, 1, false);
  check_restart(shear_scene<double, 2, neighbor::all_pairs>(6, 100), 200, 90, 1, 1, true);
}

TEST_CASE("exact restart across a strain reversal with 2 threads where threads engage") {
  // 48² = 2304 disks: two threads of the step (min_particles_per_thread = 1000); the first part
  // runs on one thread and the resumed part on two
  check_restart(shear_scene<double, 2>(48, 60), 100, 40, 1, 2, true);
}

TEST_CASE("resuming through integrate_steps instead of continue_steps changes the result") {
  // why continue_steps exists: integrate_steps prepares again (forces from the end-of-step
  // velocities) and times its steps from the box's time, both of which change the bits
  const shear_scene<double, 2> scene(12, 200);
  auto p = scene.packing();
  auto whole = scene.make(1);
  REQUIRE(integrate_steps(velocity_verlet{}, whole, p, scene.dt, 300).ok());
  auto q = scene.packing();
  auto first = scene.make(1);
  REQUIRE(integrate_steps(velocity_verlet{}, first, q, scene.dt, 150).ok());
  io::checkpoint c;
  io::save_system(c, first, q);
  std::stringstream bytes;
  c.write(bytes);
  auto naive = scene.make(1);
  decltype(q) r;
  io::restore_system(io::checkpoint::read(bytes), naive, r);
  REQUIRE(integrate_steps(velocity_verlet{}, naive, r, scene.dt, 150).ok());
  const std::size_t differ = differing(snapshot(whole, p), snapshot(naive, r), 2);
  MESSAGE("integrate_steps after a restore: " << differ << " of " << p.size()
                                              << " particles differ");
  CHECK(differ > 0);
}

TEST_CASE("the system's state reads and restores as a value") {
  const shear_scene<double, 2> scene(8, 50);
  auto p = scene.packing();
  auto sys = scene.make(1);
  REQUIRE(integrate_steps(velocity_verlet{}, sys, p, scene.dt, 80).ok());
  const auto s = sys.state();
  CHECK(s.prepared_for == p.size());
  CHECK(s.box.time == sys.boundary().time());
  CHECK(s.search.first.size() == sys.pairs().size());
  CHECK(s.ledger.work == sys.ledger().work);

  auto other = scene.make(1);
  other.restore(s, p);
  const auto t = other.state();
  CHECK(t.box.lengths == s.box.lengths);
  CHECK(same_bits(t.search.first, s.search.first));
  CHECK(same_bits(t.search.second, s.search.second));
  CHECK(t.search.reference == s.search.reference);
  CHECK(std::memcmp(&t.ledger, &s.ledger, sizeof(energy_ledger)) == 0);

  SUBCASE("a box whose protocol differs is refused, and nothing changes") {
    using protocol = shear_scene<double, 2>::protocol;
    auto amplitude =
        shear_scene<double, 2>::system(contact::linear_spring_dashpot<double>(1e4, 0.2938),
                                       boundary::periodic_box<2, protocol>(protocol(
                                           testing::cube<2>(scene.side), {0.03, 50 * scene.dt})),
                                       {}, damping::background_friction<double>(0.0294));
    CHECK_THROWS_WITH_AS(amplitude.restore(s, p), doctest::Contains("protocol differs"),
                         invalid_input);
    CHECK(amplitude.boundary().time() == 0);
  }
  SUBCASE("a list state for other particles is refused and leaves the box as it was") {
    auto fresh = scene.make(1);
    auto state = s;
    state.search.reference.pop_back();
    CHECK_THROWS_WITH_AS(fresh.restore(state, p), doctest::Contains("neighbour list state"),
                         invalid_input);
    CHECK(fresh.boundary().time() == 0);
  }
  SUBCASE("a non-finite ledger is refused") {
    auto state = s;
    state.ledger.work = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_AS(other.restore(state, p), invalid_input);
  }
}

namespace {

/// A small valid checkpoint: 2D, 16 disks after a few steps, and a driver's sections.
std::string small_checkpoint() {
  const shear_scene<double, 2> scene(4, 50);
  auto p = scene.packing();
  auto sys = scene.make(1);
  REQUIRE(integrate_steps(velocity_verlet{}, sys, p, scene.dt, 20).ok());
  io::checkpoint c;
  io::save_system(c, sys, p);
  c.put_parameters("run.parameters", {{"cycles", "2"}, {"seed", "7"}});
  c.put_text("run.random", "mt19937_64 state as text");
  std::ostringstream out;
  c.write(out);
  return out.str();
}

io::checkpoint parse(const std::string& bytes) {
  std::istringstream in(bytes);
  return io::checkpoint::read(in, "test");
}

}  // namespace

TEST_CASE("a checkpoint truncated at every byte offset is refused") {
  const std::string bytes = small_checkpoint();
  REQUIRE_NOTHROW(parse(bytes));
  std::size_t refused = 0, named = 0;
  for (std::size_t length = 0; length < bytes.size(); ++length) {
    try {
      parse(bytes.substr(0, length));
    } catch (const invalid_input& e) {
      ++refused;
      named += std::string(e.what()).find("truncated") != std::string::npos;
    }
  }
  MESSAGE(bytes.size() << "-byte checkpoint: " << refused << " truncations refused, " << named
                       << " of them as truncated");
  CHECK(refused == bytes.size());
  CHECK(named == bytes.size());
}

TEST_CASE("a checkpoint with any one byte changed is refused") {
  const std::string bytes = small_checkpoint();
  for (unsigned char mask : {0xFFu, 0x01u}) {
    std::size_t refused = 0;
    for (std::size_t at = 0; at < bytes.size(); ++at) {
      std::string bad = bytes;
      bad[at] = char(bad[at] ^ mask);
      try {
        parse(bad);
      } catch (const invalid_input&) {
        ++refused;
      }
    }
    CAPTURE(int(mask));
    CHECK(refused == bytes.size());
  }
  std::string longer = bytes + '\0';
  CHECK_THROWS_WITH_AS(parse(longer), doctest::Contains("after the payload"), invalid_input);
}

namespace {
/// bytes with the header field at `offset` (4 bytes) set to value and the header CRC redone.
std::string with_header_field(std::string bytes, std::size_t offset, std::uint32_t value) {
  for (int k = 0; k < 4; ++k) bytes[offset + k] = char((value >> (8 * k)) & 0xFF);
  const std::uint32_t crc = io::crc32(reinterpret_cast<const unsigned char*>(bytes.data()), 28);
  for (int k = 0; k < 4; ++k) bytes[28 + k] = char((crc >> (8 * k)) & 0xFF);
  return bytes;
}
}  // namespace

TEST_CASE("the checkpoint reader names what it refuses") {
  const std::string bytes = small_checkpoint();
  CHECK(io::crc32(reinterpret_cast<const unsigned char*>("123456789"), 9) == 0xCBF43926u);
  CHECK_THROWS_WITH_AS(parse("a,b\n1,2\n"), doctest::Contains("not a granum checkpoint"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(parse(with_header_field(bytes, 8, 2)), doctest::Contains("format version 2"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(parse(with_header_field(bytes, 12, 1000000)),
                       doctest::Contains("more than the limit"), invalid_input);
  // a header that claims 4 GiB of payload: refused as truncated without allocating it
  {
    std::string huge = with_header_field(bytes, 16, 0);
    huge = with_header_field(huge, 20, 1);
    CHECK_THROWS_WITH_AS(parse(huge), doctest::Contains("truncated"), invalid_input);
    io::checkpoint_limits small;
    small.max_payload_bytes = 1 << 20;
    std::istringstream in(huge);
    CHECK_THROWS_WITH_AS(io::checkpoint::read(in, "test", small),
                         doctest::Contains("more than the limit"), invalid_input);
  }
  const auto c = parse(bytes);
  CHECK(c.text("run.random") == "mt19937_64 state as text");
  CHECK_THROWS_WITH_AS(c.text("run.missing"), doctest::Contains("no section 'run.missing'"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(c.array<double>("run.random"),
                       doctest::Contains("is text, expected float64"), invalid_input);
  CHECK_THROWS_WITH_AS(c.array<double>("system.ledger", 4), doctest::Contains("expected 4"),
                       invalid_input);

  const shear_scene<double, 2> scene(4, 50);
  SUBCASE("too many particles for the limit") {
    auto sys = scene.make(1);
    particles<double, 2> p;
    io::checkpoint_limits limits;
    limits.max_particles = 10;
    CHECK_THROWS_WITH_AS(io::restore_system(c, sys, p, "system", limits),
                         doctest::Contains("limit 10"), invalid_input);
  }
  SUBCASE("another law, scalar type or dimension: the first conflicting parameter is named") {
    particles<double, 2> p;
    auto stiffer =
        shear_scene<double, 2>::system(contact::linear_spring_dashpot<double>(2e4, 0.2938),
                                       boundary::periodic_box<2, shear_scene<double, 2>::protocol>(
                                           {testing::cube<2>(scene.side), {0.02, 50 * scene.dt}}),
                                       {}, damping::background_friction<double>(0.0294));
    CHECK_THROWS_WITH_AS(io::restore_system(c, stiffer, p),
                         doctest::Contains("system parameter 'law.normal_stiffness' is '10000'"),
                         invalid_input);
    auto single = shear_scene<float, 2>(6, 50).make(1);
    particles<float, 2> pf;
    CHECK_THROWS_WITH_AS(io::restore_system(c, single, pf),
                         doctest::Contains("system parameter 'scalar'"), invalid_input);
    auto solid = shear_scene<double, 3>(3, 50).make(1);
    particles<double, 3> p3;
    CHECK_THROWS_WITH_AS(io::restore_system(c, solid, p3),
                         doctest::Contains("system parameter 'dimension'"), invalid_input);
  }
  SUBCASE("non-finite or impossible values") {
    auto replaced = [&](const std::string& name, auto values) {
      io::checkpoint out;
      for (const auto& section : c.names()) {
        if (section == name) {
          out.put_array(section, values);
        } else {
          out.put_section(section, c.type_of(section), c.data(section));
        }
      }
      return out;
    };
    auto sys = scene.make(1);
    particles<double, 2> p;
    auto x = c.array<double>("system.particles.positions");
    x[5] = std::numeric_limits<double>::infinity();
    CHECK_THROWS_WITH_AS(io::restore_system(replaced("system.particles.positions", x), sys, p),
                         doctest::Contains("holds a non-finite value at 5"), invalid_input);
    x[5] = 3 * scene.side;
    CHECK_THROWS_WITH_AS(io::restore_system(replaced("system.particles.positions", x), sys, p),
                         doctest::Contains("more than a box length outside"), invalid_input);
    auto radii = c.array<double>("system.particles.radii");
    radii[3] = -1;
    CHECK_THROWS_WITH_AS(io::restore_system(replaced("system.particles.radii", radii), sys, p),
                         doctest::Contains("radius"), invalid_input);
    auto first = c.array<std::uint32_t>("system.list.first");
    REQUIRE(!first.empty());
    first.back() = 1000;
    CHECK_THROWS_WITH_AS(io::restore_system(replaced("system.list.first", first), sys, p),
                         doctest::Contains("is not i < j"), invalid_input);
    auto box = c.array<double>("system.box");
    box[0] = std::numeric_limits<double>::quiet_NaN();
    CHECK_THROWS_WITH_AS(io::restore_system(replaced("system.box", box), sys, p),
                         doctest::Contains("box time"), invalid_input);
    CHECK(p.empty());  // nothing was restored
    CHECK(sys.boundary().time() == 0);
  }
}

TEST_CASE("check_parameters names the first conflicting parameter") {
  const io::parameter_list saved{{"particles", "1000"}, {"cycles", "2"}, {"threads", "1"}};
  CHECK_NOTHROW(io::check_parameters(
      saved, {{"particles", "1000"}, {"cycles", "3"}, {"threads", "2"}}, {"cycles", "threads"}));
  CHECK_THROWS_WITH_AS(
      io::check_parameters(saved, {{"particles", "2000"}, {"cycles", "3"}, {"threads", "1"}}),
      doctest::Contains("'particles' is '1000' in the checkpoint but '2000' here"), invalid_input);
  CHECK_THROWS_WITH_AS(io::check_parameters(saved, {{"particles", "1000"}, {"threads", "1"}}),
                       doctest::Contains("'cycles' is '2' in the checkpoint but not given here"),
                       invalid_input);
  CHECK_THROWS_WITH_AS(
      io::check_parameters(saved, {{"particles", "1000"}, {"cycles", "2"}, {"seed", "1"}},
                           {"threads"}),
      doctest::Contains("'seed' is '1' here but missing from the checkpoint"), invalid_input);
  // a parameter added since the checkpoint was written resumes at its default, and only there
  const io::parameter_list defaults{{"seed", "1"}, {"threads", "1"}};
  CHECK_NOTHROW(io::check_parameters(
      saved, {{"particles", "1000"}, {"cycles", "2"}, {"seed", "1"}}, {"threads"}, "flag", defaults));
  CHECK_THROWS_WITH_AS(
      io::check_parameters(saved, {{"particles", "1000"}, {"cycles", "2"}, {"seed", "2"}},
                           {"threads"}, "flag", defaults),
      doctest::Contains("flag 'seed' is '2' here but missing from the checkpoint"), invalid_input);
  // path-valued parameters compare as the files they name from the current directory
  const std::string here = fs::current_path().string();
  const io::parameter_list with_path{{"input", "runs/p.csv"}};
  CHECK_NOTHROW(io::check_parameters(with_path, {{"input", here + "/runs/./p.csv"}}, {}, "flag",
                                     {}, {"input"}));
  CHECK_NOTHROW(io::check_parameters(with_path, {{"input", "other/../runs/p.csv"}}, {}, "flag",
                                     {}, {"input"}));
  CHECK_THROWS_WITH_AS(io::check_parameters(with_path, {{"input", "runs/q.csv"}}, {}, "flag", {},
                                            {"input"}),
                       doctest::Contains("'input' is 'runs/p.csv' in the checkpoint"),
                       invalid_input);
  CHECK_THROWS_AS(io::check_parameters(with_path, {{"input", here + "/runs/p.csv"}}),
                  invalid_input);  // not named a path: text
}

namespace {
std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
io::checkpoint labelled(const std::string& label, std::size_t filler) {
  io::checkpoint c;
  c.put_text("label", label);
  c.put_array<double>("filler", std::vector<double>(filler, label.size() * 1.5));
  return c;
}
}  // namespace

TEST_CASE("a checkpoint write that fails at any stage leaves the previous checkpoint intact") {
  const fs::path path = scratch("atomic.bin");
  labelled("previous", 1000).save(path.string());
  const std::string previous = file_bytes(path);
  struct injected {};
  for (auto stage : {io::write_stage::opened, io::write_stage::half_written,
                     io::write_stage::written, io::write_stage::synced}) {
    CAPTURE(int(stage));
    CHECK_THROWS_AS(labelled("next", 2000)
                        .save(path.string(),
                              [&](io::write_stage s) {
                                if (s == stage) throw injected{};
                              }),
                    injected);
    CHECK(file_bytes(path) == previous);
    CHECK(io::checkpoint::load(path.string()).text("label") == "previous");
    CHECK(!fs::exists(path.string() + ".partial"));
  }
  labelled("next", 2000).save(path.string());
  CHECK(io::checkpoint::load(path.string()).text("label") == "next");
  CHECK_THROWS_AS(labelled("next", 10).save((scratch("none") / "sub" / "c.bin").string()),
                  run_error);
}

TEST_CASE("a writer killed mid-write leaves a complete checkpoint, the previous or the new") {
  const fs::path path = scratch("killed.bin");
  const io::checkpoint a = labelled("a", 1 << 17), b = labelled("bb", 1 << 17);  // 1 MiB each
  a.save(path.string());
  std::size_t mid_write = 0;
  for (int round = 0; round < 6; ++round) {
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
      try {
        for (int k = 0;; ++k) (k % 2 ? a : b).save(path.string());
      } catch (...) {
        ::_exit(1);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20 + 15 * round));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    REQUIRE(WIFSIGNALED(status));
    mid_write += fs::exists(path.string() + ".partial");
    const auto label = io::checkpoint::load(path.string()).text("label");
    CHECK((label == "a" || label == "bb"));
  }
  MESSAGE("killed 6 writers, " << mid_write << " of them with a partial file beside the target");
}

TEST_CASE("a checkpoint written by another compiler's build restores (the committed fuzz seed)") {
  // tests/fuzz/fuzz_checkpoint.cpp wrote it with Clang, without OpenMP: 25 disks after 30 steps
  using protocol = boundary::pure_shear<2, boundary::one_sided_cosine>;
  const double side = 5 * (2 * 5e-3 * 0.98);
  particle_system sys(
      contact::linear_spring_dashpot<double>(1e4, 0.2938),
      boundary::periodic_box<2, protocol>(protocol(testing::cube<2>(side), {0.02, 100 * 1e-5})),
      neighbor::verlet_list<2>{}, damping::background_friction<double>(0.0294));
  particles<double, 2> p;
  const auto c = io::checkpoint::load(std::string(GRANUM_TEST_DATA_DIR) +
                                      "/../fuzz/corpus/checkpoint/2d_double_run.bin");
  io::restore_system(c, sys, p);
  CHECK(p.size() == 25);
  CHECK(c.value<std::uint64_t>("run.step") == 30);
  CHECK(sys.boundary().time() == doctest::Approx(30 * 1e-5).epsilon(1e-12));
  CHECK(sys.pairs().size() > 0);
  // and the run continues from it: the dashpots and background friction keep dissipating
  const energy_ledger before = sys.ledger();
  CHECK(before.dissipated_dashpot > 0);
  step_clock clock{c.value<double>("run.origin"), 1e-5, c.value<std::uint64_t>("run.step")};
  REQUIRE(continue_steps(velocity_verlet{}, sys, p, clock, 10).ok());
  CHECK(sys.ledger().dissipated_dashpot > before.dissipated_dashpot);
  CHECK(sys.ledger().dissipated_background > before.dissipated_background);
}

}  // namespace granum_test_checkpoint
