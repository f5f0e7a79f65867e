// Compact 16-bit storage for the pass log and the learning work buffer: how the whole
// learning state of a contour fits the SRAM of a Cortex-M4 (36 bytes a grid sample in
// float instead of 48; see learning.hpp "What is stored").
//
// A code is a signed 16-bit integer c with |c| <= code_limit; it stands for c * lsb.
// Three quantities of a pass are stored this way, one after the other in the same
// slot of the same buffer (learning.hpp):
//  1. the log: the measured joints q^j[k] as their deviation from the reference sample
//     the servo tracked at that grid instant, q^j[k] - S^j[k]. The servo writes it
//     (LogFormat::compact, servo.hpp) with lsb_i = following_error_limit_i /
//     code_limit, so every sample of a pass that did not fault is representable (the
//     following-error check bounds |q_d - q| at every tick). The Racer3 set's 0.1 rad
//     limit gives 3.1 urad (half of it 0.8 um at 0.5 m), 6.5 counts of its 17-bit
//     encoders behind a 1:100 gear: a tighter limit gives a finer log.
//  2. the learning error eps^j[k] (CompactScales: position, orientation; the joint
//     error of C2), then the same after Q, in place;
//  3. the correction S^{j+1}[k] - S^j[k] of a candidate (CompactScales::correction),
//     which the commit adds to S^j.
// Every encode checks the range and the update is refused (out_of_range, index = the
// sample) when a value does not fit: nothing is clipped silently. The quantization of
// the error and the correction is below what the loop resolves: half an lsb is
// 0.12 um (position), 0.95 urad
// (orientation; Case 2's C1 pass has 6 mrad rms about z and peaks above 15 mrad) and
// 0.95 urad (correction; 0.5 um at the Racer3's reach), against the float IK tolerance
// of 2 um and 4 urad, and errors of 0.1 mm and 0.05 mrad.
#pragma once

#include "contour/types.hpp"

#include <array>
#include <cmath>
#include <cstdint>

namespace contour {

// The largest |code|. Below INT16_MAX so that a value a rounding above a checked bound
// (the servo's last tick interpolates the last sample to within an ulp) still encodes.
inline constexpr std::int32_t code_limit = 32000;

// N 16-bit codes: 2 N bytes, 2-byte aligned.
template <int N>
using Code16 = std::array<std::int16_t, static_cast<std::size_t>(N)>;

// code = round(value / lsb) per element, given inv_lsb = 1 / lsb. False, and `out`
// untouched, when an element is not finite or |value / lsb| > code_limit.
template <typename S, int N>
[[nodiscard]] inline bool encode16(const Eigen::Matrix<S, N, 1>& value, const Eigen::Matrix<S, N, 1>& inv_lsb,
                                   Code16<N>& out) {
  Code16<N> c{};
  for (int i = 0; i < N; ++i) {
    const S x = value[i] * inv_lsb[i];
    if (!(std::abs(x) <= S(code_limit))) return false;  // NaN fails too
    // |x| <= code_limit: the shifted value truncates to the nearest integer.
    const S shifted = x >= S(0) ? x + S(0.5) : x - S(0.5);
    c[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(static_cast<std::int32_t>(shifted));
  }
  out = c;
  return true;
}

// value = code * lsb per element.
template <typename S, int N>
[[nodiscard]] inline Eigen::Matrix<S, N, 1> decode16(const Code16<N>& code, const Eigen::Matrix<S, N, 1>& lsb) {
  Eigen::Matrix<S, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = S(code[static_cast<std::size_t>(i)]) * lsb[i];
  return v;
}

// The lsb of the learning error and correction codes (the log's lsb comes from the
// servo). Defaults: powers of two, so that code * lsb is exact.
template <typename S>
struct CompactScales {
  S position = S(1) / S(1 << 22);     // m: 0.24 um, range +-7.6 mm
  S orientation = S(1) / S(1 << 19);  // rad: 1.9 urad, range +-61 mrad
  S joint_error = S(1) / S(1 << 19);  // rad, C2's q_d - q: 1.9 urad, range +-61 mrad
  S correction = S(1) / S(1 << 19);   // rad, S^{j+1} - S^j: 1.9 urad, range +-61 mrad
};

// True when every lsb is finite, > 0 and at most 1 (m or rad: a code then never stands
// for more than 32767, which the Q filter relies on, q_filter.hpp).
template <typename S>
[[nodiscard]] inline bool valid(const CompactScales<S>& c) {
  const std::array<S, 4> all{c.position, c.orientation, c.joint_error, c.correction};
  for (const S v : all) {
    if (!(v > S(0) && v <= S(1))) return false;  // NaN fails too
  }
  return true;
}

// A compact pass log as the servo hands it over: codes[k] is q^j[k] - S^j[k] in units
// of lsb, where S^j is the reference the servo tracked in the pass. The learning update
// may overwrite the codes (they are its work buffer).
template <typename S, int Dof>
struct CompactPassLog {
  Code16<Dof>* codes = nullptr;
  std::int32_t size = 0;
  JointVector<S, Dof> lsb = JointVector<S, Dof>::Zero();  // rad per code, per joint
};

}  // namespace contour
