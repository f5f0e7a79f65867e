// The two end-effector references of the paper's experiments as ANALYTIC references:
// r_p(t), r_p'(t), r_p''(t) (a PathPoint) and the orientation r_o(t) at any time, and
// sample_reference(), which fills a SampledReference or a CompactReference from either of them.
//
// Case 1, eq. (29): the spatial ellipse
//     r_p(u) = [-(sqrt3/400) sin u + 0.55;  (1/10) cos u;  (1/400) sin u + 0.65],
//     r_o = XYZ (0, pi/6, 0),
// run once round (u from 0 to 2 pi) at the constant feed 0.15 m/s. The ellipse has
// semi-axes 0.1 m (along y) and 0.005 m (in the tilted x-z plane, normal to the tool
// axis); |dr/du| ranges 0.005 .. 0.1 and the extreme points u = 0, pi have a 0.25 mm
// radius of curvature, so the path acceleration there is about 90 m/s^2.
//   Constant feed needs the arc-length parameter: s(u) = int_0^u |dr/du| du by 8-point
// Gauss-Legendre on 512 equal panels (the integrand's nearest complex singularity is
// 0.05 rad off the real axis, so each panel is exact to roundoff), u(s) by Newton's
// method safeguarded by bisection within one panel; u(t) follows from s(t). Then
//     r_p' = r_u u',   r_p'' = r_uu u'^2 + r_u u'',
//     u' = s'/|r_u|,   u'' = (s'' - (r_u . r_uu / |r_u|) u'^2) / |r_u|.
//   The paper's reference starts at full feed at u = 0, itself an extreme point: an arm
// at rest cannot follow it. So the motion here has three parts on ONE time axis, t = 0
// at the start of motion:
//   lead-in   t in [0, 1.3 s]: from rest at u = -1.541 (the flat middle of the branch
//             sin u < 0, 88 deg before the extreme point), along the contour itself, the
//             feed rising as V h(t / 1.3 s), h(x) = 10x^3 - 15x^4 + 6x^5 (minimum-jerk
//             step: zero feed acceleration and jerk at both ends, so r_p is C3 at rest and
//             at u = 0; peak tangential acceleration 0.22 m/s^2), arriving at u = 0 at
//             exactly 0.15 m/s. It covers V * 1.3 / 2 = 97.5 mm of the contour.
//   loop      t in [1.3 s, 1.3 s + P/V]: the paper's Case 1, u from 0 to 2 pi at constant
//             feed V (P = 0.40194 m, P/V = 2.6796 s).
//   lead-out  the mirror image: the feed falls as V (1 - h) over 1.3 s past u = 2 pi, and
//             the arm ends at rest at u = 2 pi + 1.541. Before t = 0 and after the end
//             the reference stays at rest at its end points.
// Only the loop is scored: sample_reference() sets the metric range to the samples whose
// time lies in [loop_begin(), loop_end()], so the figures compare with the paper's,
// which are for the constant-feed loop. The lead-in and lead-out retrace the end and the
// start of the loop (same points, other times): a contouring-error search must stay
// local in time (the paper's Newton search starts at t, eq. 9) for them not to alias.
//
// Case 2, eq. (30): the spatial astroid
//     r_p(u) = [0.05 cos^3 u + 0.5;  0.05 sin^3 u;  0.005 sin^2(2u) + 0.2],  u = pi t,
// period 2 s, with cusps at u = k pi/2 (t = k/2) where r_p' = 0. Orientation XYZ:
// phi = 0, theta point-to-point pi <-> 17 pi/18, psi point-to-point 0 <-> pi/4 "with
// constrained acceleration". The moves chosen here run from cusp to cusp: the path
// stops at every cusp, and so does the orientation, which goes to its other end point
// between two consecutive cusps, with the harmonic profile
//     sigma(t) = (1 - cos(2 pi t)) / 2,   theta = pi - sigma pi/18,   psi = sigma pi/4,
// 0 at t = 0, 1 at t = 0.5, 0 at t = 1, 1 at t = 1.5, 0 at t = 2: four moves a period,
// at rest at each cusp, |sigma'| <= pi, |sigma''| <= 2 pi^2: |theta''| <= pi^3/9,
// |psi''| <= pi^3/2 rad/s^2, and the angular acceleration vector
// |alpha| <= 2 pi^2 sqrt((pi/4)^2 + (pi/18)^2). Why at the cusps: there the path speed is
// zero, so the time t* of the closest point is ill-conditioned (the two branches of a
// cusp touch); a reference orientation that still turned there would turn that
// ambiguity into orientation error (at pi/8 rad/s, 10 ms of t* would be 4 mrad). The
// pass starts and ends with zero velocity at the cusp u = 0, so it needs no lead-in and
// the whole pass t in [0, 2] is scored, as in the paper. (Accelerations are not zero
// there: |r_p''| = 0.15 pi^2 = 1.5 m/s^2 and |alpha| is at its bound, a step at the start
// that the joint controller absorbs.) Outside [0, 2] the formulas repeat with period 2 s.
//
// Both cases assume the TCP of racer3::model() (100 mm straight tool); the reachability
// of every sample is checked in tests/reference/test_paper_cases.cpp.
#pragma once

#include "contour/reference.hpp"
#include "contour/rotation.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace contour::paper {

// The minimum-jerk step h(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1], its derivative and its
// integral from 0 (which is 1/2 at x = 1).
template <typename S>
[[nodiscard]] constexpr S min_jerk_step(S x) {
  return x * x * x * (S(10) + x * (S(-15) + S(6) * x));
}
template <typename S>
[[nodiscard]] constexpr S min_jerk_step_rate(S x) {
  const S y = x * (S(1) - x);
  return S(30) * y * y;
}
template <typename S>
[[nodiscard]] constexpr S min_jerk_step_integral(S x) {
  const S x2 = x * x;
  return x2 * x2 * (S(2.5) + x * (S(-3) + x));
}

// Arc length s along the contour and its first two time derivatives.
template <typename S>
struct FeedPoint {
  S s = S(0);    // m
  S ds = S(0);   // m/s, the feed
  S d2s = S(0);  // m/s^2
};

// Case 1 of the paper, eq. (29), at constant feed with the lead-in and lead-out
// described at the top of this file. Construction tabulates s(u) (panels + 1 values).
template <typename S>
class Case1Ellipse {
 public:
  using scalar = S;
  static constexpr S feed = S(0.15);              // V, m/s
  static constexpr S lead_in_duration = S(1.3);   // s, from rest to full feed at u = 0
  static constexpr S lead_out_duration = S(1.3);  // s, from full feed at u = 2 pi to rest
  static constexpr std::int32_t panels = 512;     // of the arc-length table over [0, 2 pi]

  Case1Ellipse() {
    // Compensated summation keeps the table at one rounding of its value in float too.
    S sum = S(0), carry = S(0);
    arc_length_table_[0] = S(0);
    for (std::int32_t i = 0; i < panels; ++i) {
      const S term = panel_arc_length(panel_start(i), panel_start(i + 1)) - carry;
      const S next = sum + term;
      carry = (next - sum) - term;
      sum = next;
      arc_length_table_[static_cast<std::size_t>(i) + 1] = sum;
    }
  }

  // The contour of eq. (29) in its own parameter u, and its u-derivatives.
  [[nodiscard]] static Vec3<S> r_p(S u) {
    const S su = std::sin(u), cu = std::cos(u);
    return Vec3<S>(-sqrt3_over_400() * su + S(0.55), S(0.1) * cu, S(0.0025) * su + S(0.65));
  }
  [[nodiscard]] static Vec3<S> dr_du(S u) {
    const S su = std::sin(u), cu = std::cos(u);
    return Vec3<S>(-sqrt3_over_400() * cu, S(-0.1) * su, S(0.0025) * cu);
  }
  [[nodiscard]] static Vec3<S> d2r_du2(S u) {
    const S su = std::sin(u), cu = std::cos(u);
    return Vec3<S>(sqrt3_over_400() * su, S(-0.1) * cu, S(-0.0025) * su);
  }
  // |dr/du| = sqrt((cos u / 200)^2 + (sin u / 10)^2): the two sine/cosine directions of
  // eq. (29) are orthogonal with lengths 1/200 and 1/10.
  [[nodiscard]] static S speed_du(S u) {
    const S a = S(0.005) * std::cos(u), b = S(0.1) * std::sin(u);
    return std::sqrt(a * a + b * b);
  }

  // Length of one loop, m.
  [[nodiscard]] S perimeter() const { return arc_length_table_[panels]; }
  // Times of u = 0 and u = 2 pi at full feed (the scored loop) and of the end of motion.
  [[nodiscard]] S loop_begin() const { return lead_in_duration; }
  [[nodiscard]] S loop_end() const { return lead_in_duration + perimeter() / feed; }
  [[nodiscard]] S duration() const { return loop_end() + lead_out_duration; }
  // The scored time span, as sample_reference() needs it.
  [[nodiscard]] S metric_begin_time() const { return loop_begin(); }
  [[nodiscard]] S metric_end_time() const { return loop_end(); }

  // s(u) = int_0^u |dr/du| du; s(u + 2 pi) = s(u) + perimeter(). NaN unless u is finite.
  [[nodiscard]] S arc_length(S u) const {
    if (!std::isfinite(u)) return std::numeric_limits<S>::quiet_NaN();
    const S turns = std::floor(u / two_pi());
    const S reduced = std::min(std::max(u - turns * two_pi(), S(0)), two_pi());
    const std::int32_t i = panel_of_parameter(reduced);
    return turns * perimeter() + arc_length_table_[static_cast<std::size_t>(i)] +
           panel_arc_length(panel_start(i), reduced);
  }

  // The contour parameter u with arc_length(u) = s. Errors: non_finite_input (s not
  // finite; u untouched), out_of_range (so many turns that u would not be finite, e.g.
  // s = 1e308 m; u untouched), search_not_converged (never seen; u untouched).
  [[nodiscard]] Status contour_parameter(S s, S& u) const {
    if (!std::isfinite(s)) return Status(StatusCode::non_finite_input, 0);
    const S p = perimeter();
    const S turns = std::floor(s / p);
    if (!std::isfinite(turns * two_pi())) return Status(StatusCode::out_of_range, 0);
    const S reduced = std::min(std::max(s - turns * p, S(0)), p);
    const auto* table = arc_length_table_.data();
    const std::int32_t i = std::min<std::int32_t>(
        panels - 1,
        std::max<std::int32_t>(
            0, static_cast<std::int32_t>(std::upper_bound(table, table + panels + 1, reduced) - table) - 1));
    const S s_lo = table[i], s_hi = table[i + 1];
    S lo = panel_start(i), hi = panel_start(i + 1);
    S x = lo + (hi - lo) * ((reduced - s_lo) / (s_hi - s_lo));
    // f(x) = s(x) - s within the panel, f' = |dr/du| >= 0.005: Newton converges
    // quadratically from the chord guess; a step leaving the bracket is a bisection.
    const S tolerance = S(8) * std::numeric_limits<S>::epsilon() * p;
    for (int iteration = 0; iteration < 60; ++iteration) {
      const S f = s_lo + panel_arc_length(panel_start(i), x) - reduced;
      const S next_x = x - f / speed_du(x);
      if (std::abs(f) <= tolerance) {  // one more step takes the error to roundoff
        u = turns * two_pi() + (next_x > lo && next_x < hi ? next_x : x);
        return Status::success();
      }
      if (f > S(0)) hi = x; else lo = x;
      x = (next_x > lo && next_x < hi) ? next_x : S(0.5) * (lo + hi);
    }
    return Status(StatusCode::search_not_converged, 0);
  }

  // s(t), s'(t), s''(t) of the lead-in / loop / lead-out feed profile (s = 0 at u = 0).
  // t must be finite.
  [[nodiscard]] FeedPoint<S> feed_profile(S t) const {
    const S t_in = lead_in_duration, t_out = lead_out_duration, t_loop_end = loop_end();
    FeedPoint<S> f;
    if (t <= S(0)) {
      f.s = -S(0.5) * feed * t_in;
    } else if (t < t_in) {
      const S x = t / t_in;
      f.s = feed * t_in * (min_jerk_step_integral(x) - S(0.5));
      f.ds = feed * min_jerk_step(x);
      f.d2s = feed * min_jerk_step_rate(x) / t_in;
    } else if (t <= t_loop_end) {
      f.s = feed * (t - t_in);
      f.ds = feed;
    } else if (t < t_loop_end + t_out) {
      const S x = (t - t_loop_end) / t_out;
      f.s = perimeter() + feed * t_out * (x - min_jerk_step_integral(x));
      f.ds = feed * (S(1) - min_jerk_step(x));
      f.d2s = -feed * min_jerk_step_rate(x) / t_out;
    } else {
      f.s = perimeter() + S(0.5) * feed * t_out;
    }
    return f;
  }

  // r_p(t), r_p'(t), r_p''(t). Errors (out untouched): non_finite_input (t not finite),
  // out_of_range and search_not_converged (from contour_parameter).
  [[nodiscard]] Status evaluate(S t, PathPoint<S>& out) const {
    if (!std::isfinite(t)) return Status(StatusCode::non_finite_input, 0);
    const FeedPoint<S> f = feed_profile(t);
    S u = S(0);
    CONTOUR_TRY(contour_parameter(f.s, u));
    const Vec3<S> r_u = dr_du(u), r_uu = d2r_du2(u);
    const S speed = r_u.norm();
    const S du = f.ds / speed;
    const S d2u = (f.d2s - r_u.dot(r_uu) / speed * du * du) / speed;
    out.position = r_p(u);
    out.velocity = du * r_u;
    out.acceleration = (du * du) * r_uu + d2u * r_u;
    return Status::success();
  }

  // r_o of eq. (29): constant.
  [[nodiscard]] static Vec3<S> xyz_angles(S /*t*/) { return Vec3<S>(S(0), pi_v<S> / S(6), S(0)); }
  [[nodiscard]] static Mat3<S> rotation(S t) { return rotation_from_xyz_angles(xyz_angles(t)); }
  [[nodiscard]] static Quat<S> orientation(S t) { return quaternion_from_rotation(rotation(t)); }

 private:
  [[nodiscard]] static S sqrt3_over_400() { return std::sqrt(S(3)) / S(400); }
  [[nodiscard]] static constexpr S two_pi() { return S(2) * pi_v<S>; }
  [[nodiscard]] static constexpr S panel_width() { return two_pi() / S(panels); }  // exact: panels = 2^9
  [[nodiscard]] static constexpr S panel_start(std::int32_t i) { return S(i) * panel_width(); }
  [[nodiscard]] static std::int32_t panel_of_parameter(S reduced_u) {
    return std::min<std::int32_t>(panels - 1, static_cast<std::int32_t>(reduced_u / panel_width()));
  }

  // int_lo^hi |dr/du| du by 8-point Gauss-Legendre (hi - lo at most one panel).
  [[nodiscard]] static S panel_arc_length(S lo, S hi) {
    constexpr S nodes[4] = {S(0.18343464249564980494), S(0.52553240991632898582),
                            S(0.79666647741362673959), S(0.96028985649753623168)};
    constexpr S weights[4] = {S(0.36268378337836198297), S(0.31370664587788728734),
                              S(0.22238103445337447054), S(0.10122853629037625915)};
    const S mid = S(0.5) * (lo + hi), half = S(0.5) * (hi - lo);
    S sum = S(0);
    for (int k = 0; k < 4; ++k) {
      sum += weights[k] * (speed_du(mid - half * nodes[k]) + speed_du(mid + half * nodes[k]));
    }
    return half * sum;
  }

  std::array<S, panels + 1> arc_length_table_{};
};

// Case 2 of the paper, eq. (30), with the cusp-to-cusp harmonic point-to-point orientation profile
// described at the top of this file.
template <typename S>
class Case2Astroid {
 public:
  using scalar = S;
  static constexpr S period = S(2);  // s; u = pi t

  [[nodiscard]] static Vec3<S> r_p(S u) {
    const S su = std::sin(u), cu = std::cos(u), s2u = std::sin(S(2) * u);
    return Vec3<S>(S(0.05) * cu * cu * cu + S(0.5), S(0.05) * su * su * su, S(0.005) * s2u * s2u + S(0.2));
  }
  [[nodiscard]] static Vec3<S> dr_du(S u) {
    const S su = std::sin(u), cu = std::cos(u);
    return Vec3<S>(S(-0.15) * cu * cu * su, S(0.15) * su * su * cu, S(0.01) * std::sin(S(4) * u));
  }
  [[nodiscard]] static Vec3<S> d2r_du2(S u) {
    const S su = std::sin(u), cu = std::cos(u);
    return Vec3<S>(S(-0.15) * cu * (cu * cu - S(2) * su * su), S(0.15) * su * (S(2) * cu * cu - su * su),
                   S(0.04) * std::cos(S(4) * u));
  }

  [[nodiscard]] static constexpr S duration() { return period; }
  [[nodiscard]] static constexpr S metric_begin_time() { return S(0); }
  [[nodiscard]] static constexpr S metric_end_time() { return period; }

  // r_p(t) = r_p(pi t), r_p' = pi r_u, r_p'' = pi^2 r_uu. Errors (out untouched):
  // non_finite_input when t is not finite, out_of_range when pi t is not (t ~ 1e308 s).
  [[nodiscard]] static Status evaluate(S t, PathPoint<S>& out) {
    if (!std::isfinite(t)) return Status(StatusCode::non_finite_input, 0);
    const S u = pi_v<S> * t;
    if (!std::isfinite(u)) return Status(StatusCode::out_of_range, 0);
    out.position = r_p(u);
    out.velocity = pi_v<S> * dr_du(u);
    out.acceleration = (pi_v<S> * pi_v<S>) * d2r_du2(u);
    return Status::success();
  }

  // The point-to-point profile sigma(t) = (1 - cos(2 pi t)) / 2 and the XYZ angles of
  // eq. (30): phi = 0, theta = pi - sigma pi/18, psi = sigma pi/4.
  [[nodiscard]] static S p2p_profile(S t) { return S(0.5) * (S(1) - std::cos(S(2) * pi_v<S> * t)); }
  [[nodiscard]] static Vec3<S> xyz_angles(S t) {
    const S sigma = p2p_profile(t);
    return Vec3<S>(S(0), pi_v<S> - sigma * pi_v<S> / S(18), sigma * pi_v<S> / S(4));
  }
  [[nodiscard]] static Mat3<S> rotation(S t) { return rotation_from_xyz_angles(xyz_angles(t)); }
  [[nodiscard]] static Quat<S> orientation(S t) { return quaternion_from_rotation(rotation(t)); }

  // Bounds of the profile: |sigma''| <= 2 pi^2, so |theta''| <= pi^3/9 and
  // |psi''| <= pi^3/2; the angular acceleration vector (the theta and psi axes are
  // orthogonal) |alpha| <= 2 pi^2 sqrt((pi/4)^2 + (pi/18)^2) = 15.9 rad/s^2.
  [[nodiscard]] static constexpr S max_profile_acceleration() { return S(2) * pi_v<S> * pi_v<S>; }
  [[nodiscard]] static S max_angular_acceleration() {
    const S a = pi_v<S> / S(4), b = pi_v<S> / S(18);
    return max_profile_acceleration() * std::sqrt(a * a + b * b);
  }
};

// Fill `out` with a paper case sampled at `sample_rate` (Hz) from t = 0, dt = 1/rate,
// position and exact velocity from evaluate(), orientation from orientation(), up to the
// first sample at or after duration() (Case 1 is then at rest); then set the metric
// range to the samples in [metric_begin_time(), metric_end_time()] and finalize.
// A time within 1e-3 dt of a grid point counts as on it. The case may be of higher
// precision than the reference (a double case into a float reference keeps the
// positions' digits, see SampledReference::push_back); it is evaluated at the
// reference's own sample times. Errors: invalid_argument (rate not finite and
// positive), capacity_exceeded (index = the reference's capacity; it is left untouched), or a
// sample's error (index = sample; the reference is then left empty).
template <typename Case, typename Reference>
[[nodiscard]] Status sample_reference(const Case& paper_case, typename Reference::scalar sample_rate, Reference& out) {
  using P = typename Case::scalar;
  using S = typename Reference::scalar;
  constexpr std::int32_t capacity = Reference::max_samples;
  if (!std::isfinite(sample_rate) || !(sample_rate > S(0))) return Status(StatusCode::invalid_argument);
  const S slack = S(1e-3);
  const S last = std::ceil(static_cast<S>(paper_case.duration()) * sample_rate - slack);  // last sample's index
  if (!(last + S(1) <= S(capacity))) return Status(StatusCode::capacity_exceeded, capacity);
  const std::int32_t count = static_cast<std::int32_t>(last) + 1;
  const S dt = S(1) / sample_rate;
  CONTOUR_TRY(out.reset(S(0), dt));
  for (std::int32_t k = 0; k < count; ++k) {
    const P t = static_cast<P>(out.time(k));
    PathPoint<P> p;
    Status s = paper_case.evaluate(t, p);
    if (s.ok()) {
      s = out.push_back(p.position, Vec3<S>(p.velocity.template cast<S>()),
                        Quat<S>(paper_case.orientation(t).template cast<S>()));
    }
    if (!s.ok()) {
      out.reset(S(0), dt).ignore();
      return Status(s.code(), k);
    }
  }
  const S begin = std::ceil(static_cast<S>(paper_case.metric_begin_time()) * sample_rate - slack);
  const S end = std::floor(static_cast<S>(paper_case.metric_end_time()) * sample_rate + slack) + S(1);
  const auto clamp_to_grid = [count](S k) {
    return static_cast<std::int32_t>(std::min(std::max(k, S(0)), S(count)));
  };
  Status s = out.set_metric_range(clamp_to_grid(begin), clamp_to_grid(end));
  if (s.ok()) s = out.finalize();
  if (!s.ok()) out.reset(S(0), dt).ignore();
  return s;
}

}  // namespace contour::paper
