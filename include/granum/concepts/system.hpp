#pragma once
// System concepts: what a stepper or a minimiser may ask of a system.
//
// ForceSystem<Sys>: a system of particles with a contact law, a periodic boundary and a search.
//   typename Sys::particles_type, Sys::dimension, typename Sys::law_type (a ContactLaw)
//   sys.law(), sys.boundary(), sys.search()    the parts it is composed of
//   sys.search().for_each_pair(part, parts, p, box, fn)   every candidate pair (i, j, image shift)
//   sys.compute_forces(p)                      F(x, v) into p.forces()
//   sys.advance_to(t, p)                       moves the box to time t and updates the search
// The conservative force −∇E of a ForceSystem is Σ_c φ'(δ_c) n_c: FIRE needs nothing more.
//
// EnergySystem<Sys>: a ForceSystem whose law has an energy φ(δ) (ConservativeContactLaw), so
//   sys.potential_energy(p) = Σ_c φ(δ_c) exists; line searches and energy criteria need it.
//
// DynamicsSystem<Sys>: a ForceSystem that a stepper and the dynamics drivers (integrate_steps,
// run_cycles(dynamics{...}, ...)) run:
//   sys.prepare(p)                   checks p against the box, builds the search, computes F
//   sys.close_step(dt)               books the energy flows of the step just taken (the ledger)
//   sys.flows().excessive_overlap    whether the last evaluation saw an overlap of more than
//   Sys::divergence_overlap          this fraction of the contact distance: the divergence guard
//   sys.max_relative_overlap(p)      the largest δ/(r_i + r_j), for the guard's message
//   sys.boundary().time()            the box's clock, where a run starts
//
// HessianSystem<Sys>: an EnergySystem whose law gives κ = φ''(δ) (HessianContactLaw), so the exact
//   Hessian Σ_c K_c, K_c = κ n nᵀ − (f/d)(I − n nᵀ), and its products with vectors exist; Newton
//   and the quadratic-model steps need it.

#include <concepts>
#include <cstdint>

#include "granum/concepts/contact_law.hpp"

namespace granum {

template <class Sys>
concept ForceSystem = requires(Sys& sys, typename Sys::particles_type& p, double t) {
  typename Sys::particles_type;
  typename Sys::law_type;
  { Sys::dimension } -> std::convertible_to<int>;
  sys.law();
  sys.boundary();
  sys.search();
  sys.compute_forces(p);
  sys.advance_to(t, p);
}
&&ContactLaw<typename Sys::law_type>;

template <class Sys>
concept DynamicsSystem = ForceSystem<Sys> &&
    requires(Sys& sys, const Sys& csys, typename Sys::particles_type& p, double dt) {
  sys.prepare(p);
  sys.close_step(dt);
  { csys.flows().excessive_overlap } -> std::convertible_to<bool>;
  { Sys::divergence_overlap } -> std::convertible_to<double>;
  { csys.max_relative_overlap(p) } -> std::convertible_to<double>;
  { csys.boundary().time() } -> std::convertible_to<double>;
};

template <class Sys>
concept EnergySystem = ForceSystem<Sys> && ConservativeContactLaw<typename Sys::law_type> &&
    requires(const Sys& sys, const typename Sys::particles_type& p) {
  { sys.potential_energy(p) } -> std::convertible_to<double>;
};

template <class Sys>
concept HessianSystem = EnergySystem<Sys> && HessianContactLaw<typename Sys::law_type>;

}  // namespace granum
