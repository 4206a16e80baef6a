#pragma once
// The candidate pairs of a neighbour search as flat arrays, the layout the contact kernel reads.
//
// Pair k is (first[k], second[k]) with first < second and the integer image shift m of the second
// particle (x_j + m ⊙ L is the image of j nearest to i when the table was built). Pairs are stored
// in rows: the pairs of particle i as first are k ∈ [row_offsets[i], row_offsets[i+1]), so that a
// block of particles owns a contiguous run of pairs.

#include <cstdint>
#include <vector>

#include "granum/neighbor/image_shift.hpp"

namespace granum::neighbor {

template <int D>
class pair_table {
 public:
  /// Starts a table of n particles; pairs are then added in non-decreasing first index.
  void start(std::size_t n) {
    particles_ = n;
    first_.clear();
    second_.clear();
    shifts_.clear();
    row_offsets_.assign(n + 1, 0);
  }
  void add(std::uint32_t i, std::uint32_t j, const image_shift<D>& m) {
    first_.push_back(i);
    second_.push_back(j);
    shifts_.push_back(m);
    ++row_offsets_[i + 1];
  }
  /// Completes the row offsets.
  void finish() {
    for (std::size_t i = 0; i < particles_; ++i) row_offsets_[i + 1] += row_offsets_[i];
  }

  std::size_t size() const noexcept { return first_.size(); }
  std::size_t particles() const noexcept { return particles_; }
  const std::uint32_t* first() const noexcept { return first_.data(); }
  const std::uint32_t* second() const noexcept { return second_.data(); }
  const image_shift<D>* shifts() const noexcept { return shifts_.data(); }
  const std::vector<std::uint32_t>& row_offsets() const noexcept { return row_offsets_; }
  const std::vector<std::uint32_t>& seconds() const noexcept { return second_; }

 private:
  std::size_t particles_ = 0;
  std::vector<std::uint32_t> first_, second_;
  std::vector<image_shift<D>> shifts_;
  std::vector<std::uint32_t> row_offsets_{0};
};

}  // namespace granum::neighbor
