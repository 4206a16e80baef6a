#pragma once
// A periodic grid of cells over a box of lengths L, the one grid of granum's neighbour searches
// (the Verlet list's build and the random insertion of prepare/random_packing.hpp).
//
// Each axis α has c_α = max(1, min(⌊L_α/side⌋, limit)) cells of length L_α/c_α ≥ side, so every
// pair closer than `side` lies in the same or in adjacent cells when c_α ≥ 3 on every axis
// (covers_neighbors()); with fewer cells the 3^D neighbourhood wraps onto itself and a search
// must look at every particle instead. Positions are taken in [0, L) (wrapped).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "granum/core/vector.hpp"

namespace granum::neighbor {

template <int D>
class cell_grid {
 public:
  using coordinates = std::array<int, D>;

  cell_grid() { cells_.fill(1); }
  /// Cells of at least `side` over lengths l, at most `limit` per axis.
  cell_grid(const vec<double, D>& l, double side, double limit) : lengths_(l) {
    for (int a = 0; a < D; ++a)
      cells_[a] = std::max(1, int(std::min(std::floor(l[a] / side), limit)));
  }

  const coordinates& cells() const noexcept { return cells_; }
  std::size_t count() const noexcept {
    std::size_t total = 1;
    for (int a = 0; a < D; ++a) total *= std::size_t(cells_[a]);
    return total;
  }
  /// Whether adjacent cells are distinct (at least 3 per axis): the 3^D neighbourhood of a cell
  /// then holds every pair closer than the cell side, each once.
  bool covers_neighbors() const noexcept {
    for (int a = 0; a < D; ++a)
      if (cells_[a] < 3) return false;
    return true;
  }

  /// The cell of a position in [0, L).
  coordinates cell_of(const vec<double, D>& x) const noexcept {
    coordinates c;
    for (int a = 0; a < D; ++a) c[a] = std::min(cells_[a] - 1, int(x[a] / lengths_[a] * cells_[a]));
    return c;
  }
  /// The flat index of cell coordinates, periodic (any integer coordinates).
  std::size_t flat(const coordinates& c) const noexcept {
    std::size_t f = 0;
    for (int a = D - 1; a >= 0; --a)
      f = f * std::size_t(cells_[a]) + std::size_t(((c[a] % cells_[a]) + cells_[a]) % cells_[a]);
    return f;
  }
  std::size_t flat_cell_of(const vec<double, D>& x) const noexcept { return flat(cell_of(x)); }

  /// fn(flat index of the row's first cell) for the 3^(D−1) rows of cells along the first axis
  /// that cross the 3^D cells around the cell c of the grid, in for_each_neighbor's order; stops
  /// early when fn returns false.
  template <class Fn>
  void for_each_row(const coordinates& c, Fn&& fn) const {
    coordinates o;
    o.fill(-1);
    while (true) {
      std::size_t f = 0;
      for (int a = D - 1; a >= 1; --a) f = f * std::size_t(cells_[a]) + wrapped(a, c[a] + o[a]);
      if (!fn(f * std::size_t(cells_[0]))) return;
      int a = 1;
      while (a < D && ++o[a] > 1) o[a++] = -1;
      if (a == D) return;
    }
  }

  /// fn(flat index) for the 3^D cells around the cell c of the grid (c itself included), offsets
  /// −1, 0, 1 with the first axis fastest; stops early when fn returns false.
  template <class Fn>
  void for_each_neighbor(const coordinates& c, Fn&& fn) const {
    for_each_row(c, [&](std::size_t row) {
      for (int o = -1; o <= 1; ++o)
        if (!fn(row + wrapped(0, c[0] + o))) return false;
      return true;
    });
  }

  /// Coordinate n along axis a, at most one cell outside the grid, wrapped onto it (no division).
  std::size_t wrapped(int a, int n) const noexcept {
    return std::size_t(n < 0 ? n + cells_[a] : n >= cells_[a] ? n - cells_[a] : n);
  }

 private:
  vec<double, D> lengths_ = vec<double, D>::Ones();
  coordinates cells_;
};

}  // namespace granum::neighbor
