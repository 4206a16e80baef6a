#pragma once
// FIRE, the fast inertial relaxation engine: damped dynamics whose velocity is steered towards
// the force and reset whenever it points uphill. It needs forces only.
//
//   fire   Bitzek, Koskinen, Gähler, Moseler & Gumbsch, PRL 97, 170201 (2006),
//          doi:10.1103/PhysRevLett.97.170201. After each MD step (velocity Verlet, as in the
//          paper): P = F·v; v ← (1 − α) v + α |v| F̂; if P > 0 for more than N_min steps,
//          Δt ← min(f_inc Δt, Δt_max), α ← f_α α; if P ≤ 0, Δt ← f_dec Δt, v ← 0, α ← α_start.
//          Published defaults N_min = 5, f_inc = 1.1, f_dec = 0.5, α_start = 0.1, f_α = 0.99,
//          Δt_max = 10 Δt_MD.
//   fire2  FIRE 2.0, Guénolé, Nöhring, Vaid, Houllé, Xie, Prakash & Bitzek, Comput. Mater. Sci.
//          175, 109584 (2020), doi:10.1016/j.commatsci.2020.109584, as in its reference
//          implementation (LAMMPS min_style fire): semi-implicit Euler with the mixing applied
//          after the kick (coefficients from v and F before it), N_delay = 20, α_start = 0.25,
//          Δt_min = 0.02 Δt_MD, no Δt shrink or α reset during the first N_delay steps, half a
//          step back x ← x − Δt v/2 on P ≤ 0 (with the forces of the point it leaves), and a stop
//          after 2000 consecutive uphill steps.
// Lengths differ from LAMMPS on purpose: the largest move per step and component defaults to
// 0.1 r_min (LAMMPS: 0.1 distance units, which in SI units is 0.1 m — ten disk radii). Δt_MD
// defaults to t_c/50 of the lightest pair at the stiffest contact, t_c = π sqrt(m*/κ_max),
// m* = m_min/2 (the seed's Δt = 1.3e-5 s for its Table 1).
// Masses: FIRE is a minimiser, not dynamics, and its masses are a metric. `fire` gives every
// particle the same mass (fire_masses::uniform, m = 1; Δt_MD then follows from κ_max alone):
// heavy particles no longer lag the light ones that set Δt, and on the seed's packings (radii
// 3.7–7.4 mm, masses over a factor 4) it takes 30–40 % fewer iterations than with the
// particles' masses (docs/minimize.md). `fire2` keeps the particles' masses, as LAMMPS.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

#include "granum/concepts/landscape.hpp"
#include "granum/concepts/minimizer.hpp"
#include "granum/minimize/common.hpp"

namespace granum::minimize {

enum class fire_integrator { semi_implicit_euler, velocity_verlet };
enum class fire_masses { physical, uniform };

inline const char* to_string(fire_masses m) noexcept {
  return m == fire_masses::uniform ? "uniform" : "physical";
}

inline fire_masses fire_masses_named(std::string_view name) {
  if (name == "uniform") return fire_masses::uniform;
  if (name == "physical") return fire_masses::physical;
  throw invalid_input(
      granum::detail::concat("unknown FIRE masses '", name, "'; expected uniform or physical"));
}

struct fire_parameters {
  double time_step = 0;              ///< Δt_MD [s]; 0: t_c/50 (see above)
  double max_time_step_factor = 10;  ///< Δt_max = factor Δt_MD
  double min_time_step_factor = 0;   ///< Δt_min = factor Δt_MD
  std::size_t delay = 5;             ///< N_min (2006) or N_delay (2.0)
  double increase = 1.1;             ///< f_inc
  double decrease = 0.5;             ///< f_dec
  double alpha_start = 0.1;          ///< α_start
  double alpha_decrease = 0.99;      ///< f_α
  std::size_t max_uphill = std::numeric_limits<std::size_t>::max();  ///< consecutive P ≤ 0
  bool half_step_back = false;
  bool initial_delay = false;
  fire_integrator integrator = fire_integrator::velocity_verlet;
  double max_move_fraction = 0.1;  ///< largest move per step and component, in r_min
  double max_move = 0;             ///< the same as a length [m]; overrides the fraction if > 0
  fire_masses masses = fire_masses::physical;
  /// A run whose smallest residual has not fallen by 1 % for this many iterations, and for as
  /// many as it took to reach it, stops as not converged (stalled): its tolerance lies below
  /// what the rounding of the force sums lets it reach (near 5e-11 of the mean contact force
  /// on 10 000 disks at the seed's pressure), or it circles. 0: only max_iterations stops it.
  std::size_t stall_iterations = 50'000;

  /// Bitzek et al. 2006, with uniform masses.
  static fire_parameters bitzek2006() {
    fire_parameters p;
    p.masses = fire_masses::uniform;
    return p;
  }
  /// Guénolé et al. 2020 (LAMMPS's defaults, lengths in r_min).
  static fire_parameters guenole2020() {
    fire_parameters p;
    p.min_time_step_factor = 0.02;
    p.delay = 20;
    p.alpha_start = 0.25;
    p.max_uphill = 2000;
    p.half_step_back = true;
    p.initial_delay = true;
    p.integrator = fire_integrator::semi_implicit_euler;
    return p;
  }

  void validate() const {
    require_non_negative("FIRE time step", time_step);
    require_positive("FIRE max time step factor", max_time_step_factor);
    require_non_negative("FIRE min time step factor", min_time_step_factor);
    if (!(increase > 1))
      throw invalid_input(granum::detail::concat("FIRE f_inc must exceed 1, got ", increase));
    if (!(decrease > 0 && decrease < 1))
      throw invalid_input(granum::detail::concat("FIRE f_dec must lie in (0, 1), got ", decrease));
    if (!(alpha_start > 0 && alpha_start < 1))
      throw invalid_input(
          granum::detail::concat("FIRE α_start must lie in (0, 1), got ", alpha_start));
    if (!(alpha_decrease > 0 && alpha_decrease <= 1))
      throw invalid_input(
          granum::detail::concat("FIRE f_α must lie in (0, 1], got ", alpha_decrease));
    require_positive("FIRE max move fraction", max_move_fraction);
    require_non_negative("FIRE max move", max_move);
  }
};

namespace detail {

/// FIRE's test quantities of one iteration: the power F·v, |F|² and |v|².
struct fire_sums {
  double power = 0, forces = 0, velocities = 0;
};

/// With Kick, v += h F ⊙ w first (w: 1/m in every component: the second half-kick of an
/// iteration); then F·v, |F|² and |v|², in the same pass (the next iteration's test).
template <bool Kick, int D>
fire_sums kick_and_sum(field<D>& v, const field<D>& f, const field<D>& w, double h) {
  double* __restrict vp = v.data();
  const double* __restrict fp = f.data();
  const double* __restrict wp = w.data();
  const std::size_t m = std::size_t(f.size());
  double power = 0, forces = 0, velocities = 0;
#if GRANUM_PAIR_SIMD
#pragma omp simd reduction(+ : power, forces, velocities)
#endif
  for (std::size_t k = 0; k < m; ++k) {
    double vk = vp[k];
    if constexpr (Kick) {
      vk += h * (fp[k] * wp[k]);
      vp[k] = vk;
    }
    power += fp[k] * vk;
    forces += fp[k] * fp[k];
    velocities += vk * vk;
  }
  return {power, forces, velocities};
}

/// v ← a1 v + a2 F (mix) and then v += h F ⊙ w, in one pass; returns max_k |v_k| over the
/// components.
template <int D>
double mix_kick_max(field<D>& v, const field<D>& f, const field<D>& w, bool mix, double a1,
                    double a2, double h) {
  double* __restrict vp = v.data();
  const double* __restrict fp = f.data();
  const double* __restrict wp = w.data();
  const std::size_t m = std::size_t(f.size());
  if (!mix) a1 = 1, a2 = 0;
  double largest = 0;
#if GRANUM_PAIR_SIMD
#pragma omp simd reduction(max : largest)
#endif
  for (std::size_t k = 0; k < m; ++k) {
    const double mixed = a1 * vp[k] + a2 * fp[k];
    const double vk = mixed + h * (fp[k] * wp[k]);
    vp[k] = vk;
    largest = std::max(largest, std::abs(vk));
  }
  return largest;
}

template <class Landscape>
minimize_result run_fire(const fire_parameters& par, Landscape& l, const convergence& c,
                         const char* name) {
  constexpr int D = Landscape::dimension;
  par.validate();
  minimize_result r = start_result(name, c);
  require_energy_for(l, c, name);
  // FIRE reads forces only: the energy is summed for the energy criterion and for the result
  const energy_tracking<Landscape> tracking(l, c.test == criterion::energy);
  const Eigen::Index n = Eigen::Index(l.size());
  if (converged_at_start(l, c, r)) return r;
  double previous_energy = std::numeric_limits<double>::quiet_NaN();
  Eigen::VectorXd inverse_mass = l.inverse_masses();
  if (par.masses == fire_masses::uniform) inverse_mass.setOnes();
  // 1/m_k in every component of particle k: the kicks are then coefficient-wise products, which
  // the compiler vectorises across particles (the same arithmetic as scaling each column)
  field<D> inverse_mass_field(D, n);
  for (Eigen::Index k = 0; k < n; ++k) inverse_mass_field.col(k).setConstant(inverse_mass[k]);
  double dt0 = par.time_step;
  if (!(dt0 > 0)) {
    const double kmax = l.max_contact_stiffness();
    const double lightest = 1.0 / inverse_mass.maxCoeff();
    dt0 = kmax > 0 ? std::numbers::pi * std::sqrt(0.5 * lightest / kmax) / 50.0 : 1.0;
  }
  const double dt_max = par.max_time_step_factor * dt0;
  const double dt_min = par.min_time_step_factor * dt0;
  const double max_move = par.max_move > 0 ? par.max_move : par.max_move_fraction * l.min_radius();
  field<D> v = field<D>::Zero(D, n);
  field<D> kick(D, n);
  double dt = dt0, alpha = par.alpha_start;
  std::size_t last_uphill = 0, uphill_run = 0;
  const bool euler = par.integrator == fire_integrator::semi_implicit_euler;
  double best = std::numeric_limits<double>::infinity();  // the smallest residual, and when
  std::size_t best_at = 0;
  fire_sums next;  // the velocity Verlet step's second kick sums the next iteration's test
  bool summed = false;
  for (std::size_t it = 1; it <= c.max_iterations; ++it) {
    const field<D>& f = l.force();
    const fire_sums sums = summed ? next : kick_and_sum<false>(v, f, inverse_mass_field, 0.0);
    summed = false;
    const double power = sums.power;
    bool mix = false;
    double a1 = 1, a2 = 0;
    if (power > 0) {
      const double fnorm = std::sqrt(sums.forces);
      a1 = 1 - alpha;
      a2 = fnorm > 0 ? alpha * std::sqrt(sums.velocities) / fnorm : 0.0;
      mix = true;
      uphill_run = 0;
      if (it - last_uphill > par.delay) {
        dt = std::min(dt * par.increase, dt_max);
        alpha *= par.alpha_decrease;
      }
    } else {
      last_uphill = it;
      if (!(par.initial_delay && it < par.delay)) {
        alpha = par.alpha_start;
        if (dt * par.decrease >= dt_min) dt *= par.decrease;
      }
      if (++uphill_run > par.max_uphill) {
        r.iterations = it;
        close(r, l, run_status::not_converged,
              granum::detail::concat(name, " is stuck: the power F·v was not positive for ",
                                     uphill_run, " consecutive steps"));
        return r;
      }
      if (par.half_step_back) l.move(v, -0.5 * dt);
      v.setZero();
    }
    if (euler) {
      // FIRE 2.0: semi-implicit Euler, mixing after the kick
      kick = f.cwiseProduct(inverse_mass_field);
      double vmax = v.cwiseAbs().maxCoeff();
      if (vmax == 0) vmax = dt * kick.cwiseAbs().maxCoeff();
      const double dtv = dt * vmax > max_move ? max_move / vmax : dt;
      v += dtv * kick;
      if (mix) v = a1 * v + a2 * f;
      l.move(v, dtv);
      l.evaluate();
    } else {
      // FIRE 2006: mixing, then a velocity Verlet step
      const double vmax = mix_kick_max(v, f, inverse_mass_field, mix, a1, a2, 0.5 * dt);
      const double dtv = dt * vmax > max_move ? max_move / vmax : dt;
      if constexpr (requires { l.move(v, dtv, vmax, true); })
        l.move(v, dtv, vmax, true);  // vmax bounds every component: no pass to bound the move
      else
        l.move(v, dtv);
      l.evaluate();
      next = kick_and_sum<true>(v, l.force(), inverse_mass_field, 0.5 * dt);
      summed = true;
    }
    r.iterations = it;
    if (!std::isfinite(l.max_force())) {
      close(r, l, run_status::diverged,
            granum::detail::concat(name, ": the forces became non-finite"));
      return r;
    }
    if (converged_after(l, it, c, previous_energy, r)) return r;
    if (c.test == criterion::energy) previous_energy = l.energy();
    if (r.residual < 0.99 * best) {
      best = r.residual;
      best_at = it;
    } else if (par.stall_iterations > 0 && c.test != criterion::energy &&
               it - best_at > std::max(par.stall_iterations, best_at)) {
      close(r, l, run_status::not_converged,
            granum::detail::concat(name, " stalled: its smallest residual, ", best,
                                   " at iteration ", best_at, ", has not fallen by 1 % in the ",
                                   it - best_at, " iterations since; the tolerance ", c.tolerance,
                                   " may lie below what the rounding of the force sums allows"));
      return r;
    }
  }
  close(r, l, run_status::not_converged,
        limit_message(name, r.iterations, r.residual, c.tolerance));
  return r;
}

}  // namespace detail

namespace detail {
/// The published FIRE variants: the minimiser's name and its default parameters.
struct fire_bitzek2006 {
  static constexpr const char* name = "fire";
  static fire_parameters defaults() { return fire_parameters::bitzek2006(); }
};
struct fire_guenole2020 {
  static constexpr const char* name = "fire2";
  static fire_parameters defaults() { return fire_parameters::guenole2020(); }
};
}  // namespace detail

/// A FIRE minimiser starting from the defaults of Variant; every parameter can be changed.
template <class Variant>
struct basic_fire {
  static constexpr const char* name = Variant::name;
  static constexpr requirement needs = requirement::forces;
  fire_parameters parameters = Variant::defaults();

  template <Landscape L>
  minimize_result run(L& l, const convergence& c) const {
    return detail::run_fire(parameters, l, c, name);
  }
};

/// FIRE (Bitzek et al. 2006).
using fire = basic_fire<detail::fire_bitzek2006>;
/// FIRE 2.0 (Guénolé et al. 2020).
using fire2 = basic_fire<detail::fire_guenole2020>;

}  // namespace granum::minimize
