// The Verlet list (built from cells) finds exactly the contacts of all pairs, also after the box
// has deformed and particles have crossed the boundary.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numeric>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "granum/contact/tangential.hpp"
#include "granum/neighbor/pair_history.hpp"
#include "support.hpp"

namespace granum_test_neighbor {

namespace {
using namespace granum;

template <class System, class Particles>
std::set<std::pair<std::int64_t, std::int64_t>> contact_ids(const System& sys, const Particles& p) {
  std::set<std::pair<std::int64_t, std::int64_t>> ids;
  sys.for_each_contact(p, [&](const auto& c) {
    const auto a = p.ids()[c.i], b = p.ids()[c.j];
    ids.emplace(std::min(a, b), std::max(a, b));
  });
  return ids;
}

/// Checks the system's contacts against all pairs of the wrapped positions; returns their count.
template <class System, class Particles>
std::size_t check_contacts_against_all_pairs(const System& s, const Particles& q) {
  auto copy = q;
  for (auto& x : copy.positions()) x = s.boundary().wrap(x);
  granum::particle_system reference(
      s.law(), boundary::periodic_box<System::dimension>(s.boundary().lengths()),
      neighbor::all_pairs{});
  reference.prepare(copy);
  const auto listed = contact_ids(s, q);
  CHECK(listed == contact_ids(reference, copy));
  return listed.size();
}

template <class S, int D, class Drive>
void check_against_all_pairs(std::uint64_t seed) {
  const int n = D == 2 ? 14 : 6;
  const double r0 = 0.01;
  auto p = testing::lattice_packing<S, D>(n, r0, 0.02, 0.2, 0.1, 0.5, seed);
  const double side = n * 2 * r0 * 0.98;
  using protocol = boundary::pure_shear<D, boundary::symmetric_sine>;
  // the images-only drive pushes the packing through its boundary layer: a gentler cycle
  const double period = Drive::remaps_positions ? 0.02 : 0.05;
  const double amplitude = Drive::remaps_positions ? 0.15 : 0.05;
  boundary::periodic_box<D, protocol, Drive> box(
      protocol(testing::cube<D>(side), boundary::symmetric_sine{amplitude, period}));
  granum::particle_system sys(contact::linear_spring_dashpot<S>(S(1e4), S(0.3)), box,
                              neighbor::verlet_list<D>({.skin_fraction = 0.3}));
  std::size_t checks = 0;
  auto compare = [&](const auto& s, const auto& q, const step_info& info) {
    if (info.step % 250 != 0) return;
    CHECK(check_contacts_against_all_pairs(s, q) > 0);
    ++checks;
  };
  // a quarter period stretches the box by 15 %, particles move ~ 0.5 m/s × 0.02 s: several r0
  auto result = integrate_steps(velocity_verlet{}, sys, p, 2e-6, 5000, compare);
  INFO(result.message);
  REQUIRE(result.ok());
  CHECK(checks == 21);
  CHECK(sys.search().rebuild_count() > 5);
  MESSAGE("Verlet list rebuilt " << sys.search().rebuild_count() << " times");
}
}  // namespace

TEST_CASE_TEMPLATE("verlet list = all pairs under deformation (affine drive)", T, float, double) {
  check_against_all_pairs<T, 2, boundary::affine_remap>(101);
  check_against_all_pairs<T, 3, boundary::affine_remap>(102);
}

TEST_CASE_TEMPLATE("verlet list = all pairs under deformation (images only)", T, float, double) {
  check_against_all_pairs<T, 2, boundary::images_only>(103);
  check_against_all_pairs<T, 3, boundary::images_only>(104);
}

TEST_CASE("a deformation that breaks the minimum image is refused with the reason") {
  auto p = testing::lattice_packing<double, 2>(4, 0.01, 0.0, 0.0, 0.0, 0.0, 7);
  using protocol = boundary::pure_shear<2, boundary::linear_ramp>;
  // L_y = L_y0/(1 + g): shrinks from 0.08 m to 0.02 m, below twice the neighbour range
  boundary::periodic_box<2, protocol> box(
      protocol(testing::cube<2>(0.08), boundary::linear_ramp{3.0, 0.01}));
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.0), box,
                              neighbor::verlet_list<2>{});
  // the system refuses the step (a run_error); the driver ends the run there and says why
  const auto run = integrate_steps(velocity_verlet{}, sys, p, 1e-5, 1000);
  CHECK(run.status == run_status::diverged);
  CHECK(run.steps < 1000);
  CHECK(run.message.find("minimum image became invalid") != std::string::npos);
}

namespace {
/// A sheared mixture of `radii` at area fraction phi (random positions, random velocities of up
/// to 1 m/s): the list's contacts equal all pairs' at every check, and the
/// list holds few pairs per particle although r_max/r_min = 10.
void check_polydisperse(const std::vector<double>& radii, double phi, std::uint64_t seed) {
  MESSAGE("polydisperse seed " << seed);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double solid = 0;
  for (double r : radii) solid += ball_volume<2>(r);
  const double side = std::sqrt(solid / phi);
  // random insertion, largest first, with overlaps up to 5 % of the contact distance
  std::vector<double> sorted = radii;
  std::sort(sorted.rbegin(), sorted.rend());
  particles<double, 2> p;
  const boundary::periodic_box<2> fixed(testing::cube<2>(side));
  for (double r : sorted) {
    for (int attempt = 0;; ++attempt) {
      REQUIRE(attempt < 100000);
      const vec<double, 2> x{side * u(rng), side * u(rng)};
      bool free = true;
      for (std::size_t j = 0; j < p.size() && free; ++j)
        free = fixed.minimum_image(x - p.positions()[j]).norm() > 0.95 * (r + p.radii()[j]);
      if (!free) continue;
      p.add_with_density(x, r, 20.0, vec<double, 2>{2 * (u(rng) - 0.5), 2 * (u(rng) - 0.5)});
      break;
    }
  }
  using protocol = boundary::pure_shear<2, boundary::symmetric_sine>;
  boundary::periodic_box<2, protocol> box(
      protocol(testing::cube<2>(side), boundary::symmetric_sine{0.1, 0.02}));
  const double r_min = *std::min_element(radii.begin(), radii.end());
  const double m = 20.0 * ball_volume<2>(r_min);
  const contact::linear_spring_dashpot<double> law(1e4, 0.1 * std::sqrt(1e4 * m));
  granum::particle_system sys(law, box, neighbor::verlet_list<2>{});
  const double dt = contact::recommended_time_step(1e4, law.normal_damping, 0.5 * m);
  std::size_t checks = 0, most_pairs = 0;
  auto compare = [&](const auto& s, const auto& q, const step_info& info) {
    most_pairs = std::max(most_pairs, s.pairs().size());
    if (info.step % 500 != 0) return;
    CHECK(check_contacts_against_all_pairs(s, q) > 0);
    ++checks;
  };
  const auto result = integrate_steps(velocity_verlet{}, sys, p, dt, 5000, compare);
  INFO(result.message);
  REQUIRE(result.ok());
  CHECK(checks == 11);
  // pairs within r_i + r_j + skin: a few per particle (a cut-off of 2 r_max + skin for every
  // pair would list every small particle's neighbours out to ten small diameters)
  const double per_particle = double(most_pairs) / double(radii.size());
  std::size_t within_range = 0;  // the pairs a uniform cut-off r_list = 2 r_max + skin would list
  const double range = sys.search().interaction_range();
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j)
      within_range +=
          sys.boundary().minimum_image(p.positions()[i] - p.positions()[j]).norm() < range;
  CHECK(2 * most_pairs < within_range);  // measured: 3 × fewer (uniform radii), 23 × (one large)
  MESSAGE("r_max/r_min = 10: " << radii.size() << " particles, at most " << most_pairs
                               << " listed pairs (" << per_particle << " per particle), "
                               << sys.search().rebuild_count() << " rebuilds; " << within_range
                               << " pairs within 2 r_max + skin");
  CHECK(per_particle < 12);
}
}  // namespace

namespace {
/// Builds a list over random positions (radii in [r0/2, r0]) in a box of `cells` list ranges per
/// axis, sorted or not, and checks it against all pairs: every pair closer than r_i + r_j + skin
/// under the minimum image listed once, with first < second and the image that gives its
/// distance, and nothing else.
template <int D>
void check_build_against_all_pairs(int cells, bool sort, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r0 = 0.01, skin = 0.25 * r0, range = 2 * r0 + skin;
  const double side = cells * range * 1.02;
  const std::size_t n = D == 2 ? 700 : 400;
  particles<double, D> p;
  for (std::size_t k = 0; k < n; ++k) {
    vec<double, D> x;
    for (int a = 0; a < D; ++a) x[a] = side * u(rng);
    // the first radius is r0, the largest, which sets the list's range
    p.add(x, k == 0 ? r0 : r0 * (0.5 + 0.5 * u(rng)), 1.0, vec<double, D>::Zero());
  }
  const boundary::periodic_box<D> box(testing::cube<D>(side));
  neighbor::verlet_list<D> list({.skin_length = skin, .sort_particles = sort});
  list.rebuild(p, box);
  const auto& t = list.pairs();
  std::set<std::pair<std::int64_t, std::int64_t>> listed;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const std::uint32_t i = t.first()[k], j = t.second()[k];
    REQUIRE(i < j);
    const vec<double, D> r = p.positions()[i] - p.positions()[j] -
                             neighbor::shift_vector<D>(t.shifts()[k], box.lengths());
    CHECK(r.norm() < double(p.radii()[i] + p.radii()[j]) + skin);
    listed.emplace(std::min(p.ids()[i], p.ids()[j]), std::max(p.ids()[i], p.ids()[j]));
  }
  CHECK(listed.size() == t.size());  // no pair twice
  std::set<std::pair<std::int64_t, std::int64_t>> expected;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const auto r = box.minimum_image(p.positions()[i] - p.positions()[j]);
      if (r.norm() < double(p.radii()[i] + p.radii()[j]) + skin)
        expected.emplace(std::min(p.ids()[i], p.ids()[j]), std::max(p.ids()[i], p.ids()[j]));
    }
  INFO(D << "D, " << cells << " cells per axis, sorted " << sort);
  CHECK(listed == expected);
  CHECK(!expected.empty());
}
}  // namespace

TEST_CASE("a list build holds every pair within its range once, sorted or not, in 2D and 3D") {
  // 3 cells per axis: every row of the neighbourhood wraps; 5 and 9: interior rows as one run
  for (int cells : {3, 5, 9})
    for (bool sort : {true, false}) {
      check_build_against_all_pairs<2>(cells, sort, 300 + std::uint64_t(cells));
      check_build_against_all_pairs<3>(cells, sort, 400 + std::uint64_t(cells));
    }
}

TEST_CASE("very polydisperse packings: every contact found, the list's size bounded") {
  std::mt19937_64 rng(211);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r_min = 1e-3;
  std::vector<double> uniform(400), one_large(400);
  for (auto& r : uniform) r = r_min * (1 + 9 * u(rng));      // r_max/r_min = 10
  for (auto& r : one_large) r = r_min * (1 + 0.2 * u(rng));  // many small
  one_large[0] = 10 * r_min;                                 // and one large
  check_polydisperse(uniform, 0.5, 213);
  check_polydisperse(one_large, 0.5, 215);
}

TEST_CASE("particles crossing the periodic boundary a thousand times: wrapped, momentum kept") {
  // an 8 × 8 lattice drifting at U = (28, 10) m/s with relative velocities of 2 % of U: every disk
  // crosses x = L more than a thousand times, colliding gently with its neighbours
  const double r = 5e-3, a = 2.2 * r, side = 8 * a, k = 1e4;
  std::mt19937_64 rng(223);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const vec<double, 2> flow{28.0, 10.0};
  particles<double, 2> p;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j)
      p.add_with_density(vec<double, 2>{(i + 0.5) * a, (j + 0.5) * a}, r, 20.0,
                         flow + 0.02 * flow.norm() * vec<double, 2>{u(rng), u(rng)});
  granum::particle_system sys(contact::linear_spring_dashpot<double>(k, 0.0),
                              boundary::periodic_box<2>(testing::cube<2>(side)),
                              neighbor::verlet_list<2>({.skin_fraction = 1.0}));
  const double m = p.masses()[0];
  const double dt = contact::collision_time(k, 0.0, contact::reduced_mass(m, m)) / 50;
  const std::size_t steps = std::size_t(std::ceil(1000 * side / (flow[0] * dt))) + 2000;
  const vec<double, 2> p0 = p.momentum();
  double momentum_scale = 0;
  for (std::size_t i = 0; i < p.size(); ++i) momentum_scale += m * p.velocities()[i].norm();
  // between builds a disk moves less than half the skin (r here) past the box: allow the skin
  const double slack = r;
  std::size_t outside = 0, checks = 0, contacts_seen = 0;
  auto watch = [&](const auto& s, const auto& q, const step_info& info) {
    for (const auto& x : q.positions())
      outside += !((x.array() > -slack).all() && (x.array() < side + slack).all());
    if (info.step % 20000 != 0) return;
    contacts_seen += check_contacts_against_all_pairs(s, q);
    ++checks;
  };
  const auto result = integrate_steps(velocity_verlet{}, sys, p, dt, steps, watch);
  REQUIRE(result.ok());
  const double crossings = flow[0] * dt * double(steps) / side;
  const double drift = (p.momentum() - p0).norm() / momentum_scale;
  MESSAGE(steps << " steps: " << crossings << " crossings of x = L per disk, "
                << sys.search().rebuild_count() << " rebuilds, |ΔP|/Σm|v| = " << drift << ", "
                << contacts_seen << " contacts at " << checks << " checks");
  CHECK(crossings > 1000);
  CHECK(outside == 0);
  CHECK(drift < 1e-12);
  CHECK(contacts_seen > 0);
}

// ---- per-pair history across rebuilds (neighbor/pair_history.hpp) ----

namespace {
/// The oriented value of the pair (a, b): antisymmetric, as a tangential spring seen from a.
contact::tangential_spring<double, 2> oriented(std::int64_t a, std::int64_t b) {
  return {vec<double, 2>(double(a - b), double(a * a - b * b))};
}
template <class Table, class Particles>
std::set<std::pair<std::int64_t, std::int64_t>> pair_ids(const Table& t, const Particles& p) {
  std::set<std::pair<std::int64_t, std::int64_t>> s;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const auto a = p.ids()[t.first()[k]], b = p.ids()[t.second()[k]];
    s.emplace(std::min(a, b), std::max(a, b));
  }
  return s;
}
}  // namespace

TEST_CASE("pair history follows its pairs through reordering, wrapping and moves") {
  const double r0 = 0.01;
  auto p = testing::lattice_packing<double, 2>(12, r0, 0.02, 0.2, 0.1, 0.5, 5);
  const boundary::periodic_box<2> box(testing::cube<2>(12 * 2 * r0 * 0.98));
  neighbor::verlet_list<2> list({.skin_fraction = 0.3});
  list.rebuild(p, box);
  neighbor::pair_history<contact::tangential_spring<double, 2>> h;
  CHECK(h.carry(list.pairs(), p.ids()) == 0);  // the first table: every pair new
  REQUIRE(h.size() == list.pairs().size());
  REQUIRE(h.size() > 100);
  auto stamp = [&] {
    for (std::size_t k = 0; k < h.size(); ++k)
      h[k] = oriented(p.ids()[list.pairs().first()[k]], p.ids()[list.pairs().second()[k]]);
  };
  auto check_values = [&](const std::set<std::pair<std::int64_t, std::int64_t>>& kept) {
    for (std::size_t k = 0; k < h.size(); ++k) {
      const auto a = p.ids()[list.pairs().first()[k]], b = p.ids()[list.pairs().second()[k]];
      const bool old = kept.count({std::min(a, b), std::max(a, b)}) != 0;
      const auto expected = old ? oriented(a, b) : contact::tangential_spring<double, 2>{};
      CHECK(h[k].displacement == expected.displacement);
    }
  };
  stamp();
  // shuffled particles and a rebuild that sorts them again: the same pairs, in other slots and
  // partly the other way round
  const auto before = pair_ids(list.pairs(), p);
  std::set<std::pair<std::int64_t, std::int64_t>> stored;  // as the table orders them
  for (std::size_t k = 0; k < h.size(); ++k)
    stored.emplace(p.ids()[list.pairs().first()[k]], p.ids()[list.pairs().second()[k]]);
  std::vector<std::uint32_t> order(p.size());
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937(3));
  p.permute(order);
  list.rebuild(p, box);
  CHECK(h.carry(list.pairs(), p.ids()) == before.size());
  CHECK(pair_ids(list.pairs(), p) == before);
  std::size_t turned = 0;  // pairs the new table stores the other way round
  for (std::size_t k = 0; k < h.size(); ++k)
    turned += stored.count({p.ids()[list.pairs().first()[k]], p.ids()[list.pairs().second()[k]]}) == 0;
  CHECK(turned > 0);
  check_values(before);
  // every particle moved by a box length (wrapped back by the list) and a small random step:
  // pairs that stay keep their value, new ones start from zero, and lost ones are forgotten
  stamp();
  const auto previous = pair_ids(list.pairs(), p);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.4 * r0, 0.4 * r0);
  for (auto& x : p.positions()) x += box.lengths() + vec<double, 2>(u(rng), u(rng));
  list.rebuild(p, box);
  const auto now = pair_ids(list.pairs(), p);
  std::set<std::pair<std::int64_t, std::int64_t>> common;
  std::set_intersection(previous.begin(), previous.end(), now.begin(), now.end(),
                        std::inserter(common, common.begin()));
  REQUIRE(common.size() < previous.size());  // the move changed the pair set
  CHECK(h.carry(list.pairs(), p.ids()) == common.size());
  check_values(common);
}

TEST_CASE("pair history refuses a table that names a pair twice or a particle it lacks") {
  neighbor::pair_table<2> t;
  t.start(3);
  t.add(0, 1, {});
  t.add(1, 0, {});
  t.finish();
  const std::vector<std::int64_t> ids = {7, 8, 9};
  neighbor::pair_history<contact::tangential_spring<double, 2>> h;
  CHECK_THROWS_WITH_AS(h.carry(t, ids), doctest::Contains("ids 7 and 8 is in the table twice"),
                       invalid_input);
  const std::vector<std::int64_t> short_ids = {7};
  CHECK_THROWS_WITH_AS(h.carry(t, short_ids), doctest::Contains("names particle 1 of 1"),
                       invalid_input);
}

}  // namespace granum_test_neighbor
