#pragma once
// Per-pair state that outlives the neighbour list's rebuilds: the history of a contact law (the
// tangential spring of contact/tangential.hpp, for one), one value per pair of the current table.
//
// A pair is known by its particles' ids, which survive the list's reordering of the particles
// and periodic wrapping (the pair's image follows from the positions: the nearest one, unique
// while the list's range is below half the box). After every rebuild, carry() moves each value
// to the pair's new slot, turned with reversed() where the table now stores the pair as (j, i)
// instead of (i, j), and starts the pairs the old table lacked from H{}; a pair the new table
// lacks is forgotten (its particles moved apart beyond the list's range).
//
//   pair_history<tangential_spring<double, 2>> springs;
//   springs.carry(list.pairs(), p.ids());   // after list.rebuild(...): springs[k] is pair k's
//
// H is default-constructible (the state of a new pair) and has h.reversed() (the state seen from
// the other particle: −ξ for a tangential spring).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/neighbor/pair_table.hpp"

namespace granum::neighbor {

template <class H>
class pair_history {
 public:
  /// The values of pair k of the table carry() last saw.
  H& operator[](std::size_t k) noexcept { return values_[k]; }
  const H& operator[](std::size_t k) const noexcept { return values_[k]; }
  std::size_t size() const noexcept { return values_.size(); }

  /// Follows a rebuilt table: `ids` are the particles' ids in the table's order. Returns how many
  /// pairs kept their value.
  template <int D>
  std::size_t carry(const pair_table<D>& table, std::span<const std::int64_t> ids) {
    std::vector<entry> next(table.size());
    for (std::size_t k = 0; k < table.size(); ++k) {
      const std::uint32_t i = table.first()[k], j = table.second()[k];
      if (i >= ids.size() || j >= ids.size())
        throw invalid_input(detail::concat("pair_history: pair ", k, " names particle ",
                                           std::max(i, j), " of ", ids.size()));
      const std::int64_t a = ids[i], b = ids[j];
      next[k] = {std::min(a, b), std::max(a, b), a > b, k};
    }
    std::sort(next.begin(), next.end(), by_ids);
    std::vector<H> values(table.size());
    std::size_t kept = 0, old = 0;
    for (const entry& e : next) {
      while (old < sorted_.size() && by_ids(sorted_[old], e)) ++old;
      if (old < sorted_.size() && !by_ids(e, sorted_[old])) {
        const entry& was = sorted_[old];
        const H& value = values_[was.slot];
        values[e.slot] = was.reversed == e.reversed ? value : value.reversed();
        ++kept;
      }
    }
    for (std::size_t k = 1; k < next.size(); ++k) {
      if (!by_ids(next[k - 1], next[k]))
        throw invalid_input(detail::concat("pair_history: the pair of ids ", next[k].low, " and ",
                                           next[k].high, " is in the table twice"));
    }
    values_ = std::move(values);
    sorted_ = std::move(next);
    return kept;
  }

 private:
  struct entry {
    std::int64_t low, high;  ///< the pair's ids, smaller first
    bool reversed;           ///< the table stores it as (high, low)
    std::size_t slot;        ///< its index in the table
  };
  static bool by_ids(const entry& x, const entry& y) noexcept {
    return x.low != y.low ? x.low < y.low : x.high < y.high;
  }
  std::vector<H> values_;
  std::vector<entry> sorted_;
};

}  // namespace granum::neighbor
