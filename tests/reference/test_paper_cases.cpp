// The analytic paper cases (lib/include/contour/paper_cases.hpp): Case 1, eq. (29), at
// constant feed with its lead-in and lead-out, and Case 2, eq. (30), with its
// point-to-point orientation; sample_reference(); reachability by the default robot.
//
// Expectations are independent of the code under test: eq. (29) and (30) are written
// out again here, arc lengths are brute-force chord sums in long double, derivatives
// are 5-point central differences, rotations are composed by Eigen's AngleAxis.
// Finite-difference checks run in double (float cannot resolve them); float is checked
// against double. Tolerances are stated where they are used, with the error model.
#include "contour/paper_cases.hpp"
#include "contour/racer3.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>

namespace {

using contour::JointVector;
using contour::PathPoint;
using contour::Quat;
using contour::SampledReference;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::paper::Case1Ellipse;
using contour::paper::Case2Astroid;
using Vec3d = Eigen::Vector3d;
using Vec3l = Eigen::Matrix<long double, 3, 1>;

constexpr double pi = 3.14159265358979323846;

// Eq. (29) and (30), written out again.
template <typename T>
Eigen::Matrix<T, 3, 1> ellipse(T u) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  return {-sqrt(T(3)) / T(400) * sin(u) + T(0.55), cos(u) / T(10), sin(u) / T(400) + T(0.65)};
}
Vec3d astroid(double u) {
  const double c = std::cos(u), s = std::sin(u), s2 = std::sin(2 * u);
  return {0.05 * c * c * c + 0.5, 0.05 * s * s * s, 0.005 * s2 * s2 + 0.2};
}

// Length of eq. (29) from u = a to u = b as the sum of n chords, in long double.
long double chord_sum(long double a, long double b, long n) {
  long double sum = 0;
  Vec3l previous = ellipse<long double>(a);
  for (long i = 1; i <= n; ++i) {
    const Vec3l next = ellipse<long double>(a + (b - a) * static_cast<long double>(i) / static_cast<long double>(n));
    sum += (next - previous).norm();
    previous = next;
  }
  return sum;
}
// The chord deficit is c h^2 + O(h^4): Richardson on n and 2n chords removes c h^2.
double arc_length_by_chords(double a, double b, long n) {
  const long double la = static_cast<long double>(a), lb = static_cast<long double>(b);
  return static_cast<double>((4 * chord_sum(la, lb, 2 * n) - chord_sum(la, lb, n)) / 3);
}

template <typename Case>
PathPoint<double> at(const Case& c, double t) {
  PathPoint<double> p;
  REQUIRE(c.evaluate(t, p).ok());
  return p;
}

// 5-point central differences, truncation h^4 f^(5) / 30 and h^4 f^(6) / 90.
template <typename F>
Vec3d first_derivative(F f, double t, double h) {
  return (f(t - 2 * h) - 8 * f(t - h) + 8 * f(t + h) - f(t + 2 * h)) / (12 * h);
}
template <typename F>
Vec3d second_derivative(F f, double t, double h) {
  return (-f(t - 2 * h) + 16 * f(t - h) - 30 * f(t) + 16 * f(t + h) - f(t + 2 * h)) / (12 * h * h);
}

// fd_model: finite differences of Case 1 in double. The ellipse's ends are a 1.7 ms
// event (rho / V), and r_p's derivatives there grow faster than V^n / rho^(n-1):
// measured by differences of the exact r_p'', |r'''| <= 5.6e4, |r^(4)| <= 1.3e8,
// |r^(5)| <= 2.6e11 m/s^n, and the 5-point second difference at h = 0.1 ms errs by
// 1.1e-3 m/s^2 there (|r^(6)| ~ 1e15). Steps and tolerances:
//   velocity,     h = 10 us: h^4 |r^(5)| / 30 = 9e-11, roundoff 1e-11     -> 1e-9 m/s
//   acceleration, h = 20 us: h^4 |r^(6)| / 90 ~ 2e-6, roundoff 64 ulp(0.65) / 12 h^2 ~ 1e-6
//                                                                         -> 1e-5 m/s^2
constexpr double fd_velocity_step = 1e-5, fd_velocity_tolerance = 1e-9;
constexpr double fd_acceleration_step = 2e-5, fd_acceleration_tolerance = 1e-5;

std::string text(double v, int digits) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

template <typename S, std::int32_t N>
std::unique_ptr<SampledReference<S, N>> make_reference() {
  return std::make_unique<SampledReference<S, N>>();
}

// The rotation vector of R by Eigen, independent of contour::so3_log.
Vec3d rotation_vector(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

}  // namespace

TEST_CASE_TEMPLATE("Case 1: perimeter and loop duration match a brute-force chord sum of eq. (29)", S, float, double) {
  const Case1Ellipse<S> c;
  // 1e6 chords: deficit = (h^2/24) int |r_u x r_uu|^2 / |r_u|^3 du ~ h^2 * 0.4 / 24 = 7e-13 m.
  const double brute = static_cast<double>(chord_sum(0, 2 * static_cast<long double>(pi), 1000000));
  // double: the table is exact to roundoff; float: a few ulps of 0.4 m.
  const double tol = std::is_same_v<S, double> ? 2e-12 : 1e-7;
  MESSAGE("perimeter: brute force ", text(brute, 16), " m, table ", text(static_cast<double>(c.perimeter()), 16), " m");
  CHECK(std::abs(static_cast<double>(c.perimeter()) - brute) <= tol);
  const double loop = static_cast<double>(c.loop_end() - c.loop_begin());
  CHECK(std::abs(loop - brute / 0.15) <= (std::is_same_v<S, double> ? 2e-11 : 1e-6));
  CHECK(static_cast<double>(c.loop_begin()) == doctest::Approx(1.3).epsilon(1e-7));
  CHECK(static_cast<double>(c.duration() - c.loop_end()) == doctest::Approx(1.3).epsilon(1e-6));
}

TEST_CASE_TEMPLATE("Case 1: arc_length(u) against chord sums; contour_parameter(s) inverts it", S, float, double) {
  const Case1Ellipse<S> c;
  contour::test::Rng rng(101);
  const int count = contour::test::cases(40);
  CONTOUR_RANDOM_INFO(rng, count);
  const double p = static_cast<double>(c.perimeter());
  // Richardson on 2e4 / 4e4 chords: error O(h^4), below 1e-14 m. Float: roundoff of s.
  const double tol_s = std::is_same_v<S, double> ? 2e-14 : 2e-7;
  for (int i = 0; i < count; ++i) {
    const double u = rng.uniform(-1.0, 2 * pi + 1.0);
    CAPTURE(u);
    const double expected = u >= 0 ? arc_length_by_chords(0, u, 20000) : -arc_length_by_chords(u, 0, 20000);
    CHECK(std::abs(static_cast<double>(c.arc_length(static_cast<S>(u))) - expected) <= tol_s);
  }
  // Inverse: s(u(s)) = s to within the Newton tolerance 8 eps P (and one more step).
  const double tol_inverse = 8 * static_cast<double>(std::numeric_limits<S>::epsilon()) * p;
  double worst = 0;
  const int inverse_count = contour::test::cases(20000);
  for (int i = 0; i < inverse_count; ++i) {
    const S s = rng.uniform<S>(-0.3, p + 0.3);
    S u = S(0);
    REQUIRE(c.contour_parameter(s, u).ok());
    worst = std::max(worst, std::abs(static_cast<double>(c.arc_length(u) - s)));
  }
  MESSAGE("worst |s(u(s)) - s| = ", worst, " m (tolerance ", tol_inverse, ")");
  CHECK(worst <= tol_inverse);
  S u = S(7);
  CHECK(c.contour_parameter(std::numeric_limits<S>::quiet_NaN(), u) == Status(StatusCode::non_finite_input, 0));
  CHECK(c.contour_parameter(std::numeric_limits<S>::infinity(), u) == Status(StatusCode::non_finite_input, 0));
  CHECK(u == S(7));
  CHECK(std::isnan(c.arc_length(std::numeric_limits<S>::quiet_NaN())));
}

TEST_CASE("Case 1: the scored loop runs at the feed 0.15 m/s (double)") {
  const Case1Ellipse<double> c;
  double worst_exact = 0, worst_fd = 0;
  const auto position = [&](double t) { return at(c, t).position; };
  for (double t = c.loop_begin(); t <= c.loop_end(); t += 1e-3) {
    worst_exact = std::max(worst_exact, std::abs(at(c, t).velocity.norm() - 0.15));
    // 5-point difference of positions, h = 10 us: truncation h^4 |r^(5)| / 30 = 9e-11
    // m/s (see fd_model below), roundoff 1e-11.
    worst_fd = std::max(worst_fd, std::abs(first_derivative(position, t, fd_velocity_step).norm() - 0.15));
  }
  MESSAGE("speed over the loop: |r_p'| - V worst ", worst_exact, ", central difference worst ", worst_fd, " m/s");
  // Landmarks: u = 0 at the start and end of the loop and, the ellipse being symmetric,
  // u = pi half a perimeter later.
  const double half = c.loop_begin() + 0.5 * (c.loop_end() - c.loop_begin());
  CHECK((at(c, c.loop_begin()).position - ellipse(0.0)).norm() <= 1e-15);
  CHECK((at(c, half).position - ellipse(pi)).norm() <= 1e-15);
  CHECK((at(c, c.loop_end()).position - ellipse(2 * pi)).norm() <= 1e-15);
  CHECK(worst_exact <= 1e-12);
  CHECK(worst_fd <= 1e-9);
}

TEST_CASE("Cases 1 and 2: r_p' and r_p'' match central differences of r_p (double)") {
  const Case1Ellipse<double> c1;
  const Case2Astroid<double> c2;
  contour::test::Rng rng(102);
  const int count = contour::test::cases(3000);
  CONTOUR_RANDOM_INFO(rng, count);
  // Case 1 junctions of the feed profile, where r^(4) jumps (avoided by the stencils).
  const double junctions[] = {0.0, c1.loop_begin(), c1.loop_end(), c1.duration()};
  double worst[2][2] = {{0, 0}, {0, 0}};
  for (int i = 0; i < count; ++i) {
    const double t1 = rng.uniform(-0.2, c1.duration() + 0.2);
    bool near_junction = false;
    for (const double j : junctions) near_junction = near_junction || std::abs(t1 - j) < 5e-4;
    if (!near_junction) {
      CAPTURE(t1);
      const auto position = [&](double t) { return at(c1, t).position; };
      const PathPoint<double> p = at(c1, t1);
      worst[0][0] = std::max(worst[0][0], (first_derivative(position, t1, fd_velocity_step) - p.velocity).norm());
      worst[0][1] =
          std::max(worst[0][1], (second_derivative(position, t1, fd_acceleration_step) - p.acceleration).norm());
    }
    const double t2 = rng.uniform(-0.5, 2.5);
    const auto position2 = [&](double t) { return at(c2, t).position; };
    const PathPoint<double> p2 = at(c2, t2);
    // The analytic position is eq. (30) itself.
    CHECK((p2.position - astroid(pi * t2)).norm() <= 1e-15);
    worst[1][0] = std::max(worst[1][0], (first_derivative(position2, t2, 1e-4) - p2.velocity).norm());
    worst[1][1] = std::max(worst[1][1], (second_derivative(position2, t2, 1e-3) - p2.acceleration).norm());
  }
  MESSAGE("Case 1 worst |FD - exact|: velocity ", worst[0][0], " m/s, acceleration ", worst[0][1], " m/s^2");
  MESSAGE("Case 2 worst |FD - exact|: velocity ", worst[1][0], " m/s, acceleration ", worst[1][1], " m/s^2");
  // Case 1: see fd_model.
  CHECK(worst[0][0] <= fd_velocity_tolerance);
  CHECK(worst[0][1] <= fd_acceleration_tolerance);
  // Case 2: |r^(5)| = 1.2e3 (measured), |r^(6)| <= 2e4 m/s^n (pi^6 times the u-derivative
  // bounds of eq. 30): truncation 4e-15 and 2e-10, roundoff 1e-12 and 3e-10.
  CHECK(worst[1][0] <= 1e-11);
  CHECK(worst[1][1] <= 1e-8);
}

TEST_CASE("Cases 1 and 2 in float agree with double") {
  const Case1Ellipse<float> c1f;
  const Case1Ellipse<double> c1d;
  double worst1[3] = {0, 0, 0}, worst2[3] = {0, 0, 0};
  for (int k = 0; k <= 5300; ++k) {
    const float tf = static_cast<float>(k) * 1e-3f;
    const double t = static_cast<double>(tf);
    PathPoint<float> pf;
    REQUIRE(c1f.evaluate(tf, pf).ok());
    const PathPoint<double> pd = at(c1d, t);
    worst1[0] = std::max(worst1[0], (pf.position.cast<double>() - pd.position).norm());
    worst1[1] = std::max(worst1[1], (pf.velocity.cast<double>() - pd.velocity).norm());
    worst1[2] = std::max(worst1[2], (pf.acceleration.cast<double>() - pd.acceleration).norm());
    if (k <= 2000) {
      REQUIRE(Case2Astroid<float>::evaluate(tf, pf).ok());
      const PathPoint<double> qd = at(Case2Astroid<double>{}, t);
      worst2[0] = std::max(worst2[0], (pf.position.cast<double>() - qd.position).norm());
      worst2[1] = std::max(worst2[1], (pf.velocity.cast<double>() - qd.velocity).norm());
      worst2[2] = std::max(worst2[2], (pf.acceleration.cast<double>() - qd.acceleration).norm());
    }
  }
  MESSAGE("Case 1 float vs double: position ", worst1[0], " m, velocity ", worst1[1], " m/s, acceleration ",
          worst1[2], " m/s^2");
  MESSAGE("Case 2 float vs double: position ", worst2[0], " m, velocity ", worst2[1], " m/s, acceleration ",
          worst2[2], " m/s^2");
  // Float resolves t ~ 5 s to 5e-7 s, s ~ 0.4 m to 3e-8 m; at the ends |r_u| = 0.005,
  // so u(s) carries s's rounding / 0.005 into the direction of r_p' and r_p''.
  CHECK(worst1[0] <= 1e-6);
  CHECK(worst1[1] <= 1e-4);
  CHECK(worst1[2] <= 0.1);  // of 90 m/s^2
  CHECK(worst2[0] <= 1e-7);
  CHECK(worst2[1] <= 1e-6);
  CHECK(worst2[2] <= 1e-5);
}

TEST_CASE_TEMPLATE("Case 1: the lead-in starts at rest on the contour and joins the loop C2", S, float, double) {
  const Case1Ellipse<S> c;
  PathPoint<S> p0, before, end, after;
  REQUIRE(c.evaluate(S(0), p0).ok());
  REQUIRE(c.evaluate(S(-1), before).ok());
  REQUIRE(c.evaluate(c.duration(), end).ok());
  REQUIRE(c.evaluate(c.duration() + S(1), after).ok());
  // At rest: the min-jerk step has h(0) = h'(0) = 0, so r_p' and r_p'' vanish exactly.
  CHECK(p0.velocity.norm() == S(0));
  CHECK(p0.acceleration.norm() == S(0));
  CHECK(end.velocity.norm() == S(0));
  CHECK(end.acceleration.norm() == S(0));
  CHECK(before.position == p0.position);
  CHECK(after.position == end.position);
  CHECK(before.velocity.norm() == S(0));
  CHECK(after.velocity.norm() == S(0));
  // The start lies on eq. (29), 0.15 * 1.3 / 2 = 97.5 mm of arc before u = 0, on the
  // flat middle of the branch (the documented u = -1.541).
  S u0 = S(0);
  REQUIRE(c.contour_parameter(S(-0.0975), u0).ok());
  CHECK(static_cast<double>(u0) == doctest::Approx(-1.5409355).epsilon(1e-6));
  const double tol_p = std::is_same_v<S, double> ? 1e-14 : 2e-7;
  CHECK((p0.position.template cast<double>() - ellipse(static_cast<double>(u0))).norm() <= tol_p);
  CHECK(std::abs(arc_length_by_chords(static_cast<double>(u0), 0, 20000) - 0.0975) <=
        (std::is_same_v<S, double> ? 1e-13 : 2e-7));

  if constexpr (std::is_same_v<S, double>) {
    // Every point of the motion, lead-in and lead-out included, lies on the ellipse: in
    // the frame of its axes (1/200 along (-sqrt3, 0, 1)/2, 1/10 along y) a^2 + b^2 = 1,
    // normal part 0.
    const Vec3d centre(0.55, 0, 0.65), minor = Vec3d(-std::sqrt(3.0), 0, 1) / 2, normal = Vec3d(1, 0, std::sqrt(3.0)) / 2;
    double worst = 0;
    for (double t = 0; t <= c.duration(); t += 1e-3) {
      const Vec3d d = at(c, t).position - centre;
      const double a = d.dot(minor) / 0.005, b = d.y() / 0.1;
      worst = std::max({worst, std::abs(a * a + b * b - 1) * 0.005, std::abs(d.dot(normal))});
    }
    CHECK(worst <= 1e-15);
    // One-sided limits at the two junctions: the jumps over 2 delta are what smooth
    // motion gives, |r_p'| 2 delta, |r_p''| 2 delta, |r_p'''| 2 delta with |r_p''| <= 100
    // m/s^2 and |r_p'''| <= V^3 / rho^2 = 5.4e4 -> 1e5 m/s^3. A kink in the feed (h'(1) != 0)
    // would jump r_p'' by ~0.2 m/s^2.
    const double delta = 1e-9;
    for (const double tj : {c.loop_begin(), c.loop_end()}) {
      CAPTURE(tj);
      const PathPoint<double> l = at(c, tj - delta), r = at(c, tj + delta);
      CHECK((r.position - l.position).norm() <= 0.15 * 2 * delta * 1.001 + 1e-15);
      CHECK((r.velocity - l.velocity).norm() <= 100 * 2 * delta + 1e-13);
      CHECK((r.acceleration - l.acceleration).norm() <= 1e5 * 2 * delta + 1e-11);
      // And r_p is C2 across the junction: its central differences there give r_p', r_p''
      // (the jump of r^(4), 6 V h'''(1) / T^2 ~ 5 m/s^4, adds h^2 * 5 / 12 ~ 4e-9).
      const auto position = [&](double t) { return at(c, t).position; };
      const PathPoint<double> m = at(c, tj);
      CHECK((first_derivative(position, tj, fd_velocity_step) - m.velocity).norm() <= fd_velocity_tolerance);
      CHECK((second_derivative(position, tj, fd_acceleration_step) - m.acceleration).norm() <=
            fd_acceleration_tolerance);
      CHECK(std::abs(m.velocity.norm() - 0.15) <= 1e-14);
    }
  }
}

TEST_CASE_TEMPLATE("Case 2: the four cusps at t = k/2 have zero path velocity", S, float, double) {
  const Vec3d tips[5] = {{0.55, 0, 0.2}, {0.5, 0.05, 0.2}, {0.45, 0, 0.2}, {0.5, -0.05, 0.2}, {0.55, 0, 0.2}};
  // cos(pi/2) rounds to eps-sized values, so "zero" is |r_p'| <= 0.15 pi * 2 eps.
  const double eps = static_cast<double>(std::numeric_limits<S>::epsilon());
  for (int k = 0; k <= 4; ++k) {
    CAPTURE(k);
    PathPoint<S> p;
    REQUIRE(Case2Astroid<S>::evaluate(S(0.5) * S(k), p).ok());
    CHECK(static_cast<double>(p.velocity.norm()) <= 0.15 * pi * 2 * eps * 4);
    CHECK((p.position.template cast<double>() - tips[k]).norm() <= 0.6 * 4 * eps);
    // Away from the cusps the path moves: |r_p'| >= 0.01 m/s 0.05 s off each.
    PathPoint<S> q;
    REQUIRE(Case2Astroid<S>::evaluate(S(0.5) * S(k) + S(0.05), q).ok());
    CHECK(q.velocity.norm() > S(0.01));
  }
}

TEST_CASE_TEMPLATE("Orientation: Case 1 constant, Case 2 point-to-point with bounded acceleration", S, float, double) {
  const double eps = static_cast<double>(std::numeric_limits<S>::epsilon());
  const auto expected = [](double theta, double psi) {
    return Eigen::Quaterniond(Eigen::AngleAxisd(psi, Vec3d::UnitZ()) * Eigen::AngleAxisd(theta, Vec3d::UnitY()));
  };
  const auto distance = [](const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
    return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm());
  };
  for (double t : {-1.0, 0.0, 1.3, 4.0}) {
    CHECK(distance(Case1Ellipse<S>::orientation(static_cast<S>(t)).template cast<double>(), expected(pi / 6, 0)) <=
          8 * eps);
  }
  // End values of the P2P profile at the cusps t = k / 2: theta pi <-> 17 pi / 18, psi 0 <-> pi / 4.
  const double ends[5][2] = {{pi, 0}, {17 * pi / 18, pi / 4}, {pi, 0}, {17 * pi / 18, pi / 4}, {pi, 0}};
  for (int k = 0; k <= 4; ++k) {
    CAPTURE(k);
    const Vec3d angles = Case2Astroid<S>::xyz_angles(S(0.5) * S(k)).template cast<double>();
    CHECK(std::abs(angles.x()) == 0.0);
    CHECK(std::abs(angles.y() - ends[k][0]) <= 8 * eps);
    CHECK(std::abs(angles.z() - ends[k][1]) <= 8 * eps);
    CHECK(distance(Case2Astroid<S>::orientation(S(0.5) * S(k)).template cast<double>(), expected(ends[k][0], ends[k][1])) <=
          8 * eps);
  }
  if constexpr (std::is_same_v<S, double>) {
    // Angular velocity w = log(R(t+h) R(t-h)^T) / 2h and acceleration (w(t+h) - w(t-h)) / 2h
    // by Eigen's AngleAxis; h = 1e-4: truncation h^2 |w'''| / 6 < 1e-7, roundoff 1e-8.
    const double h = 1e-4;
    const auto omega = [&](double t) {
      return Vec3d(rotation_vector(Case2Astroid<double>::rotation(t + h) *
                                   Case2Astroid<double>::rotation(t - h).transpose()) /
                   (2 * h));
    };
    const auto angles = [](double t) { return Case2Astroid<double>::xyz_angles(t); };
    const double bound = Case2Astroid<double>::max_angular_acceleration();
    double worst_alpha = 0, worst_theta = 0, worst_psi = 0;
    for (double t = 0; t <= 2.0 + 1e-12; t += 1e-3) {
      worst_alpha = std::max(worst_alpha, ((omega(t + h) - omega(t - h)) / (2 * h)).norm());
      const Vec3d dd = second_derivative(angles, t, 1e-3);
      worst_theta = std::max(worst_theta, std::abs(dd.y()));
      worst_psi = std::max(worst_psi, std::abs(dd.z()));
    }
    MESSAGE("Case 2 orientation: max |alpha| ", worst_alpha, " rad/s^2 (bound ", bound, "), max |theta''| ",
            worst_theta, " (bound ", pi * pi * pi / 9, "), max |psi''| ", worst_psi, " (bound ", pi * pi * pi / 2, ")");
    CHECK(worst_alpha <= bound + 1e-5);
    CHECK(worst_alpha >= bound * (1 - 1e-6));  // attained at the turns, the cusps t = k / 2
    CHECK(worst_theta <= pi * pi * pi / 9 + 1e-7);
    CHECK(worst_psi <= pi * pi * pi / 2 + 1e-7);
    for (double t : {0.0, 0.5, 1.0, 1.5, 2.0}) CHECK(omega(t).norm() <= 1e-9);  // at rest at the cusps
  }
}

TEST_CASE_TEMPLATE("sample_reference: grid, exact samples, metric range, errors", S, float, double) {
  const Case1Ellipse<S> c1;
  auto ref = make_reference<S, 27000>();
  for (const double rate : {1000.0, 5000.0}) {
    CAPTURE(rate);
    REQUIRE(contour::paper::sample_reference(c1, static_cast<S>(rate), *ref).ok());
    CHECK(ref->finalized());
    CHECK(ref->t0() == S(0));
    CHECK(ref->dt() == S(1) / static_cast<S>(rate));
    const std::int32_t n = ref->size();
    // Last sample at or after the end of motion (at rest), the one before it earlier.
    CHECK(ref->time(n - 1) >= c1.duration() * (S(1) - S(1e-6)));
    CHECK(ref->time(n - 2) < c1.duration());
    CHECK(ref->sample_velocity(n - 1).norm() == S(0));
    CHECK(ref->sample_velocity(0).norm() == S(0));
    // The metric range is the loop [loop_begin, loop_end] (1.3 s at k = 1.3 rate).
    CHECK(ref->metric_begin() == static_cast<std::int32_t>(std::lround(1.3 * rate)));
    CHECK(ref->time(ref->metric_end() - 1) <= c1.loop_end());
    CHECK(ref->time(ref->metric_end()) > c1.loop_end());
    for (const std::int32_t k : {std::int32_t{0}, ref->metric_begin(), n / 2, n - 1}) {
      PathPoint<S> p;
      REQUIRE(c1.evaluate(ref->time(k), p).ok());
      // Stored as offsets from the origin: equal to the rounding of the sum.
      CHECK((ref->sample_position(k) - p.position).norm() <= S(4) * std::numeric_limits<S>::epsilon());
      CHECK(ref->sample_velocity(k) == p.velocity);
    }
  }
  REQUIRE(contour::paper::sample_reference(Case2Astroid<S>{}, S(1000), *ref).ok());
  CHECK(ref->size() == 2001);
  CHECK(ref->metric_begin() == 0);
  CHECK(ref->metric_end() == 2001);

  // Errors leave a reference that does not fit untouched.
  auto small = make_reference<S, 1000>();
  REQUIRE(small->reset(S(0), S(0.5)).ok());
  for (int k = 0; k < 3; ++k) REQUIRE(small->push_back(Vec3<S>(S(k), S(0), S(0)), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  CHECK(contour::paper::sample_reference(Case2Astroid<S>{}, S(1000), *small) ==
        Status(StatusCode::capacity_exceeded, 1000));
  for (const S bad : {S(0), S(-1000), std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity()}) {
    CHECK(contour::paper::sample_reference(c1, bad, *small) == Status(StatusCode::invalid_argument));
  }
  CHECK(small->size() == 3);
  CHECK(small->dt() == S(0.5));
  CHECK(small->sample_position(2).x() == S(2));
  // Exactly full fits: Case 2 at 499.5 Hz spans its 2 s in 999 steps, 1000 samples.
  CHECK(contour::paper::sample_reference(Case2Astroid<S>{}, S(499.5), *small).ok());
  CHECK(small->size() == 1000);
}

namespace {

// Reachability walk: IK warm-started along the sampled path from a seed found for the
// first sample among a few candidates; collects the margins.
struct Reach {
  double min_singular = 1e9, min_q5 = 1e9, min_limit_margin = 1e9, max_jump = 0;
  int worst_joint = -1, failures = 0, first_failure = -1;
};

template <typename S, std::int32_t N>
Reach walk(const SampledReference<S, N>& ref) {
  using namespace contour;
  const SerialChain<S, 6> model = racer3::model<S>();
  ChainData<S, 6> data;
  const double margin_required = 5 * pi / 180;
  const auto pose = [&](std::int32_t k) {
    Pose<S> p;
    p.position = ref.sample_position(k);
    p.rotation = ref.sample_orientation(k).toRotationMatrix();
    return p;
  };
  // Candidate seeds: elbow up / wrist bent either way, the two q4 branches.
  const double candidates[][6] = {{0, 0.5, -1.6, 0, -1.6, -3.1}, {0, 0.3, -0.5, 0, 1.0, 0},
                                  {0, 0.3, -0.5, 0, 0.8, 0},    {0, 0.2, -1.2, 0, 1.2, 0}};
  JointVector<S, 6> q;
  bool seeded = false;
  IkOptions<S> first;
  first.max_iterations = 300;
  for (const auto& c : candidates) {
    JointVector<S, 6> seed;
    for (int i = 0; i < 6; ++i) seed[i] = static_cast<S>(c[i]);
    if (!inverse_kinematics(model, data, pose(0), seed, first, q).ok()) continue;
    bool inside = true;
    for (int i = 0; i < 6; ++i) {
      inside = inside && static_cast<double>(q[i] - model.joints[i].q_min) >= margin_required &&
               static_cast<double>(model.joints[i].q_max - q[i]) >= margin_required;
    }
    if (inside && std::abs(q[4]) >= S(0.1)) {
      seeded = true;
      MESSAGE("first-sample seed ", contour::test::str(seed.transpose()), " -> q ", contour::test::str(q.transpose()));
      break;
    }
  }
  REQUIRE_MESSAGE(seeded, "no candidate seed reaches the first sample");
  Reach r;
  const IkOptions<S> options;
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    JointVector<S, 6> next = q;
    const Status s = inverse_kinematics(model, data, pose(k), q, options, next);
    if (!s.ok()) {
      if (r.failures++ == 0) r.first_failure = k;
      continue;
    }
    if (k > 0) r.max_jump = std::max(r.max_jump, static_cast<double>((next - q).cwiseAbs().maxCoeff()));
    q = next;
    REQUIRE(forward_kinematics_jacobian(model, data, q).ok());
    r.min_singular = std::min(r.min_singular, static_cast<double>(min_singular_value(data.jacobian)));
    r.min_q5 = std::min(r.min_q5, static_cast<double>(std::abs(q[4])));
    for (int i = 0; i < 6; ++i) {
      const double m = std::min(static_cast<double>(q[i] - model.joints[i].q_min),
                                static_cast<double>(model.joints[i].q_max - q[i]));
      if (m < r.min_limit_margin) {
        r.min_limit_margin = m;
        r.worst_joint = i + 1;
      }
    }
  }
  return r;
}

}  // namespace

TEST_CASE_TEMPLATE("Both cases are reachable by racer3::model() (100 mm tool) at 1 kHz", S, float, double) {
  auto ref = make_reference<S, 6000>();
  const char* names[2] = {"Case 1 (lead-in, loop, lead-out)", "Case 2"};
  for (int which = 0; which < 2; ++which) {
    CAPTURE(which);
    const Status built = which == 0 ? contour::paper::sample_reference(Case1Ellipse<S>{}, S(1000), *ref)
                                    : contour::paper::sample_reference(Case2Astroid<S>{}, S(1000), *ref);
    REQUIRE(built.ok());
    const Reach r = walk(*ref);
    MESSAGE(std::string(names[which]), " (", std::string(std::is_same_v<S, double> ? "double" : "float"), "): ", ref->size(),
            " samples, IK failures ", r.failures, ", min singular value ", r.min_singular, ", min |q5| ", r.min_q5,
            " rad, worst joint-limit margin ", r.min_limit_margin * 180 / pi, " deg (joint ", r.worst_joint,
            "), max joint step ", r.max_jump, " rad per sample");
    CHECK_MESSAGE(r.failures == 0, "first IK failure at sample ", r.first_failure);
    CHECK(r.min_singular >= 0.03);                   // away from every singularity
    CHECK(r.min_q5 >= 0.1);                          // away from the wrist singularity q5 = 0
    CHECK(r.min_limit_margin >= 5 * pi / 180);       // 5 deg inside every joint limit
    CHECK(r.max_jump <= 0.01);                       // one IK branch: < 10 rad/s at 1 kHz
  }
}
