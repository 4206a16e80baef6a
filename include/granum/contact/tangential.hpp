#pragma once
// Tangential contact force with Coulomb friction and a per-contact history: the linear tangential
// spring-dashpot of Cundall & Strack (Géotechnique 29, 47 (1979)), in the form of Luding
// (Granular Matter 10, 235 (2008), section 2.3). One step of a touching pair:
//
//   ξ ← |ξ| (ξ − (ξ·n) n)/|ξ − (ξ·n) n|   the stored spring turned into the current tangent plane,
//                                          its length kept (the pair rotated since the last step)
//   ξ ← ξ + v_t Δt                         v_t: the tangential velocity of i's contact point
//                                          relative to j's (relative_contact_velocity below)
//   f_t = −k_t ξ − γ_t v_t                 sticking (the trial force)
//   |f_t| > μ max(f_n, 0):                 sliding: f_t ← μ max(f_n, 0) f_t/|f_t| and
//                                          ξ ← −(f_t + γ_t v_t)/k_t, the spring that the Coulomb bound
//                                          leaves once the dashpot has its share (ξ ← 0 where the
//                                          bound is 0: μ = 0, or a normal force that pulls)
//
// f_t acts on i and −f_t on j, at the contact point; the spring holds E_t = k_t |ξ|²/2 (potential
// energy; turning it keeps it). The step's dissipation is the work the pair's relative motion did
// against f_t less what the spring stored, −f_t·v_t Δt − ΔE_t: the dashpot's γ_t |v_t|² Δt, the
// slip's μ f_n |v_t| Δt while sliding, and ½ k_t |v_t|² Δt² from the spring's update at the end of
// the step (a first-order error, like any ledger of a discrete step). The normal force f_n bounds
// |f_t| only where it pushes (an unclipped dashpot can pull at separation).
//
// History type: tangential_spring<S, D> (the vector ξ), stored per contact by whoever owns the
// contacts; a contact that opens forgets it. Rotation: the contact point of i lies at
// x_i − a_i n (n from j to i, a_i = r_i − δ/2 the branch length from i's centre), so the torque on
// i is (−a_i n) × f_t and on j (a_j n) × (−f_t); in 2D the angular velocity and the torque are
// scalars (the z components).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include <Eigen/Geometry>  // cross products

#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"

namespace granum::contact {

/// The angular quantity of dimension D: a scalar (about z) in 2D, a 3-vector in 3D.
template <Scalar S, int D>
using angular = std::conditional_t<D == 2, S, vec<S, 3>>;

/// ω × (a n) for an angular velocity ω and a vector a n in the plane (2D) or space (3D).
template <Scalar S, int D>
vec<S, D> cross(const angular<S, D>& omega, const vec<S, D>& r) noexcept {
  if constexpr (D == 2) {
    return vec<S, 2>(-omega * r[1], omega * r[0]);
  } else {
    return omega.cross(r);
  }
}

/// r × f: the torque of force f applied at r from the centre.
template <Scalar S, int D>
angular<S, D> moment(const vec<S, D>& r, const vec<S, D>& f) noexcept {
  if constexpr (D == 2) {
    return r[0] * f[1] - r[1] * f[0];
  } else {
    return r.cross(f);
  }
}

/// The velocity of i's material at the contact point relative to j's: v_i − v_j + ω_i × (−a_i n)
/// − ω_j × (a_j n), with n the unit normal from j to i and a_i, a_j the distances of the contact
/// point from the centres.
template <Scalar S, int D>
vec<S, D> relative_contact_velocity(const vec<S, D>& v_i, const vec<S, D>& v_j,
                                    const angular<S, D>& omega_i, const angular<S, D>& omega_j,
                                    const vec<S, D>& normal, S arm_i, S arm_j) noexcept {
  return v_i - v_j - cross<S, D>(omega_i, (arm_i * normal).eval()) -
         cross<S, D>(omega_j, (arm_j * normal).eval());
}

/// The part of u in the plane normal to n (|n| = 1).
template <Scalar S, int D>
vec<S, D> tangential_part(const vec<S, D>& u, const vec<S, D>& normal) noexcept {
  return u - u.dot(normal) * normal;
}

/// u turned into the plane normal to n with its length kept (zero if u is along n): how a stored
/// tangential spring follows the pair's rotation.
template <Scalar S, int D>
vec<S, D> turned_into_plane(const vec<S, D>& u, const vec<S, D>& normal) noexcept {
  const S length = u.norm();
  if (!(length > S(0))) return u;
  const vec<S, D> turned = tangential_part<S, D>(u, normal);
  const S turned_length = turned.norm();
  return turned_length > S(0) ? vec<S, D>(turned * (length / turned_length)) : vec<S, D>::Zero();
}

/// The history of a frictional contact: the stored tangential spring ξ [m].
template <Scalar S, int D>
struct tangential_spring {
  vec<S, D> displacement = vec<S, D>::Zero();
  /// The spring seen from the other particle (the pair stored as (j, i)): −ξ.
  tangential_spring reversed() const { return {vec<S, D>(-displacement)}; }
  /// As numbers (checkpoints): ξ.
  static constexpr std::size_t values = D;
  void save(S* out) const noexcept {
    for (int a = 0; a < D; ++a) out[a] = displacement[a];
  }
  void load(const S* in) noexcept {
    for (int a = 0; a < D; ++a) displacement[a] = in[a];
  }
};

/// What the tangential law sees at a touching pair for one step.
template <Scalar S, int D>
struct tangential_contact {
  vec<S, D> normal;            ///< n, unit, from j to i, at the end of the step
  vec<S, D> contact_velocity;  ///< relative_contact_velocity (its normal part is ignored)
  S normal_force;              ///< f_n, the normal law's force (repulsive positive)
  S dt;                        ///< the step [s]
  S contact_radius = 0;        ///< a = sqrt(R* δ) (Mindlin's stiffness; the linear law ignores it)
};

/// The law's answer for one step.
template <Scalar S, int D>
struct tangential_response {
  vec<S, D> force = vec<S, D>::Zero();  ///< f_t on i (−f_t on j)
  S dissipation = 0;                    ///< −f_t·v_t Δt − ΔE_t over the step [J]
  bool sliding = false;                 ///< Coulomb's bound was reached
};

/// Cundall–Strack linear tangential spring-dashpot with Coulomb's bound.
template <Scalar S>
struct linear_coulomb_friction {
  using scalar_type = S;
  template <int D>
  using history_type = tangential_spring<S, D>;

  S tangential_stiffness;  ///< k_t [N/m]
  S tangential_damping;    ///< γ_t [N s/m]
  S friction_coefficient;  ///< μ

  linear_coulomb_friction(S stiffness, S damping, S mu)
      : tangential_stiffness(stiffness), tangential_damping(damping), friction_coefficient(mu) {
    require_positive("tangential stiffness", stiffness);
    require_non_negative("tangential damping", damping);
    require_non_negative("friction coefficient", mu);
  }

  /// Advances the contact's spring by one step and returns the tangential force.
  template <int D>
  tangential_response<S, D> update(tangential_spring<S, D>& history,
                                   const tangential_contact<S, D>& c) const noexcept {
    vec<S, D>& xi = history.displacement;
    const S stored = energy(history);
    xi = turned_into_plane<S, D>(xi, c.normal);
    const vec<S, D> vt = tangential_part<S, D>(c.contact_velocity, c.normal);
    xi += vt * c.dt;
    tangential_response<S, D> r;
    r.force = -tangential_stiffness * xi - tangential_damping * vt;
    const S bound = friction_coefficient * std::max(c.normal_force, S(0));
    const S trial = r.force.norm();
    if (trial > bound) {
      r.force *= trial > S(0) ? bound / trial : S(0);
      // without a normal force to bound it (μ = 0, or a contact that pulls) the spring holds
      // nothing; otherwise what the bound leaves once the dashpot has its share
      if (bound > S(0)) {
        xi = -(r.force + tangential_damping * vt) / tangential_stiffness;
      } else {
        xi.setZero();
      }
      r.sliding = true;
    }
    r.dissipation = -r.force.dot(vt) * c.dt - (energy(history) - stored);
    return r;
  }

  /// E_t = k_t |ξ|²/2 [J].
  template <int D>
  S energy(const tangential_spring<S, D>& history) const noexcept {
    return S(0.5) * tangential_stiffness * history.displacement.squaredNorm();
  }
};

/// The history of a Mindlin contact: the elastic tangential force F it holds and the contact
/// radius of the step that set it.
template <Scalar S, int D>
struct mindlin_spring {
  vec<S, D> force = vec<S, D>::Zero();
  S contact_radius = 0;
  /// The spring seen from the other particle: −F.
  mindlin_spring reversed() const { return {vec<S, D>(-force), contact_radius}; }
  /// As numbers (checkpoints): F, then a.
  static constexpr std::size_t values = D + 1;
  void save(S* out) const noexcept {
    for (int a = 0; a < D; ++a) out[a] = force[a];
    out[D] = contact_radius;
  }
  void load(const S* in) noexcept {
    for (int a = 0; a < D; ++a) force[a] = in[a];
    contact_radius = in[D];
  }
};

/// Mindlin's no-slip tangential stiffness for Hertzian contacts, k_t = 8 G* a (a = sqrt(R* δ),
/// G* the effective shear modulus), with Coulomb's bound, in the incremental form: the stored
/// elastic force F changes by −k_t v_t Δt, so a stiffness that grows on loading stores no energy
/// it was not given; where the contact radius shrinks, F is scaled by a/a_prev (as LAMMPS's
/// mindlin_rescale does), so that unloading releases energy instead of creating it (E_t =
/// |F|²/(2 k_t)). The damping γ_t v_t and the sliding rule are those of linear_coulomb_friction.
template <Scalar S>
struct mindlin_coulomb_friction {
  using scalar_type = S;
  template <int D>
  using history_type = mindlin_spring<S, D>;

  S effective_shear_modulus;  ///< G* [Pa]
  S tangential_damping;       ///< γ_t [N s/m]
  S friction_coefficient;     ///< μ

  mindlin_coulomb_friction(S shear_modulus, S damping, S mu)
      : effective_shear_modulus(shear_modulus), tangential_damping(damping),
        friction_coefficient(mu) {
    require_positive("effective shear modulus", shear_modulus);
    require_non_negative("tangential damping", damping);
    require_non_negative("friction coefficient", mu);
  }

  S stiffness(S contact_radius) const noexcept {
    return S(8) * effective_shear_modulus * contact_radius;
  }

  template <int D>
  tangential_response<S, D> update(mindlin_spring<S, D>& history,
                                   const tangential_contact<S, D>& c) const noexcept {
    vec<S, D>& f_elastic = history.force;
    const S stored = energy(history);
    f_elastic = turned_into_plane<S, D>(f_elastic, c.normal);
    if (c.contact_radius < history.contact_radius)  // unloading: scaled with the radius
      f_elastic *= c.contact_radius / history.contact_radius;
    history.contact_radius = c.contact_radius;
    const S kt = stiffness(c.contact_radius);
    const vec<S, D> vt = tangential_part<S, D>(c.contact_velocity, c.normal);
    f_elastic -= kt * c.dt * vt;
    tangential_response<S, D> r;
    r.force = f_elastic - tangential_damping * vt;
    const S bound = friction_coefficient * std::max(c.normal_force, S(0));
    const S trial = r.force.norm();
    if (trial > bound) {
      r.force *= trial > S(0) ? bound / trial : S(0);
      if (bound > S(0)) {
        f_elastic = r.force + tangential_damping * vt;
      } else {
        f_elastic.setZero();
      }
      r.sliding = true;
    }
    if (!(kt > S(0))) f_elastic.setZero();  // no contact area holds no force
    r.dissipation = -r.force.dot(vt) * c.dt - (energy(history) - stored);
    return r;
  }

  /// E_t = |F|²/(2 k_t) at the history's contact radius [J].
  template <int D>
  S energy(const mindlin_spring<S, D>& history) const noexcept {
    const S kt = stiffness(history.contact_radius);
    return kt > S(0) ? history.force.squaredNorm() / (S(2) * kt) : S(0);
  }
};

/// No rolling resistance (frictional_system's default): no rolling spring is stored.
struct no_rolling_resistance {
  static constexpr bool enabled = false;
};

/// Rolling resistance as an elastic–plastic spring-dashpot on the relative rolling motion
/// (Iwashita & Oda, J. Eng. Mech. 124, 285 (1998); Luding, Granular Matter 10, 235 (2008),
/// section 2.4): with R* = r_i r_j/(r_i + r_j) (r_i at a wall) the rolling velocity
///   v_r = −R* (ω_i − ω_j) × n
/// loads a rolling spring ξ_r exactly as linear_coulomb_friction loads the tangential one
/// (turned into the tangent plane, f_r = −k_r ξ_r − γ_r v_r, bounded by μ_r max(f_n, 0)), and
/// f_r acts as the torque −R* n × f_r on i and R* n × f_r on j (their power is f_r·v_r), with no
/// force on the centres.
/// The bound caps the resisting torque at μ_r R* f_n: a ball rolling on a wall under its weight
/// m g decelerates at μ_r g/(1 + κ) (κ = I/(m r²)) and then rests; on an incline it rests while
/// tan θ ≤ μ_r (and μ). v_r is the same seen from either particle, so the spring is not turned
/// round when a pair is stored the other way. E_r = k_r |ξ_r|²/2 is potential energy.
template <Scalar S>
struct rolling_resistance {
  using scalar_type = S;
  static constexpr bool enabled = true;
  linear_coulomb_friction<S> spring;  ///< k_r [N/m], γ_r [N s/m], μ_r (dimensionless)

  rolling_resistance(S stiffness, S damping, S coefficient) : spring(stiffness, damping, coefficient) {}

  S stiffness() const noexcept { return spring.tangential_stiffness; }
  S damping() const noexcept { return spring.tangential_damping; }
  S coefficient() const noexcept { return spring.friction_coefficient; }

  /// v_r for the unit normal n from j to i.
  template <int D>
  static vec<S, D> rolling_velocity(const angular<S, D>& omega_i, const angular<S, D>& omega_j,
                                    const vec<S, D>& normal, S reduced_radius) noexcept {
    return -reduced_radius * cross<S, D>(angular<S, D>(omega_i - omega_j), normal);
  }
};

}  // namespace granum::contact
