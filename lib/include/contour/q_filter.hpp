// The learning filter Q of the paper (Section IV-B, controllers C2-C4):
//
//     Q(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2),   wn = 2 pi fs,  fs = 15 Hz, zeta = 0.7,
//
// discretized at the learning grid's sample rate and applied zero-phase (forward, then
// backward) in place on a fixed buffer, as eq. (23)'s Q L eps needs it after a pass.
//
// Discretization: the bilinear transform with prewarping at wn,
//     s = K (z - 1) / (z + 1),   K = wn / tan(wn T / 2),
// chosen over the matched-z and impulse-invariant maps because
//  * it maps the whole j-omega axis onto the unit circle once, so nothing aliases: the
//    discrete response is exactly the continuous one at a warped frequency,
//        Q_d(e^{j w T}) = Q(j w'),   w' = wn tan(w T / 2) / tan(wn T / 2),
//    which equals w at DC and at wn (the prewarp point) and differs from it by the
//    relative amount (T^2 / 12)(w^2 - wn^2) + O(T^4) elsewhere (3e-3 below wn and 2.4%
//    at 3 wn at 500 Hz; 100 times less at 5 kHz). The zero-phase |Q_d|^2 then departs
//    from |Q(j w)|^2 by at most 2.0e-3 at 500 Hz, 5.0e-4 at 1 kHz, 2.0e-5 at 5 kHz
//    (measured up to w T / 2 = 0.4 by tests/learning/test_q_filter.cpp, within the
//    first-order bound |d|Q|^2/dw| w (T^2/12)|w^2 - wn^2|);
//  * its DC gain is exactly 1 (z = 1 <-> s = 0), so a learned constant offset is passed
//    unchanged; impulse invariance has a DC gain of 1 + O(T) and would need rescaling;
//  * its double zero at z = -1 rejects the noise near Nyquist that the continuous filter
//    only attenuates by (wn / w)^2.
// The result is the biquad
//     Q_d(z) = b0 (1 + z^-1)^2 / (1 + a1 z^-1 + a2 z^-2),   W = tan(wn T / 2),
//     b0 = W^2 / n,  a1 = 2 (W^2 - 1) / n,  a2 = (1 - 2 zeta W + W^2) / n,  n = 1 + 2 zeta W + W^2.
//
// Implementation form. At 5 kHz the poles sit 0.013 from z = 1 and 1 + a1 + a2 = 4 b0
// is 3.5e-4: in the direct forms the DC gain would hang on the cancellation of a1 and a2
// (a relative error of 1e-3 in float). Here the recursion is written around the DC
// gain, with d = 1 + a1 + a2 = 4 b0 computed directly from W:
//     y[n] = y[n-1] + a2 (y[n-1] - y[n-2]) + d (xm[n] - y[n-1]),
//     xm[n] = (x[n] + 2 x[n-1] + x[n-2]) / 4,
// which is the biquad above exactly (a1 = d - 1 - a2) and has a DC gain of exactly 1
// whatever the rounding of d and a2: a constant in steady state passes bit-exactly.
//
// Edges. The signal is extended by P samples at each end by odd reflection about its end
// samples (x[-i] = 2 x[0] - x[i]), which continues a ramp as the same ramp, and each pass
// starts at the far end of its pad in the steady state of a ramp through that point
// (slope = the chord over the pad): for x[n] = a + b n the biquad's steady output is
// a + b (n - tau), tau = (1 - a2) / d samples, its DC group delay (2 zeta / wn seconds).
// So a constant and a ramp are passed unchanged at both ends up to roundoff, for any
// P >= 1 (a constant bit-exactly); other signals start with a transient that has decayed
// by r^P at the data, r the pole radius (e^-1 per `time_constant_samples()`). What no pad
// removes is the reflection's own error: 2 x[0] - x[i] differs from the unknown x[-i] by
// at most (i T)^2 max|x''|, so every output sample is within
//     max|x''| sum_{m >= 1} |h2[m]| (m T)^2      (h2 the zero-phase impulse response)
// of the infinitely long signal's response: 2.1e-4 s^2 x max|x''| for the paper's Q
// (about 1.8 / wn^2 at any rate), 8e-3 of the amplitude of a 1 Hz sinusoid (measured:
// 6e-4). A longer pad does not reduce this part. And the recursion runs on the
// residual from the chord line through the end samples, which is added back afterwards:
// the same result in exact arithmetic, but a ramp then costs no roundoff (in float at
// 5 kHz the poles amplify rounding errors about 500 times). Scratch: P samples of C channels, the
// raw right-hand pad, which the forward pass then overwrites with its output; nothing else
// is stored (the left pad is formed on the fly).
//
// Edges, the alternative (QEdge::zero): the signal is extended by zeros and both passes
// start at rest, the forward pass running on into the right pad's P samples, so the
// result is R H_b H_f x with H_f, H_b the causal and anti-causal Toeplitz sections of
// the biquad on N + P samples and R the restriction to the data: its 2-norm is at most
// max |Q_d(e^{jw})|^2 (1 for zeta >= 1/sqrt 2, 1.0004 at the paper's 0.7), as a filter
// in a contraction argument needs (eq. 24's A = Q (I - L T) is then below 1 wherever
// the bracket is). The reflection above passes the chord through the end samples
// unchanged: the lifted filter then carries a unit end sample into the whole pass, a
// 2-norm of 2.5 for the paper's Q at 1 kHz. The price of zeros is that a signal is pulled
// towards 0 within a few time constants of each end.
//
// Edges, the mirror (QEdge::mirror): each end is extended by its even reflection between
// samples, x[-1-i] = x[i] and x[N+i] = x[N-1-i], and each pass starts at the far end
// of its pad in the steady state of the sample there. On the infinitely long extension
// this is the periodic convolution of the 2N-periodic even signal with the zero-phase
// kernel h2, which the DCT-II diagonalizes: the lifted filter is symmetric, and
//     Q c_k = |Q_d(e^{j w_k})|^2 c_k,   c_k[n] = cos(w_k (n + 1/2)),  w_k = pi k / N,
// so its 2-norm is max_k |Q_d(e^{j w_k})|^2 (<= 1.0004 at zeta 0.7), as for zero edges,
// while a constant passes bit-exactly (each pass starts in its steady state) instead of
// being pulled towards 0 at the ends. The finite pad truncates each pass's start, and
// the departure from the relation above decays as r^P; unlike the zero edges' bound,
// this one needs the pad. Measured at 20 Hz / 1 kHz on 200 to 2001 samples: the
// cosines' residual up to 8e-3 of |c_k| with a pad of three time constants (35
// samples, suggested_pad(q, 3, ...)), 5e-4 at six, 1e-6 at twelve; the lifted 2-norm
// 1.27 with a pad of 1, 1.02 of 5, 1.003 of 16, 1.0005 of 35 (at 5 kHz, three time
// constants: 1.0012). Use a pad of three time constants or more. A ramp is not
// continued: its end bends towards the mirrored ramp (by about its slope times the
// kernel's width). Scratch: P samples, the raw right-hand pad, as for the reflection.
//
// Errors (data untouched, all checked before any write): empty_input (index = the
// number of samples needed, P + 1), invalid_argument (P < 1), non_finite_input and
// out_of_range (index = the sample; out_of_range for a magnitude above sqrt(max), 1e154
// in double and 1.8e19 in float, where the reflection or the gain could overflow).
#pragma once

#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace contour {

// The paper's Q: fs = 15 Hz, zeta = 0.7 (Section IV-B).
template <typename S> constexpr S paper_q_cutoff_hz = S(15);
template <typename S> constexpr S paper_q_zeta = S(0.7);

// A unity-DC-gain second-order low-pass with a double zero at z = -1:
//     Q_d(z) = (d / 4) (1 + z^-1)^2 / (1 + a1 z^-1 + a2 z^-2),  a1 = d - 1 - a2.
// Build it with make_q_filter().
template <typename S>
struct Biquad {
  S d = S(1);   // 1 + a1 + a2 = 4 b0
  S a2 = S(0);
  S cutoff_hz = S(0);       // the continuous prototype, for the record
  S zeta = S(0);
  S sample_rate_hz = S(0);

  [[nodiscard]] S b0() const { return S(0.25) * d; }
  [[nodiscard]] S a1() const { return d - S(1) - a2; }
  // DC group delay of one pass, samples: (1 - a2) / d = zeta / tan(wn T / 2).
  [[nodiscard]] S dc_delay_samples() const { return (S(1) - a2) / d; }
  // Radius of the slower pole, the roots of z^2 + a1 z + a2: sqrt(a2) for a complex pair
  // (zeta < 1), (|a1| + sqrt(a1^2 - 4 a2)) / 2 for real poles (zeta >= 1, where sqrt(a2)
  // would be the geometric mean of the two and too fast a decay); and the samples in
  // which the free response decays by e: -1 / ln r (~ 1 / (zeta wn T) for zeta < 1).
  [[nodiscard]] S pole_radius() const {
    const S a = a1();
    const S discriminant = a * a - S(4) * a2;
    return discriminant < S(0) ? std::sqrt(a2) : S(0.5) * (std::abs(a) + std::sqrt(discriminant));
  }
  [[nodiscard]] S time_constant_samples() const { return S(-1) / std::log(pole_radius()); }
};

// The bilinear-with-prewarp discretization of Q(s) (see the top of the file).
// invalid_argument, index = the argument at fault (0 cutoff, 1 zeta, 2 sample rate):
// not finite, not positive (zeta: below 1e-3, a resonance of gain above 500),
// cutoff_hz >= sample_rate_hz / 2 (Nyquist), or (index 0) coefficients whose poles are
// not inside the unit circle in S: a cut-off so far below the rate that a pole rounds
// onto it, or, in float, one within a few ulps of Nyquist (1 - a1 + a2 rounds to <= 0).
template <typename S>
[[nodiscard]] inline Result<Biquad<S>> make_q_filter(S cutoff_hz, S zeta, S sample_rate_hz) {
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > S(0))) return Status(StatusCode::invalid_argument, 2);
  if (!std::isfinite(zeta) || !(zeta >= S(1e-3))) return Status(StatusCode::invalid_argument, 1);
  if (!std::isfinite(cutoff_hz) || !(cutoff_hz > S(0)) || !(cutoff_hz < S(0.5) * sample_rate_hz)) {
    return Status(StatusCode::invalid_argument, 0);
  }
  const S w = std::tan(pi_v<S> * cutoff_hz / sample_rate_hz);  // tan(wn T / 2)
  const S n = S(1) + S(2) * zeta * w + w * w;
  Biquad<S> q;
  q.d = S(4) * w * w / n;
  q.a2 = (S(1) - S(2) * zeta * w + w * w) / n;
  q.cutoff_hz = cutoff_hz;
  q.zeta = zeta;
  q.sample_rate_hz = sample_rate_hz;
  // A pole rounded onto (or past) the unit circle in S would give a filter that never
  // forgets (a cut-off far below the rate) or rings undamped (next to Nyquist): refused.
  // Jury's conditions for z^2 + a1 z + a2: |a2| < 1, 1 + a1 + a2 = d > 0, 1 - a1 + a2 > 0.
  if (!std::isfinite(q.d) || !(q.d > S(0)) || !std::isfinite(q.a2) || !(q.a2 < S(1)) || !(q.a2 > S(-1)) ||
      !(S(2) + S(2) * q.a2 - q.d > S(0))) {
    return Status(StatusCode::invalid_argument, 0);
  }
  return q;
}

// The paper's Q at a grid rate.
template <typename S>
[[nodiscard]] inline Result<Biquad<S>> make_paper_q_filter(S sample_rate_hz) {
  return make_q_filter<S>(paper_q_cutoff_hz<S>, paper_q_zeta<S>, sample_rate_hz);
}

// A pad length for the zero-phase filter: `time_constants` decay times of the slower
// pole, rounded up, at most `capacity` and at least 1 (even for a capacity below 1).
template <typename S>
[[nodiscard]] inline std::int32_t suggested_pad(const Biquad<S>& q, S time_constants, std::int32_t capacity) {
  const S want = std::ceil(time_constants * q.time_constant_samples());
  std::int32_t pad = std::isfinite(want) && want < S(capacity) ? static_cast<std::int32_t>(want) : capacity;
  if (pad < 1) pad = 1;
  return pad;
}

// How the zero-phase filter extends the signal at its ends (the top of the file).
enum class QEdge : std::uint8_t {
  reflect,  // odd reflection about the end samples: ramps pass unchanged
  zero,     // zeros, both passes from rest: the lifted filter's 2-norm is <= max |Q|^2
  mirror,   // even reflection between samples (x[-1-i] = x[i]): constants pass, and with a
            // pad of three time constants or more the lifted filter is symmetric with the
            // eigenvalues |Q|^2 on the DCT-II grid, up to the pad's truncation
};

namespace detail {

// One direction of the biquad on C channels, in the DC-gain form above.
template <typename S, int C>
struct BiquadState {
  using Sample = Eigen::Matrix<S, C, 1>;
  Sample x1, x2, y1, y2;

  // The steady state of the ramp x[n] = x0 + slope n that reaches x0 now.
  void start_on_ramp(const Biquad<S>& q, const Sample& x0, const Sample& slope) {
    const S tau = q.dc_delay_samples();
    x1 = x0 - slope;
    x2 = x0 - S(2) * slope;
    y1 = x1 - tau * slope;
    y2 = x2 - tau * slope;
  }

  Sample step(const Biquad<S>& q, const Sample& x0) {
    // ((x0 + x2) + 2 x1) / 4 is exact for a constant (each operation doubles it).
    const Sample mean = S(0.25) * ((x0 + x2) + S(2) * x1);
    Sample y0 = y1 + (q.a2 * (y1 - y2) + q.d * (mean - y1));
    x2 = x1;
    x1 = x0;
    y2 = y1;
    y1 = y0;
    return y0;
  }
};

}  // namespace detail

namespace detail {

// A store whose samples are finite and within the filter's range by construction
// (compact codes, whose values are at most 32767 lsb with lsb <= 1) declares
// `static constexpr bool bounded_samples = true`.
template <typename Data, typename = void>
struct BoundedSamples : std::false_type {};
template <typename Data>
struct BoundedSamples<Data, std::enable_if_t<Data::bounded_samples>> : std::true_type {};

// The filter's input check: every sample finite and within sqrt(max) (1e154 in double,
// 1.8e19 in float): with zeta >= 1e-3 the zero-phase gain is below 1e6 at any frequency,
// so nothing overflows on the way. A bounded store is not read for it.
template <typename S, typename Data>
[[nodiscard]] inline Status check_filter_input(const Data& data) {
  if constexpr (!BoundedSamples<Data>::value) {
    const S limit = std::sqrt(std::numeric_limits<S>::max());
    for (std::int32_t k = 0; k < data.size(); ++k) {
      const auto& x = data.get(k);  // a reference, or a temporary kept alive
      if (!all_finite(x)) return Status(StatusCode::non_finite_input, k);
      if (!(x.cwiseAbs().maxCoeff() <= limit)) return Status(StatusCode::out_of_range, k);
    }
  }
  return Status::success();
}

// QEdge::zero: both passes start at rest on zeros; the forward pass runs on into the
// pad, whose output the backward pass starts from.
template <typename S, int C, typename Data>
[[nodiscard, gnu::flatten]] inline Status zero_phase_zero_edge(const Biquad<S>& q, Data& data,
                                                 Span<Eigen::Matrix<S, C, 1>> scratch) {
  using Sample = Eigen::Matrix<S, C, 1>;
  const std::int32_t n = data.size();
  const std::int32_t pad = scratch.size();
  BiquadState<S, C> st;
  st.start_on_ramp(q, Sample::Zero(), Sample::Zero());
  for (std::int32_t k = 0; k < n; ++k) {
    if (!data.set(k, st.step(q, Sample(data.get(k))))) return Status(StatusCode::out_of_range, k);
  }
  for (std::int32_t i = 0; i < pad; ++i) scratch[i] = st.step(q, Sample::Zero());
  st.start_on_ramp(q, Sample::Zero(), Sample::Zero());
  for (std::int32_t i = pad - 1; i >= 0; --i) st.step(q, scratch[i]);
  for (std::int32_t k = n - 1; k >= 0; --k) {
    if (!data.set(k, st.step(q, Sample(data.get(k))))) return Status(StatusCode::out_of_range, k);
  }
  return Status::success();
}

// QEdge::reflect: the residual from the chord line through the end samples is filtered
// and the line added back: the same result in exact arithmetic (lines pass unchanged),
// but the recursion then works on the signal's deviation from a line instead of its
// full magnitude. Each end is padded by point reflection (2 x[end] - x[mirror]).
template <typename S, int C, typename Data>
[[nodiscard, gnu::flatten]] inline Status zero_phase_reflect_edge(const Biquad<S>& q, Data& data,
                                                    Span<Eigen::Matrix<S, C, 1>> scratch) {
  using Sample = Eigen::Matrix<S, C, 1>;
  const std::int32_t n = data.size();
  const std::int32_t pad = scratch.size();
  const Sample line_start = data.get(0);
  const Sample line_step = (data.get(n - 1) - line_start) / S(n - 1);
  const auto residual = [&](std::int32_t k) -> Sample { return data.get(k) - (line_start + S(k) * line_step); };

  // The raw right-hand pad, before the forward pass overwrites the data.
  const Sample last = residual(n - 1);
  for (std::int32_t i = 0; i < pad; ++i) scratch[i] = S(2) * last - residual(n - 2 - i);

  // Forward over [left pad, data, right pad]; the left pad is 2 x[0] - x[pad - i].
  BiquadState<S, C> st;
  const Sample first = residual(0);
  const Sample at_pad = residual(pad);
  st.start_on_ramp(q, Sample(S(2) * first - at_pad), Sample((at_pad - first) / S(pad)));
  for (std::int32_t i = 0; i < pad; ++i) st.step(q, Sample(S(2) * first - residual(pad - i)));
  for (std::int32_t k = 0; k < n; ++k) {
    if (!data.set(k, st.step(q, residual(k)))) return Status(StatusCode::out_of_range, k);
  }
  for (std::int32_t i = 0; i < pad; ++i) scratch[i] = st.step(q, scratch[i]);

  // Backward from the far end of the right pad.
  const Sample far = scratch[pad - 1];
  st.start_on_ramp(q, far, Sample((data.get(n - 1) - far) / S(pad)));
  for (std::int32_t i = pad - 1; i >= 0; --i) st.step(q, scratch[i]);
  for (std::int32_t k = n - 1; k >= 0; --k) {
    if (!data.set(k, Sample(st.step(q, data.get(k)) + (line_start + S(k) * line_step)))) {
      return Status(StatusCode::out_of_range, k);
    }
  }
  return Status::success();
}

// QEdge::mirror: each end is padded by its even reflection between samples,
// x[-1-i] = x[i] and x[N+i] = x[N-1-i], and each pass starts at the far end of its pad
// in the steady state of that sample. The recursion runs on the deviation from the
// first sample, added back at the end (a constant passes exactly, so the result is the
// same in exact arithmetic, and an offset costs no roundoff). The raw right-hand pad is
// kept in the scratch before the forward pass overwrites the data; the left pad is read
// on the fly.
template <typename S, int C, typename Data>
[[nodiscard, gnu::flatten]] inline Status zero_phase_mirror_edge(const Biquad<S>& q, Data& data,
                                                   Span<Eigen::Matrix<S, C, 1>> scratch) {
  using Sample = Eigen::Matrix<S, C, 1>;
  const std::int32_t n = data.size();
  const std::int32_t pad = scratch.size();
  const Sample base = data.get(0);
  const auto deviation = [&](std::int32_t k) -> Sample { return data.get(k) - base; };
  for (std::int32_t i = 0; i < pad; ++i) scratch[i] = deviation(n - 1 - i);

  BiquadState<S, C> st;
  st.start_on_ramp(q, deviation(pad - 1), Sample::Zero());
  for (std::int32_t i = pad - 1; i >= 0; --i) st.step(q, deviation(i));
  for (std::int32_t k = 0; k < n; ++k) {
    if (!data.set(k, st.step(q, deviation(k)))) return Status(StatusCode::out_of_range, k);
  }
  for (std::int32_t i = 0; i < pad; ++i) scratch[i] = st.step(q, scratch[i]);

  st.start_on_ramp(q, scratch[pad - 1], Sample::Zero());
  for (std::int32_t i = pad - 1; i >= 0; --i) st.step(q, scratch[i]);
  for (std::int32_t k = n - 1; k >= 0; --k) {
    if (!data.set(k, Sample(st.step(q, data.get(k)) + base))) return Status(StatusCode::out_of_range, k);
  }
  return Status::success();
}

}  // namespace detail

// Zero-phase Q (forward, then backward) in place on `data`, C channels a sample, with a
// pad of P = scratch.size() samples at each end (see the top of the file). The result
// has the frequency response |Q_d(e^{j w T})|^2 and no phase.
//
// `data` is any sample store with size(), get(k) -> Eigen::Matrix<S, C, 1> and
// set(k, sample) -> bool (false: the value cannot be stored; the filter then stops with
// out_of_range, index = k, and the store holds partial work). Between the two passes
// the store holds the forward pass's output (QEdge::reflect: of the deviation from the
// chord through the end samples; QEdge::mirror: from the first sample; QEdge::zero: of
// the signal itself), so a store that quantizes rounds twice. The Span overload below
// is the plain case.
template <typename S, int C, typename Data>
[[nodiscard]] inline Status zero_phase_filter_store(const Biquad<S>& q, Data& data,
                                                    Span<Eigen::Matrix<S, C, 1>> scratch,
                                                    QEdge edge = QEdge::reflect) {
  const std::int32_t n = data.size();
  const std::int32_t pad = scratch.size();
  if (pad < 1) return Status(StatusCode::invalid_argument);
  if (n < pad + 1) return Status(StatusCode::empty_input, pad + 1);
  CONTOUR_TRY(detail::check_filter_input<S>(data));
  switch (edge) {
    case QEdge::zero:
      return detail::zero_phase_zero_edge<S, C>(q, data, scratch);
    case QEdge::mirror:
      return detail::zero_phase_mirror_edge<S, C>(q, data, scratch);
    case QEdge::reflect:
      break;
  }
  return detail::zero_phase_reflect_edge<S, C>(q, data, scratch);
}

namespace detail {
// A plain buffer as a sample store.
template <typename S, int C>
struct SpanStore {
  Span<Eigen::Matrix<S, C, 1>> data;
  [[nodiscard]] std::int32_t size() const { return data.size(); }
  [[nodiscard]] const Eigen::Matrix<S, C, 1>& get(std::int32_t k) const { return data[k]; }
  [[nodiscard]] bool set(std::int32_t k, const Eigen::Matrix<S, C, 1>& v) const {
    data[k] = v;
    return true;
  }
};
}  // namespace detail

// Zero-phase Q in place on a plain buffer of samples (zero_phase_filter_store).
template <typename S, int C>
[[nodiscard]] inline Status zero_phase_filter(const Biquad<S>& q, Span<Eigen::Matrix<S, C, 1>> data,
                                              Span<Eigen::Matrix<S, C, 1>> scratch, QEdge edge = QEdge::reflect) {
  detail::SpanStore<S, C> store{data};
  return zero_phase_filter_store<S, C>(q, store, scratch, edge);
}

// A pad buffer of capacity P for C channels, for zero_phase_filter(q, data, ws.span(pad)).
template <typename S, int C, std::int32_t P>
struct ZeroPhaseScratch {
  static_assert(P >= 1, "the zero-phase filter needs a pad of at least one sample");
  using Sample = Eigen::Matrix<S, C, 1>;
  std::array<Sample, P> pad{};

  // The first `count` samples (clamped to [0, P]); a span of 0 is refused by the filter.
  [[nodiscard]] Span<Sample> span(std::int32_t count) {
    return Span<Sample>(pad.data(), count < 0 ? 0 : (count > P ? P : count));
  }
};

}  // namespace contour
