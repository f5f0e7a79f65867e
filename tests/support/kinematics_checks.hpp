// Checks shared by the kinematics suites: the TCP pose of a joint vector by the
// library's forward kinematics (REQUIRE'd to succeed), and the angle between two
// rotations measured independently of the library's so3_log.
#pragma once

#include "contour/kinematics.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

namespace contour::test {

template <typename S, int Dof>
Pose<S> fk_tcp(const SerialChain<S, Dof>& model, const JointVector<S, Dof>& q) {
  ChainData<S, Dof> data;
  const Status s = forward_kinematics(model, data, q);
  REQUIRE(s.ok());
  return data.tcp;
}

// Rotation angle between two rotation matrices from the Frobenius norm of their
// difference, ||A - B||_F = 2 sqrt(2) sin(angle / 2): independent of so3_log, and
// accurate for small angles (the difference of nearly equal entries is exact).
template <typename S>
S rotation_distance(const Mat3<S>& a, const Mat3<S>& b) {
  const S f = (a - b).norm();
  return S(2) * std::asin(std::min(S(1), f / (S(2) * std::sqrt(S(2)))));
}

}  // namespace contour::test
