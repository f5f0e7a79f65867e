// The joint reference S^j as the learning controllers store it and the servo reads it:
// either as it is (Dof scalars a sample: 24 bytes in float for six joints), or in
// 16-bit codes (JointStorage::compact: 13.9 bytes a sample), and the size-erased view
// that reads either, JointSamples.
//
// The compact form. The samples are cut into blocks of joint_block_size = 16. Block b
// keeps its first sample, anchor A_b = S[16 b], as it is; the block's samples are coded
// against the chord from A_b to the next block's anchor (the last block: to the last
// sample), per joint i
//     S[16 b + m]_i = base_i + c_i 2^(e_b,i),   base = A_b + (A_next - A_b) (m / len),
// len the samples from A_b to A_next (16 but in the last block), c_i a 16-bit code
// (|c| <= code_limit, compact_log.hpp) and e_b,i the block's exponent for joint i,
// the least that codes its largest deviation from the chord. A joint reference is
// smooth, so the deviation from a 16-sample chord is small: at most a (16 dt)^2 / 8
// for a joint accelerating at a, 1.3 mrad for 10 rad/s^2 at a 500 Hz grid, whose lsb
// 2^-24 rad (60 nrad) is a float's own resolution at 1 rad. So a decoded sample is
// within half an lsb (and the rounding of the sum) of the sample stored, the lsb a
// power of two so that c 2^e is exact, and the host and the target decode the same
// codes to the same bits of each term. The lsb grows with the joints' acceleration and
// the grid's spacing (x 4 for twice the spacing); an anchor and the last sample are
// stored as they are.
//
// Writing goes sample by sample in order, k = 0, 1, ..., n - 1 (begin, put, finish),
// and may rewrite the store in place while it is read: sample k may be read by get()
// until sample k itself is put. A block is coded when the next block's first sample is
// put (the chord's end), and only its own codes, exponents and anchor are written
// then, which no sample after it needs: this is how a learning update replaces S^j by
// S^{j+1} without a second copy (learning.hpp, IlcBase::learn). The samples put must
// be finite; check_coding() gives the samples as they would be decoded, without writing,
// which is how the learning controllers check the S they will commit (the joint limits
// and the step bound on the decoded values) and how reset() refuses a sample that
// cannot be coded before anything is written.
#pragma once

#include "contour/compact_log.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace contour {

// How a learning controller keeps S^j (IlcBase's Storage).
enum class JointStorage : std::uint8_t { dense, compact };

inline constexpr std::int32_t joint_block_size = 16;

// The arrays of a compact joint store, as its views read them.
template <typename S, int Dof>
struct CompactJointData {
  const Code16<Dof>* codes = nullptr;                        // a sample each
  const JointVector<S, Dof>* anchors = nullptr;              // A_b; the last: the last sample
  const std::array<std::int8_t, Dof>* exponents = nullptr;  // e_b,i
  std::int32_t size = 0;
};

namespace detail {

// The exponents a compact block may use: 2^e and 2^-e are normal floats for all of them.
inline constexpr int joint_exponent_min = -126;
inline constexpr int joint_exponent_max = 126;

// 2^e, exact, for joint_exponent_min <= e <= joint_exponent_max: the bits of the
// power of two, where ldexpf would be a library call on the target (decoding reads it
// at every sample; only coding calls frexp).
template <typename S>
[[nodiscard]] inline S pow2(int e) {
  static_assert(std::is_same<S, float>::value || std::is_same<S, double>::value, "pow2: float or double");
  if constexpr (std::is_same<S, float>::value) {
    const std::uint32_t bits = static_cast<std::uint32_t>(e + 127) << 23;
    float v = 0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  } else {
    const std::uint64_t bits = static_cast<std::uint64_t>(e + 1023) << 52;
    double v = 0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
}

// The chord's point m samples into block b (the file comment), from its anchor a0 to
// the next anchor a1 over len samples: the same expression for the coder and the reader.
template <typename S, int Dof>
[[nodiscard]] inline JointVector<S, Dof> chord_point(const JointVector<S, Dof>& a0, const JointVector<S, Dof>& a1,
                                                     std::int32_t m, std::int32_t len) {
  return a0 + (a1 - a0) * (S(m) / S(len));
}

// Samples from block b's anchor to the next anchor (the last sample in the last block).
[[nodiscard]] inline std::int32_t chord_length(std::int32_t b, std::int32_t size) {
  return std::min(joint_block_size, size - 1 - b * joint_block_size);
}

// Sample m of a block coded against the chord from `anchor` to `next` over len samples:
// the anchor (m = 0) and the chord's end (m = len, the last sample) as they are.
template <typename S, int Dof>
[[nodiscard]] inline JointVector<S, Dof> decode_in_block(const JointVector<S, Dof>& anchor,
                                                         const JointVector<S, Dof>& next, std::int32_t m,
                                                         std::int32_t len, const Code16<Dof>& c,
                                                         const std::array<std::int8_t, Dof>& e) {
  if (m == 0) return anchor;
  if (m == len) return next;
  JointVector<S, Dof> q = chord_point<S, Dof>(anchor, next, m, len);
  for (int i = 0; i < Dof; ++i) {
    q[i] += S(c[static_cast<std::size_t>(i)]) * pow2<S>(e[static_cast<std::size_t>(i)]);
  }
  return q;
}

// Sample k of compact data, 0 <= k < d.size.
template <typename S, int Dof>
[[nodiscard]] inline JointVector<S, Dof> decode_joint_sample(const CompactJointData<S, Dof>& d, std::int32_t k) {
  const std::int32_t b = k / joint_block_size;
  const std::int32_t m = k - b * joint_block_size;
  return decode_in_block<S, Dof>(d.anchors[b], d.anchors[b + 1], m, chord_length(b, d.size), d.codes[k],
                                 d.exponents[b]);
}

// One block's codes: the exponents (the least that code each joint's largest deviation
// from the chord) and the codes of its `count` samples; `uncoded` is the first sample
// whose deviation does not fit (beyond code_limit 2^126: only a sample far beyond any
// joint's range), else -1.
template <int Dof>
struct CodedBlock {
  std::array<std::int8_t, Dof> exponents{};
  std::array<Code16<Dof>, static_cast<std::size_t>(joint_block_size)> codes{};
  std::int32_t uncoded = -1;
};

// Codes samples[0, count) (finite) against the chord from samples[0] to `next` over len.
template <typename S, int Dof>
inline void code_joint_block(const JointVector<S, Dof>* samples, std::int32_t count, const JointVector<S, Dof>& next,
                             std::int32_t len, CodedBlock<Dof>& out) {
  const JointVector<S, Dof>& anchor = samples[0];
  const auto deviation = [&](std::int32_t m) -> JointVector<S, Dof> {
    if (m == 0 || m == len) return JointVector<S, Dof>::Zero();  // stored as they are
    return samples[m] - chord_point<S, Dof>(anchor, next, m, len);
  };
  JointVector<S, Dof> largest = JointVector<S, Dof>::Zero();
  for (std::int32_t m = 0; m < count; ++m) largest = largest.cwiseMax(deviation(m).cwiseAbs());
  JointVector<S, Dof> inv;
  for (int i = 0; i < Dof; ++i) {
    int x = joint_exponent_min;
    if (largest[i] > S(0)) {
      (void)std::frexp(largest[i] / S(code_limit), &x);  // = f 2^x, 0.5 <= f < 1: 2^x codes it
      x = std::min(std::max(x, joint_exponent_min), joint_exponent_max);
    }
    out.exponents[static_cast<std::size_t>(i)] = static_cast<std::int8_t>(x);
    inv[i] = pow2<S>(-x);
  }
  out.uncoded = -1;
  for (std::int32_t m = 0; m < count; ++m) {
    Code16<Dof>& c = out.codes[static_cast<std::size_t>(m)];
    if (!encode16<S, Dof>(deviation(m), inv, c)) {
      c.fill(0);
      if (out.uncoded < 0) out.uncoded = m;
    }
  }
}

}  // namespace detail

namespace detail {
// T in a parameter that takes part in no template argument deduction, so that a Span
// converts to the JointSamples it stands for (C++20's std::type_identity_t).
template <typename T>
struct TypeIdentity {
  using type = T;
};
template <typename T>
using no_deduce = typename TypeIdentity<T>::type;
}  // namespace detail

// A read-only view of a joint reference's samples, stored as they are (a Span converts
// to it) or in the codes of a compact store. Sample k is returned by value, decoded
// where it is compact. The buffer must outlive the view.
template <typename S, int Dof>
class JointSamples {
 public:
  using Vector = JointVector<S, Dof>;
  JointSamples() = default;
  // NOLINTNEXTLINE(google-explicit-constructor): a Span of joint vectors is such a view
  JointSamples(Span<const Vector> dense) : dense_(dense.data()), size_(dense.size()) {}
  explicit JointSamples(const CompactJointData<S, Dof>& compact)
      : compact_(compact), size_(compact.size), is_compact_(true) {}

  [[nodiscard]] std::int32_t size() const { return size_; }
  [[nodiscard]] bool compact() const { return is_compact_; }
  // The samples themselves where they are stored as they are; nullptr for codes.
  [[nodiscard]] const Vector* data() const { return is_compact_ ? nullptr : dense_; }
  [[nodiscard]] Vector operator[](std::int32_t k) const {
    return is_compact_ ? detail::decode_joint_sample<S, Dof>(compact_, k) : dense_[k];
  }

 private:
  const Vector* dense_ = nullptr;
  CompactJointData<S, Dof> compact_{};
  std::int32_t size_ = 0;
  bool is_compact_ = false;
};

namespace detail {

// S as it is: Capacity joint vectors.
template <typename S, int Dof, std::int32_t Capacity>
class DenseJointStore {
 public:
  using Vector = JointVector<S, Dof>;
  [[nodiscard]] const Vector& get(std::int32_t k) const { return data_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] JointSamples<S, Dof> view(std::int32_t n) const { return Span<const Vector>(data_.data(), n); }
  [[nodiscard]] Span<const Vector> span(std::int32_t n) const { return Span<const Vector>(data_.data(), n); }
  void begin(std::int32_t) {}
  void put(std::int32_t k, const Vector& q) { data_[static_cast<std::size_t>(k)] = q; }
  [[nodiscard]] static Status finish() { return Status::success(); }

 private:
  std::array<Vector, static_cast<std::size_t>(Capacity)> data_{};
};

// S in 16-bit codes (the file comment).
template <typename S, int Dof, std::int32_t Capacity>
class CompactJointStore {
  static constexpr std::int32_t blocks = (Capacity + joint_block_size - 1) / joint_block_size;

 public:
  using Vector = JointVector<S, Dof>;
  [[nodiscard]] Vector get(std::int32_t k) const { return decode_joint_sample<S, Dof>(data(size_), k); }
  [[nodiscard]] JointSamples<S, Dof> view(std::int32_t n) const { return JointSamples<S, Dof>(data(n)); }

  // The samples source(k), k = 0 .. n-1, as they would be decoded once stored, handed to
  // accept(k, decoded) in order, without writing anything: the first status accept
  // returns that is not ok, or non_finite_input (index = the sample) for a sample that
  // is not finite, out_of_range (index = the sample) for one that cannot be coded.
  template <typename Source, typename Accept>
  [[nodiscard]] static Status check_coding(std::int32_t n, Source&& source, Accept&& accept) {
    std::array<Vector, static_cast<std::size_t>(joint_block_size)> staged;
    staged.fill(Vector::Zero());  // (an Eigen vector's own constructor leaves it unset)
    std::int32_t count = 0;
    Vector q = source(0);
    for (std::int32_t k = 0; k < n; ++k) {
      if (!all_finite(q)) return Status(StatusCode::non_finite_input, k);
      staged[static_cast<std::size_t>(count++)] = q;
      if (k + 1 == n) break;
      q = source(k + 1);
      if (count == joint_block_size) {
        if (!all_finite(q)) return Status(StatusCode::non_finite_input, k + 1);
        CONTOUR_TRY(check_block(staged, count, q, joint_block_size, k + 1 - count, accept));
        count = 0;
      }
    }
    return check_block(staged, count, staged[static_cast<std::size_t>(count - 1)], count - 1, n - count, accept);
  }

  // A new S of n samples (2 <= n <= Capacity), put in order, then finish().
  void begin(std::int32_t n) {
    size_ = n;
    block_ = 0;
    staged_ = 0;
    refused_ = Status::success();
  }
  void put(std::int32_t k, const Vector& q) {
    if (refused_.ok() && !all_finite(q)) refused_ = Status(StatusCode::non_finite_input, k);
    if (staged_ == joint_block_size) {
      write_block(q, joint_block_size);
      ++block_;
      staged_ = 0;
    }
    staging_[static_cast<std::size_t>(staged_++)] = q;
  }
  // Codes the last block against the last sample, which becomes the last anchor.
  // invalid_argument when not every sample of begin(n) was put; non_finite_input or
  // out_of_range (index = the first such sample, as check_coding) when a sample could
  // not be stored: S is then not usable (check_coding first to refuse before writing).
  [[nodiscard]] Status finish() {
    if (staged_ == 0 || block_ * joint_block_size + staged_ != size_) return Status(StatusCode::invalid_argument);
    const Vector last = staging_[static_cast<std::size_t>(staged_ - 1)];
    write_block(last, staged_ - 1);
    anchors_[static_cast<std::size_t>(block_ + 1)] = last;
    return refused_;
  }

 private:
  [[nodiscard]] CompactJointData<S, Dof> data(std::int32_t n) const {
    return CompactJointData<S, Dof>{codes_.data(), anchors_.data(), exponents_.data(), n};
  }

  // check_coding's block of `count` samples from sample `first`, coded against `next`.
  template <typename Accept>
  [[nodiscard]] static Status check_block(const std::array<Vector, static_cast<std::size_t>(joint_block_size)>& staged,
                                          std::int32_t count, const Vector& next, std::int32_t len,
                                          std::int32_t first, Accept& accept) {
    CodedBlock<Dof> c;
    code_joint_block<S, Dof>(staged.data(), count, next, len, c);
    if (c.uncoded >= 0) return Status(StatusCode::out_of_range, first + c.uncoded);
    for (std::int32_t m = 0; m < count; ++m) {
      const Vector q = decode_in_block<S, Dof>(staged[0], next, m, len, c.codes[static_cast<std::size_t>(m)], c.exponents);
      CONTOUR_TRY(accept(first + m, q));
    }
    return Status::success();
  }

  // The staged block_ coded against the chord to `next` over len samples: its anchor,
  // exponents and codes written.
  void write_block(const Vector& next, std::int32_t len) {
    CodedBlock<Dof> c;
    code_joint_block<S, Dof>(staging_.data(), staged_, next, len, c);
    if (c.uncoded >= 0 && refused_.ok()) refused_ = Status(StatusCode::out_of_range, block_ * joint_block_size + c.uncoded);
    exponents_[static_cast<std::size_t>(block_)] = c.exponents;
    std::copy(c.codes.begin(), c.codes.begin() + staged_, codes_.begin() + block_ * joint_block_size);
    anchors_[static_cast<std::size_t>(block_)] = staging_[0];
  }

  std::array<Code16<Dof>, static_cast<std::size_t>(Capacity)> codes_{};
  std::array<Vector, static_cast<std::size_t>(blocks + 1)> anchors_{};
  std::array<std::array<std::int8_t, Dof>, static_cast<std::size_t>(blocks)> exponents_{};
  std::array<Vector, static_cast<std::size_t>(joint_block_size)> staging_{};
  std::int32_t size_ = 0;
  std::int32_t block_ = 0;
  std::int32_t staged_ = 0;
  Status refused_{};  // the first sample put that could not be stored
};

}  // namespace detail

}  // namespace contour
