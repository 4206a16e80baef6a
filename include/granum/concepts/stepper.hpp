#pragma once
// Stepper and observer concepts.
//
// Stepper<St, Sys>: advances the particles of a DynamicsSystem by one time step.
//   st.do_step(sys, p, t, dt) -> double   moves p from t to t + dt (box included); returns the
//                                          kinetic energy after the step (the driver's check that
//                                          the run stays finite)
//
// Observer<Obs, Sys>: sees the state after a step and may end the run.
//   obs(sys, p, info) -> void | observer_action   with const Sys&, const particles&, step_info

#include <concepts>
#include <type_traits>

#include "granum/concepts/system.hpp"
#include "granum/core/run_result.hpp"

namespace granum {

template <class St, class Sys>
concept Stepper = DynamicsSystem<Sys> &&
    requires(const St& st, Sys& sys, typename Sys::particles_type& p, double t, double dt) {
  { st.do_step(sys, p, t, dt) } -> std::convertible_to<double>;
};

template <class Obs, class Sys>
concept Observer = requires(Obs& obs, const Sys& sys, const typename Sys::particles_type& p,
                            const step_info& info) {
  obs(sys, p, info);
}
&&(std::is_void_v<std::invoke_result_t<Obs&, const Sys&, const typename Sys::particles_type&,
                                       const step_info&>> ||
   std::same_as<std::invoke_result_t<Obs&, const Sys&, const typename Sys::particles_type&,
                                     const step_info&>,
                observer_action>);

namespace detail {
template <class...>
inline constexpr bool always_false = false;

/// The drivers' readable form of ForceSystem: a static_assert naming the first part a system
/// misses, or the particles that are not its own; true when nothing is missing.
template <class Sys, class Particles>
constexpr bool check_force_system() {
  if constexpr (!ForceSystem<Sys>) {
    static_assert(always_false<Sys>,
                  "granum: the system does not model ForceSystem: it needs particles_type, "
                  "law_type (a ContactLaw), dimension, law(), boundary(), search(), "
                  "compute_forces(p) and advance_to(t, p)");
    return false;
  } else if constexpr (!std::same_as<Particles, typename Sys::particles_type>) {
    static_assert(always_false<Sys>,
                  "granum: the particles are not the system's particles_type (their scalar or "
                  "dimension differ)");
    return false;
  } else {
    return true;
  }
}

/// The readable form of Stepper<St, Sys>: what integrate_steps and run_cycles(dynamics) call.
template <class St, class Sys, class Particles>
constexpr bool check_dynamics() {
  if constexpr (!check_force_system<Sys, Particles>()) {
    return false;
  } else if constexpr (!requires(Sys & s, Particles & p) { s.prepare(p); }) {
    static_assert(always_false<Sys>,
                  "granum: the system has no prepare(p), which the dynamics drivers call first "
                  "(it checks the particles against the box, builds the search and computes "
                  "the forces): it does not model DynamicsSystem");
    return false;
  } else if constexpr (!requires(Sys & s, double dt) { s.close_step(dt); }) {
    static_assert(always_false<Sys>,
                  "granum: the system has no close_step(dt), which books a step's energy "
                  "flows: it does not model DynamicsSystem");
    return false;
  } else if constexpr (!requires(const Sys& s) {
                         { s.flows().excessive_overlap } -> std::convertible_to<bool>;
                       }) {
    static_assert(always_false<Sys>,
                  "granum: the system has no flows().excessive_overlap, the dynamics drivers' "
                  "divergence guard: it does not model DynamicsSystem");
    return false;
  } else if constexpr (!requires(const Sys& s, const Particles& p) {
                         { s.max_relative_overlap(p) } -> std::convertible_to<double>;
                         { Sys::divergence_overlap } -> std::convertible_to<double>;
                       }) {
    static_assert(always_false<Sys>,
                  "granum: the system has no max_relative_overlap(p) or divergence_overlap, "
                  "which the divergence guard reports: it does not model DynamicsSystem");
    return false;
  } else if constexpr (!requires(const Sys& s) {
                         { s.boundary().time() } -> std::convertible_to<double>;
                       }) {
    static_assert(always_false<Sys>,
                  "granum: the system's boundary has no time(), the clock a run starts from: "
                  "it does not model DynamicsSystem");
    return false;
  } else if constexpr (!Stepper<St, Sys>) {
    static_assert(always_false<St>,
                  "granum: the stepper has no do_step(sys, p, t, dt) returning the kinetic "
                  "energy: it does not model Stepper");
    return false;
  } else {
    return true;
  }
}

/// The readable form of Observer<Obs, Sys>.
template <class Sys, class Obs>
constexpr bool check_observer() {
  if constexpr (!Observer<Obs, Sys>) {
    static_assert(always_false<Obs>,
                  "granum: an observer is called as obs(const System&, const Particles&, const "
                  "step_info&) and returns void or observer_action; this one cannot be");
    return false;
  } else {
    return true;
  }
}
}  // namespace detail

}  // namespace granum
