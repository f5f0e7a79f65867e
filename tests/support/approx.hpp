// Small comparison helpers shared by the host suites. Tolerances are never hidden in
// here: every call site passes its own, stated and justified next to it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace contour::test {

template <typename S> constexpr S eps = std::numeric_limits<S>::epsilon();

// Largest absolute element of a - b (infinity when either has a NaN).
template <typename A, typename B>
typename A::Scalar max_abs_diff(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  using S = typename A::Scalar;
  S worst = S(0);
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const S d = std::abs(a(i, j) - b(i, j));
      if (!(d <= worst)) worst = std::isnan(d) ? std::numeric_limits<S>::infinity() : d;
    }
  }
  return worst;
}

// Largest absolute coefficient difference of two quaternions, up to their common sign
// (q and -q are one rotation).
template <typename S>
S quat_diff_up_to_sign(const Eigen::Quaternion<S>& a, const Eigen::Quaternion<S>& b) {
  return std::min(max_abs_diff(a.coeffs(), b.coeffs()), max_abs_diff(a.coeffs(), (-b.coeffs()).eval()));
}

// Rotation angle, in [0, pi], of a * b^-1 for unit quaternions; computed with atan2 of
// the relative quaternion, which is accurate at every angle (unlike acos of a dot).
template <typename S>
S angle_between(const Eigen::Quaternion<S>& a, const Eigen::Quaternion<S>& b) {
  const Eigen::Quaternion<S> d = a * b.conjugate();
  return S(2) * std::atan2(d.vec().norm(), std::abs(d.w()));
}

// x wrapped into [-pi, pi].
template <typename S>
S wrap_angle(S x) {
  return std::remainder(x, S(2) * S(3.14159265358979323846264338327950288));
}

}  // namespace contour::test
