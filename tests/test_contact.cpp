// Contact laws: the force is the derivative of the energy, the stiffness that of the force; the
// fabric, anisotropy, coordination and rattlers of small known configurations, and the
// coordination columns trace.csv writes for them.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <granum/run/observers.hpp>

#include "support.hpp"

namespace granum_test_contact {

namespace {
using namespace granum;

template <class Law>
void check_derivatives(const Law& law) {
  for (double overlap : {1e-5, 3e-4, 2e-3}) {
    const double h = overlap * 1e-4;
    auto at = [&](double d) { return contact::normal_contact<double>{d, 0.0, 5e-3, 6e-3}; };
    const double de = (law.energy(at(overlap + h)) - law.energy(at(overlap - h))) / (2 * h);
    const double df =
        (law.elastic_force(at(overlap + h)) - law.elastic_force(at(overlap - h))) / (2 * h);
    CHECK(law.elastic_force(at(overlap)) == doctest::Approx(de).epsilon(1e-8));
    CHECK(law.stiffness(at(overlap)) == doctest::Approx(df).epsilon(1e-8));
    // at rest the dashpot adds nothing
    CHECK(law.normal_force(at(overlap)) == law.elastic_force(at(overlap)));
  }
}
}  // namespace

TEST_CASE("linear spring-dashpot: φ' = f, φ'' = k, dashpot γ_n δ̇") {
  const contact::linear_spring_dashpot<double> law(1e4, 0.2938);
  check_derivatives(law);
  const contact::normal_contact<double> c{1e-4, 0.5, 5e-3, 5e-3};
  CHECK(law.normal_force(c) == doctest::Approx(1e4 * 1e-4 + 0.2938 * 0.5));
  CHECK(law.energy(c) == doctest::Approx(0.5 * 1e4 * 1e-8));
}

TEST_CASE("Hertz: φ = (2/5) k δ^{5/2}, f = k δ^{3/2}, κ = (3/2) k δ^{1/2}") {
  const contact::hertz<double> law(2e6, 3.0);
  check_derivatives(law);
  const contact::normal_contact<double> c{4e-4, 0.1, 5e-3, 5e-3};
  CHECK(law.normal_force(c) == doctest::Approx(2e6 * std::pow(4e-4, 1.5) + 3.0 * 0.02 * 0.1));
  CHECK(contact::hertz_stiffness(1e9, 2.5e-3) == doctest::Approx(4.0 / 3.0 * 1e9 * 0.05));
}

TEST_CASE("contact time and restitution invert to stiffness and damping") {
  const double mstar = 4.3e-4;
  const auto params = contact::parameters_from_collision(6.53e-4, 0.8, mstar);
  CHECK(contact::collision_time(params.stiffness, params.damping, mstar) ==
        doctest::Approx(6.53e-4).epsilon(1e-12));
  CHECK(contact::restitution(params.stiffness, params.damping, mstar) ==
        doctest::Approx(0.8).epsilon(1e-12));
}

TEST_CASE("3D caution: Table 1's damping is overdamped for small spheres") {
  const double m = 20.0 * ball_volume<3>(3.7e-3);
  const double mstar = contact::reduced_mass(m, m);
  CHECK(2 * std::sqrt(1e4 * mstar) == doctest::Approx(0.29).epsilon(0.05));
  CHECK(contact::is_overdamped(1e4, 0.2938, mstar));
  CHECK_THROWS_WITH_AS(contact::collision_time(1e4, 0.2938, mstar), doctest::Contains("overdamped"),
                       invalid_input);
}

TEST_CASE("undamped<Law> is the law without its dashpot, at compile time") {
  using law = contact::linear_spring_dashpot<double>;
  const contact::undamped<law> spring(law(1e4, 0.3));
  static_assert(!contact::undamped<law>::is_dissipative && law::is_dissipative);
  static_assert(HessianContactLaw<contact::undamped<law>> &&
                StabilityBoundedLaw<contact::undamped<law>>);
  const contact::normal_contact<double> c{1e-4, 2.0, 5e-3, 5e-3};
  CHECK(spring.normal_force(c) == 1e4 * 1e-4);  // no γ_n δ̇ = 0.6 N
  CHECK(law(1e4, 0.3).normal_force(c) == doctest::Approx(1.0 + 0.6));
  CHECK(spring.energy(c) == 0.5 * 1e4 * 1e-8);
  const contact::undamped<contact::hertz<double>> hertz(contact::hertz<double>(1e9, 5.0));
  CHECK(hertz.normal_force(c) == hertz.elastic_force(c));
}

// Fabric F = (1/N) Σ_i Σ_{c∈i} n_c ⊗ n_c, anisotropy (F_yy − F_xx)/tr F, coordination 2N_c/N and
// the rattlers (fewer than D + 1 contacts, removed iteratively), against hand counts.
namespace {

constexpr double fabric_radius = 5e-3;

observe::fabric_measure<2> fabric_of(const particles<double, 2>& p, const vec<double, 2>& box) {
  auto q = p;
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.0),
                              boundary::periodic_box<2>(box), neighbor::all_pairs{});
  sys.prepare(q);
  return observe::fabric(sys, q);
}

/// The one row trace.csv holds for p at rest in a fixed box, by column name; the header's last
/// column in `last`.
std::map<std::string, double> trace_row(const particles<double, 2>& p, const vec<double, 2>& box,
                                        std::string& last) {
  namespace fs = std::filesystem;
  auto q = p;
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.0),
                              boundary::periodic_box<2>(box), neighbor::all_pairs{});
  sys.prepare(q);
  const fs::path dir = fs::temp_directory_path() / "granum_test_contact_trace";
  fs::remove_all(dir);
  {
    output_directory out(dir);
    trace_recorder<2> trace(out, {2 * fabric_radius, 20.0});
    trace(sys, q, step_info{0, 0.0, 1e-5});
  }
  std::ifstream in(dir / "trace.csv");
  std::string header, row;
  std::getline(in, header), std::getline(in, row);
  std::map<std::string, double> values;
  std::istringstream names(header), numbers(row);
  for (std::string name, number;
       std::getline(names, name, ',') && std::getline(numbers, number, ',');)
    values[name] = std::stod(number), last = name;
  fs::remove_all(dir);
  return values;
}

/// A triangular lattice stretched along x: bonds (a_x, 0) and (a_x/2, ±h), all six touching
/// (|bond| < 2r), the second neighbours (0, 2h) apart; nx × ny disks (ny even) in a periodic box.
particles<double, 2> stretched_triangular(int nx, int ny, double ax, double h) {
  particles<double, 2> p;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      p.add_with_density(vec<double, 2>{(i + 0.5 * (j % 2) + 0.25) * ax, (j + 0.5) * h},
                         fabric_radius, 20.0);
  return p;
}

}  // namespace

TEST_CASE("fabric: three disks in a triangle, an open chain, and iterated rattlers") {
  const double r = fabric_radius, a = 1.9 * r;
  const vec<double, 2> box{40 * r, 40 * r}, c{20 * r, 20 * r};
  {
    // equilateral triangle: normals at 0°, 60°, 120°; Σ n⊗n = (3/2) I over the 3 contacts,
    // F = 2 (3/2) I / 3 = I; every disk has 2 < 3 contacts: all rattlers
    particles<double, 2> p;
    p.add_with_density(c, r, 20.0);
    p.add_with_density(c + vec<double, 2>{a, 0}, r, 20.0);
    p.add_with_density(c + vec<double, 2>{a / 2, a * std::sqrt(3.0) / 2}, r, 20.0);
    const auto f = fabric_of(p, box);
    CHECK(f.contacts == 3);
    CHECK(f.tensor(0, 0) == doctest::Approx(1.0));
    CHECK(f.tensor(1, 1) == doctest::Approx(1.0));
    CHECK(f.tensor(0, 1) == doctest::Approx(0.0).scale(1));
    CHECK(f.anisotropy == doctest::Approx(0.0).scale(1));
    CHECK(f.coordination == doctest::Approx(2.0));
    CHECK(f.rattlers == 3);
    CHECK(f.coordination_without_rattlers == 0.0);

    // a fourth disk touching only the first: in the first pass the first keeps 3 contacts and
    // the others fall; in the second the first has none left. All four are rattlers.
    p.add_with_density(c - vec<double, 2>{a, 0}, r, 20.0);
    const auto g = fabric_of(p, box);
    CHECK(g.contacts == 4);
    // one more contact along x: Σ n⊗n = (3/2) I + e_x e_x, F = 2 Σ/4
    CHECK(g.tensor(0, 0) == doctest::Approx(2 * 2.5 / 4));
    CHECK(g.tensor(1, 1) == doctest::Approx(2 * 1.5 / 4));
    CHECK(g.anisotropy == doctest::Approx((0.75 - 1.25) / 2.0));
    CHECK(g.coordination == doctest::Approx(2.0));
    CHECK(g.rattlers == 4);
  }
  {
    // open chain of three along x: two contacts along e_x, F_xx = 2·2/3, anisotropy −1
    particles<double, 2> p;
    for (int i = 0; i < 3; ++i) p.add_with_density(c + vec<double, 2>{i * a, 0}, r, 20.0);
    const auto f = fabric_of(p, box);
    CHECK(f.contacts == 2);
    CHECK(f.tensor(0, 0) == doctest::Approx(4.0 / 3));
    CHECK(f.tensor(1, 1) == doctest::Approx(0.0).scale(1));
    CHECK(f.anisotropy == doctest::Approx(-1.0));
    CHECK(f.coordination == doctest::Approx(4.0 / 3));
    CHECK(f.rattlers == 3);
  }
}

TEST_CASE("fabric: the rattlers of a random packing are those removed round by round") {
  // disks at random positions, sized for about four contacts each: many have fewer, and removing
  // them leaves others short in turn; against the definition, every particle short of D + 1
  // contacts among the rest removed at once, then the counts again
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = fabric_radius;
  const int n = 600;
  const vec<double, 2> box{40 * r, 40 * r};  // n π r² / area ≈ 1.18: contacts ≈ 4.7 per disk
  particles<double, 2> p;
  for (int i = 0; i < n; ++i)
    p.add_with_density(vec<double, 2>{u(rng) * box[0], u(rng) * box[1]}, r * (0.8 + 0.4 * u(rng)),
                       20.0);
  auto q = p;
  granum::particle_system sys(contact::linear_spring_dashpot<double>(1e4, 0.0),
                              boundary::periodic_box<2>(box), neighbor::all_pairs{});
  sys.prepare(q);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> contacts;
  sys.for_each_contact(q, [&](const auto& c) { contacts.emplace_back(c.i, c.j); });
  std::vector<char> gone(n, 0);
  std::size_t rounds = 0;
  for (bool changed = true; changed; ++rounds) {
    std::vector<int> z(n, 0);
    for (auto [i, j] : contacts)
      if (!gone[i] && !gone[j]) ++z[i], ++z[j];
    changed = false;
    for (int i = 0; i < n; ++i)
      if (!gone[i] && z[i] < 3) gone[i] = 1, changed = true;
  }
  std::size_t rattlers = 0, kept_contacts = 0;
  for (char g : gone) rattlers += std::size_t(g);
  for (auto [i, j] : contacts) kept_contacts += std::size_t(!gone[i] && !gone[j]);
  REQUIRE(rounds > 3);  // removals cascade
  REQUIRE(rattlers > 20);
  REQUIRE(rattlers < std::size_t(n) / 2);
  const auto f = observe::fabric(sys, q);
  CHECK(f.contacts == contacts.size());
  CHECK(f.rattlers == rattlers);
  CHECK(f.coordination_without_rattlers ==
        doctest::Approx(2.0 * double(kept_contacts) / double(n - int(rattlers))));
}

TEST_CASE("fabric: a stretched triangular crystal, with a vacancy and a rattler in it") {
  // bond angle θ to x: per disk Σ n⊗n = diag(2 + 4cos²θ, 4 sin²θ), tr = 6 = coordination
  const double r = fabric_radius, ax = 1.9 * r, bond = 1.7 * r;
  const double h = std::sqrt(bond * bond - 0.25 * ax * ax), c2 = 0.25 * ax * ax / (bond * bond);
  const int nx = 6, ny = 6, n = nx * ny;
  const vec<double, 2> box{nx * ax, ny * h};
  auto p = stretched_triangular(nx, ny, ax, h);
  const auto f = fabric_of(p, box);
  CHECK(f.contacts == 3 * std::size_t(n));
  CHECK(f.tensor(0, 0) == doctest::Approx(2 + 4 * c2));
  CHECK(f.tensor(1, 1) == doctest::Approx(4 * (1 - c2)));
  CHECK(f.tensor(0, 1) == doctest::Approx(0.0).scale(1));
  CHECK(f.anisotropy == doctest::Approx((4 * (1 - c2) - 2 - 4 * c2) / 6));
  CHECK(f.coordination == doctest::Approx(6.0));
  CHECK(f.rattlers == 0);
  CHECK(f.coordination_without_rattlers == doctest::Approx(6.0));

  // a vacancy: its six contacts (two per bond direction) go; a small disk in it touching nobody
  // is a rattler; its neighbours keep five contacts each
  const std::size_t hole = std::size_t(2 * nx + 2);
  const vec<double, 2> centre = p.positions()[hole];
  particles<double, 2> q;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (i != hole) q.add_with_density(p.positions()[i], r, 20.0);
  q.add_with_density(centre, 0.45 * r, 20.0);  // 1.45 r from touching, 1.7 r away
  const auto g = fabric_of(q, box);
  const double contacts = 3.0 * n - 6;
  CHECK(g.contacts == std::size_t(contacts));
  // the crystal's Σ_c n⊗n = (n/2) diag(2 + 4c², 4s²) loses two bonds of each direction
  CHECK(g.tensor(0, 0) == doctest::Approx(2 * ((n - 2) / 2.0) * (2 + 4 * c2) / n));
  CHECK(g.tensor(1, 1) == doctest::Approx(2 * ((n - 2) / 2.0) * 4 * (1 - c2) / n));
  CHECK(g.coordination == doctest::Approx(2 * contacts / n));
  CHECK(g.rattlers == 1);
  CHECK(g.coordination_without_rattlers == doctest::Approx(2 * contacts / (n - 1)));

  // the small disk moved to touch one neighbour (along +x): one more contact, still a rattler
  particles<double, 2> s = q;
  // 1.9r − 0.53r = 1.37r < 1.45r from the +x neighbour, 1.47r > 1.45r from the two beside it
  s.positions().back()[0] += 0.53 * r;
  const auto k = fabric_of(s, box);
  CHECK(k.contacts == std::size_t(contacts) + 1);
  CHECK(k.tensor(0, 0) == doctest::Approx(g.tensor(0, 0) + 2.0 / n));
  CHECK(k.tensor(1, 1) == doctest::Approx(g.tensor(1, 1)));
  CHECK(k.coordination == doctest::Approx(2 * (contacts + 1) / n));
  CHECK(k.rattlers == 1);
  CHECK(k.coordination_without_rattlers == doctest::Approx(2 * contacts / (n - 1)));

  // trace.csv writes both coordinations, the rattler-free one as its last column
  std::string last;
  const auto row = trace_row(s, box, last);
  CHECK(last == "coordination_without_rattlers");
  CHECK(row.at("coordination") == doctest::Approx(2 * (contacts + 1) / n));
  CHECK(row.at("coordination_without_rattlers") == doctest::Approx(2 * contacts / (n - 1)));
  CHECK(trace_row(p, box, last).at("coordination_without_rattlers") == doctest::Approx(6.0));
}

}  // namespace granum_test_contact
