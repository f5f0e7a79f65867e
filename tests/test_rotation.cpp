// Rotations (lib/include/contour/rotation.hpp): elementary rotations, the XYZ angles
// R = Rz(psi) Ry(theta) Rx(phi), quaternions, the SO(3) exponential and logarithm,
// slerp (paper eq. 11) and the orientation error of eq. (4).
//
// References are independent of the code under test: hand values, Eigen::AngleAxis and
// Eigen::Quaternion (whose own conversions are not used by rotation.hpp except in
// quaternion_from_rotation, which is checked against AngleAxis-built quaternions),
// products of the elementary rotations, and invariants.
//
// Tolerances are multiples of the unit roundoff eps of the scalar (float 1.19e-7,
// double 2.22e-16), so one statement covers both precisions; each is derived from the
// few roundings of the operation next to it.
#include "contour/rotation.hpp"

#include "support/approx.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <type_traits>
#include <vector>

using contour::Mat3;
using contour::Quat;
using contour::Vec3;
using contour::test::angle_between;
using contour::test::eps;
using contour::test::max_abs_diff;
using contour::test::quat_diff_up_to_sign;
using contour::test::str;
using contour::test::wrap_angle;

namespace {

constexpr double pi = 3.14159265358979323846;

template <typename S>
Mat3<S> mat(double a00, double a01, double a02, double a10, double a11, double a12, double a20,
            double a21, double a22) {
  Mat3<S> m;
  m << S(a00), S(a01), S(a02), S(a10), S(a11), S(a12), S(a20), S(a21), S(a22);
  return m;
}

template <typename S>
Quat<S> angle_axis_quat(S angle, const Vec3<S>& axis) {
  return Quat<S>(Eigen::AngleAxis<S>(angle, axis));
}

template <typename S>
Mat3<S> angle_axis_matrix(S angle, const Vec3<S>& axis) {
  return Eigen::AngleAxis<S>(angle, axis).toRotationMatrix();
}

// Rotation matrix of a rotation vector through Eigen (reference for so3_exp).
template <typename S>
Mat3<S> reference_exp(const Vec3<S>& v) {
  const S angle = v.norm();
  if (angle == S(0)) return Mat3<S>::Identity();
  return angle_axis_matrix<S>(angle, (v / angle).eval());
}

template <typename S>
bool finite(const Vec3<S>& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

}  // namespace

// ---------------------------------------------------------------------------------
// Elementary rotations
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("rotation_x/y/z: hand values at pi/2, pi/3 and -pi/6", S, float, double) {
  // Right-handed rotations of the basis vectors (counter-clockwise seen from the tip of
  // the axis): Rx(pi/2) y = z, Ry(pi/2) z = x, Rz(pi/2) x = y.
  // cos(pi/3) = 1/2, sin(pi/3) = sqrt(3)/2; cos(-pi/6) = sqrt(3)/2, sin(-pi/6) = -1/2.
  // Tolerance 4 eps: the angle argument is rounded to S (<= 1 eps at |angle| < 2) and
  // libm sin/cos add <= 1 ulp; the exact entries 0 and 1 are copied.
  const S tol = S(4) * eps<S>;
  const double h = std::sqrt(3.0) / 2.0;

  CHECK(max_abs_diff(contour::rotation_x(S(pi / 2)), mat<S>(1, 0, 0, 0, 0, -1, 0, 1, 0)) <= tol);
  CHECK(max_abs_diff(contour::rotation_y(S(pi / 2)), mat<S>(0, 0, 1, 0, 1, 0, -1, 0, 0)) <= tol);
  CHECK(max_abs_diff(contour::rotation_z(S(pi / 2)), mat<S>(0, -1, 0, 1, 0, 0, 0, 0, 1)) <= tol);

  CHECK(max_abs_diff(contour::rotation_x(S(pi / 3)), mat<S>(1, 0, 0, 0, 0.5, -h, 0, h, 0.5)) <= tol);
  CHECK(max_abs_diff(contour::rotation_y(S(pi / 3)), mat<S>(0.5, 0, h, 0, 1, 0, -h, 0, 0.5)) <= tol);
  CHECK(max_abs_diff(contour::rotation_z(S(pi / 3)), mat<S>(0.5, -h, 0, h, 0.5, 0, 0, 0, 1)) <= tol);

  CHECK(max_abs_diff(contour::rotation_x(S(-pi / 6)), mat<S>(1, 0, 0, 0, h, 0.5, 0, -0.5, h)) <= tol);
  CHECK(max_abs_diff(contour::rotation_y(S(-pi / 6)), mat<S>(h, 0, -0.5, 0, 1, 0, 0.5, 0, h)) <= tol);
  CHECK(max_abs_diff(contour::rotation_z(S(-pi / 6)), mat<S>(h, 0.5, 0, -0.5, h, 0, 0, 0, 1)) <= tol);

  // Angle 0 is exactly the identity (cos 0 = 1, sin 0 = 0 exactly).
  CHECK(contour::rotation_x(S(0)) == Mat3<S>::Identity());
  CHECK(contour::rotation_y(S(0)) == Mat3<S>::Identity());
  CHECK(contour::rotation_z(S(0)) == Mat3<S>::Identity());
}

TEST_CASE_TEMPLATE("rotation_x/y/z: orthonormal, det 1, composition adds angles", S, float, double) {
  contour::test::Rng rng(101);
  const int n = contour::test::cases(500);
  CONTOUR_RANDOM_INFO(rng, n);
  // Orthonormality and det: a few roundings of products of entries <= 1: 4 eps.
  // R(a) R(b) = R(a + b): the rounded sum a + b (|a + b| <= 2 pi, half an ulp <= 2 eps),
  // trig (1 ulp each) and one 3x3 product (2 eps): 8 eps.
  const S tol_orth = S(4) * eps<S>;
  const S tol_comp = S(8) * eps<S>;
  for (int k = 0; k < n; ++k) {
    const S a = rng.uniform<S>(-pi, pi);
    const S b = rng.uniform<S>(-pi, pi);
    CAPTURE(a);
    CAPTURE(b);
    using Fn = Mat3<S> (*)(S);
    const std::array<Fn, 3> fns{&contour::rotation_x<S>, &contour::rotation_y<S>, &contour::rotation_z<S>};
    for (int axis = 0; axis < 3; ++axis) {
      CAPTURE(axis);
      const Mat3<S> r = fns[static_cast<std::size_t>(axis)](a);
      CHECK(max_abs_diff((r * r.transpose()).eval(), Mat3<S>::Identity()) <= tol_orth);
      CHECK(std::abs(r.determinant() - S(1)) <= tol_orth);
      CHECK(max_abs_diff(fns[static_cast<std::size_t>(axis)](-a), r.transpose()) <= S(2) * eps<S>);
      const Mat3<S> composed = r * fns[static_cast<std::size_t>(axis)](b);
      CHECK(max_abs_diff(composed, fns[static_cast<std::size_t>(axis)](a + b)) <= tol_comp);
    }
  }
}

// ---------------------------------------------------------------------------------
// XYZ angles
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("rotation_from_xyz_angles equals Rz(psi) Ry(theta) Rx(phi)", S, float, double) {
  // Hand values: one angle at a time gives the elementary rotation about that fixed axis.
  CHECK(max_abs_diff(contour::rotation_from_xyz_angles(Vec3<S>(S(0.3), S(0), S(0))),
                     contour::rotation_x(S(0.3))) <= S(2) * eps<S>);
  CHECK(max_abs_diff(contour::rotation_from_xyz_angles(Vec3<S>(S(0), S(0.3), S(0))),
                     contour::rotation_y(S(0.3))) <= S(2) * eps<S>);
  CHECK(max_abs_diff(contour::rotation_from_xyz_angles(Vec3<S>(S(0), S(0), S(0.3))),
                     contour::rotation_z(S(0.3))) <= S(2) * eps<S>);
  // [pi/2, pi/2, 0] gives Ry(pi/2) Rx(pi/2), worked out on the basis vectors:
  // Rx(pi/2): x -> x, y -> z, z -> -y; then Ry(pi/2): x -> -z, y -> y, z -> x. So
  // x -> -z, y -> z -> x, z -> -y -> -y: columns (0,0,-1), (1,0,0), (0,-1,0).
  CHECK(max_abs_diff(contour::rotation_from_xyz_angles(Vec3<S>(S(pi / 2), S(pi / 2), S(0))),
                     mat<S>(0, 1, 0, 0, 0, -1, -1, 0, 0)) <= S(4) * eps<S>);

  contour::test::Rng rng(102);
  const int n = contour::test::cases(1000);
  CONTOUR_RANDOM_INFO(rng, n);
  // Each entry of the closed form and of the product is a sum of <= 2 products of
  // <= 3 trig values (1 ulp each): <= 6 eps apart; 8 eps.
  const S tol = S(8) * eps<S>;
  for (int k = 0; k < n; ++k) {
    const Vec3<S> a(rng.uniform<S>(-pi, pi), rng.uniform<S>(-pi, pi), rng.uniform<S>(-pi, pi));
    INFO("angles = ", str(a));
    const Mat3<S> product = contour::rotation_z(a.z()) * contour::rotation_y(a.y()) * contour::rotation_x(a.x());
    CHECK(max_abs_diff(contour::rotation_from_xyz_angles(a), product) <= tol);
  }
}

TEST_CASE_TEMPLATE("xyz_angles_from_rotation: random round trips", S, float, double) {
  contour::test::Rng rng(103);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  const S spi = contour::pi_v<S>;
  for (int k = 0; k < n; ++k) {
    // (a) angles -> R -> angles inside the principal range, away from the lock
    // (|theta| <= pi/2 - 0.05, so 1/cos(theta) <= 20). atan2 of entries that carry their
    // own relative precision: a few ulps of the result (|angle| <= pi: ulp <= 2 eps);
    // 16 eps absolute.
    const Vec3<S> a(rng.uniform<S>(-pi, pi), rng.uniform<S>(-pi / 2 + 0.05, pi / 2 - 0.05),
                    rng.uniform<S>(-pi, pi));
    INFO("angles = ", str(a));
    const Mat3<S> r = contour::rotation_from_xyz_angles(a);
    const Vec3<S> b = contour::xyz_angles_from_rotation(r);
    INFO("returned = ", str(b));
    CHECK(std::abs(wrap_angle(b.x() - a.x())) <= S(16) * eps<S>);
    CHECK(std::abs(b.y() - a.y()) <= S(16) * eps<S>);
    CHECK(std::abs(wrap_angle(b.z() - a.z())) <= S(16) * eps<S>);
    CHECK(std::abs(b.x()) <= spi);
    CHECK(std::abs(b.y()) <= spi / S(2));
    CHECK(std::abs(b.z()) <= spi);

    // (b) A general rotation (Haar-random, built by Eigen: orthonormal to roundoff only)
    // -> angles -> R. Tolerance 32 eps: the input is orthonormal to ~3 eps, atan2/sqrt/
    // sin/cos add 1 ulp each and the rebuild ~6 eps; a well-conditioned extraction stays
    // below 8 eps at every theta.
    const Mat3<S> g = rng.rotation<S>();
    INFO("R = ", str(g));
    const Vec3<S> c = contour::xyz_angles_from_rotation(g);
    INFO("angles(R) = ", str(c));
    CHECK(finite(c));
    CHECK(max_abs_diff(contour::rotation_from_xyz_angles(c), g) <= S(32) * eps<S>);
    CHECK(std::abs(c.x()) <= spi);
    CHECK(std::abs(c.y()) <= spi / S(2));
    CHECK(std::abs(c.z()) <= spi);
  }
}

TEST_CASE_TEMPLATE("sin_cos: one reduction and Cephes' polynomials, within 2 ulp; sin_cos_batch the same bits",
                   S, float, double) {
  contour::test::Rng rng(139);
  const int n = contour::test::cases(20000);
  CONTOUR_RANDOM_INFO(rng, n);
  // Against sin and cos in long double. |x| <= 4 (every joint angle of the chains here):
  // 2 ulp of the value; to the reduction's range (float |x| <= 8192, double |x| <= 2^20):
  // 2 ulp of 1 absolute (the reduction's own error is far below).
  const S range = std::is_same<S, float>::value ? S(8192) : S(1048576);
  const auto ulp = [](long double v) {
    int e = 0;
    std::frexp(v, &e);
    return std::ldexp(1.0L, e - std::numeric_limits<S>::digits);
  };
  const long double ulp_of_one = std::ldexp(1.0L, -std::numeric_limits<S>::digits);
  double worst_near = 0, worst_far = 0;
  for (int k = 0; k < n; ++k) {
    const bool near = k % 2 == 0;
    const S x = near ? rng.uniform<S>(-4, 4) : rng.uniform<S>(-double(range), double(range));
    S s = 0, c = 0;
    contour::sin_cos(x, s, c);
    // The batch's lane k % 6 of six angles, the others random too: the same bits.
    S xs[6], bs[6], bc[6];
    for (int i = 0; i < 6; ++i) xs[i] = rng.uniform<S>(-4, 4);
    xs[k % 6] = x;
    contour::sin_cos_batch(xs, bs, bc);
    CHECK((bs[k % 6] == s && bc[k % 6] == c && std::signbit(bs[k % 6]) == std::signbit(s)));
    const long double ts = std::sin(static_cast<long double>(x)), tc = std::cos(static_cast<long double>(x));
    const long double es = std::abs(static_cast<long double>(s) - ts), ec = std::abs(static_cast<long double>(c) - tc);
    INFO("x = " << x << " sin " << s << " cos " << c);
    if (near) {
      const double e = double(std::max(es / ulp(ts), ec / ulp(tc)));
      worst_near = std::max(worst_near, e);
      CHECK(e <= 2.0);
    } else {
      const double e = double(std::max(es, ec) / ulp_of_one);
      worst_far = std::max(worst_far, e);
      CHECK(e <= 2.0);
    }
  }
  MESSAGE("sin_cos: worst " << worst_near << " ulp for |x| <= 4, " << worst_far << " ulp of 1 for |x| <= "
                            << range);
  // The quadrants' exact values and signs, zeros, and what goes to the library.
  S s = 0, c = 0;
  contour::sin_cos(S(0), s, c);
  CHECK((s == S(0) && !std::signbit(s) && c == S(1)));
  contour::sin_cos(S(-0.0), s, c);
  CHECK((s == S(0) && std::signbit(s) && c == S(1)));
  const S half_pi = contour::pi_v<S> / 2;
  for (int q = -4; q <= 4; ++q) {
    contour::sin_cos(S(q) * half_pi, s, c);
    INFO("quadrant " << q);
    CHECK(std::abs(s - S(std::sin(q * 1.5707963267948966L))) <= S(8) * eps<S>);
    CHECK(std::abs(c - S(std::cos(q * 1.5707963267948966L))) <= S(8) * eps<S>);
  }
  // Next to the multiples of pi/2, where sin or cos is small: within |x| <= 4 still
  // 2 ulp of the value (the reduction carries pi/2 to more digits than S: three parts),
  // beyond 2 ulp of 1 as elsewhere.
  double worst_seam = 0;
  for (int q = -8; q <= 8; ++q) {
    if (q == 0) continue;
    S x = S(q * 1.5707963267948966192L);
    for (int step = 0; step < 4; ++step, x = std::nextafter(x, S(1e30))) {
      contour::sin_cos(x, s, c);
      const long double ts = std::sin(static_cast<long double>(x)), tc = std::cos(static_cast<long double>(x));
      const long double es = std::abs(static_cast<long double>(s) - ts), ec = std::abs(static_cast<long double>(c) - tc);
      INFO("x = " << x << " (" << q << " pi/2) sin " << s << " cos " << c);
      if (std::abs(x) <= S(4)) {
        const double e = double(std::max(es / ulp(ts), ec / ulp(tc)));
        worst_seam = std::max(worst_seam, e);
        CHECK(e <= 2.0);
      } else {
        CHECK(double(std::max(es, ec) / ulp_of_one) <= 2.0);
      }
    }
  }
  MESSAGE("sin_cos: worst " << worst_seam << " ulp next to the multiples of pi/2 within |x| <= 4");
  // A batch in range with zeros of both signs and a subnormal: the lanes' path, its
  // bits (the sign of sin(-0) included) those of sin_cos.
  {
    S xs[6] = {S(-0.0), S(0), S(1), S(-1), S(2), std::numeric_limits<S>::denorm_min()}, bs[6], bc[6];
    contour::sin_cos_batch(xs, bs, bc);
    for (int i = 0; i < 6; ++i) {
      S es = 0, ec = 0;
      contour::sin_cos(xs[i], es, ec);
      INFO("lane " << i << " x = " << xs[i]);
      CHECK((bs[i] == es && bc[i] == ec && std::signbit(bs[i]) == std::signbit(es)));
    }
    CHECK(std::signbit(bs[0]));
    CHECK(bs[5] == std::numeric_limits<S>::denorm_min());
  }
  for (const S x : {std::nextafter(range, S(1e30)), S(-1e12), std::numeric_limits<S>::infinity(),
                    std::numeric_limits<S>::quiet_NaN()}) {
    contour::sin_cos(x, s, c);
    INFO("x = " << x);
    CHECK(((s == std::sin(x) && c == std::cos(x)) || (std::isnan(s) && std::isnan(std::sin(x)) && std::isnan(c))));
    // In a batch beside angles in range, that lane alone goes to the library.
    S xs[6] = {S(0.5), x, S(-0.0), S(3), x, S(-2)}, bs[6], bc[6];
    contour::sin_cos_batch(xs, bs, bc);
    for (int i = 0; i < 6; ++i) {
      S es = 0, ec = 0;
      contour::sin_cos(xs[i], es, ec);
      INFO("lane " << i);
      CHECK(((bs[i] == es && bc[i] == ec && std::signbit(bs[i]) == std::signbit(es)) ||
             (std::isnan(bs[i]) && std::isnan(es) && std::isnan(bc[i]))));
    }
  }
}

TEST_CASE_TEMPLATE("arctan2: Cephes' forms in every octant, within 2 ulp (double) and 3 ulp (float)", S, float, double) {
  contour::test::Rng rng(157);
  const int n = contour::test::cases(20000);
  CONTOUR_RANDOM_INFO(rng, n);
  using contour::arctan2;
  const double bound = std::is_same<S, float>::value ? 3.0 : 2.0;
  const auto ulp = [](long double v) {
    int e = 0;
    std::frexp(v, &e);
    return std::ldexp(1.0L, e - std::numeric_limits<S>::digits);
  };
  // Against atan2 in long double: arguments of both signs and of scales 1e-6 to 1e6 each,
  // so every octant and quotients from 1e-12 to 1e12.
  double worst = 0;
  for (int k = 0; k < n; ++k) {
    const S y = rng.log_uniform<S>(1e-6, 1e6) * (rng.uniform<S>(-1, 1) < 0 ? S(-1) : S(1));
    const S x = rng.log_uniform<S>(1e-6, 1e6) * (rng.uniform<S>(-1, 1) < 0 ? S(-1) : S(1));
    const long double truth = std::atan2(static_cast<long double>(y), static_cast<long double>(x));
    const double e = double(std::abs(static_cast<long double>(arctan2(y, x)) - truth) / ulp(truth));
    INFO("y = " << y << " x = " << x << " arctan2 " << arctan2(y, x));
    worst = std::max(worst, e);
    CHECK(e <= bound);
  }
  // Near the octants' seams |y| = |x| and |y| = tan(pi/8) |x| (float) or 0.66 |x| (double).
  for (const S t : {S(1), std::nextafter(S(1), S(0)), S(0.414213562373095), S(0.66), std::nextafter(S(0.66), S(1))}) {
    for (const S sy : {S(1), S(-1)}) {
      for (const S sx : {S(1), S(-1)}) {
        for (const bool swap : {false, true}) {
          const S y = swap ? sx : sy * t, x = swap ? sy * t : sx;
          const long double truth = std::atan2(static_cast<long double>(y), static_cast<long double>(x));
          const double e = double(std::abs(static_cast<long double>(arctan2(y, x)) - truth) / ulp(truth));
          INFO("y = " << y << " x = " << x);
          worst = std::max(worst, e);
          CHECK(e <= bound);
        }
      }
    }
  }
  MESSAGE("arctan2: worst " << worst << " ulp");
  // The axes and zeros as atan2 gives them; both zero, infinities and NaN from the library.
  const S spi = contour::pi_v<S>;
  CHECK(arctan2(S(0), S(1)) == S(0));
  CHECK(std::signbit(arctan2(S(-0.0), S(1))));
  CHECK(std::abs(arctan2(S(0), S(-1)) - spi) <= eps<S> * spi);
  CHECK(std::abs(arctan2(S(-0.0), S(-1)) + spi) <= eps<S> * spi);
  CHECK(std::abs(arctan2(S(1), S(0)) - spi / 2) <= eps<S>);
  CHECK(std::abs(arctan2(S(-1), S(-0.0)) + spi / 2) <= eps<S>);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  for (const S y : {S(0), S(-0.0), S(1), inf, -inf, nan}) {
    for (const S x : {S(0), S(-0.0), inf, -inf, nan}) {
      INFO("y = " << y << " x = " << x);
      const S a = arctan2(y, x), b = std::atan2(y, x);
      CHECK(((a == b && std::signbit(a) == std::signbit(b)) || (std::isnan(a) && std::isnan(b))));
    }
  }
}

TEST_CASE_TEMPLATE("atan2_small: the series where |y| <= x / 16, the library elsewhere", S, float, double) {
  contour::test::Rng rng(131);
  const int n = contour::test::cases(4000);
  CONTOUR_RANDOM_INFO(rng, n);
  using contour::detail::atan2_small;
  // Against atan2 in long double (an independent evaluation). The series: z = y / x
  // rounded once, the polynomial's roundings (~1.5 ulp of the result): 4 eps relative.
  for (int k = 0; k < n; ++k) {
    const S x = rng.log_uniform<S>(1e-6, 1e3);
    const S y = x * rng.uniform<S>(-1.0 / 16, 1.0 / 16);
    INFO("y = " << y << " x = " << x);
    const long double truth = std::atan2(static_cast<long double>(y), static_cast<long double>(x));
    CHECK(std::abs(static_cast<long double>(atan2_small(y, x)) - truth) <=
          4.0L * static_cast<long double>(eps<S>) * std::abs(truth));
  }
  // The edge of the series, |y| = x / 16 (atan(1/16) = 0.0624188...), and just past it.
  const S edge = S(1) / S(16);
  CHECK(std::abs(atan2_small(edge, S(1)) - std::atan2(edge, S(1))) <= S(2) * eps<S> * edge);
  CHECK(atan2_small(-edge, S(1)) == -atan2_small(edge, S(1)));
  const S past = std::nextafter(edge, S(1));
  CHECK(atan2_small(past, S(1)) == contour::arctan2(past, S(1)));
  // Zeros keep their sign; x <= 0, NaN and infinities go to arctan2 unchanged.
  CHECK(std::signbit(atan2_small(S(-0.0), S(1))));
  CHECK(atan2_small(S(0), S(1)) == S(0));
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  CHECK(atan2_small(S(1e-3), S(-1)) == contour::arctan2(S(1e-3), S(-1)));
  CHECK(atan2_small(S(1e-3), S(0)) == contour::arctan2(S(1e-3), S(0)));
  CHECK(atan2_small(S(0), inf) == S(0));
  CHECK(atan2_small(S(1), inf) == contour::arctan2(S(1), inf));
  CHECK(std::isnan(atan2_small(nan, S(1))));
  CHECK(std::isnan(atan2_small(S(0), nan)));
}

TEST_CASE_TEMPLATE("xyz_angles_from_rotation: small rotations (the contouring error's) round trip", S, float, double) {
  contour::test::Rng rng(137);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  // Angles up to 0.05 rad, where every atan2 of the extraction takes the series: the
  // entries' own roundoff (a few eps absolute) dominates, 8 eps absolute.
  for (int k = 0; k < n; ++k) {
    const Vec3<S> a(rng.uniform<S>(-0.05, 0.05), rng.uniform<S>(-0.05, 0.05), rng.uniform<S>(-0.05, 0.05));
    INFO("angles = ", str(a));
    const Vec3<S> b = contour::xyz_angles_from_rotation(contour::rotation_from_xyz_angles(a));
    INFO("returned = ", str(b));
    CHECK((b - a).cwiseAbs().maxCoeff() <= S(8) * eps<S>);
  }
}

// The cuts themselves, evaluated in long double (its roundoff ~1e-19 relative, far
// below the bound): what each cut leaves out is at most 2^-54 of the value, on both
// sides of every cut, so a cut moved by a factor 2 fails.
TEST_CASE("atan_series and asin_series: what each cut leaves out, in long double") {
  using contour::detail::asin_series;
  using contour::detail::atan_series;
  const long double bound = std::ldexp(1.0L, -54);
  const long double roundoff = 16.0L * std::numeric_limits<long double>::epsilon();
  long double worst_atan = 0, worst_asin = 0;
  for (int e = -40; e <= -4; ++e) {
    for (int m = 0; m < 64; ++m) {
      const long double z = std::ldexp(1.0L + m / 64.0L, e);
      if (z <= 1.0L / 16) {
        const long double rel = std::abs(atan_series(z) - std::atan(z)) / z;
        worst_atan = std::max(worst_atan, rel);
        INFO("z = " << static_cast<double>(z) << " relative " << static_cast<double>(rel));
        CHECK(rel <= bound + roundoff);
      }
      if (z <= 1.0L / 32) {
        const long double rel = std::abs(asin_series(z) - std::asin(z)) / z;
        worst_asin = std::max(worst_asin, rel);
        INFO("x = " << static_cast<double>(z) << " relative " << static_cast<double>(rel));
        CHECK(rel <= bound + roundoff);
      }
    }
  }
  MESSAGE("worst omitted part: atan 2^" << std::log2(static_cast<double>(worst_atan)) << ", asin 2^"
                                        << std::log2(static_cast<double>(worst_asin)));
}

TEST_CASE_TEMPLATE("atan_series and asin_series: each cut of the series against long double", S, float, double) {
  contour::test::Rng rng(139);
  const int n = contour::test::cases(4000);
  CONTOUR_RANDOM_INFO(rng, n);
  using contour::detail::asin_series;
  using contour::detail::atan_series;
  // Each cut leaves out less than 2^-54 |z| and the polynomial rounds ~1.5 ulp: 2 eps
  // relative. Arguments log-uniform over every cut, with both signs.
  const auto atan_close = [](S z) {
    const long double truth = std::atan(static_cast<long double>(z));
    return std::abs(static_cast<long double>(atan_series(z)) - truth) <=
           2.0L * static_cast<long double>(eps<S>) * std::abs(truth);
  };
  const auto asin_close = [](S x) {
    const long double truth = std::asin(static_cast<long double>(x));
    return std::abs(static_cast<long double>(asin_series(x)) - truth) <=
           2.0L * static_cast<long double>(eps<S>) * std::abs(truth);
  };
  for (int k = 0; k < n; ++k) {
    const S sign = rng.uniform<S>(-1, 1) < S(0) ? S(-1) : S(1);
    const S z = sign * rng.log_uniform<S>(1e-12, 1.0 / 16);
    const S x = sign * rng.log_uniform<S>(1e-12, 1.0 / 32);
    INFO("z = " << z << " x = " << x);
    CHECK(atan_close(z));
    CHECK(asin_close(x));
  }
  // On each cut and next to it: z^2 = 2^-26 and 2^-14 (|z| = 2^-13, 2^-7), the domain's
  // ends 1/16 and 1/32.
  for (const S at : {S(1) / S(8192), S(1) / S(128), S(1) / S(16)}) {
    for (const S z : {at, std::nextafter(at, S(1)), std::nextafter(at, S(0)), -at}) {
      INFO("z = " << z);
      CHECK(atan_close(z));
    }
  }
  for (const S at : {S(1) / S(8192), S(1) / S(32)}) {
    for (const S x : {at, std::nextafter(at, S(1)), std::nextafter(at, S(0)), -at}) {
      INFO("x = " << x);
      CHECK(asin_close(x));
    }
  }
  // Zeros keep their sign; NaN stays NaN.
  CHECK(std::signbit(atan_series(S(-0.0))));
  CHECK(std::signbit(asin_series(S(-0.0))));
  CHECK(std::isnan(atan_series(std::numeric_limits<S>::quiet_NaN())));
  CHECK(std::isnan(asin_series(std::numeric_limits<S>::quiet_NaN())));
}

TEST_CASE_TEMPLATE("xyz_angles_from_rotation: the small rotation's way against the general formulas", S, float, double) {
  contour::test::Rng rng(149);
  const int n = contour::test::cases(4000);
  CONTOUR_RANDOM_INFO(rng, n);
  // The general way's formulas in long double on the same entries (theta = atan2(-R20,
  // |(R00, R10)|), psi = atan2(R10, R00), phi = atan2(n, d) as in the comment). Angles up
  // to 0.2 rad, past the short way's edges (|sin theta| = 1/32, tangents 1/16), so both
  // ways are compared: 2 eps relative (a quotient, a series, the entries' own roundoff)
  // plus 0.25 eps absolute (an angle that the roundoff of O(1) entries decides).
  const auto ld = [](S v) { return static_cast<long double>(v); };
  const long double e = static_cast<long double>(eps<S>);
  const auto close = [&](S value, long double truth) {
    return std::abs(ld(value) - truth) <= 2.0L * e * std::abs(truth) + 0.25L * e;
  };
  for (int k = 0; k < n; ++k) {
    const S scale = rng.log_uniform<S>(1e-7, 0.2);
    const Vec3<S> a(scale * rng.uniform<S>(-1, 1), scale * rng.uniform<S>(-1, 1), scale * rng.uniform<S>(-1, 1));
    const Mat3<S> r = contour::rotation_from_xyz_angles(a);
    INFO("angles = ", str(a));
    const Vec3<S> b = contour::xyz_angles_from_rotation(r);
    INFO("returned = ", str(b));
    const long double theta = std::atan2(-ld(r(2, 0)), std::sqrt(ld(r(0, 0)) * ld(r(0, 0)) + ld(r(1, 0)) * ld(r(1, 0))));
    const long double psi = std::atan2(ld(r(1, 0)), ld(r(0, 0)));
    const long double phi = std::atan2(ld(r(1, 0)) * ld(r(0, 2)) - ld(r(0, 0)) * ld(r(1, 2)),
                                       ld(r(0, 0)) * ld(r(1, 1)) - ld(r(1, 0)) * ld(r(0, 1)));
    CHECK(close(b.x(), phi));
    CHECK(close(b.y(), theta));
    CHECK(close(b.z(), psi));
  }
  // Across the short way's edge, |sin theta| = 1/32: the two ways agree to an ulp.
  const S edge = std::asin(S(1) / S(32));
  for (const S theta : {std::nextafter(edge, S(0)), edge, std::nextafter(edge, S(1))}) {
    const Vec3<S> a(S(0.01), theta, S(-0.02));
    const Vec3<S> b = contour::xyz_angles_from_rotation(contour::rotation_from_xyz_angles(a));
    INFO("angles = ", str(a), " returned = ", str(b));
    CHECK((b - a).cwiseAbs().maxCoeff() <= S(8) * eps<S>);
  }
  // A rotation whose first column is off unit length by delta: theta does not move with
  // delta to first order (the general way's does not at all). delta = 1e-8 in double,
  // 1e-4 in float, where a first-order error (theta delta) would be over 100 eps.
  const S delta = std::is_same_v<S, double> ? S(1e-8) : S(1e-4);
  for (const S theta : {S(0.03), S(-0.02), S(0.001)}) {
    const Vec3<S> a(S(0.004), theta, S(-0.005));
    Mat3<S> r = contour::rotation_from_xyz_angles(a);
    const S exact = contour::xyz_angles_from_rotation(r).y();
    r.col(0) *= S(1) + delta;
    INFO("theta = " << theta);
    CHECK(std::abs(contour::xyz_angles_from_rotation(r).y() - exact) <= S(4) * eps<S>);
  }
  // Degenerate entries (d = 0: the zero matrix, a first column along z) take the
  // general way and give its finite angles, not 0 / 0.
  for (const Mat3<S>& r : {Mat3<S>(Mat3<S>::Zero()), Mat3<S>((Mat3<S>() << 0, 0, 1, 0, 1, 0, S(-0.01), 0, 0).finished())}) {
    INFO("R = ", str(r));
    CHECK(finite(contour::xyz_angles_from_rotation(r)));
  }
}

TEST_CASE_TEMPLATE("xyz_angles_from_rotation: exactly at the gimbal lock", S, float, double) {
  // theta = +pi/2 (st = 1, ct = 0), d = psi - phi:
  //   R = [0 -sin d  cos d; 0 cos d  sin d; -1 0 0].
  // theta = -pi/2 (st = -1, ct = 0), s = psi + phi:
  //   R = [0 -sin s -cos s; 0 cos s -sin s;  1 0 0].
  // Documented result at the lock: phi = 0, theta = +-pi/2, psi = d resp. s.
  // Tolerances: the matrix entries are the rounded sin/cos of d (1 ulp); atan2 adds 1 ulp
  // of the result (|psi| <= pi: 2 eps); the rebuild at theta = S(pi/2), whose cosine is
  // not exactly 0 (6e-17 in double, -4.4e-8 = 0.37 eps in float), adds ~2 eps: 8 eps.
  for (double d : {0.0, 0.7, -2.9, pi, -pi / 2}) {
    CAPTURE(d);
    const double c = std::cos(d), s = std::sin(d);
    const Mat3<S> up = mat<S>(0, -s, c, 0, c, s, -1, 0, 0);
    const Vec3<S> a_up = contour::xyz_angles_from_rotation(up);
    INFO("angles(+lock) = ", str(a_up));
    REQUIRE(finite(a_up));
    CHECK(a_up.x() == S(0));
    CHECK(std::abs(a_up.y() - S(pi / 2)) <= S(2) * eps<S>);
    CHECK(std::abs(wrap_angle(a_up.z() - S(d))) <= S(8) * eps<S>);
    CHECK(max_abs_diff(contour::rotation_from_xyz_angles(a_up), up) <= S(8) * eps<S>);

    const Mat3<S> down = mat<S>(0, -s, -c, 0, c, -s, 1, 0, 0);
    const Vec3<S> a_down = contour::xyz_angles_from_rotation(down);
    INFO("angles(-lock) = ", str(a_down));
    REQUIRE(finite(a_down));
    CHECK(a_down.x() == S(0));
    CHECK(std::abs(a_down.y() + S(pi / 2)) <= S(2) * eps<S>);
    CHECK(std::abs(wrap_angle(a_down.z() - S(d))) <= S(8) * eps<S>);
    CHECK(max_abs_diff(contour::rotation_from_xyz_angles(a_down), down) <= S(8) * eps<S>);
  }
}

TEST_CASE_TEMPLATE("xyz_angles_from_rotation: near the gimbal lock", S, float, double) {
  // theta = +-(pi/2 - delta), delta from 1e-7 to 1e-3 (the listed decades) and
  // log-uniform random delta in [1e-9, 1e-2]; phi, psi random.
  // Two inputs per case:
  //  * structured: R = rotation_from_xyz_angles(angles), whose entries carry their own
  //    relative precision;
  //  * general: the same rotation passed through a random rotation and back,
  //    G = Q (Q^T R), orthonormal to roundoff only, like any R out of forward kinematics.
  // Both must come back finite, with theta in [-pi/2, pi/2], and rebuild their input to
  // 40 eps: the documented lock branch (|cos theta| < 16 eps, phi set to 0) rebuilds
  // R(2,1) = cos(theta) sin(phi) as 0 and R(2,2) = cos(theta) cos(phi) as cos(theta),
  // errors up to 16 eps and 2 * 16 eps; plus ~8 eps of rounding in extraction and
  // rebuild (see the random round trip, where a correct extraction stays below 8 eps).
  contour::test::Rng rng(104);
  const int n = contour::test::cases(400);
  CONTOUR_RANDOM_INFO(rng, n);
  std::vector<double> deltas{1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3};
  for (int k = 0; k < n; ++k) deltas.push_back(rng.log_uniform(1e-9, 1e-2));
  const S tol = S(40) * eps<S>;
  S worst_structured = S(0), worst_general = S(0);
  for (double delta : deltas) {
    for (double sign : {1.0, -1.0}) {
      const Vec3<S> a(rng.uniform<S>(-pi, pi), S(sign * (pi / 2 - delta)), rng.uniform<S>(-pi, pi));
      const Mat3<S> q = rng.rotation<S>();
      const Mat3<S> r = contour::rotation_from_xyz_angles(a);
      const Mat3<S> g = q * (q.transpose() * r).eval();
      CAPTURE(delta);
      INFO("angles = ", str(a));
      INFO("general R = ", str(g));
      const Vec3<S> b = contour::xyz_angles_from_rotation(r);
      const Vec3<S> c = contour::xyz_angles_from_rotation(g);
      INFO("angles(structured) = ", str(b), "  angles(general) = ", str(c));
      REQUIRE(finite(b));
      REQUIRE(finite(c));
      CHECK(std::abs(b.y()) <= contour::pi_v<S> / S(2));
      CHECK(std::abs(c.y()) <= contour::pi_v<S> / S(2));
      const S es = max_abs_diff(contour::rotation_from_xyz_angles(b), r);
      const S eg = max_abs_diff(contour::rotation_from_xyz_angles(c), g);
      CHECK(es <= tol);
      CHECK(eg <= tol);
      worst_structured = std::max(worst_structured, es);
      worst_general = std::max(worst_general, eg);
    }
  }
  MESSAGE("near-lock rebuild error (eps units): structured ", worst_structured / eps<S>,
          ", general ", worst_general / eps<S>);
}

// ---------------------------------------------------------------------------------
// Quaternions
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("quaternion_from_rotation: hand values", S, float, double) {
  // q = (cos(a/2), sin(a/2) n). Tolerance 4 eps: entries of R are 1-ulp sin/cos values;
  // Eigen's conversion takes one sqrt and one division, then normalize.
  const S tol = S(4) * eps<S>;
  const double r2 = std::sqrt(0.5);
  const Quat<S> qz = contour::quaternion_from_rotation(contour::rotation_z(S(pi / 2)));
  CHECK(std::abs(qz.w() - S(r2)) <= tol);  // cos(pi/4)
  CHECK(std::abs(qz.x()) <= tol);
  CHECK(std::abs(qz.y()) <= tol);
  CHECK(std::abs(qz.z() - S(r2)) <= tol);  // sin(pi/4)

  const Quat<S> qx = contour::quaternion_from_rotation(contour::rotation_x(S(pi / 3)));
  CHECK(std::abs(qx.w() - S(std::sqrt(3.0) / 2)) <= tol);  // cos(pi/6)
  CHECK(std::abs(qx.x() - S(0.5)) <= tol);                  // sin(pi/6)
  CHECK(std::abs(qx.y()) <= tol);
  CHECK(std::abs(qx.z()) <= tol);

  // A half turn about y: w = cos(pi/2) = 0, vector +-y; the canonical sign keeps w >= 0.
  const Quat<S> qy = contour::quaternion_from_rotation(mat<S>(-1, 0, 0, 0, 1, 0, 0, 0, -1));
  CHECK(qy.w() >= S(0));
  CHECK(std::abs(qy.w()) <= tol);
  CHECK(std::abs(std::abs(qy.y()) - S(1)) <= tol);

  // A rotation with w < 0 in its AngleAxis form (angle 3 pi/2 about z) comes back with
  // w >= 0, i.e. as the rotation by -pi/2: (cos(pi/4), 0, 0, -sin(pi/4)).
  const Quat<S> qn = contour::quaternion_from_rotation(contour::rotation_z(S(3 * pi / 2)));
  CHECK(std::abs(qn.w() - S(r2)) <= tol);
  CHECK(std::abs(qn.z() + S(r2)) <= tol);
}

TEST_CASE_TEMPLATE("quaternion_from_rotation: random rotations, w >= 0, unit", S, float, double) {
  contour::test::Rng rng(105);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  // Tolerance 8 eps on coefficients: R from Eigen's quaternion (~3 eps per entry), then
  // the conversion back (sqrt, division: ~3 eps). Unit norm: 4 eps after normalize.
  for (int k = 0; k < n; ++k) {
    Quat<S> ref = rng.quaternion<S>();
    // Near the half turn too: every 8th case has angle pi - 10^-u.
    if (k % 8 == 0) {
      const S angle = S(pi - rng.log_uniform(1e-9, 1e-2));
      ref = angle_axis_quat<S>(angle, rng.unit_vector<S>());
    }
    INFO("reference ", str(ref));
    const Mat3<S> r = ref.toRotationMatrix();
    const Quat<S> q = contour::quaternion_from_rotation(r);
    INFO("returned ", str(q));
    CHECK(q.w() >= S(0));
    CHECK(std::abs(q.norm() - S(1)) <= S(4) * eps<S>);
    CHECK(quat_diff_up_to_sign(q, ref) <= S(8) * eps<S>);
  }
}

TEST_CASE_TEMPLATE("is_unit and unit_quaternion_tolerance", S, float, double) {
  // The documented purpose of the tolerance: a unit quaternion printed with 10 (double)
  // or 7 (float) significant digits and read back is still accepted, while a quaternion
  // scaled by 1 + 10 tol is rejected.
  // Printing error per coefficient <= 0.5e-9 (double) / 0.5e-6 (float) relative; the norm
  // moves by at most sum |q_i| * that <= 2 * 0.5e-9 = 1e-9 resp. 1e-6 < 1e-5.
  const S tol = contour::unit_quaternion_tolerance<S>();
  const bool is_double = std::numeric_limits<S>::digits > 30;
  contour::test::Rng rng(106);
  const int n = contour::test::cases(500);
  CONTOUR_RANDOM_INFO(rng, n);
  for (int k = 0; k < n; ++k) {
    const Quat<S> q = rng.quaternion<S>();
    Quat<S> printed;
    for (int i = 0; i < 4; ++i) {
      char text[64];
      std::snprintf(text, sizeof text, is_double ? "%.9e" : "%.6e", static_cast<double>(q.coeffs()[i]));
      printed.coeffs()[i] = static_cast<S>(std::strtod(text, nullptr));
    }
    INFO("printed ", str(printed));
    CHECK(contour::is_unit(printed, tol));
    Quat<S> scaled = q;
    scaled.coeffs() *= S(1) + S(10) * tol;
    CHECK_FALSE(contour::is_unit(scaled, tol));
    scaled.coeffs() = q.coeffs() * (S(1) - S(10) * tol);
    CHECK_FALSE(contour::is_unit(scaled, tol));
  }
}

// ---------------------------------------------------------------------------------
// SO(3) exponential and logarithm
// ---------------------------------------------------------------------------------

namespace {
// Angles at which exp/log are probed: zero, tiny (series branch), around the series
// threshold sqrt(eps) of each precision, moderate, and close to and at pi.
template <typename S>
std::vector<double> probe_angles() {
  const double se = std::sqrt(static_cast<double>(eps<S>));
  // 1/16 and its neighbours: where so3_exp's series hands over to its trigonometry.
  const double sixteenth = 1.0 / 16.0;
  // asin(2^-5): where so3_log's series (sin^2(angle) <= 2^-10) hands over to the quaternion.
  const double log_seam = std::asin(1.0 / 32.0);
  return {0.0,  1e-12, 1e-8, 0.5 * se, se,  2.0 * se, 1e-3, log_seam * (1 - 1e-7), log_seam * (1 + 1e-7),
          sixteenth * (1 - 1e-7), sixteenth, sixteenth * (1 + 1e-7), 0.1, 0.5, 1.0, 2.0, 3.0, 3.1, pi - 1e-3, pi - 1e-6,
          pi - 1e-9, pi};
}
}  // namespace

TEST_CASE_TEMPLATE("so3_exp against Eigen::AngleAxis", S, float, double) {
  contour::test::Rng rng(107);
  const int axes = contour::test::cases(40);
  CONTOUR_RANDOM_INFO(rng, axes);
  // Tolerance 8 eps: w = angle * axis is rounded (so |w| differs from angle by ~1 eps
  // relative, moving R by <= eps * angle <= 4 eps), plus the roundings of Rodrigues'
  // formula and of Eigen's reference (~2 eps each).
  const S tol = S(8) * eps<S>;
  CHECK(contour::so3_exp(Vec3<S>::Zero().eval()) == Mat3<S>::Identity());
  // Hand value: a rotation vector along z is rotation_z.
  CHECK(max_abs_diff(contour::so3_exp(Vec3<S>(S(0), S(0), S(0.8))), contour::rotation_z(S(0.8))) <= tol);
  CHECK(max_abs_diff(contour::so3_exp(Vec3<S>(S(-2), S(0), S(0))), contour::rotation_x(S(-2))) <= tol);
  for (int k = 0; k < axes; ++k) {
    const Vec3<S> axis = rng.unit_vector<S>();
    for (double angle : probe_angles<S>()) {
      const Vec3<S> w = (S(angle) * axis).eval();
      INFO("w = ", str(w));
      const Mat3<S> r = contour::so3_exp(w);
      CHECK(max_abs_diff(r, reference_exp(w)) <= tol);
      // Rodrigues sums a K and b K^2 whose entries reach ~pi and ~2: each entry of R is
      // rounded at magnitude ~3 (3 eps), and R R^T doubles that: 16 eps.
      CHECK(max_abs_diff((r * r.transpose()).eval(), Mat3<S>::Identity()) <= S(16) * eps<S>);
    }
    // Beyond pi the exponential still is a rotation (no principal range on this side).
    const Vec3<S> big = (rng.uniform<S>(3.2, 12.0) * axis).eval();
    INFO("w = ", str(big));
    // |w| up to 12: half an ulp of the rounded angle is up to 4 eps (ulp of [8, 16) is
    // 8 eps) and sin/cos of it 1 ulp, on top of the 8 eps above: 16 eps.
    CHECK(max_abs_diff(contour::so3_exp(big), reference_exp(big)) <= S(16) * eps<S>);
  }
}

TEST_CASE_TEMPLATE("so3_log: round trips near 0, moderate, near and at pi", S, float, double) {
  contour::test::Rng rng(108);
  const int axes = contour::test::cases(40);
  CONTOUR_RANDOM_INFO(rng, axes);
  // The input R is built by Eigen from (angle, axis). Expected rotation vector:
  // angle * axis, or for an angle above pi (only float: S(pi) = pi + 8.7e-8) the same
  // rotation by 2 pi - angle about -axis. At the half turn (within 64 eps of pi) the
  // sign of the axis is not determined by R: either sign is accepted.
  // Tolerance 16 eps relative to the angle (so tiny angles are checked relatively):
  // near 0 the skew part of R carries sin(angle) n with relative precision and the
  // quaternion path keeps it; near pi the angle comes from atan2 with ~2 eps error and
  // the axis from the largest-diagonal branch with ~4 eps.
  for (int k = 0; k < axes; ++k) {
    const Vec3<S> axis = rng.unit_vector<S>();
    for (double angle_d : probe_angles<S>()) {
      const S angle = S(angle_d);
      const Mat3<S> r = angle == S(0) ? Mat3<S>::Identity() : angle_axis_matrix<S>(angle, axis);
      INFO("angle = ", angle, ", axis = ", str(axis));
      const Vec3<S> v = contour::so3_log(r);
      INFO("log = ", str(v));
      REQUIRE(finite(v));
      CHECK(v.norm() <= contour::pi_v<S> * (S(1) + S(2) * eps<S>));
      const double a = static_cast<double>(angle);
      const double principal = a > pi ? 2 * pi - a : a;
      const Vec3<S> expected = (S(a > pi ? -principal : principal) * axis).eval();
      const S tol = S(16) * eps<S> * std::max(S(principal), std::numeric_limits<S>::min());
      const S err = max_abs_diff(v, expected);
      if (pi - principal <= 64 * static_cast<double>(eps<S>)) {
        CHECK(std::min(err, max_abs_diff(v, (-expected).eval())) <= tol);
      } else {
        CHECK(err <= tol);
      }
      if (angle == S(0)) CHECK(v == Vec3<S>::Zero());
      // And back to the same R (Eigen reference exponential), 16 eps.
      CHECK(max_abs_diff(reference_exp(v), r) <= S(16) * eps<S>);
    }
  }
}

TEST_CASE_TEMPLATE("so3_log near the identity: its series against the exact log, relative to the angle", S, float,
                   double) {
  contour::test::Rng rng(111);
  const int n = contour::test::cases(20000);
  CONTOUR_RANDOM_INFO(rng, n);
  // R = exp(w) in long double rounded to S, angles 1e-9 to 0.1 (both sides of the series'
  // edge, sin^2 = 2^-10 at 0.03125): |log R - w| within 4 eps of the angle. R's skew
  // part carries the rotation vector with the relative precision of its entries: their
  // rounding costs up to sqrt(3)/2 eps of the angle, the half difference, the sum of the
  // series and its product about 1 eps each component, under 4 in all; the quaternion
  // path (quaternion_log of quaternion_from_rotation) on the same R is reported beside.
  using LVec = Eigen::Matrix<long double, 3, 1>;
  using LMat = Eigen::Matrix<long double, 3, 3>;
  double worst_series = 0, worst_quaternion = 0;
  for (int k = 0; k < n; ++k) {
    const Vec3<S> axis = rng.unit_vector<S>();
    const long double angle = static_cast<long double>(rng.log_uniform<double>(1e-9, 0.1));
    const LVec w = angle * axis.template cast<long double>().normalized();
    LMat kx;
    kx << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    const LMat exact = LMat::Identity() + std::sin(angle) / angle * kx + (1 - std::cos(angle)) / (angle * angle) * kx * kx;
    const Mat3<S> r = exact.template cast<S>();
    const Vec3<S> v = contour::so3_log(r);
    const Vec3<S> q = contour::quaternion_log(contour::quaternion_from_rotation(r));
    const long double unit = static_cast<long double>(eps<S>) * angle;
    const double es = double((v.template cast<long double>() - w).norm() / unit);
    const double eq = double((q.template cast<long double>() - w).norm() / unit);
    INFO("angle = " << double(angle) << " log " << str(v) << " quaternion path " << str(q));
    worst_series = std::max(worst_series, es);
    worst_quaternion = std::max(worst_quaternion, eq);
    CHECK(es <= 4.0);
  }
  MESSAGE("so3_log near the identity: worst " << worst_series << " eps of the angle (the quaternion path "
                                              << worst_quaternion << ")");
}

TEST_CASE_TEMPLATE("so3_log: random rotations round trip through so3_exp", S, float, double) {
  contour::test::Rng rng(109);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  // exp(log(R)) = R for Haar-random R: log ~4 eps in the rotation vector, exp ~4 eps,
  // R's own non-orthonormality ~3 eps: 16 eps.
  for (int k = 0; k < n; ++k) {
    const Mat3<S> r = rng.rotation<S>();
    INFO("R = ", str(r));
    const Vec3<S> v = contour::so3_log(r);
    CHECK(v.norm() <= contour::pi_v<S> * (S(1) + S(2) * eps<S>));
    CHECK(max_abs_diff(contour::so3_exp(v), r) <= S(16) * eps<S>);
  }
}

TEST_CASE_TEMPLATE("quaternion_exp and quaternion_log", S, float, double) {
  contour::test::Rng rng(110);
  const int axes = contour::test::cases(40);
  CONTOUR_RANDOM_INFO(rng, axes);
  // Reference for exp(v): Eigen's AngleAxis quaternion (cos(a/2), sin(a/2) n).
  // w: 4 eps absolute; the vector part relative to its size (8 eps: norm, sin, division
  // and product on each side, ~1 ulp each), so the series
  // branch below sqrt(eps) (sin(a/2)/a = 1/2 - a^2/48) is checked at full precision.
  // log(exp(v)) = v: 16 eps relative, as for so3_log.
  for (int k = 0; k < axes; ++k) {
    const Vec3<S> axis = rng.unit_vector<S>();
    for (double angle_d : probe_angles<S>()) {
      if (angle_d >= pi - 1e-9) continue;  // at pi the sign of log is free; covered by so3_log
      const S angle = S(angle_d);
      const Vec3<S> v = (angle * axis).eval();
      INFO("v = ", str(v));
      const Quat<S> q = contour::quaternion_exp(v);
      INFO("exp(v) = ", str(q));
      const Quat<S> ref = angle == S(0) ? Quat<S>::Identity() : angle_axis_quat<S>(v.norm(), (v / v.norm()).eval());
      CHECK(std::abs(q.w() - ref.w()) <= S(4) * eps<S>);
      CHECK(max_abs_diff(q.vec(), ref.vec()) <= S(8) * eps<S> * std::max(ref.vec().norm(), std::numeric_limits<S>::min()));
      CHECK(std::abs(q.norm() - S(1)) <= S(4) * eps<S>);
      const Vec3<S> back = contour::quaternion_log(q);
      CHECK(max_abs_diff(back, v) <= S(16) * eps<S> * std::max(angle, std::numeric_limits<S>::min()));
    }
  }

  // log of a random unit quaternion: the same for q and -q (exactly: the code negates),
  // angle in [0, pi], and exp(log q) is q with w >= 0. Reference log in double/long
  // double: 2 atan2(|vec|, |w|) * vec/|vec| * sign(w).
  const int n = contour::test::cases(2000);
  for (int k = 0; k < n; ++k) {
    Quat<S> q = rng.quaternion<S>();
    // Every 4th case with a tiny vector part around the series threshold of the log.
    if (k % 4 == 0) {
      const S small = rng.log_uniform<S>(0.1 * std::sqrt(static_cast<double>(eps<S>)),
                                         10 * std::sqrt(static_cast<double>(eps<S>)));
      const Vec3<S> dir = rng.unit_vector<S>();
      q = Quat<S>(std::sqrt(S(1) - small * small), small * dir.x(), small * dir.y(), small * dir.z());
    }
    INFO("q = ", str(q));
    const Vec3<S> v = contour::quaternion_log(q);
    Quat<S> minus_q = q;
    minus_q.coeffs() = -q.coeffs();
    CHECK(contour::quaternion_log(minus_q) == v);
    using Wide = long double;
    const Wide n_vec = std::sqrt(Wide(q.x()) * Wide(q.x()) + Wide(q.y()) * Wide(q.y()) + Wide(q.z()) * Wide(q.z()));
    const Wide w = q.w() < S(0) ? -Wide(q.w()) : Wide(q.w());
    const Wide sgn = q.w() < S(0) ? Wide(-1) : Wide(1);
    const Wide k_ref = n_vec > 0 ? Wide(2) * std::atan2(n_vec, w) / n_vec : Wide(2);
    const Vec3<S> ref(S(sgn * k_ref * Wide(q.x())), S(sgn * k_ref * Wide(q.y())), S(sgn * k_ref * Wide(q.z())));
    // 8 eps relative: q's norm is 1 +- 1 eps, atan2 and division 1 ulp each.
    CHECK(max_abs_diff(v, ref) <= S(8) * eps<S> * std::max(ref.norm(), std::numeric_limits<S>::min()));
    const Quat<S> e = contour::quaternion_exp(v);
    Quat<S> canonical = q;
    if (canonical.w() < S(0)) canonical.coeffs() = -canonical.coeffs();
    CHECK(max_abs_diff(e.coeffs(), canonical.coeffs()) <= S(8) * eps<S>);
  }
}

// ---------------------------------------------------------------------------------
// Slerp, paper eq. (11)
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("slerp: endpoints", S, float, double) {
  contour::test::Rng rng(111);
  const int n = contour::test::cases(1000);
  CONTOUR_RANDOM_INFO(rng, n);
  for (int k = 0; k < n; ++k) {
    const Quat<S> q1 = rng.quaternion<S>();
    const Quat<S> q2 = rng.quaternion<S>();
    INFO("q1 = ", str(q1), "  q2 = ", str(q2));
    // dt = 0: exp(0) is exactly (1, 0, 0, 0) and (1,0,0,0) * q1 = q1 exactly; only the
    // final normalization of an already unit q1 remains: 1 ulp per coefficient, 2 eps.
    const Quat<S> a = contour::slerp(q1, q2, S(0));
    CHECK(max_abs_diff(a.coeffs(), q1.coeffs()) <= S(2) * eps<S>);
    // dt = 1: exp(log(q2 q1*)) q1 = +-q2 up to a log, an exp and two products: 16 eps.
    const Quat<S> b = contour::slerp(q1, q2, S(1));
    CHECK(quat_diff_up_to_sign(b, q2) <= S(16) * eps<S>);
    CHECK(std::abs(b.norm() - S(1)) <= S(2) * eps<S>);
  }
}

TEST_CASE_TEMPLATE("slerp: rotations about one fixed axis interpolate the angle", S, float, double) {
  // Hand value: from the identity to Rz(pi/2), the midpoint is Rz(pi/4):
  // q = (cos(pi/8), 0, 0, sin(pi/8)) = (sqrt(2 + sqrt 2)/2, 0, 0, sqrt(2 - sqrt 2)/2).
  const S tol = S(16) * eps<S>;  // a log, an exp and two quaternion products
  {
    const Quat<S> q1 = Quat<S>::Identity();
    const Quat<S> q2(S(std::sqrt(0.5)), S(0), S(0), S(std::sqrt(0.5)));
    const Quat<S> mid = contour::slerp(q1, q2, S(0.5));
    CHECK(std::abs(mid.w() - S(std::sqrt(2 + std::sqrt(2.0)) / 2)) <= tol);
    CHECK(std::abs(mid.x()) <= tol);
    CHECK(std::abs(mid.y()) <= tol);
    CHECK(std::abs(mid.z() - S(std::sqrt(2 - std::sqrt(2.0)) / 2)) <= tol);
  }
  contour::test::Rng rng(112);
  const int n = contour::test::cases(500);
  CONTOUR_RANDOM_INFO(rng, n);
  for (int k = 0; k < n; ++k) {
    // q(t) about a fixed axis n from angle a to angle b (|b - a| < pi, the short way) is
    // the rotation by a + t (b - a) about n, for interpolation and extrapolation.
    const Vec3<S> axis = rng.unit_vector<S>();
    // a and b as rounded to S, so the reference uses the same end angles.
    const double a = static_cast<double>(rng.uniform<S>(-pi, pi));
    const double b = static_cast<double>(S(a + rng.uniform(-3.0, 3.0)));
    const Quat<S> q1 = angle_axis_quat<S>(S(a), axis);
    const Quat<S> q2 = angle_axis_quat<S>(S(b), axis);
    INFO("axis = ", str(axis), " a = ", a, " b = ", b);
    for (double t : {0.5, 0.1, 0.25, 0.75, 0.9, -0.5, 1.5}) {
      CAPTURE(t);
      const Quat<S> q = contour::slerp(q1, q2, S(t));
      const Quat<S> expected = angle_axis_quat<S>(S(a + t * (b - a)), axis);
      // The reference angle is rounded once more than the slerp's input angles; the
      // extrapolated ones (|t| up to 1.5) scale the errors by < 2: 32 eps.
      CHECK(quat_diff_up_to_sign(q, expected) <= S(32) * eps<S>);
    }
  }
}

TEST_CASE_TEMPLATE("slerp: nearly equal quaternions (the polynomial power) about a fixed axis", S, float, double) {
  // As above, with b - a from 1e-9 rad to 0.02 rad (log-uniform), across the half angle
  // 6.3 mrad where slerp changes from its polynomial form to the log / exp one, and t
  // in [-0.5, 1.5]. The expected rotation is built in double from the same rounded end
  // angles; the error allowed is that of the two quaternion products and the
  // normalization (8 eps), plus the rounding of the expected angle.
  contour::test::Rng rng(117);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  double worst = 0;
  for (int k = 0; k < n; ++k) {
    const Vec3<S> axis = rng.unit_vector<S>();
    const double a = static_cast<double>(rng.uniform<S>(-pi, pi));
    const double b = static_cast<double>(S(a + (rng.uniform(0.0, 1.0) < 0.5 ? -1 : 1) * rng.log_uniform<double>(1e-9, 0.02)));
    const Quat<S> q1 = angle_axis_quat<S>(S(a), axis);
    const Quat<S> q2 = angle_axis_quat<S>(S(b), axis);
    INFO("axis = ", str(axis), " a = ", a, " b = ", b);
    for (double t : {0.0, 0.1, 0.37, 0.5, 0.9, 1.0, -0.5, 1.5}) {
      CAPTURE(t);
      const Quat<S> q = contour::slerp(q1, q2, S(t));
      const Quat<S> expected = angle_axis_quat<S>(S(a + t * (b - a)), axis);
      const S err = quat_diff_up_to_sign(q, expected);
      CHECK(err <= S(16) * eps<S>);
      worst = std::max(worst, double(err));
    }
  }
  MESSAGE("slerp of nearly equal quaternions (", std::string(sizeof(S) == 8 ? "double" : "float"), "): worst ", worst);
}

// Between equal quaternions slerp returns q1 normalized without the polynomial path's
// products. On the host (no fused multiply-adds) that path gives the same bits: q q^*
// has a vector part of exact zeros (the premise, checked here on quaternions of random
// direction and norms 1 +- 1e-6), so its power is (1, 0, 0, 0) and the product with q
// is q exactly, then normalized.
TEST_CASE_TEMPLATE("slerp: equal quaternions, bit for bit the interpolation's own result", S, float, double) {
  contour::test::Rng rng(131);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  for (int k = 0; k < n; ++k) {
    Quat<S> q = angle_axis_quat<S>(rng.uniform<S>(-pi, pi), rng.unit_vector<S>());
    q.coeffs() *= S(1 + rng.uniform(-1e-6, 1e-6));
    INFO("q = ", str(Vec3<S>(q.vec())), " w = ", q.w());
    const Quat<S> delta = q * q.conjugate();
    REQUIRE(delta.x() == S(0));
    REQUIRE(delta.y() == S(0));
    REQUIRE(delta.z() == S(0));
    REQUIRE(delta.w() > S(0));
    Quat<S> expected = Quat<S>(S(1), S(0), S(0), S(0)) * q;
    expected.normalize();
    for (double t : {0.0, 0.25, 0.5, 1.0, -0.5, 1.5}) {
      CAPTURE(t);
      const Quat<S> got = contour::slerp(q, q, S(t));
      CHECK(got.coeffs() == expected.coeffs());
    }
  }
}

TEST_CASE_TEMPLATE("slerp: constant angular velocity", S, float, double) {
  // Samples at equal steps of dt are separated by the same rotation exp(w / N) in the
  // base frame, w = log(q2 q1*): equal angle and equal axis between equal steps, with
  // total angle = the angle between q1 and q2 (the shorter one, <= pi).
  contour::test::Rng rng(113);
  const int n = contour::test::cases(300);
  CONTOUR_RANDOM_INFO(rng, n);
  constexpr int steps = 16;
  // Each sample carries ~16 eps; the relative rotation of two samples ~32 eps; 64 eps.
  const S tol = S(64) * eps<S>;
  for (int k = 0; k < n; ++k) {
    const Quat<S> q1 = rng.quaternion<S>();
    const Quat<S> q2 = rng.quaternion<S>();
    INFO("q1 = ", str(q1), "  q2 = ", str(q2));
    const S total = angle_between(q2, q1);
    std::array<Quat<S>, steps + 1> samples;
    for (int i = 0; i <= steps; ++i) samples[static_cast<std::size_t>(i)] = contour::slerp(q1, q2, S(i) / S(steps));
    const Quat<S> first_step = samples[1] * samples[0].conjugate();
    for (int i = 0; i < steps; ++i) {
      CAPTURE(i);
      const Quat<S>& a = samples[static_cast<std::size_t>(i)];
      const Quat<S>& b = samples[static_cast<std::size_t>(i + 1)];
      CHECK(std::abs(angle_between(b, a) - total / S(steps)) <= tol);
      CHECK(quat_diff_up_to_sign(Quat<S>(b * a.conjugate()), first_step) <= tol);
      // Angle travelled from q1 grows linearly: (i + 1)/N of the total.
      CHECK(std::abs(angle_between(b, q1) - total * S(i + 1) / S(steps)) <= tol);
    }
  }
}

TEST_CASE_TEMPLATE("slerp: takes the shorter way when q1 . q2 < 0", S, float, double) {
  // Hand case: q1 = identity, q2 = -(cos(pi/4), 0, 0, sin(pi/4)), i.e. Rz(pi/2) with a
  // negative dot. The short path's midpoint is Rz(pi/4); the long one would be the
  // rotation by pi/4 - pi = -3pi/4 about z.
  const S tol = S(16) * eps<S>;
  {
    const Quat<S> q1 = Quat<S>::Identity();
    const Quat<S> q2(S(-std::sqrt(0.5)), S(0), S(0), S(-std::sqrt(0.5)));
    const Mat3<S> mid = contour::slerp(q1, q2, S(0.5)).toRotationMatrix();
    const double c = std::sqrt(0.5);
    CHECK(max_abs_diff(mid, mat<S>(c, -c, 0, c, c, 0, 0, 0, 1)) <= tol);
  }
  contour::test::Rng rng(114);
  const int n = contour::test::cases(1000);
  CONTOUR_RANDOM_INFO(rng, n);
  for (int k = 0; k < n; ++k) {
    const Quat<S> q1 = rng.quaternion<S>();
    Quat<S> q2 = rng.quaternion<S>();
    if (q1.dot(q2) > S(0)) q2.coeffs() = -q2.coeffs();
    INFO("q1 = ", str(q1), "  q2 = ", str(q2));
    Quat<S> q2_pos = q2;
    q2_pos.coeffs() = -q2.coeffs();
    const S total = angle_between(q2, q1);  // in [0, pi]
    for (double t : {0.25, 0.5, 0.75}) {
      CAPTURE(t);
      const Quat<S> q = contour::slerp(q1, q2, S(t));
      // The same rotation as with the sign-flipped q2 (positive dot) ...
      CHECK(quat_diff_up_to_sign(q, contour::slerp(q1, q2_pos, S(t))) <= tol);
      // ... t of the short angle from q1 and 1 - t of it from q2 (sum = total <= pi).
      CHECK(std::abs(angle_between(q, q1) - S(t) * total) <= S(32) * eps<S>);
      CHECK(std::abs(angle_between(q, q2) - S(1 - t) * total) <= S(32) * eps<S>);
    }
  }
}

// ---------------------------------------------------------------------------------
// Orientation error, paper eq. (4)
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("orientation_error: composition property", S, float, double) {
  // Hand value: about one axis the error is the difference of the angles.
  CHECK(max_abs_diff(contour::orientation_error(contour::rotation_z(S(0.9)), contour::rotation_z(S(0.2))),
                     contour::rotation_z(S(0.7))) <= S(8) * eps<S>);
  contour::test::Rng rng(115);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  // Two 3x3 products of orthonormal matrices: <= 3 eps each, plus the inputs'
  // non-orthonormality ~3 eps: 16 eps.
  for (int k = 0; k < n; ++k) {
    const Mat3<S> r = rng.rotation<S>();
    const Mat3<S> re = rng.rotation<S>();
    INFO("R = ", str(r), "  R_e = ", str(re));
    const Mat3<S> actual = re * r;
    CHECK(max_abs_diff(contour::orientation_error(actual, r), re) <= S(16) * eps<S>);
    CHECK(max_abs_diff(contour::orientation_error(r, r), Mat3<S>::Identity()) <= S(8) * eps<S>);
  }
}
