// SampledReference (lib/include/contour/reference.hpp) built from the analytic paper
// cases: accuracy of its cubic Hermite interpolant against the exact curve, compared
// with plain linear interpolation of the same samples (the paper's choice, Sec. III-B);
// the C2 spline velocities of fit_velocities(); and its handling of bad input.
//
// The truth is always the double-precision analytic case (paper_cases.hpp, validated by
// finite differences and chord sums in test_paper_cases.cpp), evaluated at the exact
// double time of each interpolation point; deviations are time-synchronous
// |interpolant(t) - r_p(t)|, an upper bound of the distance to the curve.
#include "contour/contour_error.hpp"
#include "contour/paper_cases.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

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
using Vec3d = Eigen::Vector3d;

constexpr std::int32_t big = 27000;  // Case 1 with lead-in and lead-out at 5 kHz: 26400

template <typename S, std::int32_t N>
std::unique_ptr<SampledReference<S, N>> make_reference() {
  return std::make_unique<SampledReference<S, N>>();
}

template <typename Case>
PathPoint<double> truth(const Case& c, double t) {
  PathPoint<double> p;
  REQUIRE(c.evaluate(t, p).ok());
  return p;
}

struct Deviation {
  double cubic = 0, linear = 0;
};

// Worst deviation over segments [first, last) at tau = j/8, j = 1..7 (both
// interpolants err most mid-segment), of the reference's Hermite interpolant and of
// linear interpolation of the same samples, from the double-precision truth.
template <typename S, std::int32_t N, typename Truth>
Deviation deviation(const SampledReference<S, N>& ref, const Truth& exact, std::int32_t first, std::int32_t last) {
  Deviation d;
  const double t0 = static_cast<double>(ref.t0()), dt = static_cast<double>(ref.dt());
  // Positions relative to the reference's origin, added in double: the figures are
  // those of the interpolant, not of rounding a base-frame position to S.
  const Vec3d origin = ref.origin().template cast<double>();
  for (std::int32_t k = first; k < last; ++k) {
    for (int j = 1; j < 8; ++j) {
      const S tau = static_cast<S>(j) / S(8);
      const Vec3d r = truth(exact, t0 + (k + static_cast<double>(tau)) * dt).position;
      const Vec3d cubic = origin + ref.relative_position(GridPoint<S>{k, tau}).template cast<double>();
      const Vec3d linear =
          origin + ((S(1) - tau) * ref.relative_sample_position(k) + tau * ref.relative_sample_position(k + 1))
                       .template cast<double>();
      d.cubic = std::max(d.cubic, (cubic - r).norm());
      d.linear = std::max(d.linear, (linear - r).norm());
    }
  }
  return d;
}

std::string type_name(float) { return "float"; }
std::string type_name(double) { return "double"; }

}  // namespace

TEST_CASE_TEMPLATE("Interpolation of the sampled paper cases: cubic Hermite vs linear at 1 and 5 kHz", S, float,
                   double) {
  auto ref = make_reference<S, big>();
  const Case1Ellipse<S> c1;
  const Case1Ellipse<double> exact1;
  // Bounds, double: the Hermite error h^4 |r^(4)| / 384 with |r^(4)| <= 1.3e8 m/s^4 at the
  // 0.25 mm ends (measured in test_paper_cases): 3.4e-7 m at 1 kHz, 5.4e-10 m at 5 kHz;
  // float adds the rounding of positions near 0.65 m and of the sample times (~1e-7 m).
  const bool is_double = std::is_same_v<S, double>;
  for (const double rate : {1000.0, 5000.0}) {
    CAPTURE(rate);
    REQUIRE(contour::paper::sample_reference(c1, static_cast<S>(rate), *ref).ok());
    const Deviation loop = deviation(*ref, exact1, ref->metric_begin(), ref->metric_end() - 1);
    const Deviation whole = deviation(*ref, exact1, 0, ref->segments());
    MESSAGE(type_name(S{}), " Case 1 at ", rate, " Hz, scored loop: cubic ", loop.cubic, " m, linear ", loop.linear,
            " m; whole path with lead-in/out: cubic ", whole.cubic, " m, linear ", whole.linear, " m");
    const double bound = rate == 1000.0 ? 5e-7 : (is_double ? 1e-9 : 2e-7);
    CHECK(loop.cubic <= bound);
    CHECK(whole.cubic <= bound);
    // The trade-off: linear is far worse (in float at 5 kHz both sit near the rounding).
    if (is_double || rate == 1000.0) CHECK(loop.cubic * 10 <= loop.linear);
  }
  if constexpr (!std::is_same_v<S, double>) {
    // A float reference sampled from the double case keeps the positions' digits
    // (offsets from its origin): the interpolant, not the rounding, then dominates.
    for (const double rate : {1000.0, 5000.0}) {
      CAPTURE(rate);
      REQUIRE(contour::paper::sample_reference(exact1, static_cast<S>(rate), *ref).ok());
      const Deviation loop = deviation(*ref, exact1, ref->metric_begin(), ref->metric_end() - 1);
      MESSAGE("float from the double case, Case 1 at ", rate, " Hz, scored loop: cubic ", loop.cubic, " m, linear ",
              loop.linear, " m");
      CHECK(loop.cubic <= (rate == 1000.0 ? 5e-7 : 5e-8));
    }
  }
  const Case2Astroid<double> exact2;
  for (const double rate : {1000.0, 5000.0}) {
    CAPTURE(rate);
    REQUIRE(contour::paper::sample_reference(Case2Astroid<S>{}, static_cast<S>(rate), *ref).ok());
    const Deviation whole = deviation(*ref, exact2, 0, ref->segments());
    MESSAGE(type_name(S{}), " Case 2 at ", rate, " Hz: cubic ", whole.cubic, " m, linear ", whole.linear, " m");
    // |r^(4)| <= pi^4 |(1.05, 1.05, 0.64)| = 157 m/s^4 (the u-derivative bounds of eq. 30):
    // h^4 * 157 / 384 = 4.1e-13 m at 1 kHz; at 5 kHz 6.5e-16 m, under the rounding.
    CHECK(whole.cubic <= (is_double ? (rate == 1000.0 ? 1e-12 : 1e-14) : 1e-7));
  }
}

namespace {

// max |r_p^(5)| along a case by a central third difference of the exact r_p'' (step and
// grid 20 us, fine enough for the 1.7 ms ends of Case 1): the constant of the spline's
// O(h^4) slope error.
template <typename Case>
double max_fifth_derivative(const Case& c, double t_begin, double t_end) {
  const double h = 2e-5;
  double worst = 0;
  for (double t = t_begin; t <= t_end; t += 2e-5) {
    const auto a = [&](double s) { return truth(c, s).acceleration; };
    worst = std::max(worst, ((a(t + 2 * h) - 2 * a(t + h) + 2 * a(t - h) - a(t - 2 * h)) / (2 * h * h * h)).norm());
  }
  return worst;
}

}  // namespace

TEST_CASE_TEMPLATE("fit_velocities recovers r_p' from positions only to O(h^4)", S, float, double) {
  auto exact_ref = make_reference<S, big>();
  auto fitted = make_reference<S, big>();
  const Case1Ellipse<double> exact1;
  const Case2Astroid<double> exact2;
  const double m5[2] = {max_fifth_derivative(exact1, 0, exact1.duration()), max_fifth_derivative(exact2, 0, 2)};
  MESSAGE("max |r_p^(5)|: Case 1 ", m5[0], " m/s^5, Case 2 ", m5[1], " m/s^5");
  for (int which = 0; which < 2; ++which) {
    for (const double rate : {1000.0, 5000.0}) {
      CAPTURE(which);
      CAPTURE(rate);
      const Status built = which == 0
                               ? contour::paper::sample_reference(Case1Ellipse<S>{}, static_cast<S>(rate), *exact_ref)
                               : contour::paper::sample_reference(Case2Astroid<S>{}, static_cast<S>(rate), *exact_ref);
      REQUIRE(built.ok());
      const std::int32_t n = exact_ref->size();
      REQUIRE(fitted->reset(exact_ref->t0(), exact_ref->dt()).ok());
      for (std::int32_t k = 0; k < n; ++k) {
        const Vec3d position = exact_ref->origin().template cast<double>() +
                               exact_ref->relative_sample_position(k).template cast<double>();
        REQUIRE(fitted->push_back(position, Vec3<S>::Zero(), exact_ref->sample_orientation(k)).ok());
      }
      REQUIRE(fitted->fit_velocities().ok());
      REQUIRE(fitted->finalize().ok());
      // Interior: the one-sided O(h^3) end slopes' error decays by 2 - sqrt3 a sample.
      const std::int32_t skip = 30;
      double worst_v = 0;
      for (std::int32_t k = skip; k < n - skip; ++k) {
        const double t = static_cast<double>(fitted->t0()) + k * static_cast<double>(fitted->dt());
        const Vec3d v = which == 0 ? truth(exact1, t).velocity : truth(exact2, t).velocity;
        worst_v = std::max(worst_v, (fitted->sample_velocity(k).template cast<double>() - v).norm());
      }
      const double h = 1 / rate;
      // Slope error of the C2 spline -h^4 r^(5) / 180 (local truncation of the
      // [1 4 1] system), times 4 for r^(5) varying within a few samples at the 0.25 mm
      // ends; float adds position rounding 6e-8 m * 3 / h.
      const double tol_v = 4 * std::pow(h, 4) * m5[which] / 180 +
                           (std::is_same_v<S, double> ? 1e-12 : 3 * 1e-7 / h);
      const Deviation d_exact = which == 0 ? deviation(*exact_ref, exact1, skip, n - 1 - skip)
                                           : deviation(*exact_ref, exact2, skip, n - 1 - skip);
      const Deviation d_fit = which == 0 ? deviation(*fitted, exact1, skip, n - 1 - skip)
                                         : deviation(*fitted, exact2, skip, n - 1 - skip);
      // Slope errors e0, e1 move the Hermite curve by h (e0 tau (1 - tau)^2 - e1 tau^2 (1 - tau)),
      // at most h max|e| tau (1 - tau) <= h max|e| / 4; float adds the rounding of the sum.
      const double tol_p = d_exact.cubic + 0.25 * h * worst_v * 1.01 + (std::is_same_v<S, double> ? 1e-15 : 2e-8);
      // And in absolute terms (measured 7.6e-7 / 5.8e-10 m for Case 1 in double).
      const double limit = which == 0 ? (rate == 1000.0 ? 1e-6 : (std::is_same_v<S, double> ? 1e-9 : 2e-7))
                                      : (std::is_same_v<S, double> ? 1e-12 : 1e-7);
      MESSAGE(type_name(S{}), " Case ", which + 1, " at ", rate, " Hz: fitted velocity error ", worst_v,
              " m/s (tolerance ", tol_v, "); interpolant with fitted velocities ", d_fit.cubic,
              " m (exact velocities ", d_exact.cubic, " m, bound ", tol_p, ")");
      CHECK(worst_v <= tol_v);
      CHECK(d_fit.cubic <= tol_p);
      CHECK(d_fit.cubic <= limit);
    }
  }
}

namespace {

// A small reference with canaries on both sides, to see that nothing is written
// outside it.
template <typename S>
struct Guarded {
  std::array<unsigned char, 64> before{};
  SampledReference<S, 8> ref;
  std::array<unsigned char, 64> after{};
  Guarded() {
    before.fill(0xA5);
    after.fill(0x5A);
  }
  [[nodiscard]] bool canaries_intact() const {
    return std::all_of(before.begin(), before.end(), [](unsigned char c) { return c == 0xA5; }) &&
           std::all_of(after.begin(), after.end(), [](unsigned char c) { return c == 0x5A; });
  }
};

template <typename S>
Vec3<S> sample_position(int k) {
  return Vec3<S>(S(0.5) + S(0.01) * static_cast<S>(k), S(0.1), S(0.2));
}

// The first `count` samples still hold what was pushed.
template <typename S>
bool samples_intact(const SampledReference<S, 8>& ref, int count) {
  for (int k = 0; k < count; ++k) {
    if (ref.sample_position(k) != sample_position<S>(k) || ref.sample_velocity(k) != Vec3<S>::Zero()) return false;
  }
  return true;
}

}  // namespace

TEST_CASE_TEMPLATE("SampledReference rejects bad input with the right code and index", S, float, double) {
  auto g = std::make_unique<Guarded<S>>();
  SampledReference<S, 8>& ref = g->ref;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const Quat<S> unit = Quat<S>::Identity();

  SUBCASE("reset: dt <= 0 or not finite, t0 not finite") {
    for (const S dt : {S(0), S(-1e-3), nan, inf, -inf}) {
      CHECK(ref.reset(S(0), dt) == Status(StatusCode::invalid_argument));
    }
    CHECK(ref.reset(nan, S(1e-3)) == Status(StatusCode::invalid_argument));
    CHECK(ref.reset(inf, S(1e-3)) == Status(StatusCode::invalid_argument));
    CHECK_FALSE(ref.finalized());
    CHECK(ref.dt() == S(1));  // the grid of a failed reset is not taken
  }

  REQUIRE(ref.reset(S(0), S(1e-3)).ok());
  for (int k = 0; k < 3; ++k) REQUIRE(ref.push_back(sample_position<S>(k), Vec3<S>::Zero(), unit).ok());

  SUBCASE("push_back: NaN or infinite position, velocity or quaternion") {
    const Vec3<S> p = sample_position<S>(3);
    CHECK(ref.push_back(Vec3<S>(nan, S(0), S(0)), Vec3<S>::Zero(), unit) == Status(StatusCode::non_finite_input, 3));
    CHECK(ref.push_back(Vec3<S>(S(0), S(0), inf), Vec3<S>::Zero(), unit) == Status(StatusCode::non_finite_input, 3));
    CHECK(ref.push_back(p, Vec3<S>(S(0), -inf, S(0)), unit) == Status(StatusCode::non_finite_input, 3));
    CHECK(ref.push_back(p, Vec3<S>::Zero(), Quat<S>(nan, S(0), S(0), S(0))) ==
          Status(StatusCode::non_finite_input, 3));
    CHECK(ref.size() == 3);
    CHECK(samples_intact(ref, 3));
  }

  SUBCASE("push_back: quaternion not unit within unit_quaternion_tolerance") {
    const S tol = contour::unit_quaternion_tolerance<S>();
    const Vec3<S> p = sample_position<S>(3);
    CHECK(ref.push_back(p, Vec3<S>::Zero(), Quat<S>(S(1) + S(4) * tol, S(0), S(0), S(0))) ==
          Status(StatusCode::not_unit_quaternion, 3));
    CHECK(ref.push_back(p, Vec3<S>::Zero(), Quat<S>(S(0.5), S(0.5), S(0.5), S(0))) ==
          Status(StatusCode::not_unit_quaternion, 3));
    CHECK(ref.push_back(p, Vec3<S>::Zero(), Quat<S>(S(0), S(0), S(0), S(0))) ==
          Status(StatusCode::not_unit_quaternion, 3));
    CHECK(ref.size() == 3);
    CHECK(samples_intact(ref, 3));
    // Within the tolerance it is accepted and stored normalized.
    REQUIRE(ref.push_back(p, Vec3<S>::Zero(), Quat<S>(S(1) + S(0.5) * tol, S(0), S(0), S(0))).ok());
    CHECK(std::abs(ref.sample_orientation(3).norm() - S(1)) <= S(2) * std::numeric_limits<S>::epsilon());
  }

  SUBCASE("push_back beyond the capacity") {
    for (int k = 3; k < 8; ++k) REQUIRE(ref.push_back(sample_position<S>(k), Vec3<S>::Zero(), unit).ok());
    for (int extra = 0; extra < 3; ++extra) {
      CHECK(ref.push_back(sample_position<S>(8), Vec3<S>::Zero(), unit) == Status(StatusCode::capacity_exceeded, 8));
    }
    CHECK(ref.size() == 8);
    CHECK(samples_intact(ref, 8));
    CHECK(g->canaries_intact());
    REQUIRE(ref.finalize().ok());  // still a valid reference of 8 samples
  }

  SUBCASE("finalize and fit_velocities with fewer than two samples") {
    REQUIRE(ref.reset(S(0), S(1e-3)).ok());
    CHECK(ref.finalize() == Status(StatusCode::empty_input, 0));
    CHECK(ref.fit_velocities() == Status(StatusCode::empty_input, 0));
    REQUIRE(ref.push_back(sample_position<S>(0), Vec3<S>::Zero(), unit).ok());
    CHECK(ref.finalize() == Status(StatusCode::empty_input, 1));
    CHECK(ref.fit_velocities() == Status(StatusCode::empty_input, 1));
    CHECK_FALSE(ref.finalized());
    CHECK(ref.size() == 1);
  }

  SUBCASE("set_metric_range out of range") {
    REQUIRE(ref.set_metric_range(1, 2).ok());
    CHECK(ref.set_metric_range(-1, 2) == Status(StatusCode::out_of_range, -1));
    CHECK(ref.set_metric_range(3, 3).code() == StatusCode::out_of_range);
    CHECK(ref.set_metric_range(2, 1).code() == StatusCode::out_of_range);
    CHECK(ref.set_metric_range(0, 4).code() == StatusCode::out_of_range);
    CHECK(ref.metric_begin() == 1);  // the range set before is kept
    CHECK(ref.metric_end() == 2);
  }

  SUBCASE("set_position out of range or not finite") {
    CHECK(ref.set_position(3, sample_position<S>(3)) == Status(StatusCode::out_of_range, 3));
    CHECK(ref.set_position(-1, sample_position<S>(3)) == Status(StatusCode::out_of_range, -1));
    CHECK(ref.set_position(1, Vec3<S>(S(0), nan, S(0))) == Status(StatusCode::non_finite_input, 1));
    CHECK(samples_intact(ref, 3));
  }
  CHECK(g->canaries_intact());
}

// A failed reset() leaves the samples in place, set_metric_range() names the bad end,
// and a finite double position whose offset overflows a float reference is rejected.
TEST_CASE_TEMPLATE("SampledReference: failed reset / set_metric_range change nothing and name the bad element",
                   S, float, double) {
  auto ref = make_reference<S, 8>();
  REQUIRE(ref->reset(S(0), S(1e-3)).ok());
  for (int k = 0; k < 3; ++k) REQUIRE(ref->push_back(sample_position<S>(k), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(ref->finalize().ok());
  CHECK(ref->reset(S(0), S(-1)) == Status(StatusCode::invalid_argument));
  CHECK(ref->size() == 3);
  CHECK(ref->finalized());
  CHECK(ref->set_metric_range(0, 4) == Status(StatusCode::out_of_range, 4));
  CHECK(ref->set_metric_range(2, 1) == Status(StatusCode::out_of_range, 1));
  if constexpr (std::is_same_v<S, float>) {
    // A double position that is finite but whose offset from the origin overflows float.
    CHECK(ref->push_back(Eigen::Vector3d(1e39, 0, 0), Vec3<S>::Zero(), Quat<S>::Identity()) ==
          Status(StatusCode::non_finite_input, 3));
    CHECK(ref->size() == 3);
    CHECK(ref->set_position(1, Eigen::Vector3d(0, -1e39, 0)) == Status(StatusCode::non_finite_input, 1));
    CHECK(samples_intact(*ref, 3));
  }
}

// The search bounds finalize() builds for the contouring-error safeguard
// (contour_error.hpp): every block's and super-block's sphere holds every point of its
// segments, and speed_min <= |dr/dtau| and |d2r/dtau2| <= accel_max hold on them. Checked
// on 33 points a segment of both paper cases at 1 and 5 kHz, against the polynomial the
// search itself evaluates. A super-block sphere must also hold its blocks' spheres.
TEST_CASE_TEMPLATE("Block and super-block bounds hold the reference's points, speeds and accelerations", S, float,
                   double) {
  const auto ref = std::make_unique<SampledReference<S, big>>();
  for (int which = 0; which < 2; ++which) {
    for (const double rate : {1000.0, 5000.0}) {
      CAPTURE(which);
      CAPTURE(rate);
      REQUIRE((which == 0 ? contour::paper::sample_reference(Case1Ellipse<S>{}, static_cast<S>(rate), *ref)
                          : contour::paper::sample_reference(Case2Astroid<S>{}, static_cast<S>(rate), *ref))
                  .ok());
      // Roundoff of evaluating the polynomial in S, relative to the extent and to the speeds.
      const S slack = S(8) * std::numeric_limits<S>::epsilon();
      double worst_sphere = -1e300, worst_speed = -1e300, worst_accel = -1e300, worst_box = -1e300;
      S worst_on_box2 = S(0);
      std::int32_t boxes_apart = 0;
      std::int32_t convex_blocks = 0;
      for (std::int32_t b = 0; b < ref->blocks(); ++b) {
        const contour::BlockBound<S>& bb = ref->block_bound(b);
        const contour::BlockBound<S>& sb = ref->super_block_bound(b / contour::reference_super_block_blocks);
        CHECK((bb.centre - sb.centre).norm() + bb.radius <= sb.radius * (S(1) + slack) + slack);
        CHECK(sb.speed_min <= bb.speed_min);
        CHECK(sb.accel_max >= bb.accel_max);
        if (bb.speed_min > S(0)) ++convex_blocks;
        const std::int32_t first = b * contour::reference_block_size;
        const std::int32_t last = std::min(ref->segments(), first + contour::reference_block_size);
        for (std::int32_t k = first; k < last; ++k) {
          const contour::HermiteSegment<S> h = ref->segment(k);
          // The segment's box distance is a lower bound on the distance to any of its
          // points: from a point 0.2 mm off its middle in a direction that turns with
          // k, and from one of its own points (box distance 0 up to roundoff).
          const S mid = S(0.5);
          const Vec3<S> off = S(2e-4) * Vec3<S>(std::cos(S(k)), std::sin(S(k)), S(0.5)).normalized();
          const Vec3<S> x = h.anchor + (h.start + mid * (h.a + mid * (h.b + mid * h.c))) + off;
          const S box2 = ref->segment_box_distance2(k, x);
          if (box2 > S(0)) ++boxes_apart;
          const S q = S(0.25);
          const Vec3<S> on = h.anchor + (h.start + q * (h.a + q * (h.b + q * h.c)));
          worst_on_box2 = std::max(worst_on_box2, ref->segment_box_distance2(k, on));
          for (int i = 0; i <= 32; ++i) {
            const S tau = S(i) / S(32);
            const Vec3<S> r = h.anchor + (h.start + tau * (h.a + tau * (h.b + tau * h.c)));
            const Vec3<S> r1 = h.a + tau * (S(2) * h.b + S(3) * tau * h.c);
            const Vec3<S> r2 = S(2) * h.b + S(6) * tau * h.c;
            const S scale = r.norm() + S(1e-3);
            worst_sphere = std::max(worst_sphere, double((r - bb.centre).norm() - bb.radius) / double(scale));
            worst_box = std::max(worst_box, (double(std::sqrt(box2)) - double((r - x).norm())) / double(scale));
            worst_speed = std::max(worst_speed, double(bb.speed_min - r1.norm()) / double(r1.norm() + S(1e-30)));
            worst_accel = std::max(worst_accel, double(r2.norm() - bb.accel_max) / double(bb.accel_max + S(1e-30)));
          }
        }
      }
      MESSAGE(which, " at ", rate, " Hz: ", ref->blocks(), " blocks, ", convex_blocks,
              " with a positive speed bound; worst (|r - c| - R)/|r| = ", worst_sphere,
              ", (speed_min - |r'|)/|r'| = ", worst_speed, ", (|r''| - accel_max)/accel_max = ", worst_accel,
              ", box distance above the true one by (relative to |r|) at most ", worst_box);
      CHECK(worst_sphere <= double(slack));
      CHECK(worst_box <= double(slack));
      CHECK(worst_on_box2 == S(0));
      // Nor is the box's: 0.2 mm off a segment at most 0.15 mm long is outside its box.
      CHECK(boxes_apart == ref->segments());
      CHECK(worst_speed <= double(slack));
      CHECK(worst_accel <= double(slack));
      // The bounds are not vacuous: away from the astroid's cusps nearly every block has a speed bound.
      CHECK(convex_blocks >= ref->blocks() * 9 / 10);
    }
  }
}

// --- ReferenceView over caller-owned storage (ReferenceView::attach) --------------------

namespace {

using contour::BlockBound;
using contour::ReferenceSample;
using contour::ReferenceStorage;
using contour::ReferenceView;

// A copy of a finalized reference's tables that a test may spoil, and its description
// (which points into the copy: movable, since a vector's move keeps its buffer, but not
// copyable).
template <typename S>
struct Tables {
  std::vector<ReferenceSample<S>> samples;
  std::vector<Vec3<S>> anchors;
  std::vector<BlockBound<S>> bounds, super_bounds;
  ReferenceStorage<S> storage;

  explicit Tables(const ReferenceView<S>& ref) : storage(ref.storage()) {
    const std::int32_t n = ref.size();
    samples.assign(storage.samples, storage.samples + n);
    anchors.assign(storage.anchors, storage.anchors + contour::reference_anchor_count(n));
    bounds.assign(storage.bounds, storage.bounds + contour::reference_block_count(n));
    super_bounds.assign(storage.super_bounds, storage.super_bounds + contour::reference_super_block_count(n));
    storage.samples = samples.data();
    storage.anchors = anchors.data();
    storage.bounds = bounds.data();
    storage.super_bounds = super_bounds.data();
  }
  Tables(const Tables&) = delete;
  Tables& operator=(const Tables&) = delete;
  Tables(Tables&&) = default;
  Tables& operator=(Tables&&) = default;
  ~Tables() = default;
};

// A helix of radius 5 cm, one turn a second and 1 cm a second of rise, turning about z
// with the angle of its phase: 600 samples at 1 kHz, 38 blocks, 3 super-blocks.
template <typename S, std::int32_t N>
void helix(SampledReference<S, N>& ref, std::int32_t n) {
  REQUIRE(ref.reset(S(0), S(1e-3)).ok());
  const double w = 2.0 * 3.14159265358979323846;
  for (std::int32_t k = 0; k < n; ++k) {
    const double t = 1e-3 * k;
    const Vec3d p(0.5 + 0.05 * std::cos(w * t), 0.05 * std::sin(w * t), 0.4 + 0.01 * t);
    const Vec3d v(-0.05 * w * std::sin(w * t), 0.05 * w * std::cos(w * t), 0.01);
    const Quat<S> q(Eigen::AngleAxis<S>(static_cast<S>(w * t), Vec3<S>::UnitZ()));
    REQUIRE(ref.push_back(p, v.cast<S>(), q).ok());
  }
  REQUIRE(ref.set_metric_range(50, 550).ok());
  REQUIRE(ref.finalize().ok());
}

// Bounds on the speed scale of compute_block_bound() over segments [first, last): the
// scale is the largest |dt v_k| + |dt v_k+1| + |r''| of a segment, so it is at least
// the largest |dt v_k| + |dt v_k+1| (`low`) and at most twice the largest |dt v_k| plus
// the acceleration bound (`high`), to roundoff.
template <typename S>
struct SpeedScale {
  S low = S(0), high = S(0);
};
template <typename S>
SpeedScale<S> speed_scale(const ReferenceView<S>& ref, std::int32_t first, std::int32_t last, S accel_max) {
  SpeedScale<S> s;
  S top = S(0);
  for (std::int32_t k = first; k < last; ++k) {
    const S m0 = (ref.dt() * ref.sample_velocity(k)).norm(), m1 = (ref.dt() * ref.sample_velocity(k + 1)).norm();
    s.low = std::max(s.low, m0 + m1);
    top = std::max({top, m0, m1});
  }
  s.high = S(2) * top + accel_max;
  return s;
}

// Empty, and on the default grid: nothing of a refused storage is left behind.
template <typename S>
bool empty_view(const ReferenceView<S>& v) {
  return !v.finalized() && !v.closed() && v.size() == 0 && v.capacity() == 0 && v.segments() == 0 &&
         v.blocks() == 0 && v.super_blocks() == 0 && v.storage().samples == nullptr && v.t0() == S(0) &&
         v.dt() == S(1) && v.origin() == Vec3<S>::Zero() && v.metric_begin() == 0 && v.metric_end() == 0;
}

}  // namespace

// A view of a SampledReference's own tables is the same reference: the same grid,
// closed() and bounds, and bit for bit the same contouring errors (Newton CEE, eqs.
// 9-11) at points scattered about both paper cases, so the flash tables of a firmware
// score exactly as the reference they were dumped from.
TEST_CASE_TEMPLATE("ReferenceView over a SampledReference's storage: bit-identical contouring errors", S, float,
                   double) {
  const auto ref = std::make_unique<SampledReference<S, 6000>>();
  contour::test::Rng rng(0x76696577);
  MESSAGE("seed ", rng.seed_value());
  const int points = contour::test::cases(300);
  for (int which = 0; which < 2; ++which) {
    CAPTURE(which);
    REQUIRE((which == 0 ? contour::paper::sample_reference(Case1Ellipse<S>{}, S(1000), *ref)
                        : contour::paper::sample_reference(Case2Astroid<S>{}, S(1000), *ref))
                .ok());
    ReferenceView<S> view;
    CHECK(empty_view(view));
    CHECK(view.revision() == 0u);
    REQUIRE(view.attach(ref->storage()).ok());
    CHECK(view.finalized());
    // Each attach is a new revision, a refused one none (the view is emptied).
    CHECK(view.revision() == 1u);
    REQUIRE(view.attach(ref->storage()).ok());
    CHECK(view.revision() == 2u);
    contour::ReferenceStorage<S> broken = ref->storage();
    broken.size = 1;
    CHECK_FALSE(view.attach(broken).ok());
    CHECK(view.revision() == 2u);
    REQUIRE(view.attach(ref->storage()).ok());
    CHECK(view.revision() == 3u);
    CHECK(view.size() == ref->size());
    CHECK(view.capacity() == ref->size());
    CHECK(view.blocks() == ref->blocks());
    CHECK(view.super_blocks() == ref->super_blocks());
    CHECK(view.metric_begin() == ref->metric_begin());
    CHECK(view.metric_end() == ref->metric_end());
    CHECK(view.t0() == ref->t0());
    CHECK(view.dt() == ref->dt());
    CHECK(view.origin() == ref->origin());
    CHECK(view.closed() == ref->closed());
    // It reads the reference's buffers in place.
    CHECK(view.storage().samples == ref->storage().samples);
    CHECK(view.storage().bounds == ref->storage().bounds);
    const contour::NewtonCeeOptions<S> options{};
    int mismatches = 0;
    for (int i = 0; i < points; ++i) {
      const std::int32_t k = rng.integer(0, ref->size() - 1);
      const S distance = rng.log_uniform<S>(1e-6, 5e-3);
      const Vec3<S> p = ref->sample_position(k) + distance * rng.unit_vector<S>();
      const contour::Mat3<S> rotation = rng.rotation<S>();
      contour::ContourError<S> a, b;
      const Status sa = contour::newton_contour_error<S>(*ref, k, p, rotation, options, a);
      const Status sb = contour::newton_contour_error<S>(view, k, p, rotation, options, b);
      REQUIRE(sa.ok());
      const bool same = sa == sb && a.position == b.position && a.rotation == b.rotation && a.angles == b.angles &&
                        a.t_star.segment == b.t_star.segment && a.t_star.tau == b.t_star.tau &&
                        a.outcome == b.outcome && a.iterations == b.iterations;
      if (!same) {
        ++mismatches;
        INFO("point ", i, " sample ", k, " p ", contour::test::str(p));
        CHECK(same);
      }
    }
    CHECK(mismatches == 0);
  }
}

TEST_CASE_TEMPLATE("ReferenceView::attach refuses every bad table with its code and index and is left empty", S,
                   float, double) {
  constexpr std::int32_t n = 600;
  const auto ref = std::make_unique<SampledReference<S, n>>();
  helix(*ref, n);
  REQUIRE(ref->blocks() == 38);
  REQUIRE(ref->super_blocks() == 3);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S eps = std::numeric_limits<S>::epsilon();
  ReferenceView<S> view;
  const Tables<S> good(*ref);

  // The untouched copy is accepted, and a failed attach leaves the view empty whatever it held.
  const auto refused = [&](const Tables<S>& t, const Status& expected) {
    REQUIRE(view.attach(good.storage).ok());
    REQUIRE(view.finalized());
    CHECK(view.attach(t.storage) == expected);
    CHECK(empty_view(view));
  };
  {
    Tables<S> t(*ref);
    REQUIRE(view.attach(t.storage).ok());
    CHECK(view.finalized());
    CHECK(view.size() == n);
    CHECK(view.metric_begin() == 50);
    CHECK(view.metric_end() == 550);
    CHECK(view.closed() == ref->closed());
    CHECK_FALSE(view.closed());  // 0.6 of a turn
  }

  SUBCASE("samples: non-finite, overflowing, not unit") {
    Tables<S> t(*ref);
    t.samples[37].velocity.y() = nan;
    refused(t, Status(StatusCode::non_finite_input, 37));
    t = Tables<S>(*ref);
    t.samples[0].local_position.x() = std::numeric_limits<S>::infinity();
    refused(t, Status(StatusCode::non_finite_input, 0));
    t = Tables<S>(*ref);
    t.samples[n - 1].orientation.coeffs()[3] = nan;
    refused(t, Status(StatusCode::non_finite_input, n - 1));
    t = Tables<S>(*ref);
    t.anchors[2].z() = nan;  // the anchor of samples 32 .. 47
    refused(t, Status(StatusCode::non_finite_input, 32));
    t = Tables<S>(*ref);
    t.storage.origin.x() = nan;
    refused(t, Status(StatusCode::non_finite_input));
    t = Tables<S>(*ref);
    t.samples[200].orientation.coeffs() *= S(1.01);
    refused(t, Status(StatusCode::not_unit_quaternion, 200));
    // Finite, but segments 39 and 40 overflow: the first of them is named, as finalize() does.
    t = Tables<S>(*ref);
    t.samples[40].velocity.x() = std::numeric_limits<S>::max() / S(4);
    refused(t, Status(StatusCode::non_finite_input, 39));
  }

  SUBCASE("size, metric range, grid, null tables") {
    Tables<S> t(*ref);
    t.storage.size = 1;
    t.storage.metric_end = 1;
    t.storage.metric_begin = 0;
    refused(t, Status(StatusCode::empty_input, 1));
    t.storage.size = 0;
    refused(t, Status(StatusCode::empty_input, 0));
    t = Tables<S>(*ref);
    t.storage.metric_begin = -1;
    refused(t, Status(StatusCode::out_of_range, -1));
    t.storage.metric_begin = n;
    t.storage.metric_end = n;
    refused(t, Status(StatusCode::out_of_range, n));
    t.storage.metric_begin = 100;
    t.storage.metric_end = 100;
    refused(t, Status(StatusCode::out_of_range, 100));
    t.storage.metric_end = n + 1;
    refused(t, Status(StatusCode::out_of_range, n + 1));
    t.storage.metric_begin = 0;
    t.storage.metric_end = n;  // the whole reference scored: fine
    REQUIRE(view.attach(t.storage).ok());
    CHECK(view.metric_end() == n);
    for (const S dt : {S(0), -S(1e-3), nan, std::numeric_limits<S>::infinity()}) {
      CAPTURE(dt);
      t = Tables<S>(*ref);
      t.storage.dt = dt;
      refused(t, Status(StatusCode::invalid_argument));
    }
    t = Tables<S>(*ref);
    t.storage.t0 = nan;
    refused(t, Status(StatusCode::invalid_argument));
    t = Tables<S>(*ref);
    t.storage.super_bounds = nullptr;
    refused(t, Status(StatusCode::invalid_argument));
  }

  // The documented roundoff of the comparison (detail::bound_roundoff_ulps).
  const S ulps = S(contour::detail::bound_roundoff_ulps) * eps;

  SUBCASE("block bounds: each must hold what finalize() builds, to roundoff") {
    const std::int32_t b = 7;
    const BlockBound<S> exact = ref->block_bound(b);
    REQUIRE(exact.speed_min > S(0));
    // The tolerance of the sphere test: ulps of |c| + r; of speed and acceleration: ulps
    // of the speed scale, bracketed by `scale`.
    const S tol = ulps * (exact.centre.norm() + exact.radius);
    const SpeedScale<S> scale = speed_scale(*ref, 16 * b, 16 * b + 16, exact.accel_max);
    REQUIRE(scale.low > S(0));
    Tables<S> t(*ref);
    t.bounds[b].radius = exact.radius - S(2) * tol;
    refused(t, Status(StatusCode::out_of_range, b));
    t.bounds[b].radius = exact.radius - S(0.5) * tol;  // within the tolerance
    CHECK(view.attach(t.storage).ok());
    t = Tables<S>(*ref);
    t.bounds[b].centre.x() += S(2) * tol;
    refused(t, Status(StatusCode::out_of_range, b));
    t.bounds[b].radius += S(3) * tol;  // a sphere moved but grown to hold the block again
    CHECK(view.attach(t.storage).ok());
    t = Tables<S>(*ref);
    t.bounds[b].speed_min = exact.speed_min + S(2) * ulps * scale.high;
    refused(t, Status(StatusCode::out_of_range, b));
    t.bounds[b].speed_min = exact.speed_min + S(0.5) * ulps * scale.low;  // within the roundoff
    CHECK(view.attach(t.storage).ok());
    t.bounds[b].speed_min = -exact.speed_min;  // a negative bound squares to a false one
    refused(t, Status(StatusCode::out_of_range, b));
    t = Tables<S>(*ref);
    t.bounds[b].accel_max = exact.accel_max - S(2) * ulps * scale.high;
    refused(t, Status(StatusCode::out_of_range, b));
    t.bounds[b].accel_max = exact.accel_max - S(0.5) * ulps * scale.low;  // within the roundoff
    CHECK(view.attach(t.storage).ok());
    t = Tables<S>(*ref);
    t.bounds[37].radius = nan;  // the last block
    refused(t, Status(StatusCode::out_of_range, 37));
    // Weaker bounds are still bounds: accepted.
    t = Tables<S>(*ref);
    t.bounds[b].radius *= S(2);
    t.bounds[b].speed_min = S(0);
    t.bounds[b].accel_max *= S(2);
    CHECK(view.attach(t.storage).ok());
    CHECK(view.block_bound(b).radius == S(2) * exact.radius);
  }

  SUBCASE("super-block bounds: index blocks() + s") {
    const std::int32_t s = 1;
    const BlockBound<S> exact = ref->super_block_bound(s);
    const S tol = ulps * (exact.centre.norm() + exact.radius);
    const SpeedScale<S> scale = speed_scale(*ref, 256 * s, 256 * s + 256, exact.accel_max);
    Tables<S> t(*ref);
    t.super_bounds[s].radius = exact.radius - S(2) * tol;
    refused(t, Status(StatusCode::out_of_range, 38 + s));
    t.super_bounds[s].radius = exact.radius - S(0.5) * tol;
    CHECK(view.attach(t.storage).ok());
    t = Tables<S>(*ref);
    t.super_bounds[s].speed_min = exact.speed_min + S(2) * ulps * scale.high;
    refused(t, Status(StatusCode::out_of_range, 38 + s));
    t = Tables<S>(*ref);
    t.super_bounds[2].accel_max = exact.accel_max * S(0.5);
    refused(t, Status(StatusCode::out_of_range, 38 + 2));
    // A block bound widened is accepted for the block, but its super-block is built
    // from the computed bounds, so the stored super-block still holds.
    t = Tables<S>(*ref);
    t.bounds[20].radius *= S(4);
    CHECK(view.attach(t.storage).ok());
    // A stored super-block sphere far wider than the contour is still a bound, but
    // closed() comes from the spheres finalize() builds: 64 ulps of an extent of 1e15 m
    // (14 m in double, 7.6e9 m in float) would otherwise call the helix's 9 cm seam closed.
    t = Tables<S>(*ref);
    t.super_bounds[0].radius = S(1e15);
    REQUIRE(view.attach(t.storage).ok());
    CHECK(view.super_block_bound(0).radius == S(1e15));
    CHECK_FALSE(view.closed());
  }

  SUBCASE("a SampledReference does not attach foreign storage") {
    Tables<S> t(*ref);
    ReferenceView<S>& base = *ref;
    CHECK(base.attach(t.storage) == Status(StatusCode::invalid_argument));
    CHECK(ref->finalized());
    CHECK(ref->size() == n);
    CHECK(ref->storage().samples != t.storage.samples);
  }
}
