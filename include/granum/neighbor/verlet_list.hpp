#pragma once
// Verlet neighbour list with a skin, built from a cell list (Allen & Tildesley, Computer
// Simulation of Liquids, 2nd ed., §5.3; doi:10.1093/oso/9780198803195.001.0001).
//
// The list holds each pair i < j within r_i + r_j + skin once (so a polydisperse packing lists
// its near pairs, not every pair within the largest particles' reach), with the integer image
// shift m of j (x_j + m ⊙ L is the image of j nearest to i at build time). Positions are wrapped
// into the box only when the list is built, so m stays valid between builds and a branch vector is
// x_i − x_j − m ⊙ L, exact while the box deforms (under the affine drive every position and image
// scales together; under images_only the images carry the box's motion).
//
// Cells have side ≥ r_list = 2 r_max + skin, the largest pair cut-off. Rebuild rule: any particle
// has moved (relative to the affine map of the box) more than half of the skin left over by the
// deformation since the build,
//   2 max_i |Δx_i| + Δ_box > skin,
// with Δ_box = max_α |L_α/L_α^build − 1| r_list (affine drive) or max_α |L_α − L_α^build|
// (images only), so that no pair can come within range unseen (a pair's cut-off is at most
// r_list, so the affine term bounds the change of every listed distance).
//
// The pairs are kept as a pair_table (flat arrays and their transpose), the layout the contact
// kernel reads. With sorting on (the default), every build reorders the particles along the cells
// for memory locality; the permutation of the last build is reported (last_permutation(),
// reorder_count()), and set_reordering(false) keeps the particles' order, e.g. while a minimiser
// holds vectors indexed by particle.
//
// The list's state (verlet_list_state: the pair table in its order, the reference positions and
// box lengths of the build, the skin) is a value: state() reads it and restore() sets it, so that
// a run restored from a checkpoint rebuilds at the same steps and sums the forces over the same
// pairs in the same order as the run that was never stopped. Rebuilding from the restored
// positions instead would give another pair order (and another reordering of the particles) and
// change the force sums in the last bit.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include "granum/core/error.hpp"
#include "granum/detail/parallel.hpp"
#include "granum/neighbor/cell_grid.hpp"
#include "granum/neighbor/image_shift.hpp"
#include "granum/neighbor/pair_table.hpp"

namespace granum::neighbor {

struct verlet_list_options {
  /// Skin as a fraction of the largest radius (used when skin_length is 0).
  double skin_fraction = 0.25;
  /// Skin as a length [m]; overrides skin_fraction when positive.
  double skin_length = 0;
  /// Reorder particles along the cells at every build, for memory locality.
  bool sort_particles = true;
};

/// What a verlet_list holds between builds (see the header).
template <int D>
struct verlet_list_state {
  static constexpr std::size_t never_built = std::size_t(-1);
  std::size_t built_for = never_built;                    ///< particles of the last build
  double skin = 0;                                        ///< [m]
  double range = 0;                                       ///< r_list = 2 r_max + skin [m]
  vec<double, D> build_lengths = vec<double, D>::Ones();  ///< box lengths at the build
  std::size_t builds = 0;
  std::size_t reorders = 0;
  bool reordering = true;
  /// Positions at the build: reduced (x/L) under the affine drive, absolute under images_only.
  std::vector<vec<double, D>> reference;
  /// The pair table in its order: pair k = (first[k], second[k]) with image shift shifts[k].
  std::vector<std::uint32_t> first, second;
  std::vector<image_shift<D>> shifts;
};

template <int D>
requires Dimension<D>
class verlet_list {
 public:
  static constexpr int dimension = D;

  verlet_list() = default;
  explicit verlet_list(verlet_list_options options) : options_(options) {
    require_non_negative("skin length", options.skin_length);
    require_non_negative("skin fraction", options.skin_fraction);
  }

  double skin() const noexcept { return skin_; }
  /// r_list = 2 r_max + skin.
  double interaction_range() const noexcept { return range_; }
  std::size_t rebuild_count() const noexcept { return builds_; }
  std::size_t pair_count() const noexcept { return table_.size(); }
  /// Particles of the last build (none yet: SIZE_MAX).
  std::size_t built_size() const noexcept { return built_for_; }
  const verlet_list_options& options() const noexcept { return options_; }
  const pair_table<D>& pairs() const noexcept { return table_; }

  /// Whether builds may reorder the particles (the options' sort_particles until set).
  void set_reordering(bool on) noexcept { options_.sort_particles = on; }
  bool reordering() const noexcept { return options_.sort_particles; }
  /// Builds that reordered the particles so far.
  std::size_t reorder_count() const noexcept { return reorders_; }
  /// The last reorder: new index k holds the particle that was at last_permutation()[k].
  const std::vector<std::uint32_t>& last_permutation() const noexcept { return order_; }

  /// The state of the list (see the header). The last permutation is not part of it.
  verlet_list_state<D> state() const {
    verlet_list_state<D> s;
    s.built_for = built_for_;
    s.skin = skin_;
    s.range = range_;
    s.build_lengths = build_lengths_;
    s.builds = builds_;
    s.reorders = reorders_;
    s.reordering = options_.sort_particles;
    s.reference = reference_;
    s.first.assign(table_.first(), table_.first() + table_.size());
    s.second.assign(table_.second(), table_.second() + table_.size());
    s.shifts.assign(table_.shifts(), table_.shifts() + table_.size());
    return s;
  }

  /// Sets the state saved by state() for the particles p (in the order they had then). Refuses a
  /// state that does not fit p or this list's options: another particle count, a skin or range
  /// that these options and radii do not give, pairs out of order or out of range.
  template <class Particles>
  void restore(verlet_list_state<D> s, const Particles& p) {
    const std::size_t n = p.size();
    if (s.built_for == verlet_list_state<D>::never_built) {
      *this = verlet_list(options_);
      options_.sort_particles = s.reordering;
      return;
    }
    auto refuse = [](const auto&... what) {
      throw invalid_input(detail::concat("neighbour list state: ", what...));
    };
    if (s.built_for != n || s.reference.size() != n)
      refuse("built for ", s.built_for, " particles with ", s.reference.size(),
             " reference positions, but there are ", n);
    const double skin = options_.skin_length > 0 ? options_.skin_length
                                                 : options_.skin_fraction * double(p.max_radius());
    if (s.skin != skin || s.range != 2.0 * double(p.max_radius()) + skin)
      refuse("skin ", s.skin, " m and range ", s.range, " m, but these options and radii give ",
             skin, " m and ", 2.0 * double(p.max_radius()) + skin, " m");
    for (int a = 0; a < D; ++a)
      if (!std::isfinite(s.build_lengths[a]) || !(s.build_lengths[a] > 0))
        refuse("box length along axis ", a, " at the build is ", s.build_lengths[a]);
    for (const auto& x : s.reference)
      for (int a = 0; a < D; ++a)
        if (!std::isfinite(x[a])) refuse("a reference position is not finite");
    const std::size_t pairs = s.first.size();
    if (s.second.size() != pairs || s.shifts.size() != pairs)
      refuse(pairs, " first indices, ", s.second.size(), " second indices and ", s.shifts.size(),
             " image shifts");
    for (std::size_t k = 0; k < pairs; ++k) {
      const std::uint32_t i = s.first[k], j = s.second[k];
      if (!(i < j && j < n) || (k > 0 && i < s.first[k - 1]))
        refuse("pair ", k, " (", i, ", ", j, ") is not i < j < ", n, " in row order");
    }
    table_.start(n);
    for (std::size_t k = 0; k < pairs; ++k) table_.add(s.first[k], s.second[k], s.shifts[k]);
    table_.finish();
    skin_ = s.skin;
    range_ = s.range;
    build_lengths_ = s.build_lengths;
    builds_ = s.builds;
    reorders_ = s.reorders;
    options_.sort_particles = s.reordering;
    reference_ = std::move(s.reference);
    built_for_ = n;
    order_.clear();
  }

  /// Rebuilds the list when the rule above asks for it; returns whether it did.
  template <class Particles, class Box>
  bool update(Particles& p, const Box& box) {
    if (built_for_ != p.size() || needs_rebuild(p, box)) {
      rebuild(p, box);
      return true;
    }
    return false;
  }

  template <class Particles, class Box>
  bool needs_rebuild(const Particles& p, const Box& box) const {
    if (built_for_ != p.size()) return true;
    const double allowed = allowed_displacement(box);
    return !(allowed > 0) || moved_beyond(p, box, allowed, 0, p.size());
  }

  /// Half of the skin left over by the box's deformation since the build: the displacement a
  /// particle may make before the list must be rebuilt (≤ 0: rebuild now).
  template <class Box>
  double allowed_displacement(const Box& box) const {
    static_assert(Box::dimension == D, "verlet_list and box differ in dimension");
    const auto& l = box.lengths();
    double box_term = 0;
    for (int a = 0; a < D; ++a) {
      if constexpr (Box::drive_type::remaps_positions) {
        box_term = std::max(box_term, std::abs(l[a] / build_lengths_[a] - 1.0) * range_);
      } else {
        box_term = std::max(box_term, std::abs(l[a] - build_lengths_[a]));
      }
    }
    return 0.5 * (skin_ - box_term);
  }

  /// Whether a particle of [begin, end) moved more than `allowed` since the build.
  template <class Particles, class Box>
  bool moved_beyond(const Particles& p, const Box& box, double allowed, std::size_t begin,
                    std::size_t end) const {
    const auto& l = box.lengths();
    vec<double, D> scale;
    for (int a = 0; a < D; ++a) scale[a] = Box::drive_type::remaps_positions ? l[a] : 1.0;
    const double allowed2 = allowed * allowed;
    const double* __restrict x = p.positions().data()->data();
    const double* __restrict reference = reference_.data()->data();
    int beyond = 0;
    // an integer or-reduction, so that the compiler vectorises the check
    GRANUM_PRAGMA(omp simd reduction(| : beyond))
    for (std::size_t i = begin; i < end; ++i) {
      double d2 = 0;
      for (int a = 0; a < D; ++a) {
        const double dx = x[i * D + a] - reference[i * D + a] * scale[a];
        d2 += dx * dx;
      }
      beyond |= int(d2 > allowed2);
    }
    return beyond != 0;
  }

  /// The largest distance a particle moved since the build (what moved_beyond compares).
  template <class Particles, class Box>
  double max_displacement(const Particles& p, const Box& box) const {
    const auto& l = box.lengths();
    vec<double, D> scale;
    for (int a = 0; a < D; ++a) scale[a] = Box::drive_type::remaps_positions ? l[a] : 1.0;
    const double* __restrict x = p.positions().data()->data();
    const double* __restrict reference = reference_.data()->data();
    const std::size_t n = std::min(p.size(), reference_.size());
    double largest = 0;
    GRANUM_PRAGMA(omp simd reduction(max : largest))
    for (std::size_t i = 0; i < n; ++i) {
      double d2 = 0;
      for (int a = 0; a < D; ++a) {
        const double dx = x[i * D + a] - reference[i * D + a] * scale[a];
        d2 += dx * dx;
      }
      largest = std::max(largest, d2);
    }
    return std::sqrt(largest);
  }

  /// Wraps positions into the box, optionally sorts particles along cells, and builds the list.
  template <class Particles, class Box>
  void rebuild(Particles& p, const Box& box) {
    static_assert(Box::dimension == D, "verlet_list and box differ in dimension");
    const auto& l = box.lengths();
    skin_ = options_.skin_length > 0 ? options_.skin_length
                                     : options_.skin_fraction * double(p.max_radius());
    range_ = 2.0 * double(p.max_radius()) + skin_;
    if (!(range_ < 0.5 * l.minCoeff())) {
      throw run_error(detail::concat(
          "minimum image is not unique: the neighbour range 2 r_max + skin = ", range_,
          " m is not below half the shortest box length ", l.minCoeff(),
          " m; use a larger box (more particles) or a smaller skin"));
    }
    auto& x = p.positions();
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!x[i].allFinite()) {
        throw run_error(detail::concat("particle id ", p.ids()[i],
                                       " has a non-finite position: the run went unstable"));
      }
      x[i] = box.wrap(x[i]);
    }

    // cells of side >= r_list, at most about 4 per particle in all (and no int overflow for a
    // huge, sparse box)
    const double cell_limit = std::pow(4.0 * double(std::max<std::size_t>(x.size(), 1)), 1.0 / D);
    const cell_grid<D> grid(l, range_, cell_limit);
    const bool use_cells = grid.covers_neighbors();
    const std::size_t n = x.size();
    if (use_cells) {
      bin(x, grid);
      if (options_.sort_particles) {
        // bin's members are the particles sorted by cell, stably (a counting sort); sorted, the
        // members of cell c are the indices [cell_start_[c], cell_start_[c+1]), which is all the
        // search below reads
        order_ = cell_members_;
        p.permute(order_);
        ++reorders_;
      }
    }

    table_.start(n);
    const auto& radius = p.radii();
    // the positions are wrapped into [0, L), so |x_i − x_j| < L on each axis and the nearest
    // image shifts by at most one length: nearest_image's shift without its division (the two
    // differ only at a separation of L/2, beyond the list's range)
    const vec<double, D> half = 0.5 * l;
    auto consider = [&](std::size_t i, std::size_t j) {
      image_shift<D> m;
      double r2 = 0;
      for (int a = 0; a < D; ++a) {
        const double d = x[i][a] - x[j][a];
        m[a] = std::int8_t(d > half[a] ? 1 : d < -half[a] ? -1 : 0);
        const double r = d - double(m[a]) * l[a];
        r2 += r * r;
      }
      const double cut = double(radius[i]) + double(radius[j]) + skin_;
      if (r2 < cut * cut) table_.add(std::uint32_t(i), std::uint32_t(j), m);
    };
    if (use_cells && options_.sort_particles) {
      // sorted, the cells of a grid row are consecutive runs of indices: the three cells of a row
      // of the 3^D neighbourhood are one run where the row does not wrap. The pairs come in the
      // order of the unsorted search below.
      const int width = grid.cells()[0];
      for (std::size_t i = 0; i < n; ++i) {
        const auto c = grid.cell_of(x[i]);
        auto scan = [&](std::size_t from, std::size_t to) {
          for (std::size_t j = std::max(from, i + 1); j < to; ++j) consider(i, j);
        };
        grid.for_each_row(c, [&](std::size_t row) {
          if (c[0] > 0 && c[0] + 1 < width) {
            scan(cell_start_[row + std::size_t(c[0] - 1)],
                 cell_start_[row + std::size_t(c[0] + 2)]);
          } else {
            for (int o = -1; o <= 1; ++o) {
              const std::size_t cell = row + grid.wrapped(0, c[0] + o);
              scan(cell_start_[cell], cell_start_[cell + 1]);
            }
          }
          return true;
        });
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        if (use_cells) {
          grid.for_each_neighbor(grid.cell_of(x[i]), [&](std::size_t cell) {
            for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
              const std::uint32_t j = cell_members_[k];
              if (j > i) consider(i, j);
            }
            return true;
          });
        } else {
          for (std::size_t j = i + 1; j < n; ++j) consider(i, j);
        }
      }
    }
    table_.finish();

    reference_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      if constexpr (Box::drive_type::remaps_positions) {
        reference_[i] = x[i].cwiseQuotient(l);
      } else {
        reference_[i] = x[i];
      }
    }
    build_lengths_ = l;
    built_for_ = n;
    ++builds_;
  }

  /// Calls fn(i, j, m) for every listed pair of part `part` of `parts` (balanced by pair count).
  template <class Particles, class Box, class Fn>
  void for_each_pair(int part, int parts, const Particles&, const Box&, Fn&& fn) const {
    const std::size_t total = table_.size();
    const std::size_t begin = total * std::size_t(part) / std::size_t(parts);
    const std::size_t end = total * std::size_t(part + 1) / std::size_t(parts);
    for (std::size_t k = begin; k < end; ++k)
      fn(table_.first()[k], table_.second()[k], table_.shifts()[k]);
  }

  /// Raw list (compressed rows): pairs of i are neighbors()[offsets()[i] .. offsets()[i+1]).
  const std::vector<std::uint32_t>& offsets() const noexcept { return table_.row_offsets(); }
  const std::vector<std::uint32_t>& neighbors() const noexcept { return table_.seconds(); }

 private:
  void bin(const std::vector<vec<double, D>>& x, const cell_grid<D>& grid) {
    cell_start_.assign(grid.count() + 1, 0);
    cell_of_.resize(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      const std::size_t cell = grid.flat_cell_of(x[i]);
      cell_of_[i] = std::uint32_t(cell);
      ++cell_start_[cell + 1];
    }
    std::partial_sum(cell_start_.begin(), cell_start_.end(), cell_start_.begin());
    cell_members_.resize(x.size());
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < x.size(); ++i)
      cell_members_[fill[cell_of_[i]]++] = std::uint32_t(i);
  }

  verlet_list_options options_{};
  double skin_ = 0;
  double range_ = 0;
  std::size_t builds_ = 0;
  std::size_t built_for_ = std::size_t(-1);
  std::size_t reorders_ = 0;
  std::vector<std::uint32_t> order_;
  pair_table<D> table_;
  std::vector<vec<double, D>> reference_;  // positions at build (reduced under the affine drive)
  vec<double, D> build_lengths_ = vec<double, D>::Ones();
  std::vector<std::uint32_t> cell_start_, cell_members_, cell_of_;
};

}  // namespace granum::neighbor
