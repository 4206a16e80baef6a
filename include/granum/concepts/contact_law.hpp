#pragma once
// Contact-law concepts.
//
// ContactLaw<L>: a normal contact law, a pure function of the contact.
//   typename L::scalar_type          the scalar S of forces
//   typename L::history_type         per-contact state the law keeps between steps; no_history for
//                                    laws without one (they then carry no per-contact storage)
//   L::is_dissipative                whether normal_force differs from elastic_force
//   law.normal_force(c) -> S         total repulsive normal force at contact c (normal_contact<S>)
//   law.elastic_force(c) -> S        its conservative part φ'(δ) (the dashpot is the difference)
//
// ConservativeContactLaw<L>: ContactLaw whose conservative part has an energy.
//   law.energy(c) -> S               φ(δ), with φ'(δ) = elastic_force(c)
//
// HessianContactLaw<L>: ConservativeContactLaw with the second derivative.
//   law.stiffness(c) -> S            κ = φ''(δ), for Hessian blocks κ n nᵀ − (f/d)(I − n nᵀ)
//
// StabilityBoundedLaw<L>: the law names the spring constant k of the stability limit ω₀Δt < 2.
//   law.stability_stiffness() -> S

#include <concepts>

#include "granum/contact/normal_contact.hpp"

namespace granum {

template <class L>
concept ContactLaw = requires(const L& law,
                              const contact::normal_contact<typename L::scalar_type>& c) {
  typename L::scalar_type;
  typename L::history_type;
  { L::is_dissipative } -> std::convertible_to<bool>;
  { law.normal_force(c) } -> std::same_as<typename L::scalar_type>;
  { law.elastic_force(c) } -> std::same_as<typename L::scalar_type>;
};

template <class L>
concept ConservativeContactLaw = ContactLaw<L> &&
    requires(const L& law, const contact::normal_contact<typename L::scalar_type>& c) {
  { law.energy(c) } -> std::same_as<typename L::scalar_type>;
};

template <class L>
concept HessianContactLaw = ConservativeContactLaw<L> &&
    requires(const L& law, const contact::normal_contact<typename L::scalar_type>& c) {
  { law.stiffness(c) } -> std::same_as<typename L::scalar_type>;
};

template <class L>
concept StabilityBoundedLaw = ContactLaw<L> && requires(const L& law) {
  { law.stability_stiffness() } -> std::convertible_to<typename L::scalar_type>;
};

/// Laws without per-contact history: the only kind the normal-force system loop carries.
template <class L>
concept HistoryFreeContactLaw =
    ContactLaw<L> && std::same_as<typename L::history_type, contact::no_history>;

}  // namespace granum
