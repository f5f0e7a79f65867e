// The cubic Hermite segment that both references interpolate with: the task reference
// (reference.hpp, per axis of the TCP position) and the joint reference
// (joint_reference.hpp, per joint). For end values x_k, x_k+1 and end tangents m0, m1
// in units per segment (dt times the time derivative), with delta = x_k+1 - x_k,
//     x(tau) - x_k = a tau + b tau^2 + c tau^3,   tau in [0, 1],
//     a = m0,   b = 3 delta - 2 m0 - m1,   c = m0 + m1 - 2 delta,
// evaluated by Horner's rule, with its first and second tau-derivatives. Templated on
// the vector type (Vec3, JointVector): every caller rounds the same way.
//
// The three evaluations return Eigen expressions, not vectors: the caller's own
// expression (x_k + cubic_offset(...), cubic_rate(...) / dt) is then evaluated in one
// loop as if written out, with no temporary vector (on the target a temporary costs
// loads and stores in the 5 kHz tick). The expressions refer to a, b and c: pass
// named vectors that outlive the statement, never temporaries.
#pragma once

namespace contour {

// a, b, c of the segment from delta and the end tangents.
template <typename V>
inline void hermite_coefficients(const V& delta, const V& m0, const V& m1, V& a, V& b, V& c) {
  using S = typename V::Scalar;
  a = m0;
  b = S(3) * delta - S(2) * m0 - m1;
  c = m0 + m1 - S(2) * delta;
}

// x(tau) - x_k = tau (a + tau (b + tau c)).
template <typename V, typename S>
[[nodiscard]] inline auto cubic_offset(const V& a, const V& b, const V& c, S tau) {
  return tau * (a + tau * (b + tau * c));
}

// dx/dtau = a + tau (2 b + 3 tau c).
template <typename V, typename S>
[[nodiscard]] inline auto cubic_rate(const V& a, const V& b, const V& c, S tau) {
  return a + tau * (S(2) * b + S(3) * tau * c);
}

// d2x/dtau2 = 2 b + 6 tau c.
template <typename V, typename S>
[[nodiscard]] inline auto cubic_curvature(const V& b, const V& c, S tau) {
  return S(2) * b + S(6) * tau * c;
}

}  // namespace contour
