#pragma once
// Stepper and observer concepts.
//
// Stepper<St, Sys>: advances a system's particles by one time step.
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
concept Stepper = ForceSystem<Sys> &&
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

}  // namespace granum
