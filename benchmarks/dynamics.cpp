// Cost of the dynamics for the seed scene (SPEC §1): soft disks at φ = 0.85, linear
// spring-dashpot, background friction, Verlet list, velocity Verlet in a pure-shear box.
//
//   forces/...        one force evaluation (particle_system::compute_forces) per law, scalar,
//                     dimension, energy tracking and background friction: what each path costs
//                     and that a path pays nothing for what it does not use (undamped<Law>, no
//                     background friction, energy tracking off)
//   forces_skin       one force evaluation with the list's skin at 5 … 25 % of r_max: the
//                     cost of the list's non-touching pairs
//   list_build        one Verlet-list build (cells, sort, pair table)
//   step              one velocity Verlet step with the box deforming, N = 1e3 … 1e6 (tiles of a
//                     relaxed packing), 1 and 2 threads: cost per particle-step and its scaling;
//                     simd:0 rows run the compiler's pair loop in place of the explicit AVX2 one
//   step_speedup      two threads against one on one system, in alternating batches of steps
//                     in one process, so that both see the same load from the machine's other
//                     work: per-step time of each one's fastest batch and the ratios
//   observers         one sample of the seed program's observers on the seed scene: stress,
//                     fabric (with rattlers), energies, and the three together (a trace row)
//   region_sync       one parallel region of two threads with two barriers and no work, the
//                     synchronisation a step pays: granum's thread team (team:1) against an
//                     OpenMP region (team:0, the runtime the step ran on before)
//   reference_step    the same work as step (deforming box with affine remap, the same list and
//                     skin, background friction, energy flows when granum's are on) as a plain
//                     hand-written loop over raw arrays: the yardstick for the abstraction's cost
//
// Rates are particle-steps per second of wall time (items_per_second with UseRealTime). Compare
// within one run: the ratio of step to reference_step is the cost of the abstraction.

#include <benchmark/benchmark.h>

#include <granum/granum.hpp>
#include <granum/prepare/random_packing.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <vector>

namespace {
using namespace granum;

/// The seed's law: Table 1 in 2D; in 3D the spring and dashpot that give the lightest pair of
/// spheres (ρ = 20 kg/m³, r = 3.7 mm) the 2D law's contact time 6.53e-4 s and restitution 0.8, as
/// cyclic_pure_shear does (Table 1 on spheres that light would be overdamped and unstable at the
/// seed's Δt).
template <class S, int D>
auto seed_law() {
  if constexpr (D == 2) {
    return contact::linear_spring_dashpot<S>(S(1e4), S(0.2938));
  } else {
    const double m = 20.0 * ball_volume<3>(3.7e-3);
    const auto c = contact::parameters_from_collision(6.53e-4, 0.8, contact::reduced_mass(m, m));
    return contact::linear_spring_dashpot<S>(S(c.stiffness), S(c.damping));
  }
}

/// A relaxed packing of the seed's distribution: 1000 disks (2D) or 400 spheres (3D), prepared
/// once, tiled k^D times for larger N.
template <class S, int D>
const prepare::packing<S, D>& base_packing() {
  static const prepare::packing<S, D> pk = [] {
    prepare::packing_options o;
    o.particles = D == 2 ? 1000 : 400;
    o.packing_fraction = D == 2 ? 0.85 : 0.68;
    o.seed = 7;
    return prepare::random_packing<S, D>(o, seed_law<S, D>());
  }();
  return pk;
}

template <class S, int D>
prepare::packing<S, D> tiled(int k) {
  const auto& base = base_packing<S, D>();
  prepare::packing<S, D> out;
  out.box_lengths = base.box_lengths * double(k);
  int tiles = 1;
  for (int a = 0; a < D; ++a) tiles *= k;
  out.particles.reserve(base.particles.size() * std::size_t(tiles));
  for (int t = 0; t < tiles; ++t) {
    vec<double, D> offset;
    for (int a = 0, r = t; a < D; ++a, r /= k) offset[a] = double(r % k) * base.box_lengths[a];
    const auto& p = base.particles;
    for (std::size_t i = 0; i < p.size(); ++i)
      out.particles.add(p.positions()[i] + offset, p.radii()[i], p.masses()[i], p.velocities()[i]);
  }
  return out;
}

/// Tiles per axis for about n particles.
template <int D>
int tiles_for(std::int64_t n) {
  const double per = D == 2 ? 1000.0 : 400.0;
  return std::max(1, int(std::lround(std::pow(double(n) / per, 1.0 / D))));
}

template <class S, int D>
const prepare::packing<S, D>& packing_of(std::int64_t n) {
  static std::map<std::int64_t, prepare::packing<S, D>> cache;
  auto it = cache.find(n);
  if (it == cache.end()) it = cache.emplace(n, tiled<S, D>(tiles_for<D>(n))).first;
  return it->second;
}

template <int D>
using shear = boundary::pure_shear<D, boundary::one_sided_cosine>;

template <class Law, class Damping, class S, int D>
auto seed_system(const prepare::packing<S, D>& pk, Law law, Damping damping, bool track,
                 int threads, neighbor::verlet_list_options list = {}, bool explicit_simd = true) {
  system_options o;
  o.track_energy = track;
  o.threads = threads;
  o.explicit_simd = explicit_simd;
  return particle_system(
      std::move(law), boundary::periodic_box<D, shear<D>>(shear<D>(pk.box_lengths, {0.001, 0.05})),
      neighbor::verlet_list<D>(list), std::move(damping), o);
}

/// The benchmark's loop over force evaluations of a prepared system; counter: pairs in the list.
template <class System, class Particles>
void time_forces(benchmark::State& state, System& sys, Particles& p) {
  sys.prepare(p);
  for (auto _ : state) {
    sys.compute_forces(p);
    benchmark::DoNotOptimize(p.forces().data());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(p.size()));
  state.counters["pairs"] = double(sys.pairs().size());
}

enum class law_kind { linear, undamped_linear, hertz };

template <class S, int D, law_kind Kind, bool Friction>
void forces(benchmark::State& state) {
  const auto& pk = packing_of<S, D>(state.range(0));
  auto p = pk.particles;
  auto law = [] {
    if constexpr (Kind == law_kind::linear) {
      return seed_law<S, D>();
    } else if constexpr (Kind == law_kind::undamped_linear) {
      return contact::undamped<contact::linear_spring_dashpot<S>>(seed_law<S, D>());
    } else {
      return contact::hertz<S>(S(2e6), S(10));
    }
  }();
  auto damping = [] {
    if constexpr (Friction) {
      return damping::background_friction<S>(S(0.0294));
    } else {
      return damping::no_background_friction{};
    }
  }();
  auto sys = seed_system(pk, law, damping, state.range(1) != 0, 1);
  time_forces(state, sys, p);
}

/// One force evaluation of the seed scene (2D, double, energy flows on) with the list's skin at
/// range(1)/100 of the largest radius: what a pair in the list costs (counters: pairs in the list,
/// contacts among them). A smaller skin means fewer pairs, and more builds in a run.
void forces_skin(benchmark::State& state) {
  const auto& pk = packing_of<double, 2>(state.range(0));
  auto p = pk.particles;
  auto sys = seed_system(pk, seed_law<double, 2>(), damping::background_friction<double>(0.0294),
                         true, 1, {.skin_fraction = double(state.range(1)) / 100});
  time_forces(state, sys, p);
  std::size_t touching = 0;
  sys.for_each_contact(p, [&](const auto&...) { ++touching; });
  state.counters["contacts"] = double(touching);
}
template <int D>
void list_build(benchmark::State& state) {
  const auto& pk = packing_of<double, D>(state.range(0));
  auto p = pk.particles;
  auto sys = seed_system(pk, seed_law<double, D>(), damping::no_background_friction{}, false, 1);
  neighbor::verlet_list<D> list;
  for (auto _ : state) {
    list.rebuild(p, sys.boundary());
    benchmark::DoNotOptimize(list.pair_count());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(p.size()));
}

/// The benchmark's loop over velocity-Verlet steps of the seed's time step from a prepared system.
template <class System, class Particles>
void time_steps(benchmark::State& state, System& sys, Particles& p) {
  sys.prepare(p);
  const double dt = 1.3e-5;
  double t = 0;
  velocity_verlet stepper;
  for (auto _ : state) {
    benchmark::DoNotOptimize(stepper.do_step(sys, p, t, dt));
    t += dt;
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(p.size()));
}

template <class S, int D>
void step(benchmark::State& state) {
  const auto& pk = packing_of<S, D>(state.range(0));
  auto p = pk.particles;
  auto sys = seed_system(pk, seed_law<S, D>(), damping::background_friction<S>(S(0.0294)),
                         state.range(1) != 0, int(state.range(2)), {}, state.range(3) != 0);
  time_steps(state, sys, p);
  state.counters["threads"] = sys.threads_for(p.size());
  state.counters["builds"] = double(sys.search().rebuild_count());
}

/// One sample of an observer (range(1): 0 stress, 1 fabric, 2 energies, 3 all three, as a row of
/// cyclic_pure_shear's trace) on the prepared seed scene, on range(2) threads.
void observers(benchmark::State& state) {
  const auto& pk = packing_of<double, 2>(state.range(0));
  auto p = pk.particles;
  auto sys = seed_system(pk, seed_law<double, 2>(), damping::background_friction<double>(0.0294),
                         true, int(state.range(2)));
  sys.prepare(p);
  const std::int64_t which = state.range(1);
  for (auto _ : state) {
    if (which == 0 || which == 3) benchmark::DoNotOptimize(observe::stress(sys, p));
    if (which == 1 || which == 3) benchmark::DoNotOptimize(observe::fabric(sys, p));
    if (which == 2 || which == 3) benchmark::DoNotOptimize(observe::energies(sys, p));
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(p.size()));
}

/// Two threads against one on the same system and packing (9 000 disks for N:10000, as step's),
/// in alternating batches of 125 steps: on a shared machine a core's speed moves by tens of per
/// cent within seconds, and batches side by side see the same load. With observe:1 each batch
/// ends with one sample of the seed program's observers (stress, fabric, energies, and the
/// energies again for the balance: its 80 samples per 10 000-step cycle). Counters: t1_us and
/// t2_us, the per-step time of each one's fastest batch; speedup_best = t1_us / t2_us;
/// speedup_paired, the median over rounds of the ratio of a round's two batches. Each batch
/// starts with one step not timed (the team's worker wakes from its sleep there).
void step_speedup(benchmark::State& state) {
  const bool observe = state.range(1) != 0;
  const auto& pk = packing_of<double, 2>(state.range(0));
  auto p = pk.particles;
  auto sys =
      seed_system(pk, seed_law<double, 2>(), damping::background_friction<double>(0.0294), true, 1);
  sys.prepare(p);
  const double dt = 1.3e-5;
  double t = 0;
  velocity_verlet stepper;
  constexpr int batch = 125;
  auto run = [&](int threads) {
    sys.set_threads(threads);
    benchmark::DoNotOptimize(stepper.do_step(sys, p, t, dt));
    t += dt;
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < batch; ++k) {
      benchmark::DoNotOptimize(stepper.do_step(sys, p, t, dt));
      t += dt;
    }
    if (observe) {
      benchmark::DoNotOptimize(observe::stress(sys, p));
      benchmark::DoNotOptimize(observe::fabric(sys, p));
      benchmark::DoNotOptimize(observe::energies(sys, p));
      benchmark::DoNotOptimize(observe::energies(sys, p));
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / batch;
  };
  std::vector<double> one, two, paired;
  for (auto _ : state) {
    one.push_back(run(1));
    two.push_back(run(2));
    paired.push_back(one.back() / two.back());
  }
  const double t1 = *std::min_element(one.begin(), one.end());
  const double t2 = *std::min_element(two.begin(), two.end());
  std::nth_element(paired.begin(), paired.begin() + std::ptrdiff_t(paired.size() / 2),
                   paired.end());
  state.counters["t1_us"] = 1e6 * t1;
  state.counters["t2_us"] = 1e6 * t2;
  state.counters["speedup_best"] = t1 / t2;
  state.counters["speedup_paired"] = paired[paired.size() / 2];
  state.counters["threads"] = sys.threads_for(p.size());
  state.SetItemsProcessed(state.iterations() * 2 * (batch + 1) * std::int64_t(p.size()));
}

#if GRANUM_VECTOR_PAIRS
/// One evaluation of the statics' forces (particle_system::static_forces: the conservative forces
/// and their sums, the energy left out, as FIRE's iteration asks) on the seed packing, with the
/// explicit AVX2 pass (simd:1) or the compiler's loop (simd:0), on range(1) threads.
void static_forces(benchmark::State& state) {
  const auto& pk = packing_of<double, 2>(state.range(0));
  auto p = pk.particles;
  auto sys = seed_system(pk, seed_law<double, 2>(), damping::background_friction<double>(0.0294),
                         false, int(state.range(1)), {}, state.range(2) != 0);
  sys.prepare(p);
  std::vector<double> force(2 * p.size());
  for (auto _ : state) {
    const auto sums = sys.static_forces<false>(p, force.data());
    benchmark::DoNotOptimize(sums.force_sum);
    benchmark::DoNotOptimize(force.data());
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(p.size()));
  state.counters["threads"] = sys.threads_for(p.size());
  state.counters["pairs"] = double(sys.pairs().size());
}
#endif

/// The frictional step (frictional_system: Coulomb friction, rotation; serial) on the same packing
/// and shear, μ = 0.5, k_t = 2/7 k_n, γ_t = γ_n: what friction costs against step<S, D>.
template <class S, int D>
void frictional_step(benchmark::State& state) {
  const auto& pk = packing_of<S, D>(state.range(0));
  auto p = rotating_particles<S, D>::from(pk.particles);
  const auto law = seed_law<S, D>();
  frictional_system sys(
      law,
      contact::linear_coulomb_friction<S>(S(2.0 / 7.0) * law.normal_stiffness, law.normal_damping,
                                          S(0.5)),
      boundary::periodic_box<D, shear<D>>(shear<D>(pk.box_lengths, {0.001, 0.05})),
      neighbor::verlet_list<D>{}, damping::background_friction<S>(S(0.0294)));
  time_steps(state, sys, p);
  state.counters["builds"] = double(sys.search().rebuild_count());
}

/// A step's synchronisation without its work (see the header): granum's team or an OpenMP region.
void region_sync(benchmark::State& state) {
  const bool team = state.range(0) != 0;
#ifndef _OPENMP
  if (!team) {
    state.SkipWithError("built without OpenMP");
    return;
  }
#endif
  for (auto _ : state) {
    if (team) {
      detail::parallel_region(2, [] {
        detail::team_barrier();
        detail::team_barrier();
      });
    } else {
#ifdef _OPENMP
#pragma omp parallel num_threads(2)
      {
#pragma omp barrier
#pragma omp barrier
      }
#endif
    }
  }
}

/// The step on particles stored in random order, with the list's spatial reordering on (the first
/// build sorts them along the cells) or off (they stay in random order): what reordering buys.
void step_order(benchmark::State& state) {
  const auto& pk = packing_of<double, 2>(state.range(0));
  auto p = pk.particles;
  std::vector<std::uint32_t> order(p.size());
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937(7));
  p.permute(order);
  system_options o;
  neighbor::verlet_list_options list;
  list.sort_particles = state.range(1) != 0;
  particle_system sys(seed_law<double, 2>(),
                      boundary::periodic_box<2, shear<2>>(shear<2>(pk.box_lengths, {0.001, 0.05})),
                      neighbor::verlet_list<2>(list), damping::background_friction<double>(0.0294),
                      o);
  time_steps(state, sys, p);
}

/// The step of the seed scene written by hand over raw arrays (2D, double), tuned as granum's
/// kernel is: kick and drift, the box's affine remap, the Verlet list's displacement check
/// (granum's list rebuilds it when needed, rarely), forces with background friction and, when on,
/// the energy flows, kick. The pair loop has no branch (nearest image by rounding, a pair apart
/// multiplied by 0) so that the compiler vectorises it, into a buffer of one chunk of pairs that a
/// second loop scatters; the flows are reductions in the loop.
template <bool Track>
void reference_forces(const particles<double, 2>& p, const neighbor::verlet_list<2>& list,
                      const boundary::periodic_box<2, shear<2>>& box, std::vector<double>& f,
                      std::vector<double>& chunk, double flows[3]) {
  const double k = 1e4, gamma = 0.2938, gamma_b = 0.0294;
  const double* __restrict x = p.positions().data()->data();
  const double* __restrict v = p.velocities().data()->data();
  const double* __restrict r = p.radii().data();
  const auto& table = list.pairs();
  const std::uint32_t* __restrict first = table.first();
  const std::uint32_t* __restrict second = table.second();
  double* __restrict fk = chunk.data();
  const std::size_t chunk_pairs = chunk.size() / 2;
  const double lx = box.lengths()[0], ly = box.lengths()[1];
  const double inverse_lx = 1 / lx, inverse_ly = 1 / ly;
  const double rate_x = box.strain_rate()[0], rate_y = box.strain_rate()[1];
  std::fill(f.begin(), f.end(), 0.0);
  double dash = 0, work = 0;
  for (std::size_t c0 = 0; c0 < table.size(); c0 += chunk_pairs) {
    const std::size_t c1 = std::min(table.size(), c0 + chunk_pairs);
#pragma omp simd reduction(+ : dash, work)
    for (std::size_t c = c0; c < c1; ++c) {
      const std::size_t i = first[c], j = second[c];
      double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
      dx -= std::nearbyint(dx * inverse_lx) * lx;
      dy -= std::nearbyint(dy * inverse_ly) * ly;
      const double d2 = dx * dx + dy * dy, sum = r[i] + r[j];
      const double on = d2 < sum * sum ? 1.0 : 0.0;
      const double d = std::sqrt(d2), inv = 1.0 / d, nx = dx * inv, ny = dy * inv;
      const double un = d * (nx * nx * rate_x + ny * ny * rate_y);
      const double vn = nx * (v[2 * i] - v[2 * j]) + ny * (v[2 * i + 1] - v[2 * j + 1]) + un;
      const double fn = on * (k * (sum - d) - gamma * vn);
      fk[2 * (c - c0)] = fn * nx;
      fk[2 * (c - c0) + 1] = fn * ny;
      if constexpr (Track) {
        dash += on * gamma * vn * vn;
        work -= fn * un;
      }
    }
    for (std::size_t c = c0; c < c1; ++c) {
      const std::size_t i = first[c], j = second[c];
      f[2 * i] += fk[2 * (c - c0)], f[2 * i + 1] += fk[2 * (c - c0) + 1];
      f[2 * j] -= fk[2 * (c - c0)], f[2 * j + 1] -= fk[2 * (c - c0) + 1];
    }
  }
  double background = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    f[i] -= gamma_b * v[i];
    if constexpr (Track) background += gamma_b * v[i] * v[i];
  }
  flows[0] = dash, flows[1] = work, flows[2] = background;
}

void reference_step(benchmark::State& state) {
  constexpr int D = 2;
  const auto& pk = packing_of<double, D>(state.range(0));
  auto p = pk.particles;
  const bool track = state.range(1) != 0;
  auto sys =
      seed_system(pk, seed_law<double, 2>(), damping::background_friction<double>(0.0294), false, 1);
  sys.prepare(p);  // builds (and sorts by) the list
  neighbor::verlet_list<D> list;
  list.rebuild(p, sys.boundary());
  auto box = sys.boundary();
  const std::size_t n = p.size();
  const double dt = 1.3e-5;
  double flows[3] = {0, 0, 0}, t = 0;
  std::vector<double> f(D * n, 0.0), chunk(2 * 1024);
  auto forces = [&] {
    if (track) {
      reference_forces<true>(p, list, box, f, chunk, flows);
    } else {
      reference_forces<false>(p, list, box, f, chunk, flows);
    }
  };
  forces();
  for (auto _ : state) {
    double* x = p.positions().data()->data();
    double* v = p.velocities().data()->data();
    const double* inverse_mass = p.inverse_masses().data();
    for (std::size_t i = 0; i < n; ++i) {
      const double h = 0.5 * dt * inverse_mass[i];
      for (int a = 0; a < D; ++a) {
        v[2 * i + a] += h * f[2 * i + a];
        x[2 * i + a] += dt * v[2 * i + a];
      }
    }
    t += dt;
    const vec<double, D> ratio = box.move_to(t);
    for (std::size_t i = 0; i < n; ++i)
      for (int a = 0; a < D; ++a) x[2 * i + a] *= ratio[a];
    if (list.needs_rebuild(p, box)) list.rebuild(p, box);
    forces();
    double kinetic = 0;
    x = p.positions().data()->data();
    v = p.velocities().data()->data();
    for (std::size_t i = 0; i < n; ++i) {
      const double h = 0.5 * dt * inverse_mass[i];
      for (int a = 0; a < D; ++a) {
        v[2 * i + a] += h * f[2 * i + a];
        kinetic += p.masses()[i] * v[2 * i + a] * v[2 * i + a];
      }
    }
    benchmark::DoNotOptimize(kinetic);
    benchmark::DoNotOptimize(flows[0] + flows[1] + flows[2]);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(n));
}

}  // namespace

/// The preparation of 1000 particles (seed 1, the program's defaults) with its relaxation by the
/// damped dynamics (relax = 0) or by FIRE (relax = 1): the whole random_packing call.
template <int D>
void preparation(benchmark::State& state) {
  prepare::packing_options o;
  o.packing_fraction = D == 2 ? 0.85 : 0.68;
  o.relaxation = state.range(0) ? prepare::relaxation_method::fire
                                : prepare::relaxation_method::dynamics;
  const double m = o.density * ball_volume<D>(o.min_radius);
  const auto [k, gamma] = D == 2 ? contact::spring_dashpot_parameters{1e4, 0.2938}
                                 : contact::parameters_from_collision(
                                       6.53e-4, 0.8, contact::reduced_mass(m, m));
  const contact::linear_spring_dashpot<double> law(k, gamma);
  std::size_t relaxation = 0;
  for (auto _ : state) relaxation = prepare::random_packing<double, D>(o, law).relaxation_steps;
  state.counters["relaxation_steps"] = double(relaxation);
}

constexpr std::int64_t seed_n = 10000;
BENCHMARK(forces<double, 2, law_kind::linear, true>)
    ->ArgsProduct({{seed_n}, {0, 1}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces<double, 2, law_kind::linear, false>)
    ->ArgsProduct({{seed_n}, {0}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces<double, 2, law_kind::undamped_linear, false>)
    ->ArgsProduct({{seed_n}, {0}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces<double, 2, law_kind::hertz, true>)
    ->ArgsProduct({{seed_n}, {0, 1}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces<float, 2, law_kind::linear, true>)
    ->ArgsProduct({{seed_n}, {0, 1}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces<double, 3, law_kind::linear, true>)
    ->ArgsProduct({{seed_n}, {0, 1}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces<float, 3, law_kind::linear, true>)
    ->ArgsProduct({{seed_n}, {1}})
    ->ArgNames({"N", "energy"})
    ->UseRealTime();
BENCHMARK(forces_skin)
    ->ArgsProduct({{seed_n}, {5, 10, 15, 25}})
    ->ArgNames({"N", "skin_percent"})
    ->UseRealTime();
#if GRANUM_VECTOR_PAIRS
BENCHMARK(static_forces)
    ->ArgsProduct({{seed_n}, {1, 2}, {0, 1}})
    ->ArgNames({"N", "threads", "simd"})
    ->UseRealTime();
#endif
BENCHMARK(list_build<2>)->Arg(seed_n)->ArgName("N")->UseRealTime();
BENCHMARK(list_build<3>)->Arg(seed_n)->ArgName("N")->UseRealTime();
BENCHMARK(step<double, 2>)
    ->ArgsProduct({{1000, 4000, 10000, 100000, 1000000}, {1}, {1, 2}, {1}})
    ->ArgNames({"N", "energy", "threads", "simd"})
    ->UseRealTime();
BENCHMARK(step<double, 2>)
    ->ArgsProduct({{10000}, {0}, {1, 2}, {1}})
    ->ArgNames({"N", "energy", "threads", "simd"})
    ->UseRealTime();
BENCHMARK(step<double, 2>)
    ->ArgsProduct({{10000}, {0, 1}, {1, 2}, {0}})
    ->ArgNames({"N", "energy", "threads", "simd"})
    ->UseRealTime();
BENCHMARK(step<float, 2>)
    ->ArgsProduct({{10000}, {1}, {1, 2}, {1}})
    ->ArgNames({"N", "energy", "threads", "simd"})
    ->UseRealTime();
BENCHMARK(step<double, 3>)
    ->ArgsProduct({{10000}, {1}, {1, 2}, {1}})
    ->ArgNames({"N", "energy", "threads", "simd"})
    ->UseRealTime();
BENCHMARK(frictional_step<double, 2>)->Arg(10000)->ArgName("N")->UseRealTime();
BENCHMARK(frictional_step<double, 3>)->Arg(10000)->ArgName("N")->UseRealTime();
BENCHMARK(observers)
    ->ArgsProduct({{10000}, {0, 1, 2, 3}, {1, 2}})
    ->ArgNames({"N", "observer", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(step_speedup)
    ->ArgsProduct({{10000}, {0, 1}})
    ->ArgNames({"N", "observe"})
    ->UseRealTime()
    ->MinTime(3.0);
BENCHMARK(region_sync)->Arg(0)->Arg(1)->ArgName("team")->UseRealTime();
BENCHMARK(step_order)
    ->ArgsProduct({{10000, 1000000}, {0, 1}})
    ->ArgNames({"N", "reorder"})
    ->UseRealTime();
BENCHMARK(preparation<2>)->Arg(0)->Arg(1)->ArgName("fire")->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(preparation<3>)->Arg(0)->Arg(1)->ArgName("fire")->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(reference_step)->ArgsProduct({{10000}, {0, 1}})->ArgNames({"N", "energy"})->UseRealTime();
BENCHMARK_MAIN();
