// libFuzzer target of the checkpoint reader: any bytes are either refused with an invalid_input
// that names the source, or accepted as a checkpoint that writes back to the same bytes; an
// accepted checkpoint either restores into a 2D double and a 3D float system (the scenes the
// seeds were written from) or is refused with an invalid_input. Each input is tried as it is and
// with its checksums and payload size made to match, so that mutations reach the section parser
// and the restore's checks instead of stopping at the checksum. Anything else (a crash, a
// sanitizer finding, another exception, a hang, unbounded memory) is a finding.
//
// GRANUM_FUZZ_WRITE_SEEDS=DIR fuzz_checkpoint writes the seed corpus (tests/fuzz/corpus/checkpoint)
// into DIR and exits.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

#include <granum/contact/linear_spring_dashpot.hpp>
#include <granum/integrate/integrate.hpp>
#include <granum/integrate/velocity_verlet.hpp>
#include <granum/io/checkpoint.hpp>

namespace {

namespace io = granum::io;

[[noreturn]] void finding(const char* what, const char* detail) {
  std::fprintf(stderr, "checkpoint reader finding: %s: %s\n", what, detail);
  std::abort();
}

/// The seeds' scene: n^D particles on a jittered lattice, sheared, with a Verlet list.
template <class S, int D>
struct scene {
  using protocol = granum::boundary::pure_shear<D, granum::boundary::one_sided_cosine>;
  using system = granum::particle_system<
      granum::contact::linear_spring_dashpot<S>, granum::boundary::periodic_box<D, protocol>,
      granum::neighbor::verlet_list<D>, granum::damping::background_friction<S>>;
  static constexpr int n = D == 2 ? 5 : 4;
  static constexpr double radius = 5e-3, spacing = 2 * radius * 0.98;

  static system make() {
    return system(granum::contact::linear_spring_dashpot<S>(S(1e4), S(0.2938)),
                  granum::boundary::periodic_box<D, protocol>(
                      protocol(granum::vec<double, D>::Constant(n * spacing), {0.02, 100 * 1e-5})),
                  {}, granum::damping::background_friction<S>(S(0.0294)));
  }
  static granum::particles<S, D> packing() {
    granum::particles<S, D> p;
    std::uint64_t state = 12345;
    auto uniform = [&] {  // in [-1, 1)
      state = state * 6364136223846793005u + 1442695040888963407u;
      return double(state >> 11) / double(std::uint64_t(1) << 52) - 1.0;
    };
    int count = 1;
    for (int a = 0; a < D; ++a) count *= n;
    for (int k = 0; k < count; ++k) {
      granum::vec<double, D> x;
      granum::vec<S, D> v;
      int rest = k;
      for (int a = 0; a < D; ++a, rest /= n) {
        x[a] = (rest % n + 0.5) * spacing + 0.05 * radius * uniform();
        v[a] = S(0.3 * uniform());
      }
      p.add_with_density(x, S(radius * (1 + 0.05 * uniform())), S(20), v);
    }
    return p;
  }
  /// A checkpoint of the scene after `steps` steps (0: never prepared).
  static io::checkpoint after(std::size_t steps) {
    auto sys = make();
    auto p = packing();
    if (steps > 0 && !granum::integrate_steps(granum::velocity_verlet{}, sys, p, 1e-5, steps).ok())
      finding("the seed scene does not run", "");
    io::checkpoint c;
    io::save_system(c, sys, p);
    return c;
  }
};

void write_seeds(const std::string& dir) {
  auto save = [&](const io::checkpoint& c, const char* name) {
    std::ofstream out(dir + "/" + name, std::ios::binary);
    c.write(out);
  };
  auto run = scene<double, 2>::after(30);
  run.put_parameters("run.parameters", {{"cycles", "2"}, {"threads", "1"}, {"seed", "7"}});
  run.put_value<std::uint64_t>("run.step", 30);
  run.put_value<double>("run.origin", 0.0);
  run.put_strings("outputs.paths", {"run/trace.csv", "run/cycles.csv"});
  run.put_array<std::uint64_t>("outputs.bytes", {4096, 120});
  run.put_text("run.random", "mt19937_64 1 2 3");
  auto must_restore = [](const io::checkpoint& c, auto scene_type) {
    using sc = decltype(scene_type);
    auto sys = sc::make();
    typename sc::system::particles_type p;
    io::restore_system(c, sys, p);  // a refused seed ends the program here
  };
  must_restore(run, scene<double, 2>{});
  save(run, "2d_double_run.bin");
  const auto solid = scene<float, 3>::after(12), unprepared = scene<double, 2>::after(0);
  must_restore(solid, scene<float, 3>{});
  must_restore(unprepared, scene<double, 2>{});
  save(solid, "3d_float.bin");
  save(unprepared, "2d_never_prepared.bin");
  io::checkpoint driver;
  driver.put_bytes("driver.bytes", "\x01\x02\x03", 3);
  driver.put_array<std::int8_t>("driver.int8", {-1, 2});
  driver.put_array<std::uint32_t>("driver.uint32", {7});
  driver.put_array<std::int64_t>("driver.int64", {-9});
  driver.put_array<float>("driver.float32", {1.5f});
  save(driver, "driver_sections.bin");
}

template <class S, int D>
void restore_and_check(const io::checkpoint& c) {
  io::checkpoint_limits limits;
  limits.max_particles = 4096;
  auto sys = scene<S, D>::make();
  typename scene<S, D>::system::particles_type p;
  try {
    io::restore_system(c, sys, p, "system", limits);
  } catch (const granum::invalid_input& e) {
    if (std::string_view(e.what()).substr(0, 6) != "fuzz: ")
      finding("a refusal does not start with the source's name", e.what());
    return;
  }
  // the restored pair table and state are used as a step would use them
  (void)sys.potential_energy(p);
  (void)sys.max_relative_overlap(p);
  if (sys.state().search.first.size() != sys.pairs().size())
    finding("the restored pair table is not the saved one", "");
}

void read_and_check(std::string_view bytes) {
  io::checkpoint_limits limits;
  limits.max_payload_bytes = 1 << 20;
  limits.max_sections = 256;
  io::checkpoint c;
  try {
    std::istringstream in{std::string(bytes)};
    c = io::checkpoint::read(in, "fuzz", limits);
  } catch (const granum::invalid_input& e) {
    if (std::string_view(e.what()).substr(0, 6) != "fuzz: ")
      finding("a refusal does not start with the source's name", e.what());
    return;
  }
  std::ostringstream out;
  c.write(out);
  if (out.str() != bytes) finding("an accepted checkpoint does not write back to its bytes", "");
  restore_and_check<double, 2>(c);
  restore_and_check<float, 3>(c);
}

void put_u32(std::string& s, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) s[at + k] = char((v >> (8 * k)) & 0xFF);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = std::getenv("GRANUM_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  read_and_check(bytes);
  if (size >= io::checkpoint::header_size) {
    std::string fixed(bytes);
    const std::uint64_t payload = size - io::checkpoint::header_size;
    put_u32(fixed, 16, std::uint32_t(payload));
    put_u32(fixed, 20, std::uint32_t(payload >> 32));
    const auto* u = reinterpret_cast<const unsigned char*>(fixed.data());
    put_u32(fixed, 24, io::crc32(u + io::checkpoint::header_size, payload));
    put_u32(fixed, 28, io::crc32(u, 28));
    if (fixed != bytes) read_and_check(fixed);
  }
  return 0;
}
