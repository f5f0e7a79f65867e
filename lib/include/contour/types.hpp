// Fixed-size types over a Scalar template parameter: float on the Cortex-M4F target,
// double on the host. Nothing here has a dynamic size.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>

namespace contour {

template <typename S> using Vec3 = Eigen::Matrix<S, 3, 1>;
template <typename S> using Vec6 = Eigen::Matrix<S, 6, 1>;
template <typename S> using Mat3 = Eigen::Matrix<S, 3, 3>;
template <typename S> using Mat6 = Eigen::Matrix<S, 6, 6>;
template <typename S> using Quat = Eigen::Quaternion<S>;
template <typename S, int Dof> using JointVector = Eigen::Matrix<S, Dof, 1>;
// The geometric Jacobian: rows 0-2 linear velocity, rows 3-5 angular velocity, both
// in the base frame; one column per joint.
template <typename S, int Dof> using Jacobian = Eigen::Matrix<S, 6, Dof>;

// A rigid transform as rotation and translation, composed without 4x4 products.
template <typename S>
struct Pose {
  Mat3<S> rotation = Mat3<S>::Identity();
  Vec3<S> position = Vec3<S>::Zero();

  [[nodiscard]] static Pose identity() { return Pose{}; }

  // this * other
  [[nodiscard]] Pose compose(const Pose& other) const {
    Pose out;
    out.rotation.noalias() = rotation * other.rotation;
    out.position.noalias() = rotation * other.position;
    out.position += position;
    return out;
  }
  [[nodiscard]] Vec3<S> apply(const Vec3<S>& point) const { return rotation * point + position; }
};

template <typename S>
[[nodiscard]] inline bool all_finite(const S* values, int count, int* first_bad = nullptr) {
  for (int i = 0; i < count; ++i) {
    if (!std::isfinite(values[i])) {
      if (first_bad != nullptr) *first_bad = i;
      return false;
    }
  }
  return true;
}

template <typename Derived>
[[nodiscard]] inline bool all_finite(const Eigen::MatrixBase<Derived>& m, int* first_bad = nullptr) {
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    if (!std::isfinite(m(i))) {
      if (first_bad != nullptr) *first_bad = static_cast<int>(i);
      return false;
    }
  }
  return true;
}

template <typename S> constexpr S pi_v = S(3.14159265358979323846264338327950288);

}  // namespace contour
