// The sampled task-space reference r_d(t) = [r_p(t); r_o(t)] of paper eq. (3), on a
// uniform time grid t_k = t0 + k dt, k = 0 .. size-1.
//
// Storage per sample: position r_p(t_k), velocity r_p'(t_k) and orientation as a unit
// quaternion (10 scalars, unpadded: ReferenceSample<float> is 40 bytes; the quaternion is
// kept unaligned, Eigen::DontAlign, which an aligned one would pad to 48, and read as an
// aligned Quat), plus one anchor point per block of block_size samples. A position is stored as its offset from its
// block's anchor, and anchors relative to the reference's origin (its first sample).
// So in float a position's resolution is that of its block's extent, not of its
// distance to the robot base (ulp 6e-8 m at 0.55 m): near a cusp, where segments
// shrink to nanometres, the tangent of a segment is then still good to a few digits,
// where absolute floats would leave it at noise. Between samples:
//  - position is the C1 cubic Hermite interpolant of (r_p, r_p') at both ends, which
//    gives r_p, r_p' and r_p'' anywhere, as the Newton search (eqs. 9-10) needs. Its
//    error is O(dt^4): on the Case 1 ellipse, whose ends have a 0.25 mm radius of
//    curvature at 0.15 m/s, the measured worst deviation from the exact curve is
//    2.4 um at 500 Hz, 0.29 um at 1 kHz, 20 nm at 2 kHz and 0.5 nm at 5 kHz, against
//    36, 11, 2.8 and 0.45 um for linear interpolation (the paper's choice), and the
//    quintic Hermite (which would also store r_p'': 64 bytes a float sample) reaches
//    0.39 um / 17 nm / 0.3 nm / 1.4 pm. The cubic at >= 1 kHz keeps the interpolation
//    below 0.3% of the paper's best contouring error for 75% of the quintic's memory.
//  - orientation is the quaternion interpolation of eq. (11) (slerp).
//
// Velocities come from the exact derivative when the reference is analytic, or from
// a C2 cubic spline fit of the positions (fit_velocities) when only positions are
// known, as for a contour read from a file.
//
// Each block of block_size segments also keeps a bounding sphere of the convex hull of
// its Bezier control points; the contouring error search uses them to prove a local
// closest point global within its window (see contour_error.hpp).
//
// SampledReference owns its storage; CompactReference (below) owns the same reference
// in codes against per-block anchors, for a contour a controller receives at run time
// and keeps in RAM: 16-bit positions, 8-bit corrections of the velocities the positions
// predict, and 16-bit rotations only in blocks whose orientation varies; in float 13.3
// bytes a sample with the block tables (19.3 where the orientation varies) instead of 42. A ReferenceView
// reads either: every sample goes through its accessors (local_position,
// sample_velocity, sample_orientation), which decode a compact sample where they read
// it. A ReferenceView can also read storage that the caller owns (tables in flash, a buffer of the firmware's own): attach() takes its
// description (ReferenceStorage), checks the samples and proves that every stored
// bound holds what finalize() would build from them, since a bound that is too small
// makes the search miss the closest point without any sign.
#pragma once

#include "contour/compact_log.hpp"
#include "contour/hermite.hpp"
#include "contour/rotation.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace contour {

template <typename S>
struct ReferenceSample {
  Vec3<S> local_position = Vec3<S>::Zero();  // r_p(t_k) - origin - its block's anchor, m
  Vec3<S> velocity = Vec3<S>::Zero();  // r_p'(t_k), m/s
  Eigen::Quaternion<S, Eigen::DontAlign> orientation = Eigen::Quaternion<S, Eigen::DontAlign>::Identity();
};
static_assert(sizeof(ReferenceSample<float>) == 10 * sizeof(float), "ReferenceSample<float>: 10 floats, no padding");

// The codes of a CompactReference, block by block in one byte pool (each code a signed
// integer in the target's byte order, read and written by memcpy). A block of m samples
// (16, or fewer in the last block) takes, in this order:
//  - m x 3 16-bit position codes: r_p(t_k) - origin - the block's anchor, in position_lsb;
//  - m x 3 8-bit velocity codes: r_p'(t_k) minus the velocity the block's position codes
//    predict (compact_velocity_prediction: the central difference, the one-sided
//    second-order differences at the block's ends), in velocity_lsb;
//  - m x 3 16-bit rotation codes, only where the block's orientation varies
//    (rotation_lsb > 0): q_a^-1 q_k as modified Rodrigues parameters v / (1 + w), w >= 0,
//    in rotation_lsb. A block whose every orientation is within epsilon / 8 of q_a in
//    each of those parameters (an angle of at most sqrt(3) epsilon / 2, below a unit
//    quaternion's rounding) keeps none, and each of its samples reads q_a. In float that
//    is an orientation given bit for bit the same (after normalization): a block whose
//    quaternions differ by an ulp keeps its rotation codes (96 bytes).
// A block of one sample (the last, where the contour has 16 b + 1 samples) has no
// neighbour to predict from: its velocity is its own 8-bit code, within |v| / 254.
inline constexpr std::int32_t compact_position_code_bytes = 6;  // a sample
inline constexpr std::int32_t compact_velocity_code_bytes = 3;
inline constexpr std::int32_t compact_rotation_code_bytes = 6;
// The largest |code| of the 8-bit velocity codes.
inline constexpr std::int32_t code8_limit = 127;
// The bytes of codes of `samples` samples of which `rotating_samples` lie in blocks
// whose orientation varies: what the pool of a CompactReference needs for them.
constexpr std::int32_t compact_reference_code_bytes(std::int32_t samples, std::int32_t rotating_samples) {
  return (compact_position_code_bytes + compact_velocity_code_bytes) * samples +
         compact_rotation_code_bytes * rotating_samples;
}

// What the codes of one block of a CompactReference are against: the anchor quaternion
// q_a (the orientation of the block's middle sample), the three lsbs, each a power of
// two (so code * lsb is exact, the same on every target) chosen from the block's own
// range (CompactReference::seal_block), and where its codes start in the pool.
template <typename S>
struct CompactReferenceBlock {
  Eigen::Quaternion<S, Eigen::DontAlign> orientation = Eigen::Quaternion<S, Eigen::DontAlign>::Identity();
  S position_lsb = S(1);  // m
  S velocity_lsb = S(1);  // m/s, of the corrections of the predicted velocity
  S rotation_lsb = S(1);  // of the modified Rodrigues parameters (tan of a quarter of the angle); 0: no rotation codes
  std::int32_t codes = 0;  // byte offset of the block's codes in the pool
};

// A signed code of the pool at p (2 bytes, or 1), in the target's byte order.
[[nodiscard]] inline std::int32_t read_code16(const unsigned char* p) {
  std::int16_t c = 0;
  std::memcpy(&c, p, sizeof c);
  return c;
}
[[nodiscard]] inline std::int32_t read_code8(const unsigned char* p) {
  std::int8_t c = 0;
  std::memcpy(&c, p, sizeof c);
  return c;
}

// The velocity the position codes `positions` (m x 3 16-bit codes of one block) predict
// at the block's sample i, coordinate `axis`, as an integer multiple of
// position_lsb / (2 dt): the central difference c_{i+1} - c_{i-1} inside the block, the
// one-sided second-order differences -3 c_0 + 4 c_1 - c_2 and 3 c_i - 4 c_{i-1} + c_{i-2}
// at its ends (the block is read alone: a block decodes without its neighbours), the
// chord 2 (c_1 - c_0) for m = 2 and 0 for m = 1. Exact in 32-bit integers.
[[nodiscard]] inline std::int32_t compact_velocity_prediction(const unsigned char* positions, std::int32_t m,
                                                              std::int32_t i, int axis) {
  const auto c = [&](std::int32_t j) {
    return read_code16(positions + compact_position_code_bytes * std::ptrdiff_t{j} + std::ptrdiff_t{2} * axis);
  };
  if (m < 2) return 0;
  if (m == 2) return 2 * (c(1) - c(0));
  if (i == 0) return -3 * c(0) + 4 * c(1) - c(2);
  if (i == m - 1) return 3 * c(i) - 4 * c(i - 1) + c(i - 2);
  return c(i + 1) - c(i - 1);
}

// r_p and its first two time derivatives at one point of the reference.
template <typename S>
struct PathPoint {
  Vec3<S> position = Vec3<S>::Zero();
  Vec3<S> velocity = Vec3<S>::Zero();
  Vec3<S> acceleration = Vec3<S>::Zero();
};

// The polynomial form of one Hermite segment relative to its first sample:
// r(tau) - r_k = a tau + b tau^2 + c tau^3, tau in [0, 1], t = t_k + tau dt,
// with r_k - origin = anchor + start (kept apart for precision; see above).
template <typename S>
struct HermiteSegment {
  Vec3<S> anchor;  // the block anchor of sample k, relative to the reference's origin
  Vec3<S> start;   // r_k - origin - anchor
  Vec3<S> a, b, c;

  // r(tau) - x for a point x given relative to the origin, summed small terms last.
  [[nodiscard]] Vec3<S> offset_from(const Vec3<S>& x, S tau) const {
    return (anchor - x) + (start + cubic_offset(a, b, c, tau));
  }
};

// What the contouring-error search knows of a block of reference_block_size segments
// without visiting them: a sphere holding the block, and bounds on the path's speed
// and acceleration over it in the segment parameter tau (dr/dtau = dt dr/dt):
// speed_min <= |r'(tau)| and |r''(tau)| <= accel_max everywhere in the block.
// With them, J_c'' = (r - p).r'' + |r'|^2 >= speed_min^2 - dmax accel_max > 0 for a
// point p whose distance to the block is at most dmax: J_c' then increases through
// the whole block, which holds at most one local minimum of the distance.
template <typename S>
struct BlockBound {
  Vec3<S> centre = Vec3<S>::Zero();
  S radius = S(0);
  S speed_min = S(0);
  S accel_max = S(0);
};

// A place on the reference: segment index and fraction within it. Kept apart rather
// than as one time so that float keeps its resolution on long contours.
template <typename S>
struct GridPoint {
  std::int32_t segment = 0;
  S tau = S(0);
};

inline constexpr std::int32_t reference_block_size = 16;
// Blocks a super-block (the second level of the search bounds): 256 segments.
inline constexpr std::int32_t reference_super_block_blocks = 16;
inline constexpr std::int32_t reference_super_block_size = reference_block_size * reference_super_block_blocks;

// The table lengths of a reference of n samples: an anchor for each block of samples
// (sample k is relative to anchor k / 16), a bound for each block of segments, and one
// for each super-block.
constexpr std::int32_t reference_anchor_count(std::int32_t n) {
  return n > 0 ? (n + reference_block_size - 1) / reference_block_size : 0;
}
constexpr std::int32_t reference_block_count(std::int32_t n) { return reference_anchor_count(n - 1); }
constexpr std::int32_t reference_super_block_count(std::int32_t n) {
  return (reference_block_count(n) + reference_super_block_blocks - 1) / reference_super_block_blocks;
}

// The checks a reference's grid and metric range get wherever they are set
// (SampledReference::reset and set_metric_range, ReferenceView::attach).
template <typename S>
[[nodiscard]] inline bool valid_grid(S t0, S dt) {
  return std::isfinite(t0) && std::isfinite(dt) && dt > S(0);
}
// out_of_range unless 0 <= begin < end <= size (index = begin, or end when begin is good).
[[nodiscard]] inline Status check_metric_range(std::int32_t begin, std::int32_t end, std::int32_t size) {
  if (begin < 0 || begin >= size) return Status(StatusCode::out_of_range, begin);
  if (end <= begin || end > size) return Status(StatusCode::out_of_range, end);
  return Status::success();
}

// Storage of a reference that its caller owns, laid out as SampledReference keeps its
// own (ReferenceView::storage() gives that description back): the tables must hold
// size, reference_anchor_count(size), reference_block_count(size) and
// reference_super_block_count(size) elements.
template <typename S>
struct ReferenceStorage {
  const ReferenceSample<S>* samples = nullptr;
  const Vec3<S>* anchors = nullptr;  // relative to origin
  const BlockBound<S>* bounds = nullptr;
  const BlockBound<S>* super_bounds = nullptr;
  std::int32_t size = 0;
  Vec3<S> origin = Vec3<S>::Zero();  // base frame
  S t0 = S(0);
  S dt = S(1);
  std::int32_t metric_begin = 0;  // scored samples [metric_begin, metric_end)
  std::int32_t metric_end = 0;
};

// The interface of every reference, whatever its capacity: the algorithms take this,
// so they are compiled once per scalar type. A SampledReference and a CompactReference
// are one; a view of its own reads a ReferenceStorage in place through attach().
//
// Not copyable: a copy of a SampledReference's view would keep reading its buffers
// while the reference is refilled, with a size and bounds that no longer match them,
// and the copy would be a silent slice. A view of the same storage is made by
// attach(reference.storage()), which checks it again.
template <typename S>
class ReferenceView {
 public:
  // An empty view (no samples, not finalized) until attach() succeeds.
  ReferenceView() : capacity_(0), external_(true) {}
  ~ReferenceView() = default;
  ReferenceView(const ReferenceView&) = delete;
  ReferenceView& operator=(const ReferenceView&) = delete;

  // Read `storage` in place as a finalized reference; it must outlive the view and not
  // change while the view is in use. Checks (the Status of the first fault found):
  //   invalid_argument   a null table, t0 not finite, dt not finite and > 0, or this
  //                      view is a SampledReference or a CompactReference (which read
  //                      only their own buffers);
  //   empty_input        size < 2 (index = size);
  //   out_of_range       metric range not 0 <= begin < end <= size (index = begin, or
  //                      end when begin is good), as set_metric_range();
  //   non_finite_input   the origin (no index); then sample by sample, sample k's
  //                      anchor, position offset, velocity or quaternion (index = k);
  //   not_unit_quaternion  sample k's orientation (index = k), as push_back(), in the
  //                      same pass over the samples;
  // then block by block, with the bounds:
  //   non_finite_input   a segment that overflows as in finalize() (index = k, the
  //                      segment's first sample);
  //   out_of_range       a stored bound that does not hold what finalize() builds
  //                      from the samples (index = the block b, or blocks() + s for
  //                      super-block s): a sphere must contain the computed one
  //                      (|c - c'| + r' <= r), speed_min must be >= 0 and at most the
  //                      computed one, accel_max at least the computed one, each to
  //                      the roundoff of detail::bound_holds(), every entry finite.
  // The bounds are built with the same functions as finalize() (detail:: below), so
  // the tables of a finalized SampledReference pass exactly. closed() is set as
  // finalize() sets it, from the bounds computed here (a stored sphere may be wider).
  // On error the view is left empty: no samples, the default grid, not finalized.
  [[nodiscard]] Status attach(const ReferenceStorage<S>& storage);

  // The tables and grid this reference reads: a SampledReference's own buffers, for
  // writing them out (finalize() first), or what attach() was given. A CompactReference
  // has no sample table (samples = nullptr: attach() refuses it).
  [[nodiscard]] ReferenceStorage<S> storage() const {
    ReferenceStorage<S> s;
    s.samples = samples_;
    s.anchors = anchors_;
    s.bounds = bounds_;
    s.super_bounds = super_bounds_;
    s.size = size_;
    s.origin = origin_;
    s.t0 = t0_;
    s.dt = dt_;
    s.metric_begin = metric_begin_;
    s.metric_end = metric_end_;
    return s;
  }

  [[nodiscard]] std::int32_t size() const { return size_; }
  [[nodiscard]] std::int32_t capacity() const { return capacity_; }
  [[nodiscard]] std::int32_t segments() const { return size_ > 1 ? size_ - 1 : 0; }
  [[nodiscard]] S t0() const { return t0_; }
  [[nodiscard]] S dt() const { return dt_; }
  [[nodiscard]] S time(std::int32_t k) const { return t0_ + S(k) * dt_; }
  [[nodiscard]] S time(const GridPoint<S>& g) const { return t0_ + (S(g.segment) + g.tau) * dt_; }
  // Samples [metric_begin, metric_end) are scored; the rest is lead-in or lead-out.
  [[nodiscard]] std::int32_t metric_begin() const { return metric_begin_; }
  [[nodiscard]] std::int32_t metric_end() const { return metric_end_; }
  // True once finalize() has validated the samples and built the search bounds, or
  // attach() has checked them.
  [[nodiscard]] bool finalized() const { return finalized_; }
  // How many times this view has been finalized (finalize(), attach()), counted from 0
  // at construction and never reset: what was derived from the reference at one
  // revision (a WindowCertificate) is known stale once it differs, even where the
  // reference was rebuilt in place, at the same address. It wraps after 2^32.
  [[nodiscard]] std::uint32_t revision() const { return revision_; }
  // A closed contour: the last sample's position is the first's (to 64 ulps of the
  // reference's extent, and for a CompactReference its first and last blocks' position
  // lsbs), as a loop run once round. The contouring-error search then
  // continues across the seam (contour_error.hpp). Set by finalize() and attach().
  [[nodiscard]] bool closed() const { return closed_; }

  [[nodiscard]] const Vec3<S>& origin() const { return origin_; }
  // r_p(t_k) in the base frame, and relative to origin().
  [[nodiscard]] Vec3<S> sample_position(std::int32_t k) const { return origin_ + relative_sample_position(k); }
  [[nodiscard]] Vec3<S> relative_sample_position(std::int32_t k) const {
    return anchors_[k / reference_block_size] + local_position(k);
  }
  [[nodiscard]] Vec3<S> sample_velocity(std::int32_t k) const {
    if (codes_ == nullptr) return samples_[k].velocity;
    return compact_velocity(k);
  }
  [[nodiscard]] Quat<S> sample_orientation(std::int32_t k) const {
    if (codes_ == nullptr) return Quat<S>(samples_[k].orientation);
    return compact_orientation(k);
  }
  // r_p(t_j) - r_p(t_i), with the precision of the offsets where both share a block.
  [[nodiscard]] Vec3<S> displacement(std::int32_t i, std::int32_t j) const {
    const std::int32_t bi = i / reference_block_size, bj = j / reference_block_size;
    const Vec3<S> local = local_position(j) - local_position(i);
    return bi == bj ? local : Vec3<S>(local + (anchors_[bj] - anchors_[bi]));
  }
  // True when the samples are stored as codes (CompactReference).
  [[nodiscard]] bool compact() const { return codes_ != nullptr; }

  [[nodiscard]] HermiteSegment<S> segment(std::int32_t k) const {
    HermiteSegment<S> h;
    h.anchor = anchors_[k / reference_block_size];
    h.start = local_position(k);
    const Vec3<S> delta = displacement(k, k + 1);
    const Vec3<S> m0 = dt_ * sample_velocity(k);
    const Vec3<S> m1 = dt_ * sample_velocity(k + 1);
    hermite_coefficients(delta, m0, m1, h.a, h.b, h.c);
    return h;
  }

  // r_p (base frame), r_p', r_p'' at a grid point (time derivatives).
  [[nodiscard]] PathPoint<S> evaluate(const GridPoint<S>& g) const {
    const HermiteSegment<S> h = segment(g.segment);
    const S t = g.tau;
    const S inv_dt = S(1) / dt_;
    PathPoint<S> p;
    p.position = origin_ + (h.anchor + (h.start + cubic_offset(h.a, h.b, h.c, t)));
    p.velocity = cubic_rate(h.a, h.b, h.c, t) * inv_dt;
    p.acceleration = cubic_curvature(h.b, h.c, t) * (inv_dt * inv_dt);
    return p;
  }

  // r_p at a grid point, in the base frame and relative to origin().
  [[nodiscard]] Vec3<S> position(const GridPoint<S>& g) const { return origin_ + relative_position(g); }
  [[nodiscard]] Vec3<S> relative_position(const GridPoint<S>& g) const {
    const HermiteSegment<S> h = segment(g.segment);
    return h.anchor + (h.start + cubic_offset(h.a, h.b, h.c, g.tau));
  }

  // Reference orientation at a grid point by eq. (11).
  [[nodiscard]] Quat<S> orientation(const GridPoint<S>& g) const {
    if (g.tau <= S(0)) return sample_orientation(g.segment);
    return slerp(sample_orientation(g.segment), sample_orientation(g.segment + 1), g.tau);
  }

  // The grid point of sample k (the last sample is the end of the last segment).
  [[nodiscard]] GridPoint<S> at_sample(std::int32_t k) const {
    if (k >= segments()) return GridPoint<S>{segments() - 1, S(1)};
    return GridPoint<S>{k, S(0)};
  }

  [[nodiscard]] std::int32_t blocks() const { return reference_block_count(size_); }
  [[nodiscard]] const BlockBound<S>& block_bound(std::int32_t b) const { return bounds_[b]; }
  // The same bounds over super-block s: blocks [16 s, 16 s + 16).
  [[nodiscard]] std::int32_t super_blocks() const { return reference_super_block_count(size_); }
  [[nodiscard]] const BlockBound<S>& super_block_bound(std::int32_t s) const { return super_bounds_[s]; }

  // The squared distance from x (relative to origin()) to the axis-aligned box of
  // segment k's Bezier control points r_k, r_k + dt v_k / 3, r_k+1 - dt v_k+1 / 3,
  // r_k+1: a lower bound on x's squared distance to the segment (the box holds their
  // convex hull, which holds the segment), without a square root. The box is grown by
  // the roundoff of forming the control points from anchors and offsets.
  [[nodiscard]] S segment_box_distance2(std::int32_t k, const Vec3<S>& x) const {
    const Knot a = knot(k), b = knot(k + 1);
    const S magnitudes = a.position.cwiseAbs().maxCoeff() + b.position.cwiseAbs().maxCoeff();
    return knot_box_distance2(a, b, x, box_margin(magnitudes), std::numeric_limits<S>::infinity());
  }

  // What the box of a segment needs of each of its two knots: the position relative to
  // origin() and the velocity. A search that scans consecutive segments forms each knot
  // once.
  struct Knot {
    Vec3<S> position;
    Vec3<S> velocity;
  };
  [[nodiscard]] Knot knot(std::int32_t k) const { return Knot{relative_sample_position(k), sample_velocity(k)}; }
  // The box's roundoff margin for knots whose largest coordinate magnitudes sum to at
  // most `magnitudes`.
  [[nodiscard]] static S box_margin(S magnitudes) { return S(64) * std::numeric_limits<S>::epsilon() * magnitudes; }
  // segment_box_distance2 of the segment from knot a to knot b with the margin `grow`
  // (box_margin of their magnitudes or more), coordinate by coordinate in the order of
  // control_points(); it stops, returning the partial sum (already a lower bound at
  // least `limit`), once that sum reaches `limit`.
  [[nodiscard]] S knot_box_distance2(const Knot& a, const Knot& b, const Vec3<S>& x, S grow, S limit) const {
    const S third = dt_ / S(3);
    S d2 = S(0);
    for (int i = 0; i < 3; ++i) {
      const S p0 = a.position[i], p1 = b.position[i];
      const S c1 = p0 + third * a.velocity[i];
      const S c2 = p1 - third * b.velocity[i];
      const S lo = std::min(std::min(p0, c1), std::min(c2, p1)) - grow;
      const S hi = std::max(std::max(p0, c1), std::max(c2, p1)) + grow;
      const S d = std::max(std::max(lo - x[i], x[i] - hi), S(0));
      d2 += d * d;
      if (d2 >= limit) break;
    }
    return d2;
  }

  // Segment k's Bezier control points relative to origin(): r_k, r_k + dt v_k / 3,
  // r_k+1 - dt v_k+1 / 3, r_k+1. Their convex hull holds the segment.
  [[nodiscard]] std::array<Vec3<S>, 4> control_points(std::int32_t k) const {
    const S third = dt_ / S(3);
    const Vec3<S> p0 = relative_sample_position(k);
    const Vec3<S> p1 = relative_sample_position(k + 1);
    return {p0, Vec3<S>(p0 + third * sample_velocity(k)), Vec3<S>(p1 - third * sample_velocity(k + 1)), p1};
  }

 protected:
  // The view of an owner's buffers (SampledReference), which attach() refuses to
  // redirect.
  explicit ReferenceView(std::int32_t capacity) : capacity_(capacity), external_(false) {}

  // closed(), from the seam and `extent`, the largest |c| + r of the super-block spheres
  // that finalize() builds, and `resolution`, what the storage's rounding may add to the
  // seam (CompactReference: its first and last blocks' position lsbs).
  void set_closed(S extent, S resolution = S(0)) {
    const Vec3<S> seam = relative_sample_position(size_ - 1) - relative_sample_position(0);
    closed_ = seam.norm() <= S(64) * std::numeric_limits<S>::epsilon() * extent + resolution;
  }

  // The last step of finalize() and attach(): finalized, a new revision().
  void mark_finalized() {
    finalized_ = true;
    ++revision_;
  }

  // r_p(t_k) - origin - its block's anchor.
  [[nodiscard]] Vec3<S> local_position(std::int32_t k) const {
    if (codes_ == nullptr) return samples_[k].local_position;
    const std::int32_t blk = k / reference_block_size;
    const CompactReferenceBlock<S>& b = compact_blocks_[blk];
    return decode_codes(codes_ + b.codes + compact_position_code_bytes * std::ptrdiff_t{k - blk * reference_block_size},
                        b.position_lsb);
  }
  // The velocity and orientation of compact sample k. The velocity is kept out of line:
  // the searches read it in many places, and inlined there it doubled their code on the
  // Cortex-M4F and lengthened their compile, for a small part of the contouring error's
  // time on the target (README, the compact reference).
  [[gnu::noinline]] [[nodiscard]] Vec3<S> compact_velocity(std::int32_t k) const {
    const std::int32_t blk = k / reference_block_size, i = k - blk * reference_block_size;
    const CompactReferenceBlock<S>& b = compact_blocks_[blk];
    const std::int32_t m = block_samples(blk);
    const unsigned char* positions = codes_ + b.codes;
    const unsigned char* v =
        positions + compact_position_code_bytes * std::ptrdiff_t{m} + compact_velocity_code_bytes * std::ptrdiff_t{i};
    const S scale = b.position_lsb * half_rate_;
    Vec3<S> out;
    for (int a = 0; a < 3; ++a) {
      out[a] = S(compact_velocity_prediction(positions, m, i, a)) * scale + S(read_code8(v + a)) * b.velocity_lsb;
    }
    return out;
  }
  [[nodiscard]] Quat<S> compact_orientation(std::int32_t k) const {
    const std::int32_t blk = k / reference_block_size, i = k - blk * reference_block_size;
    const CompactReferenceBlock<S>& b = compact_blocks_[blk];
    if (!(b.rotation_lsb > S(0))) return Quat<S>(b.orientation);
    const unsigned char* r = codes_ + b.codes +
                             (compact_position_code_bytes + compact_velocity_code_bytes) * std::ptrdiff_t{block_samples(blk)} +
                             compact_rotation_code_bytes * std::ptrdiff_t{i};
    return Quat<S>(b.orientation) * relative_rotation(decode_codes(r, b.rotation_lsb));
  }
  // The samples of block b: 16, or what the last block holds.
  [[nodiscard]] std::int32_t block_samples(std::int32_t b) const {
    return std::min(reference_block_size, size_ - b * reference_block_size);
  }
  // Three 16-bit codes at p, times lsb: exact, the lsb being a power of two
  // (CompactReference).
  [[nodiscard]] static Vec3<S> decode_codes(const unsigned char* p, S lsb) {
    return Vec3<S>(S(read_code16(p)) * lsb, S(read_code16(p + 2)) * lsb, S(read_code16(p + 4)) * lsb);
  }
  // The unit quaternion of modified Rodrigues parameters u (|u| <= 1):
  // ((1 - |u|^2), 2 u) / (1 + |u|^2), unit for every u, exact (1, 0) at u = 0, and its
  // angle moves by at most 4 |du| for a change du of u (the derivative of 4 atan|u|).
  [[nodiscard]] static Quat<S> relative_rotation(const Vec3<S>& u) {
    const S s = u.squaredNorm();
    const S inv = S(1) / (S(1) + s);
    const Vec3<S> v = (S(2) * inv) * u;
    return Quat<S>((S(1) - s) * inv, v.x(), v.y(), v.z());
  }

  // Set by the owner (SampledReference, CompactReference) or by attach(): the view only
  // reads through them. A view reads either samples_ or codes_ (with compact_blocks_).
  const ReferenceSample<S>* samples_ = nullptr;
  const unsigned char* codes_ = nullptr;
  const CompactReferenceBlock<S>* compact_blocks_ = nullptr;
  const Vec3<S>* anchors_ = nullptr;  // one a block, relative to origin_
  const BlockBound<S>* bounds_ = nullptr;
  const BlockBound<S>* super_bounds_ = nullptr;
  std::int32_t capacity_;
  std::int32_t size_ = 0;
  Vec3<S> origin_ = Vec3<S>::Zero();
  S t0_ = S(0);
  S dt_ = S(1);
  S half_rate_ = S(0.5);  // 1 / (2 dt), of the velocity prediction (CompactReference)
  std::int32_t metric_begin_ = 0;
  std::int32_t metric_end_ = 0;
  bool finalized_ = false;
  bool closed_ = false;
  std::uint32_t revision_ = 0;  // revision(): the finalizations so far

 private:
  void clear() {
    samples_ = nullptr;
    codes_ = nullptr;
    compact_blocks_ = nullptr;
    anchors_ = nullptr;
    bounds_ = nullptr;
    super_bounds_ = nullptr;
    capacity_ = 0;
    size_ = 0;
    origin_ = Vec3<S>::Zero();
    t0_ = S(0);
    dt_ = S(1);
    half_rate_ = S(0.5);
    metric_begin_ = 0;
    metric_end_ = 0;
    finalized_ = false;
    closed_ = false;
  }

  bool external_;  // a view of caller-owned storage, which attach() may (re)set
};

namespace detail {

// The sphere finalize() keeps for the box [lo, hi]: half its diagonal bounds every
// point in it; a hair more covers the roundoff of evaluating the polynomial form
// instead of the Bezier form.
template <typename S>
void sphere_of_box(const Vec3<S>& lo, const Vec3<S>& hi, BlockBound<S>& bound) {
  bound.centre = S(0.5) * (lo + hi);
  bound.radius = S(0.5) * (hi - lo).norm() * (S(1) + S(64) * std::numeric_limits<S>::epsilon()) +
                 S(64) * std::numeric_limits<S>::epsilon() * bound.centre.norm();
}

// The bound of block b of `ref` (segments [16 b, 16 b + 16) clipped to segments()) as
// finalize() stores it, read from the samples, anchors and dt only. With `speed_scale`,
// also the largest |r'0| + |r'1| + |r''| of the block's segments: speed_min and
// accel_max are differences of terms of that size (the segment's b and c, formed from
// r_k+1 - r_k and dt v), so a compiler that rounds them otherwise (a fused multiply-add)
// moves both by some ulps of it, not of themselves. non_finite_input (index = the
// segment's first sample) when a segment's polynomial or bounds overflow (finite
// samples, a velocity of 1e300 m/s); `bound` is then unspecified.
template <typename S>
[[nodiscard]] Status compute_block_bound(const ReferenceView<S>& ref, std::int32_t b, BlockBound<S>& bound,
                                         S* speed_scale = nullptr) {
  const std::int32_t first = b * reference_block_size;
  const std::int32_t last = std::min(ref.segments(), first + reference_block_size);  // exclusive
  Vec3<S> lo = ref.relative_sample_position(first), hi = lo;
  S speed_min = std::numeric_limits<S>::max();
  S accel_max = S(0);
  S scale = S(0);
  for (std::int32_t k = first; k < last; ++k) {
    const std::array<Vec3<S>, 4> c = ref.control_points(k);
    lo = lo.cwiseMin(c[1]).cwiseMin(c[2]).cwiseMin(c[3]);
    hi = hi.cwiseMax(c[1]).cwiseMax(c[2]).cwiseMax(c[3]);
    // r'' = 2b + 6c tau is linear in tau, so |r''| peaks at an end. r' moves from
    // a to a + 2b + 3c at most accel tau: |r'(tau)| >= max(|r'0| - A tau, |r'1| - A (1 - tau)),
    // whose least value over tau is (|r'0| + |r'1| - A) / 2.
    const HermiteSegment<S> h = ref.segment(k);
    const S accel = std::max((S(2) * h.b).norm(), (S(2) * h.b + S(6) * h.c).norm());
    const S v0 = h.a.norm();
    const S v1 = (h.a + S(2) * h.b + S(3) * h.c).norm();
    if (!all_finite(h.a) || !all_finite(h.b) || !all_finite(h.c) || !std::isfinite(accel) || !std::isfinite(v0) ||
        !std::isfinite(v1) || !all_finite(c[1]) || !all_finite(c[2])) {
      return Status(StatusCode::non_finite_input, k);
    }
    accel_max = std::max(accel_max, accel);
    speed_min = std::min(speed_min, std::max(S(0), S(0.5) * (v0 + v1 - accel)));
    scale = std::max(scale, v0 + v1 + accel);
  }
  if (speed_scale != nullptr) *speed_scale = scale;
  sphere_of_box(lo, hi, bound);
  // The bounds' own roundoff: a relative margin far above it.
  bound.speed_min = speed_min * (S(1) - S(1e-3));
  bound.accel_max = accel_max * (S(1) + S(1e-3));
  return Status::success();
}

// The bound of a super-block as finalize() stores it: the box of its blocks' spheres
// (add() them in block order), the least speed, the largest acceleration.
template <typename S>
class SuperBlockBound {
 public:
  void add(const BlockBound<S>& block) {
    const Vec3<S> r = Vec3<S>::Constant(block.radius);
    if (empty_) {
      lo_ = block.centre - r;
      hi_ = block.centre + r;
      speed_min_ = block.speed_min;
      accel_max_ = block.accel_max;
      empty_ = false;
      return;
    }
    lo_ = lo_.cwiseMin(block.centre - r);
    hi_ = hi_.cwiseMax(block.centre + r);
    speed_min_ = std::min(speed_min_, block.speed_min);
    accel_max_ = std::max(accel_max_, block.accel_max);
  }
  [[nodiscard]] BlockBound<S> bound() const {
    BlockBound<S> out;
    sphere_of_box(lo_, hi_, out);
    out.speed_min = speed_min_;
    out.accel_max = accel_max_;
    return out;
  }

 private:
  Vec3<S> lo_ = Vec3<S>::Zero(), hi_ = Vec3<S>::Zero();
  S speed_min_ = S(0), accel_max_ = S(0);
  bool empty_ = true;
};

// The roundoff allowed between a stored bound and the one computed here, in ulps: of
// |c| + r for the sphere, of the speed scale (compute_block_bound) for speed_min and
// accel_max. On the paper cases' float tables, bounds computed with fused multiply-adds
// (as the Cortex-M4F build does) and without (the host that writes the tables) differ
// by up to 6 ulps of the speed scale and under one ulp of the sphere's reach; the
// sphere's own margin in finalize() is 64 ulps.
inline constexpr int bound_roundoff_ulps = 16;

// True when `stored` is at least as wide as `computed` (attach()), to the roundoff above:
// its sphere holds the computed sphere, its speed bound is no higher (and not negative:
// the search squares it) and its acceleration bound no lower. Every entry must be finite.
template <typename S>
[[nodiscard]] bool bound_holds(const BlockBound<S>& stored, const BlockBound<S>& computed, S speed_scale) {
  const S ulps = S(bound_roundoff_ulps) * std::numeric_limits<S>::epsilon();
  if (!all_finite(stored.centre) || !std::isfinite(stored.radius) || !std::isfinite(stored.speed_min) ||
      !std::isfinite(stored.accel_max)) {
    return false;
  }
  const S reach = (stored.centre - computed.centre).norm() + computed.radius;
  const S speed_tol = ulps * speed_scale;
  return reach <= stored.radius + ulps * (computed.centre.norm() + computed.radius) && stored.speed_min >= S(0) &&
         stored.speed_min <= computed.speed_min + speed_tol && stored.accel_max >= computed.accel_max - speed_tol;
}

}  // namespace detail

namespace detail {

// attach()'s checks of a storage's grid and samples, before any bound is read.
template <typename S>
[[nodiscard]] Status check_storage(const ReferenceStorage<S>& s) {
  if (s.samples == nullptr || s.anchors == nullptr || s.bounds == nullptr || s.super_bounds == nullptr ||
      !valid_grid(s.t0, s.dt)) {
    return Status(StatusCode::invalid_argument);
  }
  if (s.size < 2) return Status(StatusCode::empty_input, s.size);
  CONTOUR_TRY(check_metric_range(s.metric_begin, s.metric_end, s.size));
  if (!all_finite(s.origin)) return Status(StatusCode::non_finite_input);
  for (std::int32_t k = 0; k < s.size; ++k) {
    const ReferenceSample<S>& sample = s.samples[k];
    if ((k % reference_block_size == 0 && !all_finite(s.anchors[k / reference_block_size])) ||
        !all_finite(sample.local_position) || !all_finite(sample.velocity) || !all_finite(sample.orientation.coeffs())) {
      return Status(StatusCode::non_finite_input, k);
    }
    if (!is_unit(Quat<S>(sample.orientation), unit_quaternion_tolerance<S>())) return Status(StatusCode::not_unit_quaternion, k);
  }
  return Status::success();
}

// attach()'s proof that every stored bound of `ref` holds the one finalize() builds
// from its samples (bound_holds): out_of_range with the block b, or blocks() + s for
// super-block s, on the first that does not. `extent`: the largest |c| + r of the
// computed super-block spheres (for closed()).
template <typename S>
[[nodiscard]] Status check_stored_bounds(const ReferenceView<S>& ref, S& extent) {
  extent = S(0);
  const std::int32_t block_count = ref.blocks();
  for (std::int32_t sb = 0; sb < ref.super_blocks(); ++sb) {
    SuperBlockBound<S> super;
    S super_scale = S(0);
    const std::int32_t first = sb * reference_super_block_blocks;
    const std::int32_t last = std::min(block_count, first + reference_super_block_blocks);  // exclusive
    for (std::int32_t b = first; b < last; ++b) {
      BlockBound<S> computed;
      S scale = S(0);
      CONTOUR_TRY(compute_block_bound(ref, b, computed, &scale));
      if (!bound_holds(ref.block_bound(b), computed, scale)) return Status(StatusCode::out_of_range, b);
      super.add(computed);
      super_scale = std::max(super_scale, scale);
    }
    const BlockBound<S> computed_super = super.bound();
    if (!bound_holds(ref.super_block_bound(sb), computed_super, super_scale)) {
      return Status(StatusCode::out_of_range, block_count + sb);
    }
    extent = std::max(extent, computed_super.centre.norm() + computed_super.radius);
  }
  return Status::success();
}

}  // namespace detail

namespace detail {

// finalize()'s search bounds of `ref` (its samples complete): the bound of every block
// into bounds[0 .. blocks()) and of every super-block into super[0 .. super_blocks()),
// and `extent`, the largest |c| + r of the super-block spheres (for closed()). The
// status of compute_block_bound on the first block that fails.
template <typename S>
[[nodiscard]] Status build_bounds(const ReferenceView<S>& ref, BlockBound<S>* bounds, BlockBound<S>* super, S& extent) {
  const std::int32_t block_count = ref.blocks();
  for (std::int32_t b = 0; b < block_count; ++b) CONTOUR_TRY(compute_block_bound(ref, b, bounds[b]));
  extent = S(0);
  for (std::int32_t sb = 0; sb < ref.super_blocks(); ++sb) {
    SuperBlockBound<S> sum;
    const std::int32_t first = sb * reference_super_block_blocks;
    const std::int32_t last = std::min(block_count, first + reference_super_block_blocks);  // exclusive
    for (std::int32_t b = first; b < last; ++b) sum.add(bounds[b]);
    super[sb] = sum.bound();
    extent = std::max(extent, super[sb].centre.norm() + super[sb].radius);
  }
  return Status::success();
}

}  // namespace detail

template <typename S>
Status ReferenceView<S>::attach(const ReferenceStorage<S>& storage) {
  if (!external_) return Status(StatusCode::invalid_argument);
  clear();
  CONTOUR_TRY(detail::check_storage(storage));
  samples_ = storage.samples;
  anchors_ = storage.anchors;
  bounds_ = storage.bounds;
  super_bounds_ = storage.super_bounds;
  capacity_ = storage.size;
  size_ = storage.size;
  origin_ = storage.origin;
  t0_ = storage.t0;
  dt_ = storage.dt;
  half_rate_ = S(0.5) / storage.dt;
  metric_begin_ = storage.metric_begin;
  metric_end_ = storage.metric_end;
  S extent = S(0);
  if (const Status bounds = detail::check_stored_bounds(*this, extent); !bounds.ok()) {
    clear();
    return bounds;
  }
  set_closed(extent);
  mark_finalized();
  return Status::success();
}

namespace detail {

// What SampledReference and CompactReference share: the grid, the metric range, the
// checks and the split of an appended sample, and the end of finalize().
template <typename S>
class OwnedReference : public ReferenceView<S> {
 public:
  OwnedReference(const OwnedReference&) = delete;
  OwnedReference& operator=(const OwnedReference&) = delete;

  // An owning reference reads its own buffers only (ReferenceView::attach() refuses it
  // with invalid_argument); a view of caller-owned storage is a ReferenceView.
  Status attach(const ReferenceStorage<S>& storage) = delete;

  // Mark samples [begin, end) as the scored part (the rest is lead-in / lead-out).
  [[nodiscard]] Status set_metric_range(std::int32_t begin, std::int32_t end) {
    CONTOUR_TRY(check_metric_range(begin, end, this->size_));
    this->metric_begin_ = begin;
    this->metric_end_ = end;
    metric_range_set_ = true;
    return Status::success();
  }

 protected:
  explicit OwnedReference(std::int32_t capacity) : ReferenceView<S>(capacity) {}
  ~OwnedReference() = default;

  // reset(): empty, on the grid (t0, dt); invalid_argument, nothing changed, unless dt > 0
  // and both are finite.
  [[nodiscard]] Status reset_grid(S t0, S dt) {
    if (!valid_grid(t0, dt)) return Status(StatusCode::invalid_argument);
    this->size_ = 0;
    this->finalized_ = false;
    this->metric_begin_ = 0;
    this->metric_end_ = 0;
    metric_range_set_ = false;
    this->t0_ = t0;
    this->dt_ = dt;
    this->half_rate_ = S(0.5) / dt;
    return Status::success();
  }

  // push_back()'s checks of sample k (capacity `capacity`): capacity_exceeded (index =
  // capacity), non_finite_input and not_unit_quaternion (index = k).
  template <typename P>
  [[nodiscard]] Status check_sample(std::int32_t k, std::int32_t capacity, const Vec3<P>& position,
                                    const Vec3<S>& velocity, const Quat<S>& orientation) const {
    if (k >= capacity) return Status(StatusCode::capacity_exceeded, capacity);
    if (!all_finite(position) || !all_finite(velocity) || !all_finite(orientation.coeffs())) {
      return Status(StatusCode::non_finite_input, k);
    }
    if (!is_unit(orientation, unit_quaternion_tolerance<S>())) return Status(StatusCode::not_unit_quaternion, k);
    return Status::success();
  }

  // The split of sample k's position (base frame, precision P): the first sample is the
  // origin, a block's first sample its anchor (block_start), S takes what it can hold of
  // them (split_to, types.hpp) and the rest goes on, in P, to the offset `local` from
  // `anchor` (given: the block's anchor when not block_start). False when a part is not
  // finite in S (finite in P is not enough); `origin` is this->origin_ on entry.
  template <typename P>
  [[nodiscard]] static bool split_sample(const Vec3<P>& position, std::int32_t k, bool block_start, Vec3<S>& origin,
                                         Vec3<S>& anchor, Vec3<S>& local) {
    if (block_start) {
      Vec3<P> relative, rest;
      if (k == 0) {
        split_to(position, origin, relative);
      } else {
        relative = position - origin.template cast<P>();
      }
      split_to(relative, anchor, rest);
      local = rest.template cast<S>();
    } else {
      // Formed in P and rounded once to S: a double position keeps its digits.
      local = ((position - origin.template cast<P>()) - anchor.template cast<P>()).template cast<S>();
    }
    return all_finite(origin) && all_finite(anchor) && all_finite(local);
  }

  // finalize()'s end, the bounds built (extent, resolution: set_closed): a metric range
  // never set scores every sample; the reference is finalized.
  void finish(S extent, S resolution = S(0)) {
    if (!metric_range_set_) {
      this->metric_begin_ = 0;
      this->metric_end_ = this->size_;
    }
    this->set_closed(extent, resolution);
    this->mark_finalized();
  }

 private:
  bool metric_range_set_ = false;  // by set_metric_range(), since the last reset()
};

}  // namespace detail

// A reference of at most Capacity samples in a fixed buffer. Build it with reset(),
// push_back() of each sample (or set_position() + fit_velocities()), then finalize().
template <typename S, std::int32_t Capacity>
class SampledReference : public detail::OwnedReference<S> {
  static_assert(Capacity >= 2, "a reference needs at least two samples");
  using Base = detail::OwnedReference<S>;

 public:
  using scalar = S;
  static constexpr std::int32_t max_samples = Capacity;
  static constexpr std::int32_t max_blocks = reference_block_count(Capacity);
  static constexpr std::int32_t max_super_blocks = reference_super_block_count(Capacity);

  SampledReference() : Base(Capacity) {
    this->samples_ = storage_.data();
    this->anchors_ = anchors_storage_.data();
    this->bounds_ = bounds_storage_.data();
    this->super_bounds_ = super_bounds_storage_.data();
  }
  SampledReference(const SampledReference&) = delete;
  SampledReference& operator=(const SampledReference&) = delete;
  ~SampledReference() = default;

  // Empty the reference and set its time grid. invalid_argument unless dt > 0 and
  // both are finite; the reference is then left as it was.
  [[nodiscard]] Status reset(S t0, S dt) { return this->reset_grid(t0, dt); }

  // Append a sample: position in the base frame, in any precision P (a double position
  // keeps its digits in a float reference: the offset from the origin is taken in P).
  // The first sample becomes the origin. Errors (nothing appended): capacity_exceeded
  // (index = capacity), non_finite_input and not_unit_quaternion (index = this sample).
  template <typename P>
  [[nodiscard]] Status push_back(const Vec3<P>& position, const Vec3<S>& velocity, const Quat<S>& orientation) {
    const std::int32_t k = this->size_;
    CONTOUR_TRY(this->check_sample(k, Capacity, position, velocity, orientation));
    const std::int32_t block = k / reference_block_size;
    Vec3<S> origin = this->origin_;
    Vec3<S> anchor = anchors_storage_[block];
    Vec3<S> local;
    if (!this->split_sample(position, k, k % reference_block_size == 0, origin, anchor, local)) {
      return Status(StatusCode::non_finite_input, k);
    }
    this->origin_ = origin;
    anchors_storage_[block] = anchor;
    ReferenceSample<S>& s = storage_[k];
    s.local_position = local;
    s.velocity = velocity;
    s.orientation = orientation.normalized();
    // Keep consecutive quaternions in one hemisphere so that interpolation and
    // differences between neighbours never go the long way round.
    if (k > 0 && storage_[k - 1].orientation.dot(s.orientation) < S(0)) s.orientation.coeffs() *= S(-1);
    this->size_ = k + 1;
    this->finalized_ = false;
    return Status::success();
  }

  // Replace the velocities by those of the C2 cubic spline through the positions,
  // with end slopes from one-sided third-order differences:
  //     v_{k-1} + 4 v_k + v_{k+1} = 3 (r_{k+1} - r_{k-1}) / dt,
  // solved by the Thomas algorithm in place. Interior error O(dt^4).
  [[nodiscard]] Status fit_velocities() {
    const std::int32_t n = this->size_;
    if (n < 2) return Status(StatusCode::empty_input, n);
    const S h = this->dt_;
    auto& s = storage_;
    if (n < 4) {  // too short for a spline: chord slopes
      for (std::int32_t k = 0; k < n; ++k) {
        const std::int32_t a = k > 0 ? k - 1 : 0, b = k + 1 < n ? k + 1 : n - 1;
        s[k].velocity = this->displacement(a, b) / (S(b - a) * h);
      }
      this->finalized_ = false;
      return Status::success();
    }
    // Clamped ends: v0 = (-11 r0 + 18 r1 - 9 r2 + 2 r3) / (6 h), mirrored at the end,
    // written with displacements from r0 (and r_{n-1}) to keep their precision.
    const Vec3<S> v_first = (S(18) * this->displacement(0, 1) - S(9) * this->displacement(0, 2) +
                             S(2) * this->displacement(0, 3)) / (S(6) * h);
    const Vec3<S> v_last = (S(18) * this->displacement(n - 2, n - 1) - S(9) * this->displacement(n - 3, n - 1) +
                            S(2) * this->displacement(n - 4, n - 1)) / (S(6) * h);
    s[0].velocity = v_first;
    s[n - 1].velocity = v_last;
    // Forward sweep over rows 1..n-2 of [1 4 1]: c'_k = 1 / (4 - c'_{k-1}), which
    // converges to 2 - sqrt(3) within working precision after a few dozen rows, so the
    // backward sweep recomputes it from a short table instead of storing n values.
    constexpr std::int32_t table = 48;
    S cprime[table] = {};  // rows 1..min(n-2, table) are written before they are read
    S c = S(0);
    for (std::int32_t k = 1; k <= n - 2; ++k) {
      Vec3<S> rhs = S(3) * this->displacement(k - 1, k + 1) / h;
      if (k == 1) rhs -= v_first;
      if (k == n - 2) rhs -= v_last;
      const S denom = S(4) - c;
      const Vec3<S> prev = k > 1 ? s[k - 1].velocity : Vec3<S>::Zero();
      s[k].velocity = (rhs - prev) / denom;
      c = S(1) / denom;
      if (k - 1 < table) cprime[k - 1] = c;
    }
    const S c_limit = S(2) - std::sqrt(S(3));
    for (std::int32_t k = n - 3; k >= 1; --k) {
      const S ck = k - 1 < table ? cprime[k - 1] : c_limit;
      s[k].velocity -= ck * s[k + 1].velocity;
    }
    this->finalized_ = false;
    return Status::success();
  }

  // Validate and build the search bounds. empty_input with fewer than two samples;
  // non_finite_input (index = sample) when a segment's polynomial or bounds overflow.
  // A reference whose metric range was never set scores every sample (all of them at
  // this finalize, however many were appended since the last). On error only the
  // search bounds, unusable until a finalize succeeds, may have changed.
  [[nodiscard]] Status finalize() {
    this->finalized_ = false;
    if (this->size_ < 2) return Status(StatusCode::empty_input, this->size_);
    S extent = S(0);
    CONTOUR_TRY(detail::build_bounds(*this, bounds_storage_.data(), super_bounds_storage_.data(), extent));
    this->finish(extent);
    return Status::success();
  }

  // Overwrite one sample's position (base frame); velocities must then be refit.
  // out_of_range or non_finite_input (index = k), nothing written.
  template <typename P>
  [[nodiscard]] Status set_position(std::int32_t k, const Vec3<P>& position) {
    if (k < 0 || k >= this->size_) return Status(StatusCode::out_of_range, k);
    if (!all_finite(position)) return Status(StatusCode::non_finite_input, k);
    const Vec3<S> local = offset_in_block(position, k / reference_block_size);
    if (!all_finite(local)) return Status(StatusCode::non_finite_input, k);
    storage_[k].local_position = local;
    this->finalized_ = false;
    return Status::success();
  }

 private:
  // A position's offset from the origin and block b's anchor, formed in P and rounded
  // once to S: a double position keeps its digits in a float reference.
  template <typename P>
  [[nodiscard]] Vec3<S> offset_in_block(const Vec3<P>& position, std::int32_t b) const {
    const Vec3<P> relative = position - this->origin_.template cast<P>();
    return (relative - anchors_storage_[static_cast<std::size_t>(b)].template cast<P>()).template cast<S>();
  }

  std::array<ReferenceSample<S>, Capacity> storage_{};
  std::array<Vec3<S>, reference_anchor_count(Capacity)> anchors_storage_{};
  std::array<BlockBound<S>, max_blocks> bounds_storage_{};
  std::array<BlockBound<S>, max_super_blocks> super_bounds_storage_{};
};


namespace detail {

// The orientation a CompactReference stores for sample k given as q: normalized, and in
// the hemisphere of the sample before it (`previous`, as stored).
template <typename S>
[[nodiscard]] Quat<S> stored_orientation(const Quat<S>& q, std::int32_t k, const Quat<S>& previous) {
  Quat<S> out = q.normalized();
  if (k > 0 && previous.dot(out) < S(0)) out.coeffs() *= S(-1);
  return out;
}

// q_a^-1 q as modified Rodrigues parameters v / (1 + w) (w >= 0: |u| <= 1, well
// conditioned up to half a turn from q_a, where the vector part alone loses its scalar
// part's sign); exactly 0 when q is q_a.
template <typename S>
[[nodiscard]] Vec3<S> rotation_parameters(const Quat<S>& anchor, const Quat<S>& q) {
  if (q.coeffs() == anchor.coeffs()) return Vec3<S>::Zero();
  Quat<S> rel = anchor.conjugate() * q;
  if (rel.w() < S(0)) rel.coeffs() *= S(-1);
  return rel.vec() / (S(1) + rel.w());
}

// A block whose every |component| of rotation_parameters is at most this keeps no
// rotation codes: its orientation is q_a to an angle of 4 sqrt(3) epsilon / 8 < epsilon.
template <typename S>
[[nodiscard]] constexpr S turning_limit() {
  return std::numeric_limits<S>::epsilon() / S(8);
}

}  // namespace detail

// The bytes of codes a CompactReference takes for a contour, from the orientations its
// push_back() would be given, one after the other: what a reader checks before it stores
// a contour (contour_csv.hpp), so that a contour whose codes do not fit is refused before
// the reference is touched.
template <typename S>
class CompactCodeCount {
 public:
  void add(const Quat<S>& orientation) {
    const Quat<S> q = detail::stored_orientation(orientation, samples_, last_);
    staged_[static_cast<std::size_t>(staged_count_)] = q;
    last_ = q;
    ++samples_;
    if (++staged_count_ == reference_block_size) {
      const bool turns = block_turns();
      bytes_ += compact_reference_code_bytes(reference_block_size, turns ? reference_block_size : 0);
      if (turns) rotating_ += reference_block_size;
      staged_count_ = 0;
    }
  }
  // The samples added so far, and the bytes of their codes (the last block's, short of
  // 16, as finalize() encodes it).
  [[nodiscard]] std::int32_t samples() const { return samples_; }
  [[nodiscard]] std::int64_t bytes() const {
    return bytes_ + compact_reference_code_bytes(staged_count_, block_turns() ? staged_count_ : 0);
  }
  // Of them, the samples in blocks whose orientation varies.
  [[nodiscard]] std::int32_t rotating_samples() const { return rotating_ + (block_turns() ? staged_count_ : 0); }

 private:
  // As CompactReference::seal_block decides it.
  [[nodiscard]] bool block_turns() const {
    if (staged_count_ == 0) return false;
    const Quat<S> anchor = staged_[static_cast<std::size_t>(staged_count_ / 2)];
    for (std::int32_t i = 0; i < staged_count_; ++i) {
      const Vec3<S> u = detail::rotation_parameters(anchor, staged_[static_cast<std::size_t>(i)]);
      if (!(u.cwiseAbs().maxCoeff() <= detail::turning_limit<S>())) return true;
    }
    return false;
  }

  std::array<Quat<S>, reference_block_size> staged_{};
  std::int32_t staged_count_ = 0;
  std::int32_t samples_ = 0;
  std::int32_t rotating_ = 0;
  std::int64_t bytes_ = 0;
  Quat<S> last_ = Quat<S>::Identity();
};

// A reference of at most Capacity samples in codes: the storage of a contour that a
// controller receives at run time and must keep in RAM. The codes of every block lie in
// one pool of CodeBytes bytes (the layout: CompactReferenceBlock): 9 bytes a sample, and
// 6 more in the blocks whose orientation varies (compact_reference_code_bytes). The
// default pool holds Capacity samples whatever their orientation; a smaller one trades
// the length of contours that turn for RAM (a contour whose codes do not fit is refused
// by push_back with capacity_exceeded, index = CodeBytes). Per block of 16 samples also
// its anchor (12 bytes in float), its CompactReferenceBlock (32) and its search bound
// (24): 13.3 bytes a sample in float with the super-block bounds where the orientation
// is constant, 19.3 where it varies, against 42.3 for SampledReference<float>. The view
// reads it like any reference; its storage() has no sample table (samples = nullptr),
// so no other view attaches to it.
//
// The codes of a block are against what the block itself spans, so the resolution
// follows the contour (each lsb a power of two, above 1/32000 (16-bit codes) or 1/127
// (8-bit) of the block's range and at most twice that):
//  - position: the offset from the block's anchor, the centre of its samples' box (so
//    half the block's extent is the range): on Case 1 at 500 Hz (0.15 m/s, 4.8 mm a
//    block) the lsb is 2^-23 m, 0.12 um, so a sample is within 0.06 um of the float
//    reference; at 5 kHz within 7 nm;
//  - velocity: the correction of the velocity that the block's decoded positions predict
//    (compact_velocity_prediction, second order in dt), whose largest component is the
//    range. Where the path is smooth the prediction is close and the lsb fine; at the
//    Case 1 ellipse ends at 500 Hz (0.25 mm radius of curvature) the corrections reach
//    a few cm/s, and half an lsb moves a Hermite tangent dt v by about 0.2 um, the path
//    between the samples by at most 4/27 of that;
//  - orientation: q_a^-1 q_k, q_a the block's middle sample, as modified Rodrigues
//    parameters u = v / (1 + w) (w >= 0: |u| = tan(angle / 4) <= 1), decoded to a unit
//    quaternion for any u and within 4 |du| in angle: a block that turns by 30 mrad
//    (15 on each side of its middle sample) has the lsb 2^-23, an angle step of 0.5 urad.
//    The decoded quaternions of a block share q_a's hemisphere, not always their
//    neighbours' (a sample half a turn from q_a); slerp and the errors take either sign.
// The search bounds (finalize) are built from the decoded samples, so they hold the
// stored contour exactly as SampledReference's hold its own.
//
// Building is SampledReference's: reset(), push_back() of each sample (a block is
// encoded when its 16th sample arrives; its samples are kept in full until then),
// fit_velocities() when only positions are known, set_metric_range(), finalize(). The
// accessors read encoded blocks only: read the samples after finalize() (or
// fit_velocities(), which encodes the last block).
// There is no set_position(): a code's range is its block's. fit_velocities() fits the
// same C2 spline, block by block from the stored positions, each block's rows solved
// over a window of `fit_window` rows beyond it on both sides (see there).
template <typename S, std::int32_t Capacity, std::int32_t CodeBytes = compact_reference_code_bytes(Capacity, Capacity)>
class CompactReference : public detail::OwnedReference<S> {
  static_assert(Capacity >= 2, "a reference needs at least two samples");
  static constexpr std::int32_t first_block = Capacity < reference_block_size ? Capacity : reference_block_size;
  static_assert(CodeBytes >= compact_reference_code_bytes(first_block, first_block) &&
                    CodeBytes <= compact_reference_code_bytes(Capacity, Capacity),
                "CodeBytes: at least the codes of one block that turns, at most those of Capacity samples that do");
  using Base = detail::OwnedReference<S>;

 public:
  using scalar = S;
  static constexpr std::int32_t max_samples = Capacity;
  static constexpr std::int32_t code_capacity = CodeBytes;
  static constexpr std::int32_t max_blocks = reference_block_count(Capacity);
  static constexpr std::int32_t max_super_blocks = reference_super_block_count(Capacity);
  static constexpr std::int32_t max_anchors = reference_anchor_count(Capacity);
  // The rows solved beyond a block on each side in fit_velocities(): the spline's
  // influence falls by 2 - sqrt(3) = 0.268 a row, so the truncation is 0.268^16 = 7e-10
  // (float) and 0.268^30 = 7e-18 (double) of the velocities, below their rounding.
  static constexpr std::int32_t fit_window = std::numeric_limits<S>::digits <= 24 ? 16 : 30;

  CompactReference() : Base(Capacity) {
    this->codes_ = pool_.data();
    this->compact_blocks_ = blocks_.data();
    this->anchors_ = anchors_storage_.data();
    this->bounds_ = bounds_storage_.data();
    this->super_bounds_ = super_bounds_storage_.data();
  }
  CompactReference(const CompactReference&) = delete;
  CompactReference& operator=(const CompactReference&) = delete;
  ~CompactReference() = default;

  // What the codes of block b (samples [16 b, 16 b + 16)) are against, once encoded.
  [[nodiscard]] const CompactReferenceBlock<S>& code_block(std::int32_t b) const {
    return blocks_[static_cast<std::size_t>(b)];
  }

  // The bytes of the pool the blocks encoded so far take.
  [[nodiscard]] std::int32_t code_bytes() const { return pool_used_; }

  // As SampledReference::reset. The blocks the last contour encoded are cleared, so that
  // a block not yet encoded (read before finalize(), against the rule above) reads the
  // codes at the start of the pool: garbage, but inside it (the pool holds a block's).
  [[nodiscard]] Status reset(S t0, S dt) {
    if (!valid_grid(t0, dt)) return Status(StatusCode::invalid_argument);
    const std::int32_t used = reference_anchor_count(this->size_);
    for (std::int32_t b = 0; b < used; ++b) blocks_[static_cast<std::size_t>(b)] = CompactReferenceBlock<S>{};
    CONTOUR_TRY(this->reset_grid(t0, dt));
    staged_ = 0;
    pool_used_ = 0;
    return Status::success();
  }

  // As SampledReference::push_back, with the same errors (nothing appended):
  // capacity_exceeded (index = capacity), non_finite_input (index = this sample, also
  // when its block's anchor or codes would overflow as the block is encoded with it),
  // not_unit_quaternion (index = this sample); capacity_exceeded with index = CodeBytes
  // when the sample completes a block whose codes the pool has no room for; and
  // invalid_argument (index = this sample) for a sample that would join a block already
  // encoded short of 16 samples (by fit_velocities() or finalize(): a reference is built
  // whole, then finalized).
  template <typename P>
  [[nodiscard]] Status push_back(const Vec3<P>& position, const Vec3<S>& velocity, const Quat<S>& orientation) {
    const std::int32_t k = this->size_;
    if (k < Capacity && staged_ != k % reference_block_size) return Status(StatusCode::invalid_argument, k);
    CONTOUR_TRY(this->check_sample(k, Capacity, position, velocity, orientation));
    // As SampledReference, against the anchor of the block's first sample (first_anchor_).
    Vec3<S> origin = this->origin_;
    Vec3<S> anchor = first_anchor_;
    Vec3<S> local;
    if (!this->split_sample(position, k, staged_ == 0, origin, anchor, local)) return Status(StatusCode::non_finite_input, k);
    const Quat<S> q = detail::stored_orientation(orientation, k, last_orientation_);
    Staged& slot = staging_[static_cast<std::size_t>(staged_)];
    const Staged kept = slot;
    slot.local = local;
    slot.velocity = velocity;
    slot.orientation = q;
    const std::int32_t staged = staged_ + 1;
    if (staged == reference_block_size) {
      staged_ = staged;
      const Vec3<S> kept_anchor = first_anchor_;
      first_anchor_ = anchor;
      if (const Sealed sealed = seal_block(k / reference_block_size); sealed != Sealed::done) {
        staged_ = staged - 1;
        first_anchor_ = kept_anchor;
        slot = kept;
        return sealed == Sealed::no_room ? Status(StatusCode::capacity_exceeded, CodeBytes)
                                         : Status(StatusCode::non_finite_input, k);
      }
    } else {
      staged_ = staged;
      first_anchor_ = anchor;
    }
    this->origin_ = origin;
    last_orientation_ = q;
    this->size_ = k + 1;
    this->finalized_ = false;
    return Status::success();
  }

  // The velocities of the C2 cubic spline through the stored positions, with the ends of
  // SampledReference::fit_velocities (one-sided third-order differences). Each block's
  // interior rows of [1 4 1] v = 3 (r_{k+1} - r_{k-1}) / dt are solved by the Thomas
  // algorithm over the rows from fit_window before the block to fit_window after it
  // (clipped to the contour), the velocities just outside that window taken from the
  // central chord; the error this leaves falls by 0.268 a row (fit_window). Errors:
  // empty_input (fewer than two samples), non_finite_input (index = a block's first
  // sample) when a block's velocities overflow; the blocks before it are then refit.
  // Either way the reference is not finalized until finalize() runs again.
  [[nodiscard]] Status fit_velocities() {
    this->finalized_ = false;  // the bounds are the old velocities' from here on
    const std::int32_t n = this->size_;
    if (n < 2) return Status(StatusCode::empty_input, n);
    CONTOUR_TRY(seal_pending());
    const S h = this->dt_;
    Vec3<S> v_first = Vec3<S>::Zero(), v_last = Vec3<S>::Zero();
    if (n >= 4) {
      v_first = (S(18) * this->displacement(0, 1) - S(9) * this->displacement(0, 2) + S(2) * this->displacement(0, 3)) /
                (S(6) * h);
      v_last = (S(18) * this->displacement(n - 2, n - 1) - S(9) * this->displacement(n - 3, n - 1) +
                S(2) * this->displacement(n - 4, n - 1)) / (S(6) * h);
    }
    for (std::int32_t b = 0; b < reference_anchor_count(n); ++b) {
      const std::int32_t k0 = b * reference_block_size;
      const std::int32_t k1 = std::min(n, k0 + reference_block_size);  // exclusive
      BlockValues v{};
      if (n < 4) {  // too short for a spline: chord slopes
        for (std::int32_t k = k0; k < k1; ++k) {
          const std::int32_t a = k > 0 ? k - 1 : 0, c = k + 1 < n ? k + 1 : n - 1;
          v[static_cast<std::size_t>(k - k0)] = this->displacement(a, c) / (S(c - a) * h);
        }
      } else {
        solve_block(k0, k1, v_first, v_last, v);
      }
      if (!encode_velocities(b, v)) return Status(StatusCode::non_finite_input, k0);
    }
    this->finalized_ = false;
    return Status::success();
  }

  // As SampledReference::finalize; the last block is encoded first.
  [[nodiscard]] Status finalize() {
    this->finalized_ = false;
    if (this->size_ < 2) return Status(StatusCode::empty_input, this->size_);
    CONTOUR_TRY(seal_pending());
    S extent = S(0);
    CONTOUR_TRY(detail::build_bounds(*this, bounds_storage_.data(), super_bounds_storage_.data(), extent));
    // Each sample is within half its block's lsb (per coordinate) of what was pushed: a
    // seam that closed before the codes is within the two lsbs after.
    const S resolution =
        blocks_[0].position_lsb + blocks_[static_cast<std::size_t>((this->size_ - 1) / reference_block_size)].position_lsb;
    this->finish(extent, resolution);
    return Status::success();
  }

 private:
  using BlockValues = std::array<Vec3<S>, reference_block_size>;

  // A sample of the block being built, before its codes.
  struct Staged {
    Vec3<S> local = Vec3<S>::Zero();  // relative to origin and first_anchor_
    Vec3<S> velocity = Vec3<S>::Zero();
    Quat<S> orientation = Quat<S>::Identity();
  };

  // The power of two at least x / limit (at least the least normal S; that for x = 0, a
  // block at rest): the lsb of codes whose largest magnitude is x, so that
  // |value / lsb| <= limit exactly.
  [[nodiscard]] static S lsb_for(S x, std::int32_t limit) {
    if (!(x > S(0))) return std::numeric_limits<S>::min();
    int e = 0;
    (void)std::frexp(x / S(limit), &e);  // x / limit = m 2^e, 0.5 <= m < 1
    return std::max(std::ldexp(S(1), e), std::numeric_limits<S>::min());
  }
  // The first m of `v` as 16-bit codes of one lsb, lsb_for their largest component,
  // written to out (m x 3 codes): false, with `lsb` and `out` unspecified, when one is
  // not finite.
  [[nodiscard]] static bool encode_block(const BlockValues& v, std::int32_t m, S& lsb, unsigned char* out) {
    S largest = S(0);
    for (std::int32_t i = 0; i < m; ++i) largest = std::max(largest, v[static_cast<std::size_t>(i)].cwiseAbs().maxCoeff());
    if (!std::isfinite(largest)) return false;
    lsb = lsb_for(largest, code_limit);
    const Vec3<S> inv = Vec3<S>::Constant(S(1) / lsb);
    for (std::int32_t i = 0; i < m; ++i) {
      Code16<3> c{};
      if (!encode16(v[static_cast<std::size_t>(i)], inv, c)) return false;
      std::memcpy(out + compact_position_code_bytes * std::ptrdiff_t{i}, c.data(), sizeof c);
    }
    return true;
  }
  // The 8-bit velocity codes of a block of m samples whose position codes are
  // `positions` (with position_lsb) and whose velocities are v: each v less its
  // prediction (compact_velocity_prediction, scaled as the view decodes it), in the lsb
  // of the largest, written to out (m x 3 codes). False, `lsb` and `out` unspecified,
  // when one is not finite.
  [[nodiscard]] bool encode_velocity_codes(const unsigned char* positions, std::int32_t m, S position_lsb,
                                           const BlockValues& v, S& lsb, unsigned char* out) const {
    const S scale = position_lsb * this->half_rate_;
    BlockValues corrections{};
    S largest = S(0);
    for (std::int32_t i = 0; i < m; ++i) {
      Vec3<S>& c = corrections[static_cast<std::size_t>(i)];
      for (int a = 0; a < 3; ++a) {
        c[a] = v[static_cast<std::size_t>(i)][a] - S(compact_velocity_prediction(positions, m, i, a)) * scale;
      }
      largest = std::max(largest, c.cwiseAbs().maxCoeff());
    }
    if (!std::isfinite(largest)) return false;
    lsb = lsb_for(largest, code8_limit);
    const S inv = S(1) / lsb;
    for (std::int32_t i = 0; i < m; ++i) {
      for (int a = 0; a < 3; ++a) {
        const S x = corrections[static_cast<std::size_t>(i)][a] * inv;
        if (!(std::abs(x) <= S(code8_limit))) return false;
        // |x| <= 127: the shifted value truncates to the nearest integer.
        const auto code = static_cast<std::int8_t>(static_cast<std::int32_t>(x >= S(0) ? x + S(0.5) : x - S(0.5)));
        std::memcpy(out + compact_velocity_code_bytes * std::ptrdiff_t{i} + a, &code, 1);
      }
    }
    return true;
  }

  enum class Sealed : std::uint8_t { done, overflow, no_room };

  // Encode the staged_ samples of block b (the block's first sample is b * 16) at the
  // end of the pool: its anchor moved to the centre of their box, the anchor quaternion
  // of its middle sample, the lsbs and every code, the rotation codes only where the
  // orientation varies. overflow when a value does not fit its codes, no_room when the
  // pool cannot take them; nothing is written then.
  [[nodiscard]] Sealed seal_block(std::int32_t b) {
    const std::int32_t m = staged_;
    Vec3<S> lo = staging_[0].local, hi = lo;
    for (std::int32_t i = 1; i < m; ++i) {
      lo = lo.cwiseMin(staging_[static_cast<std::size_t>(i)].local);
      hi = hi.cwiseMax(staging_[static_cast<std::size_t>(i)].local);
    }
    // The anchor in S, and its shift from the first anchor (exact where both are within a
    // factor 2, else to an ulp of the shift), by which every offset moves.
    const Vec3<S> anchor = first_anchor_ + (S(0.5) * lo + S(0.5) * hi);  // halves first: no overflow of lo + hi
    const Vec3<S> shift = anchor - first_anchor_;
    if (!all_finite(anchor) || !all_finite(shift)) return Sealed::overflow;
    CompactReferenceBlock<S> block;
    block.orientation = staging_[static_cast<std::size_t>(m / 2)].orientation;
    BlockValues offsets{}, velocities{}, rotations{};
    S turn = S(0);
    for (std::int32_t i = 0; i < m; ++i) {
      const Staged& st = staging_[static_cast<std::size_t>(i)];
      offsets[static_cast<std::size_t>(i)] = st.local - shift;
      velocities[static_cast<std::size_t>(i)] = st.velocity;
      rotations[static_cast<std::size_t>(i)] = detail::rotation_parameters(Quat<S>(block.orientation), st.orientation);
      turn = std::max(turn, rotations[static_cast<std::size_t>(i)].cwiseAbs().maxCoeff());
    }
    const bool turns = !(turn <= detail::turning_limit<S>());
    const std::int32_t bytes = compact_reference_code_bytes(m, turns ? m : 0);
    if (bytes > CodeBytes - pool_used_) return Sealed::no_room;
    std::array<unsigned char, static_cast<std::size_t>(compact_reference_code_bytes(reference_block_size, reference_block_size))> codes{};
    unsigned char* positions = codes.data();
    unsigned char* velocity = positions + compact_position_code_bytes * std::ptrdiff_t{m};
    unsigned char* rotation = velocity + compact_velocity_code_bytes * std::ptrdiff_t{m};
    if (!encode_block(offsets, m, block.position_lsb, positions) ||
        !encode_velocity_codes(positions, m, block.position_lsb, velocities, block.velocity_lsb, velocity) ||
        (turns && !encode_block(rotations, m, block.rotation_lsb, rotation))) {
      return Sealed::overflow;
    }
    if (!turns) block.rotation_lsb = S(0);
    block.codes = pool_used_;
    std::memcpy(pool_.data() + pool_used_, codes.data(), static_cast<std::size_t>(bytes));
    pool_used_ += bytes;
    anchors_storage_[static_cast<std::size_t>(b)] = anchor;
    blocks_[static_cast<std::size_t>(b)] = block;
    staged_ = 0;
    return Sealed::done;
  }

  // The last block, when it is short of 16 samples. non_finite_input (index = its first
  // sample) when it overflows, capacity_exceeded (index = CodeBytes) when the pool has no
  // room for it.
  [[nodiscard]] Status seal_pending() {
    if (staged_ == 0) return Status::success();
    const std::int32_t b = (this->size_ - 1) / reference_block_size;
    const Sealed sealed = seal_block(b);
    if (sealed == Sealed::no_room) return Status(StatusCode::capacity_exceeded, CodeBytes);
    if (sealed == Sealed::overflow) return Status(StatusCode::non_finite_input, b * reference_block_size);
    return Status::success();
  }

  // Block b's velocities v, re-encoded against the block's positions with their own lsb
  // (positions and rotations unchanged). False, nothing written, when one is not finite.
  [[nodiscard]] bool encode_velocities(std::int32_t b, const BlockValues& v) {
    CompactReferenceBlock<S>& block = blocks_[static_cast<std::size_t>(b)];
    const std::int32_t m = this->block_samples(b);
    const unsigned char* positions = pool_.data() + block.codes;
    std::array<unsigned char, static_cast<std::size_t>(compact_velocity_code_bytes * reference_block_size)> codes{};
    S lsb = S(1);
    if (!encode_velocity_codes(positions, m, block.position_lsb, v, lsb, codes.data())) return false;
    std::memcpy(pool_.data() + block.codes + compact_position_code_bytes * std::ptrdiff_t{m}, codes.data(),
                static_cast<std::size_t>(compact_velocity_code_bytes * m));
    block.velocity_lsb = lsb;
    return true;
  }

  // fit_velocities() for the samples [k0, k1) of one block (n >= 4): the ends' own
  // formulas at samples 0 and n - 1, the windowed Thomas solve of the interior rows.
  void solve_block(std::int32_t k0, std::int32_t k1, const Vec3<S>& v_first, const Vec3<S>& v_last,
                   BlockValues& v) const {
    const std::int32_t n = this->size_;
    const S h = this->dt_;
    const std::int32_t lo_row = std::max<std::int32_t>(1, k0), hi_row = std::min(n - 2, k1 - 1);
    if (lo_row <= hi_row) {
      const std::int32_t m = std::max<std::int32_t>(1, lo_row - fit_window);
      const std::int32_t e = std::min(n - 2, hi_row + fit_window);
      // The velocities just outside the rows: the clamped ends, or the central chord.
      const Vec3<S> left = m == 1 ? v_first : Vec3<S>(this->displacement(m - 2, m) / (S(2) * h));
      const Vec3<S> right = e == n - 2 ? v_last : Vec3<S>(this->displacement(e, e + 2) / (S(2) * h));
      std::array<Vec3<S>, reference_block_size + fit_window> d{};  // rows lo_row .. e
      std::array<S, reference_block_size + fit_window> cp{};
      S c = S(0);
      Vec3<S> prev = Vec3<S>::Zero();
      for (std::int32_t r = m; r <= e; ++r) {
        Vec3<S> rhs = S(3) * this->displacement(r - 1, r + 1) / h;
        if (r == m) rhs -= left;
        if (r == e) rhs -= right;
        const S denom = S(4) - c;
        prev = (rhs - prev) / denom;
        c = S(1) / denom;
        if (r >= lo_row) {
          d[static_cast<std::size_t>(r - lo_row)] = prev;
          cp[static_cast<std::size_t>(r - lo_row)] = c;
        }
      }
      Vec3<S> next = Vec3<S>::Zero();  // v_{e+1} is in row e's right-hand side
      for (std::int32_t r = e; r >= lo_row; --r) {
        const std::size_t i = static_cast<std::size_t>(r - lo_row);
        next = d[i] - cp[i] * next;
        if (r < k1) v[static_cast<std::size_t>(r - k0)] = next;
      }
    }
    if (k0 == 0) v[0] = v_first;
    if (k1 == n) v[static_cast<std::size_t>(n - 1 - k0)] = v_last;
  }

  std::array<unsigned char, static_cast<std::size_t>(CodeBytes)> pool_{};
  std::int32_t pool_used_ = 0;
  std::array<CompactReferenceBlock<S>, max_anchors> blocks_{};
  std::array<Vec3<S>, max_anchors> anchors_storage_{};
  std::array<BlockBound<S>, max_blocks> bounds_storage_{};
  std::array<BlockBound<S>, max_super_blocks> super_bounds_storage_{};
  // The block being built: its samples so far and the anchor of its first sample.
  std::array<Staged, reference_block_size> staging_{};
  std::int32_t staged_ = 0;
  Vec3<S> first_anchor_ = Vec3<S>::Zero();
  Quat<S> last_orientation_ = Quat<S>::Identity();  // the last sample's, as pushed (hemisphere)
};

}  // namespace contour
