#pragma once
// Energy-landscape concepts: what the minimisers call (SPEC §4). A landscape is a point x in
// D×N space with the energy E(x) and the force F = −∇E there; minimize::landscape<System> is the
// particle system's at fixed box, and any other type with these expressions (an analytic test
// energy) is minimised the same way.
//
// Landscape<L>:
//   L::dimension, L::has_energy, L::has_hessian      D; whether energy() and hessian_vector() mean
//                                                    anything
//   typename L::field_type                           Eigen::Matrix<double, D, Dynamic>: column k
//                                                    is coordinate block k
//   l.size()                                         N, the columns of a field
//   l.evaluate()                                     E and F at the current point
//   l.force(), l.energy()                            F = −∇E and E of the last evaluation (E is
//                                                    NaN without an energy)
//   l.max_force(), l.force_norm()                    max_k |F_k|, |F|₂
//   l.mean_contact_force()                           the force scale f̄ of the relative criterion
//   l.state(), l.previous_state()                    the evaluation (.force, .energy, .virial:
//                                                    the round-off scale of E, .contacts) and the
//                                                    one before the last trial
//   l.move(s, α)                                     x += α s
//   l.trial(s, α), l.reject(s, α)                    move and evaluate, keeping the state before;
//                                                    move back and restore it
//   l.iteration_done(it)                             the end of an outer iteration (monitors)
//   l.force_evaluations(), l.hessian_vector_products()   counters for the result
//   l.inverse_masses()                               1/m_k (FIRE's dynamics), an Eigen::VectorXd
//   l.min_radius()                                   the length that caps a step (0.1 of it)
//   l.max_contact_stiffness()                        the largest curvature, FIRE's time scale
//
// EnergyLandscape<L>: a Landscape with an energy (L::has_energy); line searches need it.
// HessianLandscape<L>: an EnergyLandscape with Hessian-vector products (L::has_hessian):
//   l.hessian_vector(v, out)                         out = H v at the last evaluation

#include <Eigen/Core>
#include <concepts>
#include <cstddef>

namespace granum {

template <class L>
concept Landscape = requires(L& l, const L& cl, const typename L::field_type& s, double alpha,
                             std::size_t iteration) {
  { L::dimension } -> std::convertible_to<int>;
  { L::has_energy } -> std::convertible_to<bool>;
  { L::has_hessian } -> std::convertible_to<bool>;
  requires std::same_as<typename L::field_type,
                        Eigen::Matrix<double, L::dimension, Eigen::Dynamic>>;
  { cl.size() } -> std::convertible_to<std::size_t>;
  l.evaluate();
  { cl.force() } -> std::convertible_to<const typename L::field_type&>;
  { cl.energy() } -> std::convertible_to<double>;
  { cl.max_force() } -> std::convertible_to<double>;
  { cl.force_norm() } -> std::convertible_to<double>;
  { cl.mean_contact_force() } -> std::convertible_to<double>;
  { cl.state().force } -> std::convertible_to<const typename L::field_type&>;
  { cl.state().energy } -> std::convertible_to<double>;
  { cl.state().virial } -> std::convertible_to<double>;
  { cl.state().contacts } -> std::convertible_to<std::size_t>;
  { cl.previous_state().force } -> std::convertible_to<const typename L::field_type&>;
  { cl.previous_state().energy } -> std::convertible_to<double>;
  l.move(s, alpha);
  l.trial(s, alpha);
  l.reject(s, alpha);
  cl.iteration_done(iteration);
  { cl.force_evaluations() } -> std::convertible_to<std::size_t>;
  { cl.hessian_vector_products() } -> std::convertible_to<std::size_t>;
  { cl.inverse_masses() } -> std::convertible_to<const Eigen::VectorXd&>;
  { cl.min_radius() } -> std::convertible_to<double>;
  { cl.max_contact_stiffness() } -> std::convertible_to<double>;
};

template <class L>
concept EnergyLandscape = Landscape<L> && L::has_energy;

template <class L>
concept HessianLandscape = EnergyLandscape<L> && L::has_hessian &&
    requires(L& l, const typename L::field_type& v, typename L::field_type& out) {
  l.hessian_vector(v, out);
};

}  // namespace granum
