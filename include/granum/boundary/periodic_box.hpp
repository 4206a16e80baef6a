#pragma once
// A fully periodic orthorhombic box whose lengths follow a deformation protocol.
//
// Two drives (SPEC §2):
//   affine_remap  (default) each change of the box maps every position affinely, x_α ← x_α
//   L'_α/L_α;
//                 stored velocities are peculiar (relative to the affine field ε̇ ⊙ x);
//   images_only   positions are left alone and only the periodic images move with the box, so
//                 the packing is dragged by its boundary; stored velocities are absolute.
// ε̇_α = d ln L_α/dt is taken over the last step, ln(L_α(t_{n+1})/L_α(t_n))/Δt: the rate the
// particles actually saw.
//
// The box's state (box_state: its clock, lengths and strain rate) is a value: state() reads it and
// restore() sets it, e.g. from a checkpoint; the protocol is a parameter and is not part of it.

#include <cmath>
#include <utility>
#include <vector>

#include "granum/boundary/protocols.hpp"
#include "granum/concepts/boundary.hpp"
#include "granum/core/error.hpp"
#include "granum/core/vector.hpp"

namespace granum::boundary {

/// What moving a periodic box changes: its clock, its lengths and the strain rate of the last
/// step. initial_lengths are the protocol's lengths at t = 0.
template <int D>
struct box_state {
  vec<double, D> lengths = vec<double, D>::Ones();
  vec<double, D> initial_lengths = vec<double, D>::Ones();
  vec<double, D> strain_rate = vec<double, D>::Zero();
  double time = 0;  ///< the protocol time the box is at [s]
};

struct affine_remap {
  static constexpr bool remaps_positions = true;
};
struct images_only {
  static constexpr bool remaps_positions = false;
};

template <int D, class Protocol = fixed_shape<D>, class DriveT = affine_remap>
requires Dimension<D> && DeformationProtocol<Protocol, D> && Drive<DriveT>
class periodic_box {
 public:
  static constexpr int dimension = D;
  using protocol_type = Protocol;
  using drive_type = DriveT;
  using lengths_type = vec<double, D>;
  using state_type = box_state<D>;

  explicit periodic_box(Protocol protocol) : protocol_(std::move(protocol)) {
    lengths_ = protocol_.lengths(0.0);
    check_lengths(lengths_, 0.0);
    initial_lengths_ = lengths_;
    strain_rate_.setZero();
  }

  /// A box of fixed lengths.
  explicit periodic_box(const lengths_type& lengths) requires std::same_as<Protocol, fixed_shape<D>>
      : periodic_box(fixed_shape<D>{lengths}) {}

  const lengths_type& lengths() const noexcept { return lengths_; }
  const lengths_type& initial_lengths() const noexcept { return initial_lengths_; }
  double volume() const noexcept { return lengths_.prod(); }
  double time() const noexcept { return time_; }
  /// d ln L_α/dt over the last step.
  const lengths_type& strain_rate() const noexcept { return strain_rate_; }
  /// dL_α/dt over the last step.
  lengths_type length_rate() const noexcept { return strain_rate_.cwiseProduct(lengths_); }
  const Protocol& protocol() const noexcept { return protocol_; }

  /// Moves the box to time t and, for the affine drive, the positions with it.
  template <class Positions>
  void advance_to(double t, Positions& positions) {
    const lengths_type ratio = move_to(t);
    if constexpr (DriveT::remaps_positions) {
      for (auto& x : positions) x = x.cwiseProduct(ratio);
    }
  }

  /// Moves the box (lengths, strain rate, clock) to time t and returns L(t)/L(before), the factor
  /// by which the affine drive maps the positions; the caller maps them (advance_to does both).
  lengths_type move_to(double t) {
    const lengths_type next = protocol_.lengths(t);
    check_lengths(next, t);
    const double dt = t - time_;
    const lengths_type ratio = next.cwiseQuotient(lengths_);
    if (dt != 0) {
      for (int a = 0; a < D; ++a) strain_rate_[a] = std::log(ratio[a]) / dt;
    }
    lengths_ = next;
    time_ = t;
    return ratio;
  }

  /// The clock, lengths and strain rate.
  box_state<D> state() const { return {lengths_, initial_lengths_, strain_rate_, time_}; }

  /// Sets the state saved by state(). Refuses non-finite values and a state this box's protocol
  /// does not give (other lengths at the state's time or at t = 0): the box was made with another
  /// protocol.
  void restore(const box_state<D>& s) {
    require_finite("box time", s.time);
    for (int a = 0; a < D; ++a) require_finite("box strain rate", s.strain_rate[a]);
    check_lengths(s.lengths, s.time);
    const lengths_type expected = protocol_.lengths(s.time);
    for (int a = 0; a < D; ++a) {
      if (s.initial_lengths[a] != initial_lengths_[a] || s.lengths[a] != expected[a]) {
        const bool initial = s.initial_lengths[a] != initial_lengths_[a];
        throw invalid_input(detail::concat(
            "box state: the box length along axis ", a,
            initial ? " at t = 0" : " at t = ", initial ? "" : detail::concat(s.time), " is ",
            initial ? s.initial_lengths[a] : s.lengths[a], " m in the state but ",
            initial ? initial_lengths_[a] : expected[a],
            " m under this box's protocol: the protocol differs from the saved run's"));
      }
    }
    lengths_ = s.lengths;
    strain_rate_ = s.strain_rate;
    time_ = s.time;
  }

  /// Stops the box: its strain rate is zero until the next move (statics, after an affine step).
  void hold() noexcept { strain_rate_.setZero(); }

  /// The periodic image of r closest to the origin (component-wise minimum image).
  lengths_type minimum_image(lengths_type r) const noexcept {
    for (int a = 0; a < D; ++a) r[a] -= lengths_[a] * std::nearbyint(r[a] / lengths_[a]);
    return r;
  }
  /// x mapped into [0, L).
  lengths_type wrap(lengths_type x) const noexcept {
    for (int a = 0; a < D; ++a) {
      x[a] -= lengths_[a] * std::floor(x[a] / lengths_[a]);
      if (x[a] >= lengths_[a]) x[a] = 0;  // round-off of a tiny negative value
    }
    return x;
  }
  bool contains(const lengths_type& x) const noexcept {
    for (int a = 0; a < D; ++a)
      if (!(x[a] >= 0 && x[a] < lengths_[a])) return false;
    return true;
  }

 private:
  static void check_lengths(const lengths_type& l, double t) {
    for (int a = 0; a < D; ++a) {
      if (!std::isfinite(l[a]) || !(l[a] > 0)) {
        throw invalid_input(detail::concat("box length along axis ", a,
                                           " must be finite and "
                                           "positive, the protocol gives ",
                                           l[a], " at t = ", t));
      }
    }
  }

  Protocol protocol_;
  lengths_type lengths_;
  lengths_type initial_lengths_;
  lengths_type strain_rate_;
  double time_ = 0;
};

}  // namespace granum::boundary
