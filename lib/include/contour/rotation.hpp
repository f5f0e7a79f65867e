// Rotations: rotation matrices, unit quaternions, the paper's XYZ rotation angles,
// the SO(3) exponential and logarithm, and quaternion slerp (paper eq. 11).
//
// XYZ rotation angles. The paper gives orientations as "rotation angles (XYZ)"
// [phi, theta, psi] (eqs. 29, 30) without fixing the convention. This library uses
// rotations about the fixed base axes X, then Y, then Z (roll-pitch-yaw):
//
//     R = Rz(psi) * Ry(theta) * Rx(phi),
//
// which is also the intrinsic Z-Y'-X'' sequence. It is the convention of most robot
// controllers' XYZ/RPY pose format, and it puts the gimbal lock at theta = +-pi/2,
// away from both paper cases (Case 1 theta = pi/6; Case 2 theta near pi, which maps to
// an equivalent triple with |theta| near 0). For the small errors the paper reports
// (eq. 4), all XYZ conventions agree to first order with the rotation vector of the
// error, so the reported indexes do not depend on the choice.
//
// Angle ranges returned: phi, psi in [-pi, pi], theta in [-pi/2, pi/2].
#pragma once

#include "contour/types.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace contour {

template <typename S>
[[nodiscard]] inline Mat3<S> rotation_x(S angle) {
  const S c = std::cos(angle), s = std::sin(angle);
  Mat3<S> r;
  r << S(1), S(0), S(0), S(0), c, -s, S(0), s, c;
  return r;
}

template <typename S>
[[nodiscard]] inline Mat3<S> rotation_y(S angle) {
  const S c = std::cos(angle), s = std::sin(angle);
  Mat3<S> r;
  r << c, S(0), s, S(0), S(1), S(0), -s, S(0), c;
  return r;
}

template <typename S>
[[nodiscard]] inline Mat3<S> rotation_z(S angle) {
  const S c = std::cos(angle), s = std::sin(angle);
  Mat3<S> r;
  r << c, -s, S(0), s, c, S(0), S(0), S(0), S(1);
  return r;
}

// R = Rz(psi) Ry(theta) Rx(phi) for angles = [phi, theta, psi].
template <typename S>
[[nodiscard]] inline Mat3<S> rotation_from_xyz_angles(const Vec3<S>& angles) {
  const S cf = std::cos(angles.x()), sf = std::sin(angles.x());
  const S ct = std::cos(angles.y()), st = std::sin(angles.y());
  const S cp = std::cos(angles.z()), sp = std::sin(angles.z());
  Mat3<S> r;
  r << cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,  //
      sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,   //
      -st, ct * sf, ct * cf;
  return r;
}

namespace detail {

// atan(z) for |z| <= 1/16 by its series to z^13 / 13: an alternating series whose error
// is below its first omitted term, |z|^15 / 15 <= 1e-18 |z|, under an ulp in float and
// double.
template <typename S>
[[nodiscard]] inline S atan_to_z13(S z) {
  const S z2 = z * z;
  const S tail = S(1) / S(9) - z2 * (S(1) / S(11) - z2 * (S(1) / S(13)));
  return z * (S(1) - z2 * (S(1) / S(3) - z2 * (S(1) / S(5) - z2 * (S(1) / S(7) - z2 * tail))));
}

// asin(x) / x = 1 + x^2 / 6 + 3 x^4 / 40 + 5 x^6 / 112 + 35 x^8 / 1152 as a polynomial in
// x2 = x^2, for x^2 <= 2^-10: the first omitted term, 63 x^10 / 2816, is below 2e-17,
// and the coefficients fall, so the omitted tail is at most that term / (1 - x^2).
template <typename S>
[[nodiscard]] inline S asin_ratio(S x2) {
  const S r6 = S(1) / S(6), r3_40 = S(3) / S(40), r5_112 = S(5) / S(112), r35_1152 = S(35) / S(1152);
  return S(1) + x2 * (r6 + x2 * (r3_40 + x2 * (r5_112 + x2 * r35_1152)));
}

// atan2(y, x). Where x > 0 and |y| <= x / 16, as for every angle of a small rotation,
// atan_to_z13(y / x): a division and a polynomial, cheaper still than arctan2
// (types.hpp), which it falls back to elsewhere (and for NaN: std::atan2 through
// arctan2).
template <typename S>
[[nodiscard]] inline S atan2_small(S y, S x) {
  if (x > S(0) && S(16) * std::abs(y) <= x) return atan_to_z13(y / x);
  return arctan2(y, x);
}

// atan(z) for |z| <= 1/16 by the series of atan2_small, cut where the first omitted
// term is at most 2^-54 |z| (under half an ulp in double, far under in float):
//     z^2 <= 2^-26:  z - z^3 / 3               (omitted z^5 / 5 <= 2^-54 |z|)
//     z^2 <= 2^-14:  to z^7 / 7                (omitted z^9 / 9 <= 2^-59 |z|)
//     else:          atan_to_z13.
// An error angle of a few mrad needs four terms, not seven, and the terms it drops
// would be subnormal in float (z^8 of 1e-5 rad).
template <typename S>
[[nodiscard]] inline S atan_series(S z) {
  const S z2 = z * z;
  if (z2 <= S(1) / S(16384)) {
    if (z2 <= S(1) / S(67108864)) return z * (S(1) - z2 * (S(1) / S(3)));
    return z * (S(1) - z2 * (S(1) / S(3) - z2 * (S(1) / S(5) - z2 * (S(1) / S(7)))));
  }
  return atan_to_z13(z);
}

// asin(x) for |x| <= 1/32 by its series, cut as atan_series:
//     x^2 <= 2^-26:  x (1 + x^2 / 6)           (omitted 3 x^5 / 40 < 2^-55 |x|)
//     else:          x asin_ratio(x^2)         (omitted 63 x^11 / 2816 < 2^-55 |x|)
template <typename S>
[[nodiscard]] inline S asin_series(S x) {
  const S x2 = x * x;
  if (x2 <= S(1) / S(67108864)) return x * (S(1) + x2 * (S(1) / S(6)));
  return x * asin_ratio(x2);
}

}  // namespace detail

// The inverse of rotation_from_xyz_angles. psi and theta come from the first column;
// phi is then taken from Rz(psi)^T R = Ry(theta) Rx(phi), whose second row is
// [0, cos phi, -sin phi], a combination of O(1) entries. So near the gimbal lock, where
// psi and phi are not separable and psi is decided by two tiny entries, phi still
// completes it exactly: the result is finite and reproduces R to roundoff for any R.
// At the lock itself (|cos theta| within a few ulps of 0) phi is set to 0 and psi
// carries the whole rotation about the vertical: R(0,1) = -sin(psi -+ phi),
// R(1,1) = cos(psi -+ phi).
//   Where theta, psi and phi are small (every error of a pass) the angles take a
// shorter way, with neither square root nor trigonometry: where |sin theta| <= 1/32
// and the tangents of psi and phi are below 1/16,
//     theta = asin(s),  psi = atan(R(1,0) / R(0,0)),  phi = atan(n / d),
// n = R(1,0) R(0,2) - R(0,0) R(1,2) and d = R(0,0) R(1,1) - R(1,0) R(0,1): phi is the
// general way's atan2 of (sp R(0,2) - cp R(1,2), cp R(1,1) - sp R(0,1)) with both
// arguments times cos theta > 0, which leaves the angle as it is (d > 0, strictly: a
// degenerate R with d = 0 takes the general way). s = -R(2,0) (3 - c) / 2, c the first
// column's squared length: sin theta with that column brought to unit length to first
// order, as the general way's atan2 of -R(2,0) and |(R(0,0), R(1,0))| does not depend
// on it; so a rotation matrix whose columns are of unit length to delta gives theta
// within O(delta^2) of the general way. Both ways agree to a few eps, against the
// general formulas in long double (tests/test_rotation.cpp).
template <typename S>
[[nodiscard]] inline Vec3<S> xyz_angles_from_rotation(const Mat3<S>& r) {
  {
    const S n = r(1, 0) * r(0, 2) - r(0, 0) * r(1, 2);
    const S d = r(0, 0) * r(1, 1) - r(1, 0) * r(0, 1);
    const S c = r(0, 0) * r(0, 0) + r(1, 0) * r(1, 0) + r(2, 0) * r(2, 0);
    const S sin_theta = -r(2, 0) * (S(1.5) - S(0.5) * c);
    if (S(32) * std::abs(sin_theta) <= S(1) && S(16) * std::abs(r(1, 0)) < r(0, 0) && S(16) * std::abs(n) < d) {
      return Vec3<S>(detail::atan_series(n / d), detail::asin_series(sin_theta),
                     detail::atan_series(r(1, 0) / r(0, 0)));
    }
  }
  const S cos_theta = std::sqrt(r(0, 0) * r(0, 0) + r(1, 0) * r(1, 0));
  const S theta = detail::atan2_small(-r(2, 0), cos_theta);
  if (cos_theta <= S(16) * std::numeric_limits<S>::epsilon()) {
    return Vec3<S>(S(0), theta, arctan2(-r(0, 1), r(1, 1)));
  }
  const S psi = detail::atan2_small(r(1, 0), r(0, 0));
  // cos psi and sin psi from the first column itself: no trigonometry.
  const S cp = r(0, 0) / cos_theta, sp = r(1, 0) / cos_theta;
  const S phi = detail::atan2_small(sp * r(0, 2) - cp * r(1, 2), cp * r(1, 1) - sp * r(0, 1));
  return Vec3<S>(phi, theta, psi);
}

// Unit quaternion of a rotation matrix, with w >= 0 (the canonical sign).
template <typename S>
[[nodiscard]] inline Quat<S> quaternion_from_rotation(const Mat3<S>& r) {
  Quat<S> q(r);
  q.normalize();
  if (q.w() < S(0)) q.coeffs() = -q.coeffs();
  return q;
}

// True when |q| is 1 within tol.
template <typename S>
[[nodiscard]] inline bool is_unit(const Quat<S>& q, S tol) {
  return std::abs(q.norm() - S(1)) <= tol;
}

// The tolerance on |q| - 1 accepted for input quaternions: loose enough for values
// printed with 7 (float) or 10 (double) significant digits, tight enough to catch
// unnormalized data.
template <typename S>
[[nodiscard]] constexpr S unit_quaternion_tolerance() {
  return std::numeric_limits<S>::digits > 30 ? S(1e-9) : S(1e-5);
}

// Rotation vector (axis * angle) to unit quaternion, exp(w/2).
template <typename S>
[[nodiscard]] inline Quat<S> quaternion_exp(const Vec3<S>& rotation_vector) {
  const S angle = rotation_vector.norm();
  const S half = S(0.5) * angle;
  // sin(half)/angle; Taylor series below the point where it equals 1/2 to working precision.
  S sin_half = S(0), cos_half = S(1);
  sin_cos(half, sin_half, cos_half);
  const S k = angle > std::sqrt(std::numeric_limits<S>::epsilon())
                  ? sin_half / angle
                  : S(0.5) - angle * angle / S(48);
  return Quat<S>(cos_half, k * rotation_vector.x(), k * rotation_vector.y(), k * rotation_vector.z());
}

// Unit quaternion to rotation vector, angle in [0, pi] (the shorter way round).
template <typename S>
[[nodiscard]] inline Vec3<S> quaternion_log(const Quat<S>& q_in) {
  Quat<S> q = q_in;
  if (q.w() < S(0)) q.coeffs() = -q.coeffs();
  const Vec3<S> v = q.vec();
  const S n = v.norm();
  // angle = 2 atan2(n, w) (by its series where n <= w / 16, as for the errors and
  // corrections of a pass); the factor angle/n stays well conditioned as n -> 0.
  const S k = n > std::sqrt(std::numeric_limits<S>::epsilon())
                  ? S(2) * detail::atan2_small(n, q.w()) / n
                  : S(2) / q.w() * (S(1) - n * n / (S(3) * q.w() * q.w()));
  return k * v;
}

// SO(3) exponential (Rodrigues), finite and accurate for any angle. The coefficients
// a = sin(x)/x and b = (1 - cos(x))/x^2: 1 and 1/2 below x^2 = eps (their next terms,
// x^2 / 6 and x^2 / 24, under an ulp); up to x = 1/16 (the errors and corrections of a
// pass) by their alternating series to x^8, whose first omitted terms x^10 / 11! and
// x^10 / 12! are below 3e-20; above, from sin and cos of x/2 (sin x = 2 s c,
// 1 - cos x = 2 s^2).
template <typename S>
[[nodiscard]] inline Mat3<S> so3_exp(const Vec3<S>& w) {
  const S x2 = w.squaredNorm();
  S a = S(1), b = S(0.5);  // to working precision below x^2 = eps
  if (x2 > std::numeric_limits<S>::epsilon() && x2 <= S(1) / S(256)) {
    // (The reciprocals are constants: multiplications, not divisions.)
    const S r6 = S(1) / S(6), r20 = S(1) / S(20), r42 = S(1) / S(42), r72 = S(1) / S(72);
    const S r12 = S(1) / S(12), r30 = S(1) / S(30), r56 = S(1) / S(56), r90 = S(1) / S(90);
    a = S(1) - x2 * r6 * (S(1) - x2 * r20 * (S(1) - x2 * r42 * (S(1) - x2 * r72)));
    b = S(0.5) * (S(1) - x2 * r12 * (S(1) - x2 * r30 * (S(1) - x2 * r56 * (S(1) - x2 * r90))));
  } else if (x2 > S(1) / S(256)) {
    const S angle = std::sqrt(x2);
    S s = S(0), c = S(1);
    sin_cos(S(0.5) * angle, s, c);
    a = S(2) * s * c / angle;
    b = S(2) * s * s / x2;
  }
  Mat3<S> k;
  k << S(0), -w.z(), w.y(), w.z(), S(0), -w.x(), -w.y(), w.x(), S(0);
  return Mat3<S>::Identity() + a * k + b * (k * k);
}

// SO(3) logarithm: the rotation vector of R, angle in [0, pi].
//   Near the identity (the errors and corrections of a pass): v = vee(R - R^T) / 2 is
// sin(angle) u, so omega = asin(|v|) / |v| v, and with s^2 = |v|^2 <= 2^-10 and trace
// R > 1 (angle < pi / 2, which tells angle 0 from angle pi, where v is small too)
//     asin(s) / s = 1 + s^2 / 6 + 3 s^4 / 40 + 5 s^6 / 112 + 35 s^8 / 1152 + O(s^10)
// (detail::asin_ratio), the first omitted term 63 s^10 / 2816 below 2e-17: no square
// root and no division, and v carries the same roundoff as the quaternion's vector part
// made from R.
//   Elsewhere through the quaternion, which stays accurate near angle pi where the
// trace-based formula loses all its digits.
template <typename S>
[[nodiscard]] inline Vec3<S> so3_log(const Mat3<S>& r) {
  const Vec3<S> v = S(0.5) * Vec3<S>(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  const S s2 = v.squaredNorm();
  if (s2 <= S(1) / S(1024) && r(0, 0) + r(1, 1) + r(2, 2) > S(1)) return detail::asin_ratio(s2) * v;
  return quaternion_log(quaternion_from_rotation(r));
}

// Quaternion interpolation of paper eq. (11):
//     Q(t*) = (Q(t2) Q(t1)^*)^dt Q(t1),   dt = (t* - t1) / (t2 - t1),
// the constant-angular-velocity (slerp) path from q1 to q2, taken the shorter way.
// dt outside [0, 1] extrapolates along the same great circle.
//   Between nearly equal quaternions (the neighbouring samples of a reference: a few
// mrad apart) the power is a polynomial. With delta = (cos h, sin h u) and x = h^2,
//     delta^dt = (cos(dt h), sin(dt h) / sin(h) * sin(h) u),
//     x = asin^2(sin h) = s + s^2 / 3 + 8 s^3 / 45 + O(s^4),   s = sin^2 h,
//     cos(dt h) = 1 - a / 2 + a^2 / 24 - O(a^3),   a = dt^2 x,
//     sin(dt h) / sin(h) = dt (1 - a / 6 + a^2 / 120 - O(a^3)) (h / sin h),
//     h / sin h = 1 + x / 6 + 7 x^2 / 360 + 31 x^3 / 15120 + O(x^4),
// without a division; the first omitted terms are below a^3 / 720: under 1e-16 for
// x <= 4e-5 (h <= 6.3 mrad) and max(1, dt^2) x within that. Elsewhere the log / exp form.
//   Between equal quaternions (a reference of one orientation) the result is q1
// normalized, without the two products. Where the products are not fused (x86-64's
// default) q2 q1^* then has a vector part of exact zeros, its power is exactly
// (1, 0, 0, 0), and that path gives the same bits; where the compiler fuses them into
// multiply-adds (the Cortex-M targets) that vector part is the roundoff of a product,
// and q1 normalized is the exact answer it approximates.
template <typename S>
[[nodiscard]] inline Quat<S> slerp(const Quat<S>& q1, const Quat<S>& q2, S dt) {
  if (q1.coeffs() == q2.coeffs() && std::isfinite(dt)) return q1.normalized();
  Quat<S> delta = q2 * q1.conjugate();
  if (delta.w() < S(0)) delta.coeffs() = -delta.coeffs();
  const S s = delta.vec().squaredNorm();
  const S x = s * (S(1) + s * (S(1) / S(3) + s * (S(8) / S(45))));
  const S t2 = dt * dt;
  const S a = t2 * x;
  Quat<S> out;
  if (x <= S(4e-5) && a <= S(4e-5)) {
    // (The reciprocals are constants: multiplications, not divisions.)
    const S r6 = S(1) / S(6), r12 = S(1) / S(12), r20 = S(1) / S(20);
    const S r7_360 = S(7) / S(360), r31_15120 = S(31) / S(15120);
    const S k = dt * (S(1) - a * r6 * (S(1) - a * r20)) * (S(1) + x * (r6 + x * (r7_360 + x * r31_15120)));
    const Quat<S> power(S(1) - S(0.5) * a * (S(1) - a * r12), k * delta.x(), k * delta.y(), k * delta.z());
    out = power * q1;
  } else {
    out = quaternion_exp<S>(dt * quaternion_log(delta)) * q1;
  }
  out.normalize();
  return out;
}

// Rotation of the synchronized orientation contouring error, paper eq. (4):
// dTheta = Theta * R_o(t*)^T, the rotation that takes the reference orientation at
// t* to the actual orientation, expressed in the base frame.
template <typename S>
[[nodiscard]] inline Mat3<S> orientation_error(const Mat3<S>& actual, const Mat3<S>& reference) {
  Mat3<S> out;
  out.noalias() = actual * reference.transpose();
  return out;
}

}  // namespace contour
