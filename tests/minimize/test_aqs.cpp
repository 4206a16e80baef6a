// Athermal quasi-static shear against slow dynamics, and the elastic moduli from the Hessian
// against the stress change of a small AQS step divided by its strain.
#include <doctest/doctest.h>

#include <optional>
#include <vector>

#include <granum/run/quasi_static.hpp>

#include "support.hpp"

namespace granum_test_aqs {

namespace {
using namespace granum;
namespace gm = granum::minimize;

constexpr double dashpot = 0.2938, background = 0.0294;

/// A relaxed random packing of n disks at packing fraction phi.
testing::scene<2> relaxed_packing(std::size_t n, double phi, std::uint64_t seed) {
  auto s = testing::random_disks<2>(n, phi, seed);
  granum::particle_system sys(contact::linear_spring_dashpot<double>(testing::stiffness, dashpot),
                              boundary::periodic_box<2>(s.lengths), neighbor::verlet_list<2>{});
  REQUIRE(gm::minimize(sys, s.p, gm::fire2{}, gm::convergence::relative(1e-12)).converged());
  return s;
}
}  // namespace

TEST_CASE("AQS stress follows slow dynamic shear (I ~ 1e-5) within 0.1 % of p") {
  const auto s = relaxed_packing(200, 0.86, 61);
  const double amplitude = 1e-3;
  const double m = 20.0 * ball_volume<2>(testing::min_radius);
  const double dt =
      contact::collision_time(testing::stiffness, dashpot, contact::reduced_mass(m, m)) / 50;
  const std::size_t steps = 200'000, samples = 10;
  const double duration = double(steps) * dt;
  using protocol = boundary::pure_shear<2, boundary::linear_ramp>;
  auto make_box = [&] {
    return boundary::periodic_box<2, protocol>(
        protocol(s.lengths, boundary::linear_ramp{amplitude, duration}));
  };
  // dynamics with the seed's damping
  std::vector<double> p_dyn, tau_dyn;
  {
    auto p = s.p;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(testing::stiffness, dashpot),
                                make_box(), neighbor::verlet_list<2>{},
                                granum::damping::background_friction<double>(background));
    auto watch = [&](const auto& sy, const auto& q, const step_info& info) {
      if (info.step % (steps / samples) != 0) return;
      const auto sigma = observe::stress(sy, q);
      p_dyn.push_back(observe::pressure<2>(sigma));
      tau_dyn.push_back(observe::deviatoric_stress<2>(sigma));
    };
    REQUIRE(integrate_steps(velocity_verlet{}, sys, p, dt, steps, watch).ok());
  }
  // AQS along the same path
  std::vector<double> p_aqs, tau_aqs;
  particles<double, 2> aqs_end;
  {
    auto p = s.p;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(testing::stiffness, dashpot),
                                make_box(), neighbor::verlet_list<2>{},
                                granum::damping::background_friction<double>(background));
    auto observer = [&](const auto& sy, const auto& q, const step_info& info) {
      CHECK(info.relaxation->converged());
      const auto sigma = observe::stress(sy, q);
      p_aqs.push_back(observe::pressure<2>(sigma));
      tau_aqs.push_back(observe::deviatoric_stress<2>(sigma));
    };
    const auto r =
        gm::aqs(sys, p, samples, 1, gm::trust_region{}, gm::convergence::relative(1e-10), observer);
    CHECK(r.status == run_status::completed);
    aqs_end = p;
  }
  // The quasi-static path is the energy's: the same AQS without the dashpot and the background
  // friction (which act on velocities only) must reach the same configurations.
  {
    auto p = s.p;
    granum::particle_system sys(contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
                                make_box(), neighbor::verlet_list<2>{});
    const auto r =
        gm::aqs(sys, p, samples, 1, gm::trust_region{}, gm::convergence::relative(1e-10));
    CHECK(r.status == run_status::completed);
    double moved = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      moved = std::max(moved, (p.positions()[i] - aqs_end.positions()[i]).norm());
    MESSAGE("AQS with and without damping: largest position difference " << moved << " m");
    CHECK(moved < 1e-9 * testing::min_radius);
  }
  REQUIRE(p_aqs.size() == samples + 1);
  REQUIRE(p_dyn.size() == samples + 1);
  double worst = 0;
  for (std::size_t k = 0; k <= samples; ++k) {
    worst = std::max({worst, std::abs(p_dyn[k] - p_aqs[k]) / p_aqs[k],
                      std::abs(tau_dyn[k] - tau_aqs[k]) / p_aqs[k]});
  }
  MESSAGE("p: " << p_aqs.front() << " -> " << p_aqs.back() << " N/m, τ: " << tau_aqs.front()
                << " -> " << tau_aqs.back() << " N/m (AQS); dynamics τ end " << tau_dyn.back()
                << "; worst |Δp|, |Δτ| over p = " << worst);
  CHECK(tau_aqs.back() > tau_aqs.front());
  CHECK(worst < 1e-3);
}

TEST_CASE("elastic moduli from the Hessian = stress change of a small AQS step / strain") {
  const auto s = relaxed_packing(300, 0.87, 67);
  granum::particle_system sys0(contact::linear_spring_dashpot<double>(testing::stiffness, dashpot),
                               boundary::periodic_box<2>(s.lengths), neighbor::verlet_list<2>{});
  auto p0 = s.p;
  REQUIRE(gm::minimize(sys0, p0, gm::trust_region{}, gm::convergence::relative(1e-12)).converged());
  const auto moduli = gm::elastic_moduli(sys0, p0);
  MESSAGE("B = " << moduli.bulk_modulus_B << " N/m (affine " << moduli.affine_bulk_modulus_B
                 << "), G = " << moduli.shear_modulus_G << " N/m (affine "
                 << moduli.affine_shear_modulus_G << "), p = " << moduli.pressure
                 << " N/m, CG iterations " << moduli.cg_iterations);
  REQUIRE(moduli.converged);
  CHECK(moduli.shear_modulus_G > 0);
  CHECK(moduli.shear_modulus_G < moduli.affine_shear_modulus_G);
  CHECK(moduli.bulk_modulus_B <= moduli.affine_bulk_modulus_B);
  const double h = 1e-7;
  // pure shear: λ = 1 + h, γ = 2 ln λ
  {
    using protocol = boundary::pure_shear<2, boundary::linear_ramp>;
    auto p = p0;
    granum::particle_system sys(
        contact::linear_spring_dashpot<double>(testing::stiffness, dashpot),
        boundary::periodic_box<2, protocol>(protocol(s.lengths, boundary::linear_ramp{h, 1.0})),
        neighbor::verlet_list<2>{});
    std::vector<double> tau, gamma, pressure;
    auto observer = [&](const auto& sy, const auto& q, const step_info& info) {
      REQUIRE(info.relaxation->converged());
      const auto sigma = observe::stress(sy, q, false);
      tau.push_back(observe::deviatoric_stress<2>(sigma));
      pressure.push_back(observe::pressure<2>(sigma));
      gamma.push_back(observe::deviatoric_strain(sy.boundary()));
    };
    gm::aqs(sys, p, 1, 1, gm::trust_region{}, gm::convergence::relative(1e-12), observer);
    const double g_step = 0.5 * (tau[1] - tau[0]) / (gamma[1] - gamma[0]);
    MESSAGE("AQS step: G = " << g_step << " N/m, dp/dγ = "
                             << (pressure[1] - pressure[0]) / (gamma[1] - gamma[0]));
    CHECK(moduli.shear_modulus_G == doctest::Approx(g_step).epsilon(2e-3));
    CHECK(moduli.dpressure_dshear ==
          doctest::Approx((pressure[1] - pressure[0]) / (gamma[1] - gamma[0]))
              .scale(moduli.shear_modulus_G)
              .epsilon(2e-3));
  }
  // isotropic compression: L → L e^{−h}, ε_v = 2h
  {
    using protocol = boundary::isotropic_strain<2>;
    auto p = p0;
    const vec<double, 2> l1 = s.lengths * std::exp(-h);
    granum::particle_system sys(contact::linear_spring_dashpot<double>(testing::stiffness, dashpot),
                                boundary::periodic_box<2, protocol>(protocol{s.lengths, l1, 1.0}),
                                neighbor::verlet_list<2>{});
    sys.prepare(p);
    const double p_before = observe::pressure<2>(observe::stress(sys, p, false));
    sys.advance_to(1.0, p);
    REQUIRE(gm::minimize(sys, p, gm::trust_region{}, gm::convergence::relative(1e-12)).converged());
    for (auto& v : p.velocities()) v.setZero();
    sys.law().normal_damping = 0;  // statics: the box's rate is not a velocity
    const double p_after = observe::pressure<2>(observe::stress(sys, p, false));
    const double b_step = 0.5 * (p_after - p_before) / (2 * h);
    MESSAGE("AQS step: B = " << b_step << " N/m");
    CHECK(moduli.bulk_modulus_B == doctest::Approx(b_step).epsilon(2e-3));
  }
}

TEST_CASE("a quasi-static run resumed from its state takes the steps of a whole run") {
  const auto s = relaxed_packing(120, 0.86, 73);
  using protocol = boundary::pure_shear<2, boundary::symmetric_sine>;
  const auto make_system = [&] {
    return granum::particle_system(contact::linear_spring_dashpot<double>(testing::stiffness, 0.0),
                                   boundary::periodic_box<2, protocol>(
                                       protocol(s.lengths, boundary::symmetric_sine{2e-3, 1.0})),
                                   neighbor::verlet_list<2>{});
  };
  const quasi_static<gm::fire2> aqs{6, {}, gm::convergence::relative(1e-11)};
  std::vector<double> whole_tau, resumed_tau;
  const auto record = [](std::vector<double>& tau) {
    return [&tau](const auto& sy, const auto& q, const step_info& info) {
      CHECK(info.relaxation->converged());
      tau.push_back(observe::deviatoric_stress<2>(observe::stress(sy, q, false)));
    };
  };
  auto p_whole = s.p;
  auto sys_whole = make_system();
  const auto whole = run_cycles(aqs, sys_whole, p_whole, 2, record(whole_tau));
  REQUIRE(whole.status == run_status::completed);
  CHECK(whole.steps == 12);
  CHECK(whole_tau.size() == 13);
  CHECK(whole.iterations > 0);

  // stopped after strain step 7 (a checkpoint there: system, particles, state), resumed
  auto p = s.p;
  auto sys = make_system();
  run_state state;
  std::optional<decltype(sys)> saved_system;
  std::optional<particles<double, 2>> saved_particles;
  run_state saved_state;
  auto checkpoint = [&](const auto& sy, const auto& q, const step_info& info) {
    if (info.step == 7) saved_system.emplace(sy), saved_particles.emplace(q), saved_state = state;
    return info.step == 9 ? observer_action::stop : observer_action::proceed;
  };
  const auto stopped = run_cycles(aqs, sys, p, 2, state, record(resumed_tau), checkpoint);
  CHECK(stopped.status == run_status::stopped);
  CHECK(state.step == 9);
  REQUIRE(saved_system);
  CHECK(saved_state.samples == 8);
  resumed_tau.resize(8);
  const auto resumed =
      run_cycles(aqs, *saved_system, *saved_particles, 2, saved_state, record(resumed_tau));
  REQUIRE(resumed.status == run_status::completed);
  CHECK(resumed.steps == whole.steps);
  CHECK(resumed.iterations == whole.iterations);
  CHECK(resumed.force_evaluations == whole.force_evaluations);
  CHECK(resumed_tau == whole_tau);
  double moved = 0;
  for (std::size_t i = 0; i < p_whole.size(); ++i)
    moved = std::max(moved, (saved_particles->positions()[i] - p_whole.positions()[i]).norm());
  CHECK(moved == 0);
}

}  // namespace granum_test_aqs
