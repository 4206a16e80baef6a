#pragma once
// Preparation of a dense packing (SPEC §1): random sequential insertion of N polydisperse disks
// (spheres) without overlap in a large periodic box, small random velocities, slow isotropic
// affine compression to the target packing fraction, then relaxation at fixed box: by the damped
// dynamics until E_kin/E_pot falls below a threshold, as the seed did (the default), or by FIRE to
// a force balance at rest (relaxation_method::fire: 5–15 times faster, and another packing: the
// dynamics keep rearranging it while they relax, FIRE stops in the nearest minimum, so its
// pressure is higher). Deterministic for a given seed (and thread count).
//
// The compression runs in two legs: fast through the dilute gas up to a fraction well below
// jamming (no contacts to disturb), then slow, at a strain rate ε̇ that keeps the inertial number
// I = ε̇ d̄ / sqrt(p_ref/ρ) at the requested value for the reference pressure p_ref = k/10 (2D)
// or k/(10 d̄) (3D), the order of magnitude of a packing a few per cent above jamming.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "granum/boundary/periodic_box.hpp"
#include "granum/boundary/protocols.hpp"
#include "granum/core/error.hpp"
#include "granum/core/particles.hpp"
#include "granum/damping/background_friction.hpp"
#include "granum/integrate/integrate.hpp"
#include "granum/integrate/velocity_verlet.hpp"
#include "granum/minimize/driver.hpp"
#include "granum/minimize/fire.hpp"
#include "granum/neighbor/cell_grid.hpp"
#include "granum/neighbor/verlet_list.hpp"
#include "granum/observe/measures.hpp"
#include "granum/particle_system.hpp"

namespace granum::prepare {

enum class size_distribution {
  uniform,     ///< radii uniform in [r_min, r_max]
  bidisperse,  ///< half r_min, half r_max
  lognormal,   ///< log-normal of median sqrt(r_min r_max), log-sd ln(r_max/r_min)/4, cut to the
               ///< range
};

/// "uniform", "bidisperse", "lognormal".
inline const char* to_string(size_distribution d) noexcept {
  switch (d) {
    case size_distribution::uniform:
      return "uniform";
    case size_distribution::bidisperse:
      return "bidisperse";
    case size_distribution::lognormal:
      return "lognormal";
  }
  return "unknown";
}

/// The distribution of a name of to_string; refuses others.
inline size_distribution size_distribution_named(std::string_view name) {
  for (auto d :
       {size_distribution::uniform, size_distribution::bidisperse, size_distribution::lognormal})
    if (name == to_string(d)) return d;
  throw invalid_input(granum::detail::concat("unknown size distribution '", name,
                                             "'; expected uniform, bidisperse or lognormal"));
}

/// How the compressed packing is relaxed at its final box.
enum class relaxation_method {
  dynamics,  ///< damped dynamics until E_kin/E_pot < relaxation_threshold (the seed's way)
  fire,      ///< FIRE to a force balance (max particle force ≤ relaxation_tolerance × f̄), at rest
};

struct packing_options {
  std::size_t particles = 1000;
  double packing_fraction = 0.85;
  double min_radius = 3.7e-3;  ///< [m]
  double max_radius = 7.4e-3;  ///< [m]
  size_distribution sizes = size_distribution::uniform;
  double density = 20.0;               ///< ρ [kg/m²] in 2D, [kg/m³] in 3D
  double background_damping = 0.0294;  ///< γ_b during preparation [N s/m]
  double time_step = 0;                ///< [s]; 0: t_c/50 of the lightest pair
  double insertion_fraction = 0.3;     ///< packing fraction of the insertion box
  double compression_inertial_number = 1e-3;
  relaxation_method relaxation = relaxation_method::dynamics;
  double relaxation_threshold = 1e-8;  ///< dynamics: stop relaxing when E_kin/E_pot is below this
  double relaxation_tolerance = 1e-10;  ///< fire: max particle force over the mean contact force
  std::size_t max_relaxation_steps = 5'000'000;  ///< time steps or FIRE iterations
  double initial_speed = 1e-3;  ///< random velocities, in units of r_min/t_c
  std::uint64_t seed = 1;
  int threads = 1;
};

template <Scalar S, int D>
struct packing {
  granum::particles<S, D> particles;
  vec<double, D> box_lengths;
  double packing_fraction = 0;
  double mean_overlap = 0;  ///< mean δ over the contacts, in units of the mean radius
  double ekin_over_epot = 0;
  double pressure = 0;
  std::size_t compression_steps = 0;
  std::size_t relaxation_steps = 0;  ///< time steps (dynamics) or FIRE iterations
  relaxation_method relaxation = relaxation_method::dynamics;
  double time_step = 0;
  std::vector<std::string> warnings;
};

namespace detail {

/// Radii drawn from the distribution, deterministic from the generator.
inline std::vector<double> draw_radii(const packing_options& o, std::mt19937_64& rng) {
  std::vector<double> r(o.particles);
  auto uniform01 = [&] { return double(rng() >> 11) * 0x1.0p-53; };
  for (std::size_t i = 0; i < r.size(); ++i) {
    switch (o.sizes) {
      case size_distribution::uniform:
        r[i] = o.min_radius + (o.max_radius - o.min_radius) * uniform01();
        break;
      case size_distribution::bidisperse:
        r[i] = i % 2 == 0 ? o.min_radius : o.max_radius;
        break;
      case size_distribution::lognormal: {
        const double mu = 0.5 * std::log(o.min_radius * o.max_radius);
        const double sigma = std::log(o.max_radius / o.min_radius) / 4.0;
        double x;
        do {  // Box–Muller, redrawn until inside [r_min, r_max]
          const double u1 = 1.0 - uniform01(), u2 = uniform01();
          const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
          x = std::exp(mu + sigma * z);
        } while (x < o.min_radius || x > o.max_radius);
        r[i] = x;
        break;
      }
    }
  }
  return r;
}

inline void check(const packing_options& o, int dimension) {
  if (o.particles < 2)
    throw invalid_input(
        granum::detail::concat("a packing needs at least 2 particles, got ", o.particles));
  if (!(o.packing_fraction > 0 && o.packing_fraction < 1)) {
    throw invalid_input(
        granum::detail::concat("packing fraction must be in (0, 1), got ", o.packing_fraction));
  }
  require_positive("minimum radius", o.min_radius);
  require_positive("maximum radius", o.max_radius);
  if (o.max_radius < o.min_radius) {
    throw invalid_input(granum::detail::concat(
        "maximum radius ", o.max_radius, " m is below the minimum radius ", o.min_radius, " m"));
  }
  require_positive("density", o.density);
  require_non_negative("background damping", o.background_damping);
  require_non_negative("time step", o.time_step);
  require_positive("relaxation threshold", o.relaxation_threshold);
  require_positive("relaxation tolerance", o.relaxation_tolerance);
  if (o.max_relaxation_steps == 0) throw invalid_input("max_relaxation_steps must be at least 1");
  require_positive("compression inertial number", o.compression_inertial_number);
  require_non_negative("initial speed", o.initial_speed);
  const double insertion_limit = dimension == 2 ? 0.5 : 0.35;  // below random sequential jamming
  if (!(o.insertion_fraction > 0 && o.insertion_fraction <= insertion_limit)) {
    throw invalid_input(granum::detail::concat("insertion packing fraction must be in (0, ",
                                               insertion_limit, "], got ", o.insertion_fraction));
  }
}

}  // namespace detail

/// A relaxed random packing at the target packing fraction, with the contact law `law` and
/// background friction γ_b of the options.
template <Scalar S, int D, class Law>
packing<S, D> random_packing(const packing_options& o, const Law& law) {
  detail::check(o, D);
  std::mt19937_64 rng(o.seed);
  auto uniform01 = [&] { return double(rng() >> 11) * 0x1.0p-53; };
  std::vector<double> radii = detail::draw_radii(o, rng);
  double solid = 0;
  for (double r : radii) solid += ball_volume<D>(r);
  const double start_fraction = std::min(o.insertion_fraction, o.packing_fraction);
  const double side0 = std::pow(solid / start_fraction, 1.0 / D);
  const double side1 = std::pow(solid / o.packing_fraction, 1.0 / D);
  const vec<double, D> lengths0 = vec<double, D>::Constant(side0);

  // random sequential insertion without overlap, largest first, on a grid of cells
  std::vector<std::size_t> order(radii.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return radii[a] > radii[b]; });
  const neighbor::cell_grid<D> grid(lengths0, 2.0 * o.max_radius, 1e9);
  std::vector<std::vector<std::uint32_t>> members(grid.count());
  std::vector<vec<double, D>> x(radii.size());
  boundary::periodic_box<D> insertion_box(lengths0);
  const std::size_t max_attempts = 100000;
  for (std::size_t k : order) {
    bool placed = false;
    for (std::size_t attempt = 0; attempt < max_attempts && !placed; ++attempt) {
      vec<double, D> p;
      for (int a = 0; a < D; ++a) p[a] = side0 * uniform01();
      bool free = true;
      auto overlaps = [&](std::uint32_t j) {
        const double reach = radii[k] + radii[j];
        return insertion_box.minimum_image(p - x[j]).squaredNorm() < reach * reach;
      };
      if (grid.covers_neighbors()) {
        grid.for_each_neighbor(grid.cell_of(p), [&](std::size_t cell) {
          for (std::uint32_t j : members[cell])
            if (overlaps(j)) free = false;
          return free;
        });
      } else {  // tiny boxes: check every particle placed so far
        for (auto& cell : members)
          for (std::uint32_t j : cell)
            if (overlaps(j)) free = false;
      }
      if (free) {
        x[k] = p;
        members[grid.flat_cell_of(p)].push_back(std::uint32_t(k));
        placed = true;
      }
    }
    if (!placed) {
      throw invalid_input(granum::detail::concat("could not insert particle ", k, " of radius ",
                                                 radii[k],
                                                 " m without overlap at packing fraction ",
                                                 start_fraction, "; lower the insertion fraction"));
    }
  }

  // particles, in the order drawn
  packing<S, D> out;
  const double lightest = o.density * ball_volume<D>(o.min_radius);
  const double mstar = 0.5 * lightest;
  double dt = o.time_step;
  double tc = 0;
  if constexpr (StabilityBoundedLaw<Law>) {
    const double k = double(law.stability_stiffness());
    double damping = 0;
    if constexpr (requires { law.normal_damping; }) damping = double(law.normal_damping);
    tc = contact::is_overdamped(k, damping, mstar) ? std::numbers::pi * std::sqrt(mstar / k)
                                                   : contact::collision_time(k, damping, mstar);
  } else {
    if (dt <= 0) throw invalid_input("this contact law needs an explicit preparation time step");
    tc = 50 * dt;
  }
  if (dt <= 0) dt = tc / 50;
  out.time_step = dt;
  const double speed = o.initial_speed * o.min_radius / tc;
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto& p = out.particles;
  p.reserve(radii.size());
  for (std::size_t i = 0; i < radii.size(); ++i) {
    vec<S, D> v;
    for (int a = 0; a < D; ++a) v[a] = S(speed * (2.0 * uniform01() - 1.0));
    p.add_with_density(x[i], S(radii[i]), S(o.density), v, std::int64_t(i));
  }

  // compression: fast to a dilute fraction, then at the requested inertial number
  const double dilute = std::min(o.packing_fraction, D == 2 ? 0.65 : 0.45);
  const double side_dilute = std::pow(solid / dilute, 1.0 / D);
  double mean_diameter = 0;
  for (double r : radii) mean_diameter += 2 * r / double(radii.size());
  double stiffness_scale = 1e4;
  if constexpr (StabilityBoundedLaw<Law>) stiffness_scale = double(law.stability_stiffness());
  const double reference_pressure =
      D == 2 ? stiffness_scale / 10 : stiffness_scale / (10 * mean_diameter);
  const double slow_rate =
      o.compression_inertial_number * std::sqrt(reference_pressure / o.density) / mean_diameter;
  const double fast_strain = std::log(side0 / side_dilute);
  const double slow_strain = std::log(side_dilute / side1);
  const double fast_time = std::max(200 * dt, fast_strain / (20 * slow_rate));
  const double slow_time = std::max(200 * dt, slow_strain / slow_rate);
  const double total_time = fast_time + slow_time;
  auto lengths_at = [=](double t) {
    double s;
    if (t <= fast_time) {
      s = side0 * std::exp(-fast_strain * t / fast_time);
    } else {
      const double u = std::min(1.0, (t - fast_time) / slow_time);
      s = side_dilute * std::exp(-slow_strain * u);
    }
    return vec<double, D>::Constant(s);
  };
  using compression = boundary::custom_protocol<D, decltype(lengths_at)>;
  boundary::periodic_box<D, compression> box(compression{lengths_at});
  system_options so;
  so.threads = o.threads;
  granum::particle_system sys(law, box, neighbor::verlet_list<D>{},
                              damping::background_friction<S>(S(o.background_damping)), so);
  const std::size_t compression_steps = std::size_t(std::ceil(total_time / dt));
  auto compressed = integrate_steps(velocity_verlet{}, sys, p, dt, compression_steps);
  if (!compressed.ok())
    throw run_error("preparation failed while compressing: " + compressed.message);
  out.compression_steps = compressed.steps;
  for (auto& w : compressed.warnings) out.warnings.push_back(w);

  // relaxation at the final box: FIRE to a force balance, or dynamics until E_kin/E_pot <
  // threshold. Below jamming E_pot vanishes and the ratio cannot fall: such a packing counts as
  // relaxed when E_kin is below the threshold times the energy of an overlap of 1e-3 r̄ at every
  // particle (dynamics) or when its overlaps reach round-off (FIRE's unjammed state).
  double ratio = 0;
  bool unjammed = false;
  out.relaxation = o.relaxation;
  if (o.relaxation == relaxation_method::fire) {
    // one more step of the box, which no longer changes its lengths: the compression's last
    // strain rate would otherwise stay in the dashpots' affine velocity and in the stress
    sys.advance_to(sys.boundary().time() + dt, p);
    convergence criterion = convergence::relative(o.relaxation_tolerance);
    criterion.max_iterations = o.max_relaxation_steps;
    // on the particles' masses: the packing FIRE stops in depends on its masses, and this one
    // is the packing of every run prepared this way so far (minimize/fire.hpp)
    minimize::fire relax;
    relax.parameters.masses = minimize::fire_masses::physical;
    const auto m = minimize::minimize(sys, p, relax, criterion);
    if (!std::isfinite(m.max_force))
      throw run_error("preparation failed while relaxing: " + m.message);
    out.relaxation_steps = m.iterations;
    unjammed = m.converged() && m.message.rfind("unjammed", 0) == 0;
    if (!m.converged()) {
      out.warnings.push_back(granum::detail::concat(
          "relaxation (FIRE) stopped after ", m.iterations, " iterations at max force / mean "
          "contact force = ", m.residual, ", above the tolerance ", o.relaxation_tolerance,
          m.message.empty() ? "" : ": ", m.message));
    }
  } else {
    const double unjammed_energy = o.relaxation_threshold * double(o.particles) * 0.5 *
                                   stiffness_scale * std::pow(0.5e-3 * mean_diameter, 2);
    auto relaxed = [&](const auto& s, const auto& q, const step_info&) {
      const double epot = s.potential_energy(q);
      const double ekin = s.kinetic_energy(q);
      ratio = epot > 0 ? ekin / epot : std::numeric_limits<double>::infinity();
      unjammed = !(ratio < o.relaxation_threshold) && ekin < unjammed_energy;
      return ratio < o.relaxation_threshold || unjammed;
    };
    auto relaxation = integrate_steps(velocity_verlet{}, sys, p, dt, o.max_relaxation_steps,
                                      every(100, stop_when(relaxed)));
    if (!relaxation.ok())
      throw run_error("preparation failed while relaxing: " + relaxation.message);
    out.relaxation_steps = relaxation.steps;
    if (relaxation.status != run_status::stopped) {
      out.warnings.push_back(granum::detail::concat(
          "relaxation stopped after ", relaxation.steps, " steps at E_kin/E_pot = ", ratio,
          ", above the threshold ", o.relaxation_threshold));
    }
  }

  // wrap into the box (the list's image shifts follow) and measure
  for (auto& xi : p.positions()) xi = sys.boundary().wrap(xi);
  sys.update_neighbors(p);
  out.box_lengths = sys.boundary().lengths();
  out.packing_fraction = p.solid_volume() / sys.boundary().volume();
  double overlap = 0;
  std::size_t contacts = 0;
  sys.for_each_contact(p, [&](const auto& c) {
    overlap += c.overlap;
    ++contacts;
  });
  out.mean_overlap = contacts ? overlap / double(contacts) / p.mean_radius() : 0.0;
  out.ekin_over_epot = ratio;
  out.pressure = observe::pressure<D>(observe::stress(sys, p));
  if (out.mean_overlap > 0.05) {
    out.warnings.push_back(granum::detail::concat("mean overlap is ", 100 * out.mean_overlap,
                                                  " % of the mean radius (above 5 %): packing "
                                                  "fraction ",
                                                  o.packing_fraction,
                                                  " is far above jamming for this contact law"));
  }
  if (unjammed || contacts == 0) {
    out.warnings.push_back(granum::detail::concat(
        "the packing is not jammed (", contacts, " contacts, pressure ", out.pressure,
        "): packing fraction ", o.packing_fraction, " is below jamming"));
  }
  return out;
}

}  // namespace granum::prepare
