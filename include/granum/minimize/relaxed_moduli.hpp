#pragma once
// relaxed_moduli(law, lengths, p, criteria): the athermal elastic moduli (elastic_moduli.hpp) of a
// packing at the energy minimum nearest to it, in double precision: the particles are copied
// into a fixed periodic box of the given lengths, relaxed with the trust-region minimiser to the
// criteria, and the moduli taken there. A packing that does not relax is refused.

#include "granum/boundary/periodic_box.hpp"
#include "granum/core/convergence.hpp"
#include "granum/core/convert.hpp"
#include "granum/core/error.hpp"
#include "granum/minimize/driver.hpp"
#include "granum/minimize/elastic_moduli.hpp"
#include "granum/minimize/trust_region.hpp"
#include "granum/neighbor/verlet_list.hpp"
#include "granum/particle_system.hpp"

namespace granum::minimize {

template <class Law, class Particles>
requires HessianContactLaw<Law> && std::same_as<typename Law::scalar_type, double>
    elastic_moduli_result<Particles::dimension> relaxed_moduli(
        const Law& law, const vec<double, Particles::dimension>& lengths, const Particles& start,
        const convergence& criteria = convergence::relative(1e-10)) {
  constexpr int D = Particles::dimension;
  auto p = scalar_cast<double>(start);
  for (auto& v : p.velocities()) v.setZero();
  granum::particle_system sys(law, boundary::periodic_box<D>(lengths), neighbor::verlet_list<D>{});
  const auto relaxed = minimize(sys, p, trust_region{}, criteria);
  if (!relaxed.converged())
    throw run_error("the packing did not relax to an energy minimum: " + relaxed.message);
  return elastic_moduli(sys, p);
}

}  // namespace granum::minimize
