// Error paths and short-reference branches of SampledReference (lib/include/contour/reference.hpp)
// and of the paper cases and sample_reference() (lib/include/contour/paper_cases.hpp).
//
// Every refusal is checked for its exact StatusCode and the index it names, and for
// leaving its output as it was (compared with a copy taken before the call), or, where
// the documentation says so, empty. Valid-path expectations are derived by hand in the
// comments: chord slopes and the cubic Hermite basis at tau = 1/2, polynomials that the
// Hermite interpolant and the spline reproduce exactly, and the overflow thresholds of
// each quantity finalize() forms (with L the largest finite S and R = sqrt(L): a vector
// norm overflows once a component exceeds R, since Eigen's norm() is sqrt(squaredNorm())).
#include "contour/paper_cases.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <type_traits>

namespace {

using contour::GridPoint;
using contour::PathPoint;
using contour::Quat;
using contour::SampledReference;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::paper::Case1Ellipse;
using contour::paper::Case2Astroid;

template <typename S, std::int32_t N>
std::unique_ptr<SampledReference<S, N>> make_reference() {
  return std::make_unique<SampledReference<S, N>>();
}

// max |a_i - b_i|.
template <typename S>
S max_abs_diff(const Vec3<S>& a, const Vec3<S>& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

// Distance between two quaternions up to sign (the same rotation): min |a -+ b|.
template <typename S>
S quat_distance(const Quat<S>& a, const Quat<S>& b) {
  return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm());
}

// Everything a SampledReference exposes about its samples and grid, to show that a refused
// call wrote nothing. Read in straight-line code over the whole capacity (the storage is
// value-initialized, so slots past size() are defined), and compared on the copies: no
// test-side branch sits on the library's inlined accessors, where gcov would count it.
template <typename S, std::int32_t N>
struct Snapshot {
  std::int32_t size = 0, metric_begin = 0, metric_end = 0;
  bool finalized = false;
  S t0 = S(0), dt = S(0);
  Vec3<S> origin = Vec3<S>::Zero();
  std::array<Vec3<S>, N> relative{}, velocity{};
  std::array<Eigen::Matrix<S, 4, 1>, N> orientation{};

  explicit Snapshot(const SampledReference<S, N>& ref)
      : size(ref.size()), metric_begin(ref.metric_begin()), metric_end(ref.metric_end()),
        finalized(ref.finalized()), t0(ref.t0()), dt(ref.dt()), origin(ref.origin()) {
    for (std::int32_t k = 0; k < N; ++k) {
      const auto i = static_cast<std::size_t>(k);
      relative[i] = ref.relative_sample_position(k);
      velocity[i] = ref.sample_velocity(k);
      orientation[i] = ref.sample_orientation(k).coeffs();
    }
  }
  // Bit-for-bit the same state (no arithmetic involved: exact equality is the claim).
  [[nodiscard]] bool same_as(const SampledReference<S, N>& ref) const {
    const Snapshot now(ref);
    return now.metric_begin == metric_begin && now.metric_end == metric_end && same_samples(now);
  }

 private:
  [[nodiscard]] bool same_samples(const Snapshot& now) const {
    return now.size == size && now.finalized == finalized && now.t0 == t0 && now.dt == dt &&
           now.origin == origin && now.relative == relative && now.velocity == velocity &&
           now.orientation == orientation;
  }
};

// The library's inline members that branch, called from one place each (per scalar type):
// gcov counts the branches of every inlined copy on the member's own line.
template <typename S>
[[gnu::noinline]] GridPoint<S> at_sample_of(const contour::ReferenceView<S>& ref, std::int32_t k) {
  return ref.at_sample(k);
}
template <typename S>
[[gnu::noinline]] std::int32_t segments_of(const contour::ReferenceView<S>& ref) {
  return ref.segments();
}
template <typename S>
[[gnu::noinline]] Quat<S> orientation_at(const contour::ReferenceView<S>& ref, const GridPoint<S>& g) {
  return ref.orientation(g);
}

template <typename S>
Vec3<S> x_only(S x) {
  return Vec3<S>(x, S(0), S(0));
}

}  // namespace

// ---------------------------------------------------------------------------------------
// reference.hpp: the accessors of ReferenceView, segments() below two samples, at_sample()
// past the last segment, and a straight line sampled at two points.
TEST_CASE_TEMPLATE("ReferenceView accessors and at_sample on references of 0, 1 and 2 samples", S, float, double) {
  auto ref = make_reference<S, 8>();
  CHECK(ref->capacity() == 8);
  CHECK(ref->size() == 0);
  CHECK(segments_of<S>(*ref) == 0);  // size 0: no segment (not -1)
  CHECK(ref->blocks() == 0);
  CHECK(ref->super_blocks() == 0);
  CHECK_FALSE(ref->finalized());

  // Dyadic grid and positions: every sum and difference below is exact in float and double.
  REQUIRE(ref->reset(S(0.25), S(0.125)).ok());
  CHECK(ref->t0() == S(0.25));
  CHECK(ref->dt() == S(0.125));
  CHECK(ref->metric_begin() == 0);
  CHECK(ref->metric_end() == 0);
  const Vec3<S> p0(S(0.5), S(0.25), S(0.75));
  const Vec3<S> delta(S(1) / S(32), S(-1) / S(128), S(1) / S(64));
  const Vec3<S> p1 = p0 + delta;
  // Orientation: identity, then a rotation of pi/3 about z pushed with the opposite sign
  // (the same rotation): push_back keeps neighbours in one hemisphere and flips it back.
  const Quat<S> q1(Eigen::AngleAxis<S>(contour::pi_v<S> / S(3), Vec3<S>::UnitZ()));
  const Quat<S> q1_negated(-q1.w(), -q1.x(), -q1.y(), -q1.z());
  const Vec3<S> garbage(S(9), S(-9), S(9));  // velocities fit_velocities must overwrite

  REQUIRE(ref->push_back(p0, garbage, Quat<S>::Identity()).ok());
  CHECK(ref->size() == 1);
  CHECK(segments_of<S>(*ref) == 0);  // size 1: still no segment
  CHECK(ref->blocks() == 0);
  CHECK(ref->origin() == p0);  // the first sample is the origin
  CHECK(ref->relative_sample_position(0) == Vec3<S>::Zero());

  REQUIRE(ref->push_back(p1, garbage, q1_negated).ok());
  CHECK(ref->size() == 2);
  CHECK(segments_of<S>(*ref) == 1);
  CHECK(ref->blocks() == 1);
  CHECK(ref->super_blocks() == 1);
  CHECK(ref->time(0) == S(0.25));
  CHECK(ref->time(1) == S(0.375));
  CHECK(ref->time(GridPoint<S>{0, S(0.5)}) == S(0.3125));  // t0 + (0 + 1/2) dt
  CHECK(ref->sample_position(1) == p1);
  CHECK(ref->relative_sample_position(1) == delta);
  CHECK(ref->displacement(0, 1) == delta);
  CHECK(ref->sample_velocity(1) == garbage);
  // Flipped back to q1's sign (w > 0, the hemisphere of the identity before it).
  const Quat<S> stored = ref->sample_orientation(1);
  CHECK(stored.w() > S(0));
  CHECK((stored.coeffs() - q1.coeffs()).norm() <= S(4) * std::numeric_limits<S>::epsilon());

  // n = 2 < 4: chord slopes, both samples get (r1 - r0) / dt = 8 delta (exact).
  REQUIRE(ref->fit_velocities().ok());
  CHECK(ref->sample_velocity(0) == S(8) * delta);
  CHECK(ref->sample_velocity(1) == S(8) * delta);
  REQUIRE(ref->finalize().ok());
  CHECK(ref->finalized());
  CHECK(ref->metric_begin() == 0);  // never set: every sample scored
  CHECK(ref->metric_end() == 2);

  // at_sample: sample 0 starts segment 0; sample 1 (and anything past it) is its end.
  for (const std::int32_t k : {std::int32_t{1}, std::int32_t{2}, std::int32_t{7}}) {
    CAPTURE(k);
    const GridPoint<S> g = at_sample_of<S>(*ref, k);
    CHECK(g.segment == 0);
    CHECK(g.tau == S(1));
  }
  const GridPoint<S> g0 = at_sample_of<S>(*ref, 0);
  CHECK(g0.segment == 0);
  CHECK(g0.tau == S(0));

  // With both end slopes equal to the chord the Hermite segment is the line itself:
  // b = 3 delta - 2 m - m = 0 and c = m + m - 2 delta = 0 for m = dt v = delta. Its point
  // at tau = 1/2 is the midpoint, its velocity the slope, its acceleration zero.
  // Tolerance: a few roundings of O(1) values, 8 eps.
  const S tol = S(8) * std::numeric_limits<S>::epsilon();
  CHECK(max_abs_diff(ref->position(at_sample_of<S>(*ref, 1)), p1) <= tol);
  CHECK(max_abs_diff(ref->position(GridPoint<S>{0, S(0.5)}), Vec3<S>(S(0.5) * (p0 + p1))) <= tol);
  const PathPoint<S> mid = ref->evaluate(GridPoint<S>{0, S(0.5)});
  CHECK(max_abs_diff(mid.position, Vec3<S>(S(0.5) * (p0 + p1))) <= tol);
  CHECK(max_abs_diff(mid.velocity, Vec3<S>(S(8) * delta)) <= tol);
  CHECK(mid.acceleration.norm() <= tol);
  // Orientation: at tau = 0 sample 0's; at tau = 1/2 slerp halves the angle, pi/6 about z.
  CHECK(orientation_at<S>(*ref, GridPoint<S>{0, S(0)}).coeffs() == Quat<S>::Identity().coeffs());
  const Quat<S> half(Eigen::AngleAxis<S>(contour::pi_v<S> / S(6), Vec3<S>::UnitZ()));
  CHECK(quat_distance(orientation_at<S>(*ref, GridPoint<S>{0, S(0.5)}), half) <= tol);
}

// reference.hpp fit_velocities, n < 4: chord slopes v_k = (r_b - r_a) / ((b - a) dt) with
// a = max(k - 1, 0), b = min(k + 1, n - 1).
TEST_CASE_TEMPLATE("fit_velocities on 3 samples: chord slopes and the Hermite segments they make", S, float,
                   double) {
  auto ref = make_reference<S, 8>();
  // A parabola r(t) = c0 + c1 t + A t^2 / 2 at t = 0, dt, 2 dt (local time), dt = 1/8:
  //   r1 - r0 = c1 dt + A dt^2 / 2,  r2 - r0 = 2 c1 dt + 2 A dt^2,  r2 - r1 = c1 dt + 3 A dt^2 / 2,
  // so v0 = c1 + A dt / 2, v1 = c1 + A dt (the exact r'(dt): a central chord of a parabola),
  // v2 = c1 + 3 A dt / 2.
  const S dt = S(0.125);
  const Vec3<S> c0(S(0.5), S(-0.25), S(0.75)), c1(S(0.25), S(0.5), S(-0.125)), accel(S(1), S(-2), S(0.5));
  const auto r = [&](S t) { return Vec3<S>(c0 + c1 * t + S(0.5) * accel * t * t); };
  REQUIRE(ref->reset(S(2), dt).ok());
  for (int k = 0; k < 3; ++k) REQUIRE(ref->push_back(r(S(k) * dt), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(ref->finalize().ok());
  REQUIRE(ref->fit_velocities().ok());
  CHECK_FALSE(ref->finalized());  // new velocities: the bounds must be rebuilt
  // Tolerance: positions O(1) rounded to S, divided by dt = 1/8: 64 eps.
  const S tol = S(64) * std::numeric_limits<S>::epsilon();
  CHECK(max_abs_diff(ref->sample_velocity(0), Vec3<S>(c1 + S(0.5) * dt * accel)) <= tol);
  CHECK(max_abs_diff(ref->sample_velocity(1), Vec3<S>(c1 + dt * accel)) <= tol);
  CHECK(max_abs_diff(ref->sample_velocity(2), Vec3<S>(c1 + S(1.5) * dt * accel)) <= tol);
  REQUIRE(ref->finalize().ok());

  // Cubic Hermite basis at tau = 1/2: h00 = h01 = 1/2, h10 = 1/8, h11 = -1/8, so
  //   r(1/2) = (r_k + r_k+1) / 2 + dt (v_k - v_k+1) / 8.
  // Segment 0: (r0 + r1)/2 = c0 + c1 dt/2 + A dt^2/4 and dt (v0 - v1)/8 = -A dt^2/16:
  //   c0 + c1 dt/2 + 3 A dt^2/16 (the parabola itself has 2 A dt^2/16 there).
  // Segment 1: (r1 + r2)/2 = c0 + 3 c1 dt/2 + 5 A dt^2/4, dt (v1 - v2)/8 = -A dt^2/16:
  //   c0 + 3 c1 dt/2 + 19 A dt^2/16.
  // Derivatives h00' = -3/2, h10' = -1/4, h01' = 3/2, h11' = -1/4 at 1/2: on segment 0
  //   r'(1/2) = 3 (r1 - r0) / (2 dt) - (v0 + v1)/4 = c1 + 3 A dt / 8,
  // and r'' = (2 b + 6 c tau) / dt^2 with b = -A dt^2/2, c = A dt^2/2: r''(1/2) = A / 2.
  const S dt2 = dt * dt;
  const PathPoint<S> m0 = ref->evaluate(GridPoint<S>{0, S(0.5)});
  const PathPoint<S> m1 = ref->evaluate(GridPoint<S>{1, S(0.5)});
  CHECK(max_abs_diff(m0.position, Vec3<S>(c0 + S(0.5) * dt * c1 + S(3) / S(16) * dt2 * accel)) <= tol);
  CHECK(max_abs_diff(m1.position, Vec3<S>(c0 + S(1.5) * dt * c1 + S(19) / S(16) * dt2 * accel)) <= tol);
  CHECK(max_abs_diff(m0.velocity, Vec3<S>(c1 + S(0.375) * dt * accel)) <= tol);
  // The acceleration divides by dt^2 = 1/64: 64 times the position tolerance.
  CHECK(max_abs_diff(m0.acceleration, Vec3<S>(S(0.5) * accel)) <= S(64) * tol);
  // The ends are the samples.
  CHECK(max_abs_diff(ref->position(at_sample_of<S>(*ref, 2)), r(S(2) * dt)) <= tol);
  CHECK(at_sample_of<S>(*ref, 2).segment == 1);
}

TEST_CASE_TEMPLATE("reset refuses every non-finite or non-positive grid and changes nothing", S, float, double) {
  auto ref = make_reference<S, 8>();
  REQUIRE(ref->reset(S(0.5), S(0.01)).ok());
  for (int k = 0; k < 3; ++k) {
    REQUIRE(ref->push_back(Vec3<S>(S(0.1) * S(k), S(0.2), S(0.3)), Vec3<S>(S(1), S(0), S(0)), Quat<S>::Identity()).ok());
  }
  REQUIRE(ref->set_metric_range(1, 3).ok());
  REQUIRE(ref->finalize().ok());
  const Snapshot<S, 8> before(*ref);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const S good_t0[] = {S(0), S(-3), std::numeric_limits<S>::max()};
  const S bad_t0[] = {nan, inf, -inf};
  const S good_dt[] = {S(1e-3), std::numeric_limits<S>::denorm_min(), std::numeric_limits<S>::max()};
  const S bad_dt[] = {nan, inf, -inf, S(0), -S(0), S(-1e-3), -std::numeric_limits<S>::denorm_min()};
  for (const S t0 : bad_t0) {
    for (const S dt : good_dt) CHECK(ref->reset(t0, dt) == Status(StatusCode::invalid_argument));
    for (const S dt : bad_dt) CHECK(ref->reset(t0, dt) == Status(StatusCode::invalid_argument));
  }
  for (const S t0 : good_t0) {
    for (const S dt : bad_dt) CHECK(ref->reset(t0, dt) == Status(StatusCode::invalid_argument));
  }
  CHECK(before.same_as(*ref));
  // The extremes of a valid grid are taken, and empty the reference.
  REQUIRE(ref->reset(-std::numeric_limits<S>::max(), std::numeric_limits<S>::denorm_min()).ok());
  CHECK(ref->size() == 0);
  CHECK(ref->t0() == -std::numeric_limits<S>::max());
  CHECK(ref->dt() == std::numeric_limits<S>::denorm_min());
  CHECK_FALSE(ref->finalized());
  CHECK(ref->metric_end() == 0);
}

// reference.hpp push_back: a finite position whose origin (first sample), block anchor
// (first sample of a block) or offset from the anchor is not finite once formed in S.
TEST_CASE_TEMPLATE("push_back refuses a finite position whose origin, anchor or offset overflows", S, float, double) {
  const S big = std::numeric_limits<S>::max();
  const Quat<S> unit = Quat<S>::Identity();
  auto ref = make_reference<S, 20>();

  SUBCASE("same precision: the offset from the origin overflows (0.75 L - (-0.75 L) = 1.5 L)") {
    REQUIRE(ref->reset(S(0), S(1e-3)).ok());
    REQUIRE(ref->push_back(x_only(S(-0.75) * big), Vec3<S>::Zero(), unit).ok());
    const Snapshot<S, 20> before(*ref);
    // Sample 1 is inside block 0, whose anchor is finite: the offset is what overflows.
    CHECK(ref->push_back(x_only(S(0.75) * big), Vec3<S>::Zero(), unit) == Status(StatusCode::non_finite_input, 1));
    CHECK(before.same_as(*ref));
    // The same point near the origin is fine.
    REQUIRE(ref->push_back(x_only(S(-0.5) * big), Vec3<S>::Zero(), unit).ok());
    // 0.75 L is rounded (L has a full mantissa): a few ulps of L.
    CHECK(std::abs(ref->relative_sample_position(1).x() - S(0.25) * big) <= S(4) * std::numeric_limits<S>::epsilon() * big);
  }

  SUBCASE("same precision: the anchor of block 1 overflows (sample 16)") {
    REQUIRE(ref->reset(S(0), S(1e-3)).ok());
    for (int k = 0; k < 16; ++k) REQUIRE(ref->push_back(x_only(S(-0.75) * big), Vec3<S>::Zero(), unit).ok());
    const Snapshot<S, 20> before(*ref);
    CHECK(ref->push_back(x_only(S(0.75) * big), Vec3<S>::Zero(), unit) == Status(StatusCode::non_finite_input, 16));
    CHECK(before.same_as(*ref));
    CHECK(ref->size() == 16);
  }

  SUBCASE("wider input precision: the origin, or a block anchor, overflows S") {
    REQUIRE(ref->reset(S(0), S(1e-3)).ok());
    const Snapshot<S, 20> before(*ref);
    // A value finite in the wider type P but beyond S's range.
    if constexpr (std::is_same_v<S, float>) {
      CHECK(ref->push_back(Eigen::Vector3d(1e39, 0.1, 0.2), Vec3<S>::Zero(), unit) ==
            Status(StatusCode::non_finite_input, 0));
      CHECK(before.same_as(*ref));
      // The anchor of block 1 from a double: sample 16 at 1e39 m.
      for (int k = 0; k < 16; ++k) REQUIRE(ref->push_back(Eigen::Vector3d(0.5, 0, 0), Vec3<S>::Zero(), unit).ok());
      const Snapshot<S, 20> full(*ref);
      CHECK(ref->push_back(Eigen::Vector3d(1e39, 0, 0), Vec3<S>::Zero(), unit) ==
            Status(StatusCode::non_finite_input, 16));
      CHECK(full.same_as(*ref));
    } else if constexpr (std::numeric_limits<long double>::max_exponent > std::numeric_limits<double>::max_exponent) {
      using Vec3l = Eigen::Matrix<long double, 3, 1>;
      CHECK(ref->push_back(Vec3l(1e400L, 0.1L, 0.2L), Vec3<S>::Zero(), unit) ==
            Status(StatusCode::non_finite_input, 0));
      CHECK(before.same_as(*ref));
      for (int k = 0; k < 16; ++k) REQUIRE(ref->push_back(Vec3l(0.5L, 0, 0), Vec3<S>::Zero(), unit).ok());
      const Snapshot<S, 20> full(*ref);
      CHECK(ref->push_back(Vec3l(1e400L, 0, 0), Vec3<S>::Zero(), unit) == Status(StatusCode::non_finite_input, 16));
      CHECK(full.same_as(*ref));
    } else {
      MESSAGE("long double is no wider than double here: the origin-overflow case is float-only");
    }
  }
}

namespace {

// Fill ref with samples (x only) at positions p[k], velocities v[k]; every push must pass.
template <typename S, std::int32_t N, std::size_t M>
void fill(SampledReference<S, N>& ref, S dt, const std::array<S, M>& p, const std::array<S, M>& v) {
  REQUIRE(ref.reset(S(0), dt).ok());
  for (std::size_t k = 0; k < M; ++k) REQUIRE(ref.push_back(x_only(p[k]), x_only(v[k]), Quat<S>::Identity()).ok());
}

}  // namespace

// reference.hpp finalize: a segment of finite samples whose polynomial or bounds overflow
// is refused, naming its first sample. Each case makes one quantity the first non-finite
// one, in the order finalize tests them: h.a, h.b, h.c, accel, |r'(0)|, |r'(1)|. With
// m0 = dt v_k, m1 = dt v_k+1, D = r_k+1 - r_k (x components, others 0):
//   a = m0, b = 3D - 2 m0 - m1, c = m0 + m1 - 2D, accel = max(|2b|, |2b + 6c|),
//   |r'(0)| = |a|, |r'(1)| = |a + 2b + 3c| = |m1|.
TEST_CASE_TEMPLATE("finalize refuses a segment that overflows, naming its first sample, and writes no sample", S,
                   float, double) {
  const S big = std::numeric_limits<S>::max();  // L
  const S root = std::sqrt(big);                // R
  auto ref = make_reference<S, 8>();
  const auto refused = [&](std::int32_t index) {
    const Snapshot<S, 8> before(*ref);
    CHECK(ref->finalize() == Status(StatusCode::non_finite_input, index));
    CHECK_FALSE(ref->finalized());
    // No sample, velocity, orientation, grid value or metric range is written (bounds are
    // internal; the flag was false already). The implicit metric range of a reference
    // whose range was never set, [0, size), is taken only once the segments validate.
    CHECK(before.same_as(*ref));
  };

  SUBCASE("a = dt v0 overflows: dt = 4, v0 = L/2") {
    fill<S, 8, 2>(*ref, S(4), {S(0), S(0)}, {S(0.5) * big, S(0)});
    refused(0);
  }
  SUBCASE("b overflows, a finite: v0 = 0.75 L, D = 0: b = -1.5 L") {
    fill<S, 8, 2>(*ref, S(1), {S(0), S(0)}, {S(0.75) * big, S(0)});
    refused(0);
  }
  SUBCASE("c overflows, a and b finite: D = -0.3 L, m0 = -0.45 L, m1 = 0.9 L") {
    // b = (-0.9 L + 0.9 L) - 0.9 L = -0.9 L; c = 0.45 L + 0.6 L = 1.05 L.
    fill<S, 8, 2>(*ref, S(1), {S(0), S(-0.3) * big}, {S(-0.45) * big, S(0.9) * big});
    refused(0);
  }
  SUBCASE("accel overflows, a, b, c finite: m0 = R, D = m1 = 0: |2b| = 4 R") {
    fill<S, 8, 2>(*ref, S(1), {S(0), S(0)}, {root, S(0)});
    refused(0);
  }
  SUBCASE("|r'(0)| overflows, accel finite: the line D = m0 = m1 = 2 R (b = c = 0)") {
    fill<S, 8, 2>(*ref, S(1), {S(0), S(2) * root}, {S(2) * root, S(2) * root});
    refused(0);
  }
  SUBCASE("|r'(1)| overflows, |r'(0)| and accel finite: the parabola m0 = s, D = 2s, m1 = 3s, s = 0.4 R") {
    // b = 6s - 2s - 3s = s, c = 4s - 4s = 0: accel = 2s = 0.8 R, |a| = 0.4 R, |m1| = 1.2 R.
    const S s = S(0.4) * root;
    fill<S, 8, 2>(*ref, S(1), {S(0), S(2) * s}, {s, S(3) * s});
    refused(0);
  }
  SUBCASE("the first overflowing segment is named: a jump at rest in segment 2 (b = 1.5 L), 1 (accel)") {
    fill<S, 8, 4>(*ref, S(1), {S(0), S(0), S(1), S(0.5) * big}, {S(0), S(0), S(0), S(0)});
    refused(2);
    // Segment 1 now jumps by 0.1 L: b = 0.3 L and c = -0.2 L are finite, |2b| = 0.6 L is not
    // a finite norm. It comes first.
    REQUIRE(ref->set_position(2, x_only(S(0.1) * big)).ok());
    refused(1);
    // Repaired, the same reference finalizes; a later bad edit clears the flag again.
    REQUIRE(ref->set_position(2, x_only(S(1))).ok());
    REQUIRE(ref->set_position(3, x_only(S(2))).ok());
    REQUIRE(ref->finalize().ok());
    CHECK(ref->finalized());
    REQUIRE(ref->set_position(3, x_only(S(0.5) * big)).ok());
    CHECK_FALSE(ref->finalized());
    refused(2);
  }
}

// reference.hpp finalize, accel = max(|2b|, |2b + 6c|): the bound is attained at either end
// of a segment. r(t) = t^3 at t = -1/2, 0, 1/2 with exact slopes 3 t^2, dt = 1/2: the
// Hermite interpolant is the cubic itself; in tau, r'' = dt^2 6 t runs -0.75 .. 0 on
// segment 0 (largest at tau = 0) and 0 .. 0.75 on segment 1 (largest at tau = 1).
TEST_CASE_TEMPLATE("finalize's acceleration bound takes the larger end of each segment", S, float, double) {
  auto ref = make_reference<S, 8>();
  const S dt = S(0.5);
  REQUIRE(ref->reset(S(-0.5), dt).ok());
  for (const S t : {S(-0.5), S(0), S(0.5)}) {
    REQUIRE(ref->push_back(x_only(t * t * t), x_only(S(3) * t * t), Quat<S>::Identity()).ok());
  }
  REQUIRE(ref->finalize().ok());
  const contour::HermiteSegment<S> h0 = ref->segment(0), h1 = ref->segment(1);
  // Segment 0: |2b| = 0.75 at tau = 0, |2b + 6c| = 0 at tau = 1; segment 1 the reverse.
  CHECK((S(2) * h0.b).norm() == doctest::Approx(0.75).epsilon(1e-6));
  CHECK((S(2) * h0.b + S(6) * h0.c).norm() <= S(1e-6));
  CHECK((S(2) * h1.b).norm() <= S(1e-6));
  CHECK((S(2) * h1.b + S(6) * h1.c).norm() == doctest::Approx(0.75).epsilon(1e-6));
  // The block's bound is the larger of the two with its documented 1e-3 margin, and the
  // speed bound is 0: (|r'0| + |r'1| - A) / 2 = (0.375 + 0 - 0.75) / 2 < 0 on segment 0.
  const contour::BlockBound<S>& b = ref->block_bound(0);
  CHECK(static_cast<double>(b.accel_max) == doctest::Approx(0.75 * 1.001).epsilon(1e-6));
  CHECK(b.speed_min == S(0));
  // The interpolant reproduces the cubic: r(-0.375) = -0.052734375, r'' = 6 t = -2.25.
  const PathPoint<S> q = ref->evaluate(GridPoint<S>{0, S(0.25)});
  CHECK(std::abs(q.position.x() - S(-0.052734375)) <= S(8) * std::numeric_limits<S>::epsilon());
  CHECK(std::abs(q.velocity.x() - S(3) * S(0.140625)) <= S(32) * std::numeric_limits<S>::epsilon());
  CHECK(std::abs(q.acceleration.x() - S(-2.25)) <= S(64) * std::numeric_limits<S>::epsilon());
}

// reference.hpp set_position: the written path (positions, flag) and its three refusals.
TEST_CASE_TEMPLATE("set_position overwrites a position; fit_velocities then recovers a cubic exactly", S, float,
                   double) {
  constexpr std::int32_t n = 20;  // two blocks: set_position uses sample k's own block anchor
  auto ref = make_reference<S, n>();
  const S dt = S(0.05);
  // q(t) = c0 + c1 t + c2 t^2 + c3 t^3. The clamped ends (third-order one-sided
  // differences) and the [1 4 1] rows are exact for cubics: for q' quadratic,
  // q'(t-h) + 4 q'(t) + q'(t+h) = 6 q' + h^2 q''' = 3 (q(t+h) - q(t-h)) / h.
  const Vec3<S> c0(S(0.5), S(-0.2), S(0.3)), c1(S(0.1), S(0.2), S(-0.1)), c2(S(-0.3), S(0.1), S(0.2)),
      c3(S(0.2), S(-0.1), S(0.05));
  const auto q = [&](S t) { return Vec3<S>(c0 + t * (c1 + t * (c2 + t * c3))); };
  const auto dq = [&](S t) { return Vec3<S>(c1 + t * (S(2) * c2 + S(3) * t * c3)); };
  // Pushed on a straight line, with wrong velocities, then moved onto q one by one.
  REQUIRE(ref->reset(S(0), dt).ok());
  for (std::int32_t k = 0; k < n; ++k) {
    REQUIRE(ref->push_back(Vec3<S>(c0 + S(0.01) * S(k) * Vec3<S>::Ones()), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  }
  REQUIRE(ref->finalize().ok());
  // Tolerances: a position O(1) formed from origin + anchor + offset, a few ulps (8 eps);
  // slopes from the spline, that rounding times 3 / h = 60 amplified through the [1 4 1]
  // solve (gain <= 1/2 per row, bounded): 2000 eps.
  const S eps = std::numeric_limits<S>::epsilon();
  for (std::int32_t k = 0; k < n; ++k) {
    CAPTURE(k);
    const Vec3<S> target = q(S(k) * dt);
    const Vec3<S> untouched = ref->relative_sample_position((k + 1) % n);
    REQUIRE(ref->set_position(k, target).ok());
    CHECK_FALSE(ref->finalized());
    CHECK(max_abs_diff(ref->sample_position(k), target) <= S(8) * eps);
    CHECK(ref->relative_sample_position((k + 1) % n) == untouched);  // one sample written
  }
  REQUIRE(ref->fit_velocities().ok());
  for (std::int32_t k = 0; k < n; ++k) {
    CAPTURE(k);
    CHECK(max_abs_diff(ref->sample_velocity(k), dq(S(k) * dt)) <= S(2000) * eps);
  }
  REQUIRE(ref->finalize().ok());
  // The Hermite interpolant of a cubic with its exact slopes is the cubic (slope error e
  // moves it by at most dt e / 4 = 25 eps).
  for (std::int32_t k = 0; k + 1 < n; k += 3) {
    CAPTURE(k);
    CHECK(max_abs_diff(ref->position(GridPoint<S>{k, S(0.5)}), q((S(k) + S(0.5)) * dt)) <= S(64) * eps);
  }

  // Refusals: nothing written, the finalized flag kept.
  const Snapshot<S, n> before(*ref);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  CHECK(ref->set_position(n, q(S(0))) == Status(StatusCode::out_of_range, n));
  CHECK(ref->set_position(-1, q(S(0))) == Status(StatusCode::out_of_range, -1));
  CHECK(ref->set_position(std::numeric_limits<std::int32_t>::max(), q(S(0))) ==
        Status(StatusCode::out_of_range, std::numeric_limits<std::int32_t>::max()));
  CHECK(ref->set_position(5, Vec3<S>(S(0), S(0), inf)) == Status(StatusCode::non_finite_input, 5));
  CHECK(ref->set_position(17, Vec3<S>(nan, S(0), S(0))) == Status(StatusCode::non_finite_input, 17));
  CHECK(before.same_as(*ref));
  CHECK(ref->finalized());

  // A finite position whose offset from its anchor overflows S, in S itself: origin at
  // -0.75 L, the new point at +0.75 L, offset 1.5 L.
  auto far = make_reference<S, 4>();
  const S big = std::numeric_limits<S>::max();
  REQUIRE(far->reset(S(0), dt).ok());
  for (int k = 0; k < 2; ++k) REQUIRE(far->push_back(x_only(S(-0.75) * big), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  const Snapshot<S, 4> far_before(*far);
  CHECK(far->set_position(1, x_only(S(0.75) * big)) == Status(StatusCode::non_finite_input, 1));
  CHECK(far_before.same_as(*far));
  REQUIRE(far->set_position(1, x_only(S(-0.25) * big)).ok());
  CHECK(std::abs(far->relative_sample_position(1).x() - S(0.5) * big) <= S(4) * std::numeric_limits<S>::epsilon() * big);
}

// ---------------------------------------------------------------------------------------
// paper_cases.hpp: evaluate() refuses a time that is not finite, output untouched.
TEST_CASE_TEMPLATE("Case 1 and Case 2 evaluate refuse a non-finite time and leave the output untouched", S, float,
                   double) {
  const Case1Ellipse<S> c1;
  PathPoint<S> out;
  out.position = Vec3<S>(S(1), S(2), S(3));
  out.velocity = Vec3<S>(S(4), S(5), S(6));
  out.acceleration = Vec3<S>(S(7), S(8), S(9));
  const PathPoint<S> before = out;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  for (const S t : {nan, inf, -inf}) {
    CHECK(c1.evaluate(t, out) == Status(StatusCode::non_finite_input, 0));
    CHECK(Case2Astroid<S>::evaluate(t, out) == Status(StatusCode::non_finite_input, 0));
    S u = S(7);
    CHECK(c1.contour_parameter(t, u) == Status(StatusCode::non_finite_input, 0));
    CHECK(u == S(7));
    CHECK(std::isnan(c1.arc_length(t)));
  }
  CHECK(out.position == before.position);
  CHECK(out.velocity == before.velocity);
  CHECK(out.acceleration == before.acceleration);
  // Any finite time is accepted by Case 1: before 0 and after the end it rests at its end
  // points, even at the extremes of S.
  PathPoint<S> start, end, lo, hi;
  REQUIRE(c1.evaluate(S(0), start).ok());
  REQUIRE(c1.evaluate(c1.duration(), end).ok());
  REQUIRE(c1.evaluate(-std::numeric_limits<S>::max(), lo).ok());
  REQUIRE(c1.evaluate(std::numeric_limits<S>::max(), hi).ok());
  CHECK(lo.position == start.position);
  CHECK(hi.position == end.position);
  CHECK(lo.velocity.norm() == S(0));
  CHECK(hi.velocity.norm() == S(0));
}

// paper_cases.hpp arc_length / contour_parameter: u and s are reduced to one turn by
// floor(); next to a whole number of turns the rounded remainder can fall just below 0 or
// just above one turn, and is clamped. The result must stay continuous there: s(k 2pi) = k P.
TEST_CASE_TEMPLATE("Case 1: arc_length and contour_parameter are continuous across whole turns", S, float, double) {
  const Case1Ellipse<S> c;
  const S eps = std::numeric_limits<S>::epsilon();
  const S two_pi = S(2) * contour::pi_v<S>;
  const S p = c.perimeter();
  CHECK(c.arc_length(S(0)) == S(0));
  CHECK(c.arc_length(two_pi) == p);  // one turn, reduced to u = 0 of the next
  for (int k = -60; k <= 60; ++k) {
    CAPTURE(k);
    const S turns = static_cast<S>(k);
    const S uk = turns * two_pi, sk = turns * p;
    // Tolerances: turns * P and the reduction each round at |k| P eps; |r_u| <= 0.1 turns
    // a u offset of 8 ulps into at most 0.1 * 8 ulp(u) of arc.
    const S tol_s = S(4) * eps * p * (std::abs(turns) + S(1)) + S(0.8) * eps * std::abs(uk);
    S u_lo = uk, u_hi = uk;
    for (int j = 0; j <= 8; ++j) {
      CAPTURE(j);
      CHECK(std::abs(c.arc_length(u_lo) - sk) <= tol_s);
      CHECK(std::abs(c.arc_length(u_hi) - sk) <= tol_s);
      u_lo = std::nextafter(u_lo, -std::numeric_limits<S>::infinity());
      u_hi = std::nextafter(u_hi, std::numeric_limits<S>::infinity());
    }
    // The inverse next to s = k P: s(u(s)) = s to the Newton tolerance 8 eps P plus the
    // same reductions; u within arc / min |r_u| (0.005) of k 2pi, plus the rounding of k 2pi.
    S s_lo = sk, s_hi = sk;
    for (int j = 0; j <= 8; ++j) {
      CAPTURE(j);
      for (const S s : {s_lo, s_hi}) {
        S u = std::numeric_limits<S>::quiet_NaN();
        REQUIRE(c.contour_parameter(s, u).ok());
        CHECK(std::abs(c.arc_length(u) - s) <= S(8) * eps * p + S(2) * tol_s);
        CHECK(std::abs(u - uk) <= (std::abs(s - sk) + S(8) * eps * p + S(2) * tol_s) / S(0.005) + S(4) * eps * std::abs(uk));
      }
      s_lo = std::nextafter(s_lo, -std::numeric_limits<S>::infinity());
      s_hi = std::nextafter(s_hi, std::numeric_limits<S>::infinity());
    }
  }
}

// paper_cases.hpp: far from the origin, u - floor(u / 2pi) 2pi (and s - floor(s / P) P) is
// the difference of two large numbers, off by up to an ulp of u: it falls below 0 or past
// one turn, and the clamps keep it inside the table. s(u) = (u / 2pi) P + e with
// 0 <= e + (reduced part) <= P, so |s - u P / 2pi| <= P plus the roundoff of the products,
// and likewise |u - s 2pi / P| <= 2pi.
TEST_CASE_TEMPLATE("Case 1: arc_length and contour_parameter far from the origin stay within one turn", S, float,
                   double) {
  const Case1Ellipse<S> c;
  const S eps = std::numeric_limits<S>::epsilon();
  const S two_pi = S(2) * contour::pi_v<S>;
  const S p = c.perimeter();
  // 1e2 .. 1.4e15 (float: .. 1.4e8, where one ulp of u is already 2.5 turns).
  const int top = std::is_same_v<S, float> ? 7 : 15;
  for (int e = 3; e <= top; ++e) {
    for (int m = 1; m <= 99; m += 7) {
      for (const S sign : {S(1), S(-1)}) {
        const S u = sign * S(m) * std::pow(S(10), S(e)) / S(7);
        CAPTURE(u);
        const S s = c.arc_length(u);
        // Roundoff: turns P and the reduction, a few eps of |s|; the reduction's error in u
        // (an ulp of u) moves s by at most 0.1 of it.
        CHECK(std::abs(s - u / two_pi * p) <= p + S(8) * eps * std::abs(u) * (p / two_pi + S(0.1)));
        S back = std::numeric_limits<S>::quiet_NaN();
        REQUIRE(c.contour_parameter(u, back).ok());  // u read as an arc length here
        CHECK(std::abs(back - u / p * two_pi) <= two_pi + S(8) * eps * std::abs(u) * (two_pi / p + S(200)));
      }
    }
  }
}

// paper_cases.hpp contour_parameter at the edges of its arc-length table's panels: the
// chord guess lands on a panel end and the last Newton step may leave the bracket, in
// which case the bracketed iterate is kept.
TEST_CASE_TEMPLATE("Case 1: contour_parameter at and next to every panel edge of the arc-length table", S, float,
                   double) {
  const Case1Ellipse<S> c;
  const S eps = std::numeric_limits<S>::epsilon();
  const S p = c.perimeter();
  const S width = S(2) * contour::pi_v<S> / S(Case1Ellipse<S>::panels);  // exact: panels = 2^9
  for (std::int32_t i = 0; i <= Case1Ellipse<S>::panels; ++i) {
    CAPTURE(i);
    const S ui = S(i) * width;
    const S si = c.arc_length(ui);
    S s_lo = si, s_hi = si;
    for (int j = 0; j <= 4; ++j) {
      CAPTURE(j);
      for (const S s : {s_lo, s_hi}) {
        S u = std::numeric_limits<S>::quiet_NaN();
        REQUIRE(c.contour_parameter(s, u).ok());
        // Newton tolerance 8 eps P, plus the table's and the quadrature's rounding (a few
        // ulps of P): 16 eps P. u moves by arc / |r_u| with |r_u| >= 0.005.
        CHECK(std::abs(c.arc_length(u) - s) <= S(16) * eps * p);
        CHECK(std::abs(u - ui) <= (std::abs(s - si) + S(16) * eps * p) / S(0.005) + S(4) * eps * ui);
      }
      s_lo = std::nextafter(s_lo, -std::numeric_limits<S>::infinity());
      s_hi = std::nextafter(s_hi, std::numeric_limits<S>::infinity());
    }
  }
}

namespace {

// A straight-line "paper case" for sample_reference's error paths: r(t) = (0.5 + 0.1 t,
// 0.2, 0.3), at rest orientation, duration 1 s, with one fault at t = fault_time.
template <typename P>
struct StubCase {
  using scalar = P;
  enum class Fault { none, evaluate_fails, non_finite_position, huge_position, non_unit_orientation };
  Fault fault = Fault::none;
  P fault_time = P(0.75);
  P begin_time = P(0), end_time = P(1);

  [[nodiscard]] P duration() const { return P(1); }
  [[nodiscard]] P metric_begin_time() const { return begin_time; }
  [[nodiscard]] P metric_end_time() const { return end_time; }
  [[nodiscard]] Status evaluate(P t, PathPoint<P>& out) const {
    const bool here = t == fault_time;
    if (here && fault == Fault::evaluate_fails) return Status(StatusCode::search_not_converged, 0);
    out.position = Vec3<P>(P(0.5) + P(0.1) * t, P(0.2), P(0.3));
    out.velocity = Vec3<P>(P(0.1), P(0), P(0));
    out.acceleration = Vec3<P>::Zero();
    if (here && fault == Fault::non_finite_position) out.position.y() = std::numeric_limits<P>::quiet_NaN();
    if (here && fault == Fault::huge_position) out.position.x() = P(1e39);  // finite in double only
    return Status::success();
  }
  [[nodiscard]] Quat<P> orientation(P t) const {
    return fault == Fault::non_unit_orientation && t == fault_time ? Quat<P>(P(2), P(0), P(0), P(0))
                                                                   : Quat<P>::Identity();
  }
};

// A finalized 3-sample reference on a grid of 0.5 s, to see what a refusal leaves.
template <typename S, std::int32_t N>
void prefill(SampledReference<S, N>& ref) {
  REQUIRE(ref.reset(S(0), S(0.5)).ok());
  for (int k = 0; k < 3; ++k) REQUIRE(ref.push_back(Vec3<S>(S(k), S(0), S(0)), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(ref.finalize().ok());
}

}  // namespace

// paper_cases.hpp sample_reference. Rate 4 Hz on the 1 s stub: dt = 1/4, last index
// ceil(4 - 1e-3) = 4, so samples k = 0..4 at t = k/4 (all exact), the fault at k = 3.
TEST_CASE_TEMPLATE("sample_reference: every error path, its index, and what it leaves", S, float, double) {
  using Fault = typename StubCase<S>::Fault;
  auto ref = make_reference<S, 16>();

  SUBCASE("the stub itself samples as derived: 5 samples, all scored") {
    REQUIRE(contour::paper::sample_reference(StubCase<S>{}, S(4), *ref).ok());
    CHECK(ref->size() == 5);
    CHECK(ref->dt() == S(0.25));
    CHECK(ref->metric_begin() == 0);  // ceil(0 - 1e-3) = -0
    CHECK(ref->metric_end() == 5);    // floor(4 + 1e-3) + 1
    CHECK(ref->finalized());
    CHECK(std::abs(ref->sample_position(4).x() - S(0.6)) <= S(4) * std::numeric_limits<S>::epsilon());
  }

  SUBCASE("a sample's error names the sample and leaves the reference empty") {
    const Fault faults[] = {Fault::evaluate_fails, Fault::non_finite_position, Fault::non_unit_orientation};
    const StatusCode codes[] = {StatusCode::search_not_converged, StatusCode::non_finite_input,
                                StatusCode::not_unit_quaternion};
    for (int f = 0; f < 3; ++f) {
      CAPTURE(f);
      prefill(*ref);
      StubCase<S> stub;
      stub.fault = faults[f];
      CHECK(contour::paper::sample_reference(stub, S(4), *ref) == Status(codes[f], 3));
      CHECK(ref->size() == 0);
      CHECK_FALSE(ref->finalized());
      CHECK(ref->dt() == S(0.25));  // emptied on the new grid
    }
    if constexpr (std::is_same_v<S, float>) {
      // A double case into a float reference: the same path, fine, then with a position
      // finite in double but beyond float: push_back's refusal.
      StubCase<double> fine;
      fine.begin_time = -1;  // clamped to the grid as below
      fine.end_time = 3;
      REQUIRE(contour::paper::sample_reference(fine, S(4), *ref).ok());
      CHECK(ref->size() == 5);
      CHECK(ref->metric_begin() == 0);
      CHECK(ref->metric_end() == 5);
      prefill(*ref);
      StubCase<double> stub;
      stub.fault = StubCase<double>::Fault::huge_position;
      CHECK(contour::paper::sample_reference(stub, S(4), *ref) == Status(StatusCode::non_finite_input, 3));
      CHECK(ref->size() == 0);
      CHECK_FALSE(ref->finalized());
    }
  }

  SUBCASE("a metric range outside the grid is clamped to it") {
    // begin ceil(-4 - 1e-3) = -4 -> 0; end floor(12 + 1e-3) + 1 = 13 -> 5.
    StubCase<S> stub;
    stub.begin_time = S(-1);
    stub.end_time = S(3);
    REQUIRE(contour::paper::sample_reference(stub, S(4), *ref).ok());
    CHECK(ref->metric_begin() == 0);
    CHECK(ref->metric_end() == 5);
  }

  SUBCASE("an empty metric range is refused by set_metric_range; the reference is left empty") {
    StubCase<S> stub;
    // begin ceil(8 - 1e-3) = 8 -> clamped to 5 = size: out_of_range naming 5.
    stub.begin_time = S(2);
    stub.end_time = S(3);
    prefill(*ref);
    CHECK(contour::paper::sample_reference(stub, S(4), *ref) == Status(StatusCode::out_of_range, 5));
    CHECK(ref->size() == 0);
    CHECK_FALSE(ref->finalized());
    // begin ceil(2 - 1e-3) = 2, end floor(1.6 + 1e-3) + 1 = 2 <= begin: names the end, 2.
    stub.begin_time = S(0.5);
    stub.end_time = S(0.4);
    prefill(*ref);
    CHECK(contour::paper::sample_reference(stub, S(4), *ref) == Status(StatusCode::out_of_range, 2));
    CHECK(ref->size() == 0);
    // Case 1 at 0.1 Hz: duration 5.28 s, last ceil(0.528 - 1e-3) = 1 (2 samples, t = 0, 10);
    // begin ceil(0.13 - 1e-3) = 1, end floor(0.398 + 1e-3) + 1 = 1: no sample in the loop.
    prefill(*ref);
    CHECK(contour::paper::sample_reference(Case1Ellipse<S>{}, S(0.1), *ref) == Status(StatusCode::out_of_range, 1));
    CHECK(ref->size() == 0);
    CHECK_FALSE(ref->finalized());
  }

  SUBCASE("a single sample is refused by finalize (empty_input, 1); the reference is left empty") {
    // Case 2 at 1e-4 Hz: last ceil(2e-4 - 1e-3) = -0, one sample; metric [0, 1) is valid.
    prefill(*ref);
    CHECK(contour::paper::sample_reference(Case2Astroid<S>{}, S(1e-4), *ref) == Status(StatusCode::empty_input, 1));
    CHECK(ref->size() == 0);
    CHECK_FALSE(ref->finalized());
    CHECK(ref->dt() == S(1) / S(1e-4));  // emptied on the grid dt = 1 / rate
  }

  SUBCASE("a rate whose grid step overflows, or whose sample count does, leaves the reference untouched") {
    prefill(*ref);
    const Snapshot<S, 16> before(*ref);
    // Positive and finite, but dt = 1 / denorm_min is not finite: reset's invalid_argument.
    CHECK(contour::paper::sample_reference(Case2Astroid<S>{}, std::numeric_limits<S>::denorm_min(), *ref) ==
          Status(StatusCode::invalid_argument));
    CHECK(before.same_as(*ref));
    // duration * L/2 is not finite (Case 1 lasts 5.28 s): more samples than any capacity.
    CHECK(contour::paper::sample_reference(Case1Ellipse<S>{}, S(0.5) * std::numeric_limits<S>::max(), *ref) ==
          Status(StatusCode::capacity_exceeded, 16));
    CHECK(contour::paper::sample_reference(Case2Astroid<S>{}, -std::numeric_limits<S>::infinity(), *ref) ==
          Status(StatusCode::invalid_argument));
    CHECK(before.same_as(*ref));
  }
}

// Four defects these tests found, each fixed in the library and pinned here:
// 1. finalize() took the implicit metric range [0, size) at its first finalize and kept
//    it when samples were appended after it (2 of 5 samples scored);
// 2. set_position() added origin and anchor in S before converting to the caller's
//    precision, so a float reference fed double positions lost ~3e-8 m where push_back
//    keeps ~6e-10 m: it must now store what push_back stores, bit for bit;
// 3. Case1Ellipse::contour_parameter(1e308) returned ok with u = inf;
// 4. Case2Astroid::evaluate(1.7e308) returned ok with a NaN position.
TEST_CASE_TEMPLATE("fixed: the implicit metric range follows the samples finalized", S, float, double) {
  auto ref = make_reference<S, 8>();
  fill<S, 8, 2>(*ref, S(1), {S(0), S(1)}, {S(1), S(1)});
  REQUIRE(ref->finalize().ok());
  CHECK(ref->metric_end() == 2);
  for (int k = 2; k < 5; ++k) REQUIRE(ref->push_back(x_only(S(k)), x_only(S(1)), Quat<S>::Identity()).ok());
  REQUIRE(ref->finalize().ok());
  CHECK(ref->metric_begin() == 0);
  CHECK(ref->metric_end() == 5);
  // A range the caller set stays as set.
  REQUIRE(ref->set_metric_range(1, 3).ok());
  REQUIRE(ref->push_back(x_only(S(5)), x_only(S(1)), Quat<S>::Identity()).ok());
  REQUIRE(ref->finalize().ok());
  CHECK(ref->metric_begin() == 1);
  CHECK(ref->metric_end() == 3);
  // reset() forgets it.
  fill<S, 8, 2>(*ref, S(1), {S(0), S(1)}, {S(1), S(1)});
  REQUIRE(ref->finalize().ok());
  CHECK(ref->metric_begin() == 0);
  CHECK(ref->metric_end() == 2);
}

TEST_CASE("fixed: set_position stores what push_back stores (double positions, float reference)") {
  // Positions near 0.6 m, two blocks, varied in the last digits a float cannot hold.
  constexpr std::int32_t n = 20;
  auto pushed = make_reference<float, n>();
  auto set = make_reference<float, n>();
  REQUIRE(pushed->reset(0.0f, 1e-3f).ok());
  REQUIRE(set->reset(0.0f, 1e-3f).ok());
  const auto position = [](int k) {
    return Eigen::Vector3d(0.6 + 1.234567891e-4 * k, -0.3 + 7.654321e-5 * k, 0.45 + 3.3333333e-6 * k * k);
  };
  for (int k = 0; k < n; ++k) {
    REQUIRE(pushed->push_back(position(k), Vec3<float>::Zero(), Quat<float>::Identity()).ok());
    // The same grid, the same origin and anchors (sample 0 and 16 positions), other
    // positions elsewhere that set_position then overwrites.
    const Eigen::Vector3d first = k % 16 == 0 ? position(k) : Eigen::Vector3d(position(k) + Eigen::Vector3d::Constant(1e-3));
    REQUIRE(set->push_back(first, Vec3<float>::Zero(), Quat<float>::Identity()).ok());
  }
  for (int k = 0; k < n; ++k) REQUIRE(set->set_position(k, position(k)).ok());
  for (int k = 0; k < n; ++k) {
    CAPTURE(k);
    CHECK(set->relative_sample_position(k) == pushed->relative_sample_position(k));
  }
  // And what it keeps: within 2e-9 m of the double position (push_back's precision:
  // the float offset from the block anchor, |offset| < 3e-3 m, ulp 2.3e-10 m).
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d back = set->origin().cast<double>() + set->relative_sample_position(k).cast<double>();
    CAPTURE(k);
    CHECK((back - position(k)).norm() < 2e-9);
  }
}

TEST_CASE_TEMPLATE("fixed: a parameter or time so large that u is not finite is out_of_range", S, float, double) {
  const Case1Ellipse<S> c1;
  S u = S(7);
  const S big = std::numeric_limits<S>::max();
  CHECK(c1.contour_parameter(big, u) == Status(StatusCode::out_of_range, 0));
  CHECK(c1.contour_parameter(-big, u) == Status(StatusCode::out_of_range, 0));
  CHECK(u == S(7));
  // Still fine a million turns out: u = 1e6 2 pi + u(s - 1e6 P), s reduced exactly.
  REQUIRE(c1.contour_parameter(S(1e3) * c1.perimeter(), u).ok());
  CHECK(std::isfinite(u));
  PathPoint<S> out, before;
  out.position = Vec3<S>(S(1), S(2), S(3));
  before = out;
  CHECK(Case2Astroid<S>::evaluate(big, out) == Status(StatusCode::out_of_range, 0));
  CHECK(Case2Astroid<S>::evaluate(-big, out) == Status(StatusCode::out_of_range, 0));
  CHECK(out.position == before.position);
  // pi t finite: a position on the astroid (|x - 0.5| <= 0.05), whatever t.
  REQUIRE(Case2Astroid<S>::evaluate(big / S(4), out).ok());
  CHECK(std::abs(out.position.x() - S(0.5)) <= S(0.05) * (S(1) + S(1e-6)));
}

// 5. GCC 12.2 at -O2 (x86-64) folded P(S(x)) to x in two lanes of push_back's 3-vector
//    origin and anchor splits, so a float reference dropped the part of its first
//    position a float cannot hold (2.4e-8 m of 0.6 m): the two previous lines of
//    defence (the set_position test above, 2e-9 m) could not see it at anchors.
//    split_to (types.hpp) now splits by Veltkamp's method. Expected: hi + lo == x exactly
//    in double, hi a float within half an ulp of x; and at a block's anchor sample the
//    stored origin + offset gives back the double position to 1e-14 m (the float offset
//    of a residual below 3e-8 m: its own ulp is < 4e-15 m).
TEST_CASE("fixed: push_back keeps a double position's digits at the origin and every anchor") {
  contour::test::Rng rng(5);
  INFO("seed " << rng.seed_value() << " stream 5");
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d x(rng.uniform(-2.0, 2.0), rng.uniform(-1e-3, 1e-3), rng.uniform(1e3, 1e4));
    Vec3<float> hi;
    Eigen::Vector3d lo;
    contour::split_to(x, hi, lo);
    for (int i = 0; i < 3; ++i) {
      CAPTURE(trial);
      CAPTURE(x[i]);
      CHECK(static_cast<double>(hi[i]) + lo[i] == x[i]);
      const float nearest = static_cast<float>(x[i]);
      const float magnitude = std::abs(nearest);
      const double half_ulp = 0.5 * static_cast<double>(std::nextafter(magnitude, INFINITY) - magnitude);
      CHECK(std::abs(static_cast<double>(hi[i]) - x[i]) <= half_ulp);
    }
  }
  constexpr std::int32_t n = 40;  // anchors at samples 0, 16 and 32
  auto ref = make_reference<float, n>();
  REQUIRE(ref->reset(0.0f, 1e-3f).ok());
  const auto position = [](int k) {
    return Eigen::Vector3d(0.6 + 1.234567891e-4 * k, -0.3 + 7.654321e-5 * k, 0.45 + 3.3333333e-6 * k * k);
  };
  for (int k = 0; k < n; ++k) REQUIRE(ref->push_back(position(k), Vec3<float>::Zero(), Quat<float>::Identity()).ok());
  for (const int k : {0, 16, 32}) {
    CAPTURE(k);
    const contour::HermiteSegment<float> h = ref->segment(k);  // anchor and start: the stored offset
    const Eigen::Vector3d back =
        ref->origin().cast<double>() + h.anchor.cast<double>() + h.start.cast<double>();
    CHECK((back - position(k)).norm() <= 1e-14);
  }
}
