#pragma once
// The pair loops of the seed's scene written with AVX2 intrinsics: disks (D = 2), double
// precision, the linear spring-dashpot law (and the same law without its dashpot), for the
// dynamics' pass (particle_system's pair_forces) and the statics' (static_pair_pass). The
// compiler's vectorised loops load each pair's coordinates, velocities and radii lane by lane
// where the target has no fast gathers (AMD Zen before Zen 4, most x86-64 without AVX-512): on
// such machines they spend most of their time assembling vectors and spilling registers. Here
// each particle's (x, y) and (v_x, v_y) are one 16-byte load, and four pairs' values are
// transposed into vectors with four shuffles. Per pair they compute what the compiler's loops
// compute (nearest image, contact distance, overlap, normal, affine and relative normal
// velocity, k δ + γ δ̇, the flows, the divergence test; or k δ, k δ²/2 and the statics' sums), in
// the same order of operations up to the contraction of products into FMAs, so the two forms
// agree to rounding; each form is one fixed arithmetic for any number of threads.

#include <cstddef>
#include <cstdint>

#if defined(__AVX2__) && defined(__FMA__)
#define GRANUM_PAIR_AVX2 1
#include <immintrin.h>
#else
#define GRANUM_PAIR_AVX2 0
#endif

namespace granum::detail {

#if GRANUM_PAIR_AVX2
/// The flows of the pairs a call handled, summed lane by lane and then across the lanes.
struct avx2_pair_sums {
  double dashpot = 0, box = 0;
  bool excessive = false;
  std::size_t pairs = 0;  ///< pairs handled: the largest multiple of 4 not above m
};

/// Four particles' D-vectors (D = 2: a[2 idx[0]], …) into the vectors of their first and
/// second components.
[[gnu::always_inline]] inline void load_pairs_of_four(const double* a, const std::uint32_t* idx,
                                                      __m256d& c0, __m256d& c1) noexcept {
  const __m256d p02 =
      _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(a + 2 * std::size_t(idx[0]))),
                           _mm_loadu_pd(a + 2 * std::size_t(idx[2])), 1);
  const __m256d p13 =
      _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(a + 2 * std::size_t(idx[1]))),
                           _mm_loadu_pd(a + 2 * std::size_t(idx[3])), 1);
  c0 = _mm256_unpacklo_pd(p02, p13);
  c1 = _mm256_unpackhi_pd(p02, p13);
}

/// The geometry of four pairs (first[q..q+3], second[q..q+3]) under their nearest images:
/// the branch vector b = x_i − x_j − m ⊙ L, the image m, |b|², r_i + r_j and the touching mask.
struct four_pairs {
  /// The box's lengths and their inverses, one vector per axis.
  struct frame {
    __m256d l0, l1, il0, il1;
    frame(const double* l, const double* inverse_l) noexcept
        : l0(_mm256_set1_pd(l[0])),
          l1(_mm256_set1_pd(l[1])),
          il0(_mm256_set1_pd(inverse_l[0])),
          il1(_mm256_set1_pd(inverse_l[1])) {}
  };
  __m256d b0, b1, m0, m1, d2, contact, touching;

  // inlined always: the loops keep the geometry in registers (an outlined constructor returns it
  // through memory and costs the dynamics' pass 7 %)
  [[gnu::always_inline]] four_pairs(const double* __restrict x, const double* __restrict radius,
                                    const std::uint32_t* fi, const std::uint32_t* se,
                                    const frame& box) noexcept {
    __m256d xi0, xi1, xj0, xj1;
    load_pairs_of_four(x, fi, xi0, xi1);
    load_pairs_of_four(x, se, xj0, xj1);
    const __m256d ri = _mm256_set_pd(radius[fi[3]], radius[fi[2]], radius[fi[1]], radius[fi[0]]);
    const __m256d rj = _mm256_set_pd(radius[se[3]], radius[se[2]], radius[se[1]], radius[se[0]]);
    const __m256d s0 = _mm256_sub_pd(xi0, xj0), s1 = _mm256_sub_pd(xi1, xj1);
    m0 = _mm256_round_pd(_mm256_mul_pd(s0, box.il0), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    m1 = _mm256_round_pd(_mm256_mul_pd(s1, box.il1), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    b0 = _mm256_fnmadd_pd(m0, box.l0, s0);
    b1 = _mm256_fnmadd_pd(m1, box.l1, s1);
    d2 = _mm256_fmadd_pd(b1, b1, _mm256_mul_pd(b0, b0));
    contact = _mm256_add_pd(ri, rj);
    touching = _mm256_cmp_pd(d2, _mm256_mul_pd(contact, contact), _CMP_LT_OQ);
  }
};

/// The first 4⌊m/4⌋ of the m pairs (first[k], second[k]) under the linear law f = k δ + γ δ̇
/// (Dissipative; otherwise f = k δ, and the velocities are not read):
/// f_k n_k into out (row order, D = 2 per pair). x, v: D per particle; l, inverse_l: the box's
/// lengths and their inverses; rate: ε̇ per axis (RemapsPositions: u_n = d Σ n_a² ε̇_a) or
/// length_rate: L̇ per axis (images only: u_n = −Σ n_a m_a L̇_a); limit: the divergence guard's
/// δ/(r_i + r_j). Track adds the dashpot power (f − kδ) δ̇ and the box power −f_box u_n
/// (f_box = f with DashpotFull, kδ without); DashpotFull adds u_n to the dashpot's velocity.
template <bool RemapsPositions, bool Dissipative, bool Track, bool DashpotFull>
inline avx2_pair_sums linear_pairs_avx2(const double* __restrict x, const double* __restrict v,
                                        const double* __restrict radius,
                                        const std::uint32_t* __restrict first,
                                        const std::uint32_t* __restrict second, std::size_t m,
                                        const double* l, const double* inverse_l,
                                        const double* rate, const double* length_rate,
                                        double stiffness, double damping, double limit,
                                        double* __restrict out) noexcept {
  const four_pairs::frame lengths(l, inverse_l);
  const __m256d r0 = _mm256_set1_pd(RemapsPositions ? rate[0] : length_rate[0]);
  const __m256d r1 = _mm256_set1_pd(RemapsPositions ? rate[1] : length_rate[1]);
  const __m256d k = _mm256_set1_pd(stiffness), gamma = _mm256_set1_pd(damping);
  const __m256d lim = _mm256_set1_pd(limit), one = _mm256_set1_pd(1.0);
  const __m256d zero = _mm256_setzero_pd();
  __m256d dashpot = zero, box = zero, excessive = zero;
  const std::size_t n4 = m / 4 * 4;
  for (std::size_t q = 0; q < n4; q += 4) {
    const std::uint32_t* fi = first + q;
    const std::uint32_t* se = second + q;
    const four_pairs g(x, radius, fi, se, lengths);
    const __m256d b0 = g.b0, b1 = g.b1, d2 = g.d2, contact = g.contact, touching = g.touching;
    const __m256d d = _mm256_sqrt_pd(d2), inverse = _mm256_div_pd(one, d);
    const __m256d n0 = _mm256_mul_pd(b0, inverse), n1 = _mm256_mul_pd(b1, inverse);
    const __m256d gap = _mm256_sub_pd(contact, d);
    excessive =
        _mm256_or_pd(excessive, _mm256_cmp_pd(gap, _mm256_mul_pd(lim, contact), _CMP_GT_OQ));
    const __m256d on = _mm256_and_pd(touching, one);
    const __m256d overlap = _mm256_and_pd(touching, gap);
    __m256d un = zero;
    if constexpr (Dissipative || Track) {
      if constexpr (RemapsPositions) {
        un = _mm256_mul_pd(
            _mm256_fmadd_pd(_mm256_mul_pd(n1, n1), r1, _mm256_mul_pd(_mm256_mul_pd(n0, n0), r0)),
            d);
      } else {
        un = _mm256_sub_pd(zero, _mm256_fmadd_pd(_mm256_mul_pd(n1, g.m1), r1,
                                                 _mm256_mul_pd(_mm256_mul_pd(n0, g.m0), r0)));
      }
    }
    const __m256d elastic = _mm256_mul_pd(k, overlap);
    __m256d overlap_rate = zero, force = elastic;
    if constexpr (Dissipative) {
      __m256d vi0, vi1, vj0, vj1;
      load_pairs_of_four(v, fi, vi0, vi1);
      load_pairs_of_four(v, se, vj0, vj1);
      __m256d vn = _mm256_fmadd_pd(n1, _mm256_sub_pd(vi1, vj1),
                                   _mm256_mul_pd(n0, _mm256_sub_pd(vi0, vj0)));
      if constexpr (DashpotFull) vn = _mm256_add_pd(vn, un);
      overlap_rate = _mm256_sub_pd(zero, vn);
      force = _mm256_fmadd_pd(gamma, overlap_rate, elastic);
    }
    const __m256d f = _mm256_mul_pd(on, force);
    const __m256d f0 = _mm256_mul_pd(f, n0), f1 = _mm256_mul_pd(f, n1);
    // row order: (f0, f1) of pair q, then q + 1, ...
    const __m256d lo = _mm256_unpacklo_pd(f0, f1), hi = _mm256_unpackhi_pd(f0, f1);
    _mm256_storeu_pd(out + 2 * q, _mm256_permute2f128_pd(lo, hi, 0x20));
    _mm256_storeu_pd(out + 2 * q + 4, _mm256_permute2f128_pd(lo, hi, 0x31));
    if constexpr (Track) {
      if constexpr (Dissipative)
        dashpot = _mm256_fmadd_pd(_mm256_mul_pd(on, _mm256_sub_pd(force, elastic)), overlap_rate,
                                  dashpot);
      const __m256d box_force = DashpotFull || !Dissipative ? f : _mm256_mul_pd(on, elastic);
      box = _mm256_fnmadd_pd(box_force, un, box);
    }
  }
  alignas(32) double dp[4], bp[4];
  _mm256_store_pd(dp, dashpot);
  _mm256_store_pd(bp, box);
  avx2_pair_sums sums;
  sums.dashpot = (dp[0] + dp[1]) + (dp[2] + dp[3]);
  sums.box = (bp[0] + bp[1]) + (bp[2] + bp[3]);
  sums.excessive = _mm256_movemask_pd(excessive) != 0;
  sums.pairs = n4;
  return sums;
}

/// The sums of the statics' pass over the pairs a call handled (lane by lane, then across).
struct avx2_static_sums {
  double force_sum = 0, virial = 0, relative_overlap = 0;
  std::size_t touching = 0;
  std::size_t pairs = 0;  ///< pairs handled: the largest multiple of 4 not above m
};

/// The statics' pass (particle_system's static_pair_pass) on the first 4⌊m/4⌋ of the m pairs
/// under the linear law's elastic part f = k δ: Forces writes f_k n_k into force (row order) and
/// sums f, f d, the touching pairs and the largest δ/(r_i + r_j); Energy writes k δ²/2 into
/// energy. A pair apart contributes zeros.
template <bool Forces, bool Energy>
inline avx2_static_sums linear_static_pairs_avx2(
    const double* __restrict x, const double* __restrict radius,
    const std::uint32_t* __restrict first, const std::uint32_t* __restrict second, std::size_t m,
    const double* l, const double* inverse_l, double stiffness, double* __restrict force,
    double* __restrict energy) noexcept {
  const four_pairs::frame lengths(l, inverse_l);
  const __m256d k = _mm256_set1_pd(stiffness), half_k = _mm256_set1_pd(0.5 * stiffness);
  const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
  __m256d force_sum = zero, virial = zero, touching_sum = zero, relative = zero;
  const std::size_t n4 = m / 4 * 4;
  for (std::size_t q = 0; q < n4; q += 4) {
    const four_pairs g(x, radius, first + q, second + q, lengths);
    const __m256d d = _mm256_sqrt_pd(g.d2);
    const __m256d overlap = _mm256_and_pd(g.touching, _mm256_sub_pd(g.contact, d));
    if constexpr (Forces) {
      const __m256d inverse = _mm256_div_pd(one, d);
      const __m256d n0 = _mm256_mul_pd(g.b0, inverse), n1 = _mm256_mul_pd(g.b1, inverse);
      const __m256d f = _mm256_mul_pd(k, overlap);
      const __m256d f0 = _mm256_mul_pd(f, n0), f1 = _mm256_mul_pd(f, n1);
      const __m256d lo = _mm256_unpacklo_pd(f0, f1), hi = _mm256_unpackhi_pd(f0, f1);
      _mm256_storeu_pd(force + 2 * q, _mm256_permute2f128_pd(lo, hi, 0x20));
      _mm256_storeu_pd(force + 2 * q + 4, _mm256_permute2f128_pd(lo, hi, 0x31));
      force_sum = _mm256_add_pd(force_sum, f);
      virial = _mm256_fmadd_pd(f, d, virial);
      touching_sum = _mm256_add_pd(touching_sum, _mm256_and_pd(g.touching, one));
      relative = _mm256_max_pd(relative, _mm256_div_pd(overlap, g.contact));
    }
    if constexpr (Energy)
      _mm256_storeu_pd(energy + q, _mm256_mul_pd(_mm256_mul_pd(half_k, overlap), overlap));
  }
  alignas(32) double fs[4], vs[4], ts[4], rs[4];
  _mm256_store_pd(fs, force_sum);
  _mm256_store_pd(vs, virial);
  _mm256_store_pd(ts, touching_sum);
  _mm256_store_pd(rs, relative);
  avx2_static_sums sums;
  sums.force_sum = (fs[0] + fs[1]) + (fs[2] + fs[3]);
  sums.virial = (vs[0] + vs[1]) + (vs[2] + vs[3]);
  sums.touching = std::size_t((ts[0] + ts[1]) + (ts[2] + ts[3]));
  for (double r : rs) sums.relative_overlap = r > sums.relative_overlap ? r : sums.relative_overlap;
  sums.pairs = n4;
  return sums;
}
#endif

}  // namespace granum::detail
