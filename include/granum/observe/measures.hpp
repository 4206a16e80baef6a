#pragma once
// What is observed (SPEC §3), computed from a system and its particles without changing either.
//
// Conventions: compression positive. Strains are logarithmic, ε_αα = −ln(L_α/L_α0). On the
// sheared pair of axes (x, y): pressure p = tr σ / D, deviatoric stress τ = (σ_yy − σ_xx)/2,
// deviatoric strain γ = ε_yy − ε_xx; the first half-cycle (L_x grows) has γ > 0 and τ > 0.

#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "granum/core/vector.hpp"

namespace granum::observe {

namespace detail {
/// Σ_c fn(acc, c) from `zero`: the system's reduce_contacts where it has one (threaded, the same
/// bits for any number of threads), else one for_each_contact run.
template <class System, class Particles, class Acc, class Fn, class Add>
Acc sum_over_contacts(const System& sys, const Particles& p, const Acc& zero, Fn&& fn, Add&& add) {
  if constexpr (requires { sys.reduce_contacts(p, zero, fn, add); }) {
    return sys.reduce_contacts(p, zero, fn, add);
  } else {
    Acc acc = zero;
    sys.for_each_contact(p, [&](const auto& c) { fn(acc, c); });
    return acc;
  }
}
/// m += (s u) ⊗ v entry by entry (an Eigen u * vᵀ temporary is stored by columns and loaded
/// whole, which stalls the store forwarding once per term of a sum).
template <int D>
void add_outer_product(mat<double, D>& m, double s, const vec<double, D>& u,
                       const vec<double, D>& v) {
  for (int b = 0; b < D; ++b)
    for (int a = 0; a < D; ++a) m(a, b) += (s * u[a]) * v[b];
}
}  // namespace detail

/// σ = (1/V) [Σ_c f_c ⊗ l_c + Σ_i m_i v'_i ⊗ v'_i] (Love–Weber; kinetic part optional).
/// f_c is the total contact force on i from j (normal and tangential), l_c = x_i − x_j by minimum image.
template <class System, class Particles>
mat<double, System::dimension> stress(const System& sys, const Particles& p, bool kinetic = true) {
  constexpr int D = System::dimension;
  mat<double, D> sigma = detail::sum_over_contacts(
      sys, p, mat<double, D>(mat<double, D>::Zero()),
      [](mat<double, D>& sum, const auto& c) {
        detail::add_outer_product<D>(sum, 1.0, c.force_vector(), c.branch);
      },
      [](mat<double, D>& total, const mat<double, D>& block) { total += block; });
  if (kinetic) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      const vec<double, D> v = sys.peculiar_velocity(p, i);
      sigma += double(p.masses()[i]) * v * v.transpose();
    }
  }
  return sigma / sys.boundary().volume();
}

template <int D>
double pressure(const mat<double, D>& sigma) {
  return sigma.trace() / D;
}
/// τ = (σ_yy − σ_xx)/2.
template <int D>
double deviatoric_stress(const mat<double, D>& sigma) {
  return 0.5 * (sigma(1, 1) - sigma(0, 0));
}

/// Logarithmic strains ε_αα = −ln(L_α/L_α0), compression positive.
template <class Box>
vec<double, Box::dimension> strain(const Box& box) {
  vec<double, Box::dimension> e;
  for (int a = 0; a < Box::dimension; ++a)
    e[a] = 0.0 - std::log(box.lengths()[a] / box.initial_lengths()[a]);  // no −0 at the start
  return e;
}
/// γ = ε_yy − ε_xx.
template <class Box>
double deviatoric_strain(const Box& box) {
  const auto e = strain(box);
  return e[1] - e[0];
}
/// dγ/dt over the last step.
template <class Box>
double deviatoric_strain_rate(const Box& box) {
  return box.strain_rate()[0] - box.strain_rate()[1];
}

template <int D>
struct fabric_measure {
  mat<double, D> tensor = mat<double, D>::Zero();  ///< F = (1/N) Σ_i Σ_{c∈i} n_c ⊗ n_c
  double anisotropy = 0;                           ///< (F_yy − F_xx)/tr F
  std::size_t contacts = 0;                        ///< N_c
  double coordination = 0;                         ///< 2 N_c/N
  /// particles with fewer than D + 1 contacts (2 in a frictional system), iteratively
  std::size_t rattlers = 0;
  double coordination_without_rattlers = 0;  ///< 2 N_c'/(N − N_r) over the remaining contacts
};

/// Fabric, coordination and rattlers.
template <class System, class Particles>
fabric_measure<System::dimension> fabric(const System& sys, const Particles& p) {
  constexpr int D = System::dimension;
  fabric_measure<D> out;
  struct contacts_seen {
    mat<double, D> tensor = mat<double, D>::Zero();
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  };
  contacts_seen seen = detail::sum_over_contacts(
      sys, p, contacts_seen{},
      [](contacts_seen& sum, const auto& c) {
        detail::add_outer_product<D>(sum.tensor, 2.0, c.normal, c.normal);
        sum.pairs.emplace_back(c.i, c.j);
      },
      [](contacts_seen& total, const contacts_seen& block) {
        total.tensor += block.tensor;
        total.pairs.insert(total.pairs.end(), block.pairs.begin(), block.pairs.end());
      });
  out.tensor = seen.tensor;
  const auto& pairs = seen.pairs;
  const std::size_t n = p.size();
  out.contacts = pairs.size();
  out.tensor /= double(n);
  out.coordination = 2.0 * double(out.contacts) / double(n);
  const double trace = out.tensor.trace();
  out.anisotropy = trace > 0 ? (out.tensor(1, 1) - out.tensor(0, 0)) / trace : 0.0;

  // rattlers: remove particles with fewer than D + 1 contacts (frictional: 2) until none is left,
  // the particles outside the contact graph's core of that degree, by peeling: a particle
  // removed lowers its remaining neighbours' counts, and one that falls below the least is
  // removed in turn (the core does not depend on the order)
  constexpr std::uint32_t least = [] {
    if constexpr (requires { requires System::frictional; }) {
      return 2;
    } else {
      return D + 1;
    }
  }();
  std::vector<std::uint32_t> z(n, 0), offset(n + 1, 0), neighbours(2 * pairs.size());
  for (auto [i, j] : pairs) ++z[i], ++z[j];
  for (std::size_t i = 0; i < n; ++i) offset[i + 1] = offset[i] + z[i];
  {
    std::vector<std::uint32_t> next(offset.begin(), offset.end() - 1);
    for (auto [i, j] : pairs) neighbours[next[i]++] = j, neighbours[next[j]++] = i;
  }
  std::vector<char> rattler(n, 0);
  std::vector<std::uint32_t> removed;
  for (std::size_t i = 0; i < n; ++i)
    if (z[i] < least) rattler[i] = 1, removed.push_back(std::uint32_t(i));
  while (!removed.empty()) {
    const std::uint32_t i = removed.back();
    removed.pop_back();
    for (std::uint32_t k = offset[i]; k < offset[i + 1]; ++k) {
      const std::uint32_t j = neighbours[k];
      if (!rattler[j] && --z[j] < least) rattler[j] = 1, removed.push_back(j);
    }
  }
  std::size_t kept_contacts = 0;
  for (auto [i, j] : pairs)
    if (!rattler[i] && !rattler[j]) ++kept_contacts;
  for (bool r : rattler) out.rattlers += r;
  const std::size_t kept = n - out.rattlers;
  out.coordination_without_rattlers = kept > 0 ? 2.0 * double(kept_contacts) / double(kept) : 0.0;
  return out;
}

/// The contact with the largest overlap relative to its contact distance, δ/(r_i + r_j), by the
/// particles' ids: where a run that the divergence guard stopped went wrong.
struct deepest_contact_measure {
  std::int64_t first = -1, second = -1;  ///< ids (−1, −1 without contacts)
  double relative_overlap = 0;
};

template <class System, class Particles>
deepest_contact_measure deepest_contact(const System& sys, const Particles& p) {
  deepest_contact_measure out;
  sys.for_each_contact(p, [&](const auto& c) {
    const double relative = c.overlap / (c.overlap + c.distance);
    if (relative > out.relative_overlap) out = {p.ids()[c.i], p.ids()[c.j], relative};
  });
  return out;
}

struct energy_measure {
  double kinetic = 0;    ///< E_kin of the peculiar velocities
  double potential = 0;  ///< E_pot = Σ_c φ(δ_c)
  double ratio = 0;      ///< E_kin/E_pot (0 when E_pot = 0)
  double dissipated_dashpot = 0;
  double dissipated_background = 0;
  double dissipated_friction = 0;  ///< by tangential laws (frictional systems)
  double work = 0;     ///< work done on the particles (box; walls and body forces)
  double balance = 0;  ///< E_kin + E_pot + dissipated − work (constant in an exact run)
};

template <class System, class Particles>
energy_measure energies(const System& sys, const Particles& p) {
  energy_measure e;
  e.kinetic = sys.kinetic_energy(p);
  e.potential = sys.potential_energy(p);
  e.ratio = e.potential > 0 ? e.kinetic / e.potential : 0.0;
  const auto& ledger = sys.ledger();
  e.dissipated_dashpot = ledger.dissipated_dashpot;
  e.dissipated_background = ledger.dissipated_background;
  if constexpr (requires { ledger.dissipated_friction; })
    e.dissipated_friction = ledger.dissipated_friction;
  e.work = ledger.work;
  e.balance = sys.stored_kinetic_energy(p) + e.potential + e.dissipated_dashpot +
              e.dissipated_background + e.dissipated_friction - e.work;
  return e;
}

/// I = |dγ/dt| d̄ / sqrt(p/ρ) (SPEC §2): d̄ the mean diameter, ρ the particle density.
inline double inertial_number(double strain_rate, double mean_diameter, double pressure,
                              double density) {
  if (!(pressure > 0)) return std::numeric_limits<double>::infinity();
  return std::abs(strain_rate) * mean_diameter / std::sqrt(pressure / density);
}

}  // namespace granum::observe
