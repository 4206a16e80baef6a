// Two-disk head-on collision against the linear damped oscillator (SPEC §1).
#include <doctest/doctest.h>

#include <cmath>
#include <type_traits>
#include <utility>
#include <vector>

#include "granum/contact/tangential.hpp"
#include "support.hpp"

namespace granum_test_collision {

namespace {
using namespace granum;

struct collision_measure {
  double contact_time;
  double restitution;
};

// Lagrange-quadratic root of δ(t) through three samples around a sign change.
double crossing(double t0, double dt, double d0, double d1, double d2) {
  // δ(s) at s = 0, 1, 2 (units of dt); find the root between the samples with the sign change.
  const double a = 0.5 * (d0 - 2 * d1 + d2), b = -1.5 * d0 + 2 * d1 - 0.5 * d2, c = d0;
  double s;
  if (std::abs(a) < 1e-300) {
    s = -c / b;
  } else {
    const double disc = std::sqrt(std::max(0.0, b * b - 4 * a * c));
    const double s1 = (-b - disc) / (2 * a), s2 = (-b + disc) / (2 * a);
    s = (s1 >= -1e-9 && s1 <= 2 + 1e-9) ? s1 : s2;
  }
  return t0 + s * dt;
}

/// A head-on collision of two equal disks (spheres) at relative speed 2 × 0.05 m/s, from touching:
/// the overlap after every step, until it turns negative (separated) or max_steps.
template <int D>
struct head_on {
  std::vector<double> overlap{0.0};
  double relative_speed_after = 0;
  static constexpr double speed = 0.05;

  head_on(double radius, double stiffness, double damping, double dt, std::size_t max_steps) {
    particles<double, D> p;
    vec<double, D> x0 = vec<double, D>::Constant(0.5), x1 = x0;
    // start exactly at contact so that the entry crossing is t = 0
    x1[0] += 2 * radius;
    vec<double, D> v0 = vec<double, D>::Zero(), v1 = v0;
    v0[0] = speed;
    v1[0] = -speed;
    p.add_with_density(x0, radius, 20.0, v0);
    p.add_with_density(x1, radius, 20.0, v1);
    granum::particle_system sys(contact::linear_spring_dashpot<double>(stiffness, damping),
                                boundary::periodic_box<D>(vec<double, D>::Ones()),
                                neighbor::all_pairs{});
    auto record = [&](const auto&, const auto& q, const step_info& s) {
      if (s.step == 0) return observer_action::proceed;
      const double d = (q.positions()[1] - q.positions()[0]).norm();
      overlap.push_back(2 * radius - d);
      return overlap.back() < 0 && overlap.size() > 3 ? observer_action::stop
                                                      : observer_action::proceed;
    };
    const auto result = integrate_steps(velocity_verlet{}, sys, p, dt, max_steps, record);
    CHECK(result.status != run_status::diverged);
    relative_speed_after = p.velocities()[1][0] - p.velocities()[0][0];
  }
};

template <int D>
collision_measure collide(double radius, double stiffness, double damping, double dt) {
  const head_on<D> run(radius, stiffness, damping, dt, 1'000'000);
  const auto& overlap = run.overlap;
  REQUIRE(overlap.back() < 0);
  const std::size_t k = overlap.size() - 1;  // first sample with δ < 0
  const double t_out = crossing(double(k - 2) * dt, dt, overlap[k - 2], overlap[k - 1], overlap[k]);
  return {t_out, run.relative_speed_after / (2 * head_on<D>::speed)};
}

double slope(const std::vector<double>& h, const std::vector<double>& e) {
  const std::size_t n = h.size();
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = std::log(h[i]), y = std::log(e[i]);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

constexpr double k = 1e4, gamma_n = 0.2938, r_small = 3.7e-3, r_large = 7.4e-3, rho = 20.0;

}  // namespace

TEST_CASE_TEMPLATE("analytic contact time and restitution of Table 1", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  for (double radius : {r_small, r_large}) {
    const double m = rho * ball_volume<D>(radius);
    const double mstar = contact::reduced_mass(m, m);
    if (contact::is_overdamped(k, gamma_n, mstar)) continue;  // 3D small spheres (SPEC §1)
    const double tc = contact::collision_time(k, gamma_n, mstar);
    const double r = contact::restitution(k, gamma_n, mstar);
    if (D == 2) {
      // SPEC §1 values for disks
      CHECK(tc == doctest::Approx(radius == r_small ? 6.53e-4 : 1.30e-3).epsilon(3e-3));
      CHECK(r == doctest::Approx(radius == r_small ? 0.800 : 0.895).epsilon(2e-3));
    }
    // Table 1's Δt in 2D; in 3D, where Table 1's damping leaves large spheres at r ≈ 0.3 and the
    // first-order dashpot error is larger, t_c/100
    const double dt = D == 2 ? 1.3e-5 : tc / 100;
    const auto measured = collide<D>(radius, k, gamma_n, dt);
    INFO("D = " << D << ", radius " << radius << ": t_c " << measured.contact_time << " vs " << tc
                << ", r " << measured.restitution << " vs " << r);
    CHECK(std::abs(measured.contact_time / tc - 1) < 0.01);
    CHECK(std::abs(measured.restitution / r - 1) < 0.01);
  }
}

TEST_CASE("Table 1 is self-consistent: Δt ≈ t_c/50 of the smallest pair") {
  const double m = rho * ball_volume<2>(r_small);
  const double tc = contact::collision_time(k, gamma_n, contact::reduced_mass(m, m));
  CHECK(tc / 1.3e-5 == doctest::Approx(50).epsilon(0.01));
  CHECK(contact::recommended_time_step(k, gamma_n, contact::reduced_mass(m, m)) ==
        doctest::Approx(1.3e-5).epsilon(0.01));
}

TEST_CASE("velocity Verlet: contact time converges at second order without damping") {
  const double m = rho * ball_volume<2>(r_small);
  const double mstar = contact::reduced_mass(m, m);
  const double tc = contact::collision_time(k, 0.0, mstar);
  std::vector<double> steps, errors;
  for (double divisions : {20.0, 40.0, 80.0, 160.0}) {
    const double dt = tc / divisions;
    const auto c = collide<2>(r_small, k, 0.0, dt);
    steps.push_back(dt);
    errors.push_back(std::abs(c.contact_time - tc) / tc);
    MESSAGE("dt = t_c/" << divisions << ": relative t_c error " << errors.back() << ", restitution "
                        << c.restitution);
  }
  const double order = slope(steps, errors);
  MESSAGE("observed order " << order);
  CHECK(order > 1.8);
  CHECK(order < 2.3);
}

TEST_CASE("velocity Verlet: first order or better with the dashpot") {
  const double m = rho * ball_volume<2>(r_small);
  const double mstar = contact::reduced_mass(m, m);
  const double tc = contact::collision_time(k, gamma_n, mstar);
  const double r = contact::restitution(k, gamma_n, mstar);
  std::vector<double> steps, time_errors, restitution_errors;
  for (double divisions : {20.0, 40.0, 80.0, 160.0}) {
    const double dt = tc / divisions;
    const auto c = collide<2>(r_small, k, gamma_n, dt);
    steps.push_back(dt);
    time_errors.push_back(std::abs(c.contact_time - tc) / tc);
    restitution_errors.push_back(std::abs(c.restitution - r) / r);
    MESSAGE("dt = t_c/" << divisions << ": t_c error " << time_errors.back()
                        << ", restitution error " << restitution_errors.back());
  }
  const double time_order = slope(steps, time_errors);
  const double restitution_order = slope(steps, restitution_errors);
  MESSAGE("observed orders: contact time " << time_order << ", restitution " << restitution_order);
  CHECK(time_order > 0.9);
  CHECK(restitution_order > 0.9);
}

namespace {

/// Four equal disks in a closed chain along x (spacing a < 2r, each touching its two
/// neighbours): the mode in which neighbours move in opposition, x_i = x_i⁰ + (−1)^i u, obeys
/// m ü = −4k u − 4γ_n u̇ exactly while the contacts stay closed, an oscillator of stiffness 4k,
/// damping 4γ_n and mass m. Runs it from u = u0 at rest and returns u after each step (until
/// |u| exceeds 1 % of r or `steps` steps).
std::vector<double> chain_mode(double stiffness, double damping, double dt, std::size_t steps) {
  const double r = 5e-3, a = 1.8 * r, u0 = 1e-6 * r;
  particles<double, 2> p;
  for (int i = 0; i < 4; ++i)
    p.add_with_density(vec<double, 2>{(i + 0.5) * a + (i % 2 ? -u0 : u0), 10 * r}, r, rho);
  granum::particle_system sys(contact::linear_spring_dashpot<double>(stiffness, damping),
                              boundary::periodic_box<2>(vec<double, 2>{4 * a, 20 * r}),
                              neighbor::all_pairs{});
  std::vector<double> mode;
  auto record = [&](const auto&, const auto& q, const step_info&) {
    double u = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const double x = q.positions()[i][0], x0 = (double(q.ids()[i]) + 0.5) * a;
      u += (q.ids()[i] % 2 ? -0.25 : 0.25) * (x - x0);
    }
    mode.push_back(u);
    return std::abs(u) > 1e-2 * r ? observer_action::stop : observer_action::proceed;
  };
  const auto run = integrate_steps(velocity_verlet{}, sys, p, dt, steps, record);
  CHECK(run.status != run_status::diverged);
  return mode;
}

/// Least-squares trace and determinant of the 2×2 recurrence u_{n+1} = T u_n − Δ u_{n−1} that
/// any two-variable linear step obeys (Cayley–Hamilton), from the first `count` samples.
std::pair<double, double> recurrence(const std::vector<double>& u, std::size_t count) {
  double s11 = 0, s12 = 0, s22 = 0, b1 = 0, b2 = 0;
  for (std::size_t n = 1; n + 1 < std::min(count, u.size()); ++n) {
    s11 += u[n] * u[n], s12 -= u[n] * u[n - 1], s22 += u[n - 1] * u[n - 1];
    b1 += u[n] * u[n + 1], b2 -= u[n - 1] * u[n + 1];
  }
  const double det = s11 * s22 - s12 * s12;
  return {(b1 * s22 - b2 * s12) / det, (s11 * b2 - s12 * b1) / det};
}

}  // namespace

TEST_CASE("velocity Verlet with a dashpot: stable below (2/ω₀)(sqrt(1+ζ²) − ζ), diverging above") {
  const double m = rho * ball_volume<2>(5e-3);
  for (double zeta : {0.0, 0.2, 1.0, 3.0}) {
    // the chain's mode: stiffness 4k, damping 4γ_n, mass m; ζ = 4γ_n/(2 sqrt(4k m))
    const double damping = zeta * std::sqrt(k * m);
    const double limit = contact::stability_limit(4 * k, 4 * damping, m);
    CHECK(limit == doctest::Approx(2 / std::sqrt(4 * k / m) * (std::sqrt(1 + zeta * zeta) - zeta))
                       .epsilon(1e-14));
    for (double factor : {0.99, 1.01}) {
      const double dt = factor * limit;
      const double s = std::sqrt(4 * k / m) * dt, two_zeta_s = 4 * damping * dt / m;
      const auto u = chain_mode(k, damping, dt, 3000);
      const auto [trace, determinant] = recurrence(u, 120);
      const double rho_step = contact::step_amplification(4 * k, 4 * damping, m, dt);
      double peak = 0;
      for (double x : u) peak = std::max(peak, std::abs(x));
      const double growth = std::abs(u.back() / u[u.size() / 2]);
      MESSAGE("ζ = " << zeta << ", Δt = " << factor << " × limit: trace " << trace << " (step "
                     << 2 - s * s - two_zeta_s << "), determinant " << determinant << " (step "
                     << 1 - two_zeta_s << "), spectral radius " << rho_step << ", " << u.size()
                     << " steps, peak |u|/u0 " << peak / std::abs(u.front()));
      // the run's step matrix is the derivation's M (dashpot at the half-step velocity)
      CHECK(trace == doctest::Approx(2 - s * s - two_zeta_s).epsilon(1e-6));
      CHECK(determinant == doctest::Approx(1 - two_zeta_s).scale(1).epsilon(1e-6));
      if (factor < 1) {
        CHECK(rho_step <= 1 + 1e-12);
        CHECK(u.size() == 3001);  // step 0 and 3000 steps: never left the linear range
        CHECK(peak < 20 * std::abs(u.front()));
      } else {
        CHECK(rho_step > 1);
        CHECK(std::abs(u.back()) > 1e3 * std::abs(u.front()));  // grew until stopped
        // |u| grows by the spectral radius per step (the dominant eigenvalue is real, < −1)
        const double measured = std::pow(growth, 1.0 / double(u.size() - 1 - u.size() / 2));
        CHECK(measured == doctest::Approx(rho_step).epsilon(1e-3));
      }
    }
  }
}

TEST_CASE("the time-step check refuses a step just above the damped pair limit") {
  const double m = rho * ball_volume<2>(r_small), mstar = contact::reduced_mass(m, m);
  const double damping = std::sqrt(k * mstar);  // ζ = 0.5: the limit is 0.618 × 2/ω₀
  const double limit = contact::stability_limit(k, damping, mstar);
  CHECK(limit / contact::stability_limit(k, mstar) == doctest::Approx(std::sqrt(1.25) - 0.5));
  particles<double, 2> p;
  p.add_with_density({0.1, 0.1}, r_small, rho);
  p.add_with_density({0.2, 0.1}, r_small, rho);
  const contact::linear_spring_dashpot<double> law(k, damping);
  CHECK_THROWS_WITH_AS(check_time_step(law, p, 1.001 * limit), doctest::Contains("ζ = "),
                       invalid_input);
  CHECK_NOTHROW(check_time_step(law, p, 0.999 * limit));
}

TEST_CASE("Hertz: a step above the limit at the expected overlap warns, and the guard stops it") {
  // the closed chain of four disks (see chain_mode) with Hertz contacts at overlap δ0 = 0.1 r:
  // linearised, the opposed mode is an oscillator of stiffness 4κ(δ0), κ = (3/2) k_H δ0^{1/2}
  const double r = 5e-3, overlap = 0.1 * r, a = 2 * r - overlap, hertz_k = 1e7;
  const double m = rho * ball_volume<2>(r);
  const double kappa = 1.5 * hertz_k * std::sqrt(overlap);
  const double mode_limit = contact::stability_limit(4 * kappa, 0.0, m);
  CHECK(contact::hertz_stability_limit(hertz_k, 0.0, m, overlap) ==
        doctest::Approx(contact::stability_limit(kappa, 0.0, m)));
  // the collision overlap: ½ m* v² = (2/5) k_H δ^{5/2}
  const double delta = contact::hertz_collision_overlap(hertz_k, 0.5 * m, 0.3);
  CHECK(0.4 * hertz_k * std::pow(delta, 2.5) == doctest::Approx(0.5 * 0.5 * m * 0.09));
  for (double factor : {0.5, 3.0}) {
    particles<double, 2> p;
    for (int i = 0; i < 4; ++i)
      p.add_with_density(vec<double, 2>{(i + 0.5) * a + (i % 2 ? -1e-3 : 1e-3) * r, 10 * r}, r,
                         rho);
    granum::particle_system sys(contact::hertz<double>(hertz_k, 0.0),
                                boundary::periodic_box<2>(vec<double, 2>{4 * a, 20 * r}),
                                neighbor::all_pairs{});
    const auto run = integrate_steps(velocity_verlet{}, sys, p, factor * mode_limit, 20000);
    const std::string warning = run.warnings.empty() ? "none" : run.warnings[0];
    MESSAGE("Hertz chain at " << factor << " × its linearised limit: "
                              << std::string(to_string(run.status)) << " after " << run.steps
                              << " steps; " << run.message << "; warning: " << warning);
    if (factor < 1) {
      CHECK(run.ok());
      CHECK(run.steps == 20000);
      CHECK(run.warnings.empty());
    } else {
      REQUIRE(run.warnings.size() == 1);
      CHECK(run.warnings[0].find("stability limit") != std::string::npos);
      CHECK(run.status == run_status::diverged);
      CHECK(run.message.find(detail::concat("at step ", run.steps)) != std::string::npos);
      // the pair that went too deep, by id: neighbours in the chain
      const auto deepest = observe::deepest_contact(sys, p);
      MESSAGE("deepest contact: particles " << deepest.first << " and " << deepest.second
                                            << ", δ/(r_i + r_j) = " << deepest.relative_overlap);
      CHECK(deepest.relative_overlap > decltype(sys)::divergence_overlap);
      CHECK((std::abs(deepest.first - deepest.second) == 1 ||
             std::abs(deepest.first - deepest.second) == 3));
    }
  }
}

TEST_CASE("stiffness over six orders of magnitude at the recommended step: t_c, r within 1 %") {
  const double m = rho * ball_volume<2>(r_small), mstar = contact::reduced_mass(m, m);
  for (double stiffness : {1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8}) {
    // a dashpot of fixed restitution 0.8 (ζ = 0.071) over six orders, and the seed's dashpot
    // from k = 1e3 (ζ from 0.22 to 7e-4 at 1e8). At k = 1e2 the seed's dashpot has ζ = 0.71,
    // r = 0.043, and the dashpot's first-order error at t_c/50 makes r 24 % low
    // (docs/time_step.md): not a case t_c/50 resolves to 1 %.
    std::vector<double> dampings{contact::parameters_from_collision(
                                     contact::collision_time(stiffness, 0.0, mstar), 0.8, mstar)
                                     .damping};
    if (stiffness >= 1e3) dampings.push_back(gamma_n);
    for (double damping : dampings) {
      const double tc = contact::collision_time(stiffness, damping, mstar);
      const double r = contact::restitution(stiffness, damping, mstar);
      const double dt = contact::recommended_time_step(stiffness, damping, mstar);
      CHECK(dt < contact::stability_limit(stiffness, damping, mstar));
      const auto c = collide<2>(r_small, stiffness, damping, dt);
      INFO("k = " << stiffness << " N/m, γ_n = " << damping << " N s/m: t_c " << c.contact_time
                  << " vs " << tc << ", r " << c.restitution << " vs " << r);
      CHECK(std::abs(c.contact_time / tc - 1) < 0.01);
      CHECK(std::abs(c.restitution / r - 1) < 0.01);
    }
  }
}

TEST_CASE("an overdamped contact: the overlap follows the analytic overdamped solution") {
  // m* δ̈ = −k δ − γ_n δ̇ with δ(0) = 0, δ̇(0) = v₀ and ζ > 1: the roots λ± = ω₀(−ζ ± sqrt(ζ² − 1))
  // give δ(t) = v₀ (e^{λ+ t} − e^{λ− t})/(λ+ − λ−) > 0 for all t > 0 (the disks never separate:
  // the law is not clipped, so the dashpot pulls them together as δ → 0)
  const double m = rho * ball_volume<2>(r_small), mstar = contact::reduced_mass(m, m);
  const double zeta = 3.0, w0 = std::sqrt(k / mstar), damping = 2 * zeta * std::sqrt(k * mstar);
  const double root = std::sqrt(zeta * zeta - 1), fast = w0 * (-zeta - root),
               slow = w0 * (-zeta + root);
  const double v0 = 2 * head_on<2>::speed;
  auto exact = [&](double t) {
    return v0 * (std::exp(slow * t) - std::exp(fast * t)) / (slow - fast);
  };
  const double horizon = 3.0 / -slow;  // three slow time constants
  std::vector<double> steps, errors;
  for (double per_fast : {100.0, 200.0, 400.0}) {
    const double dt = 1.0 / (-fast * per_fast);
    const head_on<2> run(r_small, k, damping, dt, std::size_t(horizon / dt));
    REQUIRE(run.overlap.size() == std::size_t(horizon / dt) + 1);
    double worst = 0, peak = 0;
    for (std::size_t n = 0; n < run.overlap.size(); ++n) {
      CHECK(run.overlap[n] >= 0);
      worst = std::max(worst, std::abs(run.overlap[n] - exact(double(n) * dt)));
      peak = std::max(peak, exact(double(n) * dt));
    }
    steps.push_back(dt);
    errors.push_back(worst / peak);
    MESSAGE("overdamped ζ = 3, Δt = 1/("
            << per_fast << " |λ−|): max |δ − δ_exact| / max δ = " << errors.back());
  }
  CHECK(errors.front() < 0.01);
  const double order = slope(steps, errors);
  MESSAGE("observed order " << order);
  CHECK(order > 0.9);
}

// ---- tangential friction (contact/tangential.hpp) against the analytic stick–slip answer ----

namespace {
template <class S, int D>
vec<S, D> axis(int a) {
  vec<S, D> e = vec<S, D>::Zero();
  e[a] = S(1);
  return e;
}
}  // namespace

TEST_CASE_TEMPLATE("tangential spring under a constant slide: stick, then slip at μ f_n", T,
                   std::pair<double, std::integral_constant<int, 2>>,
                   std::pair<double, std::integral_constant<int, 3>>,
                   std::pair<float, std::integral_constant<int, 3>>) {
  using S = typename T::first_type;
  constexpr int D = T::second_type::value;
  // n along y; the contact point of i slides at u along x (plus a normal part the law ignores)
  const S kt = 2e3, gt = 0.05, mu = 0.4, fn = 3, dt = 1e-4, u = 0.2;
  const contact::linear_coulomb_friction<S> law(kt, gt, mu);
  const vec<S, D> n = axis<S, D>(1);
  const vec<S, D> v = u * axis<S, D>(0) + S(0.7) * n;
  contact::tangential_spring<S, D> h;
  // sliding starts at the first step with k_t u t + γ_t u > μ f_n
  const double onset = (double(mu) * fn - double(gt) * u) / (double(kt) * u);
  const double eps = std::is_same_v<S, float> ? 1e-5 : 1e-12;
  bool slid = false;
  for (int step = 1; step <= 200; ++step) {
    const auto r = law.update(h, {n, v, fn, dt});
    const double t = step * double(dt);
    if (t < onset * (1 - 1e-9)) {  // sticking: ξ = u t, f_t = −(k_t u t + γ_t u) x̂
      CHECK_FALSE(r.sliding);
      CHECK(double(h.displacement[0]) == doctest::Approx(u * t).epsilon(eps));
      CHECK(double(r.force[0]) == doctest::Approx(-(kt * u * t + gt * u)).epsilon(eps));
      // −f_t·v_t Δt − ΔE_t = γ_t u² Δt + k_t u² Δt²/2
      CHECK(double(r.dissipation) ==
            doctest::Approx(gt * u * u * dt + 0.5 * kt * u * u * dt * dt).epsilon(100 * eps));
    } else if (t > onset * (1 + 1e-9)) {  // sliding: |f_t| = μ f_n against the slide
      CHECK(r.sliding);
      CHECK(double(r.force[0]) == doctest::Approx(-mu * fn).epsilon(eps));
      CHECK(double(h.displacement[0]) == doctest::Approx((mu * fn - gt * u) / kt).epsilon(eps));
      if (slid)  // steady sliding: the spring is unchanged and the slip dissipates μ f_n u Δt
        CHECK(double(r.dissipation) == doctest::Approx(mu * fn * u * dt).epsilon(100 * eps));
      slid = true;
    }
    for (int a = 1; a < D; ++a) CHECK(r.force[a] == S(0));  // no normal or out-of-plane part
  }
  CHECK(slid);
}

TEST_CASE_TEMPLATE("the stored spring turns with the pair and keeps its length", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const contact::linear_coulomb_friction<double> law(1e3, 0.0, 10.0);
  contact::tangential_spring<double, D> h;
  h.displacement = 1e-4 * axis<double, D>(0);  // tangent to n = ŷ
  const double theta = 0.3;
  vec<double, D> n = vec<double, D>::Zero();
  n[0] = -std::sin(theta), n[1] = std::cos(theta);  // n turned by θ about z
  const auto r = law.update(h, {n, vec<double, D>::Zero(), 1.0, 1e-4});
  CHECK(h.displacement.norm() == doctest::Approx(1e-4).epsilon(1e-14));
  CHECK(std::abs(h.displacement.dot(n)) < 1e-18);
  // turned about z with the pair: ξ = 1e-4 (cos θ, sin θ)
  CHECK(h.displacement[0] == doctest::Approx(1e-4 * std::cos(theta)).epsilon(1e-12));
  CHECK(h.displacement[1] == doctest::Approx(1e-4 * std::sin(theta)).epsilon(1e-12));
  CHECK(r.force.norm() == doctest::Approx(1e3 * 1e-4).epsilon(1e-12));
  CHECK(std::abs(r.dissipation) < 1e-18);  // turning stores and dissipates nothing
  CHECK(law.energy(h) == doctest::Approx(0.5 * 1e3 * 1e-8).epsilon(1e-12));
}

TEST_CASE("no friction where the normal force pulls, and bad parameters are refused") {
  const contact::linear_coulomb_friction<double> law(1e3, 0.1, 0.5);
  contact::tangential_spring<double, 2> h;
  const auto r = law.update(h, {vec<double, 2>(0, 1), vec<double, 2>(0.1, 0), -2.0, 1e-4});
  CHECK(r.sliding);
  CHECK(r.force.norm() == 0.0);
  CHECK(h.displacement[0] == doctest::Approx(-0.1 * 0.1 / 1e3));  // −γ_t v_t / k_t
  CHECK_THROWS_WITH_AS(contact::linear_coulomb_friction<double>(0.0, 0.1, 0.5),
                       doctest::Contains("tangential stiffness"), invalid_input);
  CHECK_THROWS_WITH_AS(contact::linear_coulomb_friction<double>(1e3, -1.0, 0.5),
                       doctest::Contains("tangential damping"), invalid_input);
  CHECK_THROWS_WITH_AS(contact::linear_coulomb_friction<double>(1e3, 0.1, -0.5),
                       doctest::Contains("friction coefficient"), invalid_input);
}

TEST_CASE_TEMPLATE("rolling without slipping: the contact point is at rest; the torque is a n × f", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  using contact::angular;
  // i (radius r) rolls along x on j at rest below it: n = ŷ from j to i, ω = −v/r about z
  const double r = 0.01, v = 0.3;
  const vec<double, D> n = axis<double, D>(1), vi = v * axis<double, D>(0);
  angular<double, D> omega_i, omega_j;
  if constexpr (D == 2) {
    omega_i = -v / r, omega_j = 0;
  } else {
    omega_i = vec<double, 3>(0, 0, -v / r), omega_j = vec<double, 3>::Zero();
  }
  const auto vc = contact::relative_contact_velocity<double, D>(vi, vec<double, D>::Zero(), omega_i,
                                                                omega_j, n, r, 0.02);
  CHECK(vc.norm() < 1e-15);
  // sliding instead (ω = 0): the contact point moves at v
  const auto vs = contact::relative_contact_velocity<double, D>(
      vi, vec<double, D>::Zero(), omega_j, omega_j, n, r, 0.02);
  CHECK(vs[0] == doctest::Approx(v));
  // a force F x̂ at the contact point (−r n) turns i by +r F about z
  const auto tau = contact::moment<double, D>((-r * n).eval(), (2.0 * axis<double, D>(0)).eval());
  if constexpr (D == 2) {
    CHECK(tau == doctest::Approx(2.0 * r));
  } else {
    CHECK(tau[2] == doctest::Approx(2.0 * r));
    CHECK(tau[0] == 0.0);
  }
}

TEST_CASE_TEMPLATE("Mindlin at a constant contact radius: the linear law's stick–slip with k_t = 8 G* a", T,
                   std::integral_constant<int, 2>, std::integral_constant<int, 3>) {
  constexpr int D = T::value;
  const double G = 2e6, a = 1e-4, gt = 0.02, mu = 0.3, fn = 2, dt = 1e-5, u = 0.5;
  const double kt = 8 * G * a;  // 1600 N/m
  const contact::mindlin_coulomb_friction<double> law(G, gt, mu);
  CHECK(law.stiffness(a) == doctest::Approx(kt));
  const vec<double, D> n = axis<double, D>(1), v = u * axis<double, D>(0);
  contact::mindlin_spring<double, D> h;
  h.contact_radius = a;
  const double onset = (mu * fn - gt * u) / (kt * u);
  bool slid = false;
  for (int step = 1; step <= 200; ++step) {
    const auto r = law.update(h, {n, v, fn, dt, a});
    const double t = step * dt;
    if (t < onset * (1 - 1e-9)) {
      CHECK_FALSE(r.sliding);
      CHECK(r.force[0] == doctest::Approx(-(kt * u * t + gt * u)).epsilon(1e-12));
      CHECK(r.dissipation == doctest::Approx(gt * u * u * dt + 0.5 * kt * u * u * dt * dt).epsilon(1e-9));
    } else if (t > onset * (1 + 1e-9)) {
      CHECK(r.sliding);
      CHECK(r.force[0] == doctest::Approx(-mu * fn).epsilon(1e-12));
      CHECK(h.force[0] == doctest::Approx(-(mu * fn - gt * u)).epsilon(1e-12));
      if (slid) CHECK(r.dissipation == doctest::Approx(mu * fn * u * dt).epsilon(1e-9));
      slid = true;
    }
  }
  CHECK(slid);
}

TEST_CASE("Mindlin while the contact radius changes: unloading scales F with a, no energy is created") {
  const double G = 2e6, a0 = 1e-4, dt = 1e-5;
  const contact::mindlin_coulomb_friction<double> law(G, 0.0, 10.0);  // μ large: it sticks
  const vec<double, 2> n(0, 1), still = vec<double, 2>::Zero();
  contact::mindlin_spring<double, 2> h;
  h.contact_radius = a0;
  // a sticking tangential load first: F0 = −k_t u t
  for (int step = 0; step < 50; ++step) law.update(h, {n, vec<double, 2>(0.2, 0), 100.0, dt, a0});
  const double f0 = h.force[0];
  REQUIRE(f0 < 0);
  // unloading: F ∝ a, so E_t = |F|²/(16 G* a) ∝ a falls, and the fall is the step's dissipation
  double a = a0, energy = law.energy(h);
  for (int step = 0; step < 20; ++step) {
    a *= 0.95;
    const auto r = law.update(h, {n, still, 100.0, dt, a});
    CHECK(h.force[0] == doctest::Approx(f0 * a / a0).epsilon(1e-12));
    const double now = law.energy(h);
    CHECK(now == doctest::Approx(energy * 0.95).epsilon(1e-12));
    CHECK(r.dissipation == doctest::Approx(energy - now).epsilon(1e-12));
    CHECK(r.dissipation > 0);
    energy = now;
  }
  // loading again: F is kept, the stiffer spring holds less energy; none is created
  const double f1 = h.force[0];
  for (int step = 0; step < 20; ++step) {
    a *= 1.05;
    const auto r = law.update(h, {n, still, 100.0, dt, a});
    CHECK(h.force[0] == f1);
    CHECK(law.energy(h) < energy);
    CHECK(r.dissipation >= 0);
    energy = law.energy(h);
  }
  // an opened contact area holds nothing
  const auto r = law.update(h, {n, still, 100.0, dt, 0.0});
  CHECK(h.force.norm() == 0.0);
  CHECK(law.energy(h) == 0.0);
  CHECK(r.dissipation == doctest::Approx(energy));
  CHECK_THROWS_WITH_AS(contact::mindlin_coulomb_friction<double>(0.0, 0.0, 0.5),
                       doctest::Contains("effective shear modulus"), invalid_input);
}

}  // namespace granum_test_collision
