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
#include <unordered_map>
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
  /// pairs kept their value. Linear in the pairs: each old pair is looked up in the new row of
  /// its particle (rows are short), through the particles' new indices by id.
  template <int D>
  std::size_t carry(const pair_table<D>& table, std::span<const std::int64_t> ids) {
    const std::size_t n = ids.size(), pairs = table.size();
    const std::uint32_t* first = table.first();
    const std::uint32_t* second = table.second();
    for (std::size_t k = 0; k < pairs; ++k) {
      if (first[k] >= n || second[k] >= n)
        throw invalid_input(detail::concat("pair_history: pair ", k, " names particle ",
                                           std::max(first[k], second[k]), " of ", n));
    }
    const auto& rows = table.row_offsets();
    refuse_repeated_pairs(table, ids);
    const index_by_id where(ids);
    std::vector<H> values(pairs);
    std::size_t kept = 0;
    for (std::size_t k = 0; k < old_first_.size(); ++k) {
      const std::size_t a = where(old_first_[k]), b = where(old_second_[k]);
      if (a == missing || b == missing) continue;
      // the pair as (a, b) in row a, else as (b, a) in row b, seen from its first particle
      const std::size_t slot = find(rows, second, a, b);
      if (slot != missing) {
        values[slot] = values_[k];
      } else if (const std::size_t other = find(rows, second, b, a); other != missing) {
        values[other] = values_[k].reversed();
      } else {
        continue;
      }
      ++kept;
    }
    values_ = std::move(values);
    remember(table, ids);
    return kept;
  }

  /// Sets the values of the table's pairs as carry() would have left them (a restored state:
  /// values[k] is pair k's, with the table and ids as they were saved).
  template <int D>
  void assign(const pair_table<D>& table, std::span<const std::int64_t> ids, std::vector<H> values) {
    if (values.size() != table.size())
      throw invalid_input(detail::concat("pair_history: ", values.size(), " values for ",
                                         table.size(), " pairs"));
    for (std::size_t k = 0; k < table.size(); ++k) {
      if (table.first()[k] >= ids.size() || table.second()[k] >= ids.size())
        throw invalid_input(detail::concat("pair_history: pair ", k, " names a particle beyond ",
                                           ids.size()));
    }
    values_ = std::move(values);
    remember(table, ids);
  }
  const std::vector<H>& values() const noexcept { return values_; }

 private:
  static constexpr std::size_t missing = std::size_t(-1);

  /// The pairs' ids, by which the next carry() finds them.
  template <int D>
  void remember(const pair_table<D>& table, std::span<const std::int64_t> ids) {
    old_first_.resize(table.size());
    old_second_.resize(table.size());
    for (std::size_t k = 0; k < table.size(); ++k) {
      old_first_[k] = ids[table.first()[k]];
      old_second_[k] = ids[table.second()[k]];
    }
  }

  /// The new index of a particle id: an array for ids in [0, 4n), else a hash map.
  class index_by_id {
   public:
    explicit index_by_id(std::span<const std::int64_t> ids) {
      const std::int64_t bound = 4 * std::int64_t(ids.size()) + 16;
      dense_ = std::all_of(ids.begin(), ids.end(),
                           [&](std::int64_t id) { return id >= 0 && id < bound; });
      if (dense_) {
        array_.assign(std::size_t(bound), missing);
        for (std::size_t i = 0; i < ids.size(); ++i) array_[std::size_t(ids[i])] = i;
      } else {
        map_.reserve(ids.size());
        for (std::size_t i = 0; i < ids.size(); ++i) map_.emplace(ids[i], i);
      }
    }
    std::size_t operator()(std::int64_t id) const {
      if (dense_) return id >= 0 && std::size_t(id) < array_.size() ? array_[std::size_t(id)] : missing;
      const auto it = map_.find(id);
      return it == map_.end() ? missing : it->second;
    }

   private:
    bool dense_ = false;
    std::vector<std::size_t> array_;
    std::unordered_map<std::int64_t, std::size_t> map_;
  };

  /// The slot of the pair (i, j) stored with i first, or missing.
  static std::size_t find(const std::vector<std::uint32_t>& rows, const std::uint32_t* second,
                          std::size_t i, std::size_t j) {
    for (std::size_t s = rows[i]; s < rows[i + 1]; ++s)
      if (second[s] == j) return s;
    return missing;
  }

  /// Refuses a table that holds a pair twice (as (i, j) twice, or as (i, j) and (j, i)).
  template <int D>
  static void refuse_repeated_pairs(const pair_table<D>& table,
                                    std::span<const std::int64_t> ids) {
    const auto& rows = table.row_offsets();
    const std::uint32_t* second = table.second();
    std::vector<std::size_t> seen_in_row(ids.size(), missing);
    auto refuse = [&](std::size_t i, std::size_t j) {
      throw invalid_input(detail::concat("pair_history: the pair of ids ",
                                         std::min(ids[i], ids[j]), " and ",
                                         std::max(ids[i], ids[j]), " is in the table twice"));
    };
    for (std::size_t i = 0; i + 1 < rows.size(); ++i) {
      for (std::size_t s = rows[i]; s < rows[i + 1]; ++s) {
        const std::size_t j = second[s];
        if (seen_in_row[j] == i) refuse(i, j);
        seen_in_row[j] = i;
        if (j < i && find(rows, second, j, i) != missing) refuse(i, j);
      }
    }
  }

  std::vector<H> values_;
  std::vector<std::int64_t> old_first_, old_second_;  ///< ids of the pairs of values_
};

}  // namespace granum::neighbor
