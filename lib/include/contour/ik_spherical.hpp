// Closed-form inverse kinematics of 6R arms with a spherical wrist (the COMAU Racer3's
// geometry), beside the damped least squares solver of kinematics.hpp for general chains.
//
// Geometry (standard DH, kinematics.hpp): |alpha_1| = |alpha_3| = |alpha_4| = pi/2,
// alpha_2 = 0, alpha_5 = -alpha_4, alpha_6 = 0; d_2 = d_3 = d_5 = 0; a_4 = a_5 = a_6 = 0.
// The shoulder may be offset (a_1), the elbow too (a_3), and d_1, a_2, d_4, d_6 are free.
// Then joints 4-6 turn about axes through one point, the wrist centre
//     W = p_flange - d_6 z_6,
// which joints 1-3 alone place:
// - theta_1: joints 2 and 3 turn about axes parallel to z_1, and W lies in the plane
//   through o_1 normal to z_1: W_y cos(theta_1) - W_x sin(theta_1) = 0, so
//   theta_1 = atan2(W_y, W_x) or that + pi (shoulder front / back);
// - theta_2, theta_3: in frame 1's (x_1, y_1) plane,
//     W - o_1 = a_2 (c_2, s_2) + a_3 (c_23, s_23) + e d_4 (-s_23, c_23),  e = -sin(alpha_3),
//   a two-link arm of lengths a_2 and L = sqrt(a_3^2 + d_4^2) with the second link turned
//   by beta = atan2(e d_4, a_3): cos(theta_3 + beta) = (|W - o_1|^2 - a_2^2 - L^2) / (2 a_2 L)
//   (elbow up / down: the two signs of theta_3 + beta);
// - theta_4..6: R_36 = R_03^T R_06 = Rz(theta_4) Rx(alpha_4) Rz(theta_5) Rx(-alpha_4) Rz(theta_6)
//   = Rz(theta_4) Ry(-sin(alpha_4) theta_5) Rz(theta_6), Z-Y-Z Euler angles (wrist flip:
//   the two signs of the middle angle).
// Eight branches at most. Each theta is turned into the robot's q (theta = sign q + offset)
// at the 2 pi turn nearest the seed inside the joint's limits. The seed's own branch (its
// shoulder side, the sign of its theta_3 + beta, the sign of its sin(theta_5) term) is
// solved first and kept when it lies inside every limit, so a path solved sample by
// sample stays on the seed's branch at the cost of one branch; otherwise all eight are
// solved and the one nearest the seed (largest joint difference) inside the limits is
// kept. The result is then checked by forward kinematics against the tolerances of
// IkOptions and, where roundoff near a boundary of the formulas (a stretched arm,
// cos(theta_3 + beta) near +-1; the wrist near sin(theta_5) = 0) leaves it outside them,
// polished by the damped least squares solver from it.
#pragma once

#include "contour/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace contour {

// Whether the chain has the geometry above, as SerialChain::make() found it
// (spherical_wrist_geometry, kinematics.hpp).
template <typename S>
[[nodiscard]] inline bool has_spherical_wrist(const SerialChain<S, 6>& model) {
  return model.spherical_wrist;
}

namespace detail {

// std::round(v) (halves away from zero) by a truncating conversion where |v| < 2^30,
// instead of the library call: v - trunc(v) is exact there.
template <typename S>
[[nodiscard]] inline S nearest_integer(S v) {
  if (!(std::abs(v) < S(1073741824))) return std::round(v);
  const S whole = static_cast<S>(static_cast<std::int32_t>(v));
  const S part = v - whole;
  return part >= S(0.5) ? whole + S(1) : (part <= S(-0.5) ? whole - S(1) : whole);
}

// The whole turns in `angle` (rad), nearest integer, by the reciprocal of 2 pi (a
// multiplication): it differs from the quotient's only where that is within an ulp or
// two of a half-integer, an angle pi from a whole turn, where either count is as near.
template <typename S>
[[nodiscard]] inline S whole_turns(S angle) {
  return nearest_integer(angle * (S(1) / (S(2) * pi_v<S>)));
}

// q of joint i for the DH angle theta, at the 2 pi turn nearest `near` inside the limits;
// false when no turn is inside them.
template <typename S>
[[nodiscard]] inline bool joint_from_theta(const DhJoint<S>& j, S theta, S near, S& q) {
  const S two_pi = S(2) * pi_v<S>;
  const S raw = (theta - j.offset) * j.sign;  // sign is +-1: its own inverse
  // (A seed pi away, where whole_turns may round either way, the other turn's test below
  // decides.)
  S best = raw + two_pi * whole_turns(near - raw);
  if (best < j.q_min) best += two_pi;
  if (best > j.q_max) best -= two_pi;
  if (!(best >= j.q_min && best <= j.q_max)) return false;
  // The other turn may be nearer the seed and also inside.
  const S other = best + (best < near ? two_pi : -two_pi);
  if (other >= j.q_min && other <= j.q_max && std::abs(other - near) < std::abs(best - near)) best = other;
  q = best;
  return true;
}


// What every branch of one solve shares: the wrist centre W of the target, the flange's
// rotation, and the arm's lengths.
template <typename S>
struct WristProblem {
  Mat3<S> flange_rotation = Mat3<S>::Identity();
  Vec3<S> w = Vec3<S>::Zero();  // the wrist centre
  S a1 = S(0), d1 = S(0), a2 = S(0);
  S length = S(0), beta = S(0);  // the forearm from joint 3 to W: |(a3, d4)| and its angle
  S sa1 = S(0), sa4 = S(0);
  S base_angle = S(0);  // atan2(W_y, W_x)
  S base_cos = S(1), base_sin = S(0);  // its cosine and sine, (W_x, W_y) / |(W_x, W_y)|
};

template <typename S>
[[nodiscard]] inline WristProblem<S> wrist_problem(const SerialChain<S, 6>& model, const Pose<S>& target) {
  const std::array<DhJoint<S>, 6>& j = model.joints;
  WristProblem<S> wp;
  // The flange from the TCP: R_f = R_t R_tool^T, p_f = p_t - R_f p_tool.
  if (model.tool.rotation == Mat3<S>::Identity()) {
    wp.flange_rotation = target.rotation;  // the product's every entry, exactly
  } else {
    wp.flange_rotation.noalias() = target.rotation * model.tool.rotation.transpose();
  }
  const Vec3<S> flange_position = target.position - wp.flange_rotation * model.tool.position;
  wp.w = flange_position - j[5].d * wp.flange_rotation.col(2);
  wp.a1 = j[0].a;
  wp.d1 = j[0].d;
  wp.a2 = j[1].a;
  wp.length = model.forearm_length;
  wp.beta = model.forearm_angle;
  wp.sa1 = model.sin_alpha[0];
  wp.sa4 = model.sin_alpha[3];
  // R_36 at theta_4..6 = 0 is Rx(alpha_4 + alpha_5 + alpha_6) = I for this geometry.
  // W on the base axis (a shoulder singularity: any theta_1 places it) keeps the angle 0
  // with its cosine 1 and sine 0, whatever the signs of the zeros.
  const S radial = std::sqrt(wp.w.x() * wp.w.x() + wp.w.y() * wp.w.y());
  if (radial > S(0)) {
    wp.base_angle = arctan2(wp.w.y(), wp.w.x());
    wp.base_cos = wp.w.x() / radial;
    wp.base_sin = wp.w.y() / radial;
  }
  return wp;
}

// One branch: shoulder 0 / 1 (theta_1 = atan2(W_y, W_x) or + pi), elbow 0 / 1 (the sign
// of theta_3 + beta), wrist 0 / 1 (the sign of the middle Z-Y-Z angle), into q (each
// joint the turn nearest the seed). False when it does not exist (W out of its reach)
// or leaves a joint limit. `well_conditioned`: the elbow's sin(theta_3 + beta) and the
// wrist's sin(b) are at least 0.1, where each angle carries at most ~10 ulps of error
// and the closed form is exact to roundoff (no forward kinematics check needed).
template <typename S>
[[nodiscard]] inline bool wrist_branch(const SerialChain<S, 6>& model, const WristProblem<S>& wp,
                                       const JointVector<S, 6>& seed, int shoulder, int up, int flip,
                                       JointVector<S, 6>& q, bool& well_conditioned) {
  const std::array<DhJoint<S>, 6>& j = model.joints;
  const S conditioned_cos = std::sqrt(S(1) - S(0.01));
  const S conditioned_sin = S(0.1);
  const S theta1 = wp.base_angle + (shoulder == 1 ? pi_v<S> : S(0));
  const S c1 = shoulder == 1 ? -wp.base_cos : wp.base_cos;
  const S s1 = shoulder == 1 ? -wp.base_sin : wp.base_sin;
  // Frame 1: x_1 = (c1, s1, 0), y_1 = sin(alpha_1) z_0, z_1 = -sin(alpha_1) (-s1, c1, 0).
  const Vec3<S> x1(c1, s1, S(0));
  const Vec3<S> y1(S(0), S(0), wp.sa1);
  const Vec3<S> z1 = -wp.sa1 * Vec3<S>(-s1, c1, S(0));
  const Vec3<S> r = wp.w - Vec3<S>(wp.a1 * c1, wp.a1 * s1, wp.d1);
  const S px = r.dot(x1), py = r.dot(y1);
  const S cos_elbow = (px * px + py * py - wp.a2 * wp.a2 - wp.length * wp.length) / (S(2) * wp.a2 * wp.length);
  if (!(std::abs(cos_elbow) <= S(1) + S(64) * std::numeric_limits<S>::epsilon())) return false;
  // acos of the clamped cosine as atan2 of its sine: phi's sine and cosine without a
  // round trip through the angle.
  const S c_phi = std::min(S(1), std::max(S(-1), cos_elbow));
  const S sin_elbow = std::sqrt((S(1) - c_phi) * (S(1) + c_phi));
  well_conditioned = std::abs(cos_elbow) <= conditioned_cos;
  const S s_phi = up == 0 ? sin_elbow : -sin_elbow;
  const S phi = arctan2(s_phi, c_phi);  // theta_3 + beta
  const S theta3 = phi - wp.beta;
  // theta_2 = atan2(py, px) - atan2(B, A), the second the shoulder-to-W direction in the
  // two-link arm (A = a_2 + L cos phi, B = L sin phi), as one angle: the difference's
  // sine and cosine (the joint's 2 pi turn is chosen below).
  const S arm_x = wp.a2 + wp.length * c_phi, arm_y = wp.length * s_phi;
  const S theta2 = arctan2(py * arm_x - px * arm_y, px * arm_x + py * arm_y);
  // R_03 = [x_3 y_3 z_3]: in frame 1's plane x_3 = c23 x1 + s23 y1, y'_3 = -s23 x1 + c23 y1,
  // then alpha_3 (cos 0): y_3 = sin(alpha_3) z_1, z_3 = -sin(alpha_3) y'_3.
  S s23, c23;
  sin_cos(theta2 + theta3, s23, c23);
  Mat3<S> r03;
  r03.col(0) = c23 * x1 + s23 * y1;
  r03.col(1) = model.sin_alpha[2] * z1;
  r03.col(2) = -model.sin_alpha[2] * (-s23 * x1 + c23 * y1);
  Mat3<S> m;
  m.noalias() = r03.transpose() * wp.flange_rotation;
  const S sin_b = std::sqrt(m(0, 2) * m(0, 2) + m(1, 2) * m(1, 2));
  well_conditioned = well_conditioned && sin_b >= conditioned_sin;
  const S sigma = flip == 0 ? S(1) : S(-1);
  const S b = arctan2(sigma * sin_b, m(2, 2));
  S theta4, theta6;
  if (sin_b > S(16) * std::numeric_limits<S>::epsilon()) {
    theta4 = arctan2(sigma * m(1, 2), sigma * m(0, 2));
    theta6 = arctan2(sigma * m(2, 1), -sigma * m(2, 0));
  } else {
    // Wrist singular: only theta_4 + theta_6 (b = 0) is defined; theta_4 stays the seed's.
    theta4 = j[3].sign * seed[3] + j[3].offset;
    theta6 = arctan2(m(1, 0), m(0, 0)) - theta4;
  }
  const S theta[6] = {theta1, theta2, theta3, theta4, -wp.sa4 * b, theta6};
  for (int i = 0; i < 6; ++i) {
    if (!joint_from_theta(j[static_cast<std::size_t>(i)], theta[i], seed[i], q[i])) return false;
  }
  return true;
}

// The branch of the seed: its shoulder, elbow and wrist signs, as wrist_branch numbers them.
template <typename S>
inline void seed_branch(const SerialChain<S, 6>& model, const WristProblem<S>& wp, const JointVector<S, 6>& seed,
                        int& shoulder, int& up, int& flip) {
  const std::array<DhJoint<S>, 6>& j = model.joints;
  // (An angle at +-pi, where whole_turns may round either way, is a seed on the
  // boundary between two branches, where they meet.)
  const auto wrap = [](S angle) { return angle - S(2) * pi_v<S> * whole_turns(angle); };
  const S theta1_seed = j[0].sign * seed[0] + j[0].offset;
  const S theta3_seed = j[2].sign * seed[2] + j[2].offset;
  const S theta5_seed = j[4].sign * seed[4] + j[4].offset;
  shoulder = std::abs(wrap(theta1_seed - wp.base_angle)) <= pi_v<S> / S(2) ? 0 : 1;
  up = wrap(theta3_seed + wp.beta) >= S(0) ? 0 : 1;
  // The sign of sin(-sin(alpha_4) theta_5): its angle wrapped into [-pi, pi] is >= 0.
  flip = wrap(-wp.sa4 * theta5_seed) >= S(0) ? 0 : 1;
}

// The branch for `seed`: its own where that exists inside the limits (then
// `well_conditioned` says whether the closed form alone is exact, wrist_branch), else
// the one of the other seven whose joints are nearest the seed (max norm; then
// `well_conditioned` is false: the caller checks). False when no branch exists.
template <typename S>
[[nodiscard]] inline bool nearest_branch(const SerialChain<S, 6>& model, const WristProblem<S>& wp,
                                         const JointVector<S, 6>& seed, JointVector<S, 6>& best_q,
                                         bool& well_conditioned) {
  int seed_shoulder = 0, seed_up = 0, seed_flip = 0;
  seed_branch(model, wp, seed, seed_shoulder, seed_up, seed_flip);
  if (wrist_branch(model, wp, seed, seed_shoulder, seed_up, seed_flip, best_q, well_conditioned)) return true;
  well_conditioned = false;
  S best_distance = std::numeric_limits<S>::max();
  for (int branch = 0; branch < 8; ++branch) {
    JointVector<S, 6> q = seed;
    bool conditioned = false;
    if (!wrist_branch(model, wp, seed, branch / 4, (branch / 2) % 2, branch % 2, q, conditioned)) continue;
    const S distance = (q - seed).cwiseAbs().maxCoeff();
    if (distance < best_distance) {
      best_distance = distance;
      best_q = q;
    }
  }
  return best_distance < std::numeric_limits<S>::max();
}

// The solver itself, for a chain whose geometry the caller has checked.
template <typename S>
[[nodiscard]] inline Status spherical_wrist_solve(const SerialChain<S, 6>& model, ChainData<S, 6>& data,
                                                  const Pose<S>& target, const JointVector<S, 6>& seed,
                                                  const IkOptions<S>& options, JointVector<S, 6>& q_out,
                                                  IkReport<S>* report) {
  int bad = 0;
  if (!all_finite(target.position, &bad)) return Status(StatusCode::non_finite_input, bad);
  if (!all_finite(target.rotation, &bad)) return Status(StatusCode::non_finite_input, 3 + bad);
  if (!all_finite(seed, &bad)) return Status(StatusCode::non_finite_input, bad);
  if (!valid(options)) return Status(StatusCode::invalid_argument);
  const WristProblem<S> wp = wrist_problem(model, target);
  // The seed's own branch first: where it exists inside the limits it is the nearest
  // (a path solved sample by sample), so the other seven are tried only otherwise.
  JointVector<S, 6> best_q = seed;
  bool well_conditioned = false;
  if (!nearest_branch(model, wp, seed, best_q, well_conditioned)) {
    // No branch: the wrist centre is out of reach, or every branch leaves a joint limit.
    // The damped least squares solver from the seed then says which, as it would alone
    // (its status and report: the iterations it spent, the pose error it stalled at).
    return inverse_kinematics(model, data, target, seed, options, q_out, report);
  }
  if (well_conditioned) {
    if (report != nullptr) *report = IkReport<S>{};
    q_out = best_q;
    return Status::success();
  }

  // The check, and the polish where roundoff left the closed form outside the tolerances.
  CONTOUR_TRY(forward_kinematics_pose(model, data, best_q));
  const Vec6<S> err = pose_error(target, data.tcp);
  IkReport<S> local;
  IkReport<S>& rep = report != nullptr ? *report : local;
  rep = IkReport<S>{};
  rep.position_error = err.template head<3>().norm();
  rep.orientation_error = err.template tail<3>().norm();
  if (rep.position_error <= options.position_tolerance && rep.orientation_error <= options.orientation_tolerance) {
    q_out = best_q;
    return Status::success();
  }
  return inverse_kinematics(model, data, target, best_q, options, q_out, report);
}

}  // namespace detail

// Closed-form inverse kinematics (top of the file), the branch nearest `seed`. Same
// contract as inverse_kinematics (on success q_out is within the tolerances and the
// joint limits) except that data is scratch: it holds no kinematics of q_out; on failure q_out is
// untouched and the status says why: invalid_argument (options, or a chain without this
// geometry), non_finite_input; where no branch exists (the wrist centre out of reach,
// every branch outside a joint limit) or the polish fails, the damped least squares
// solver's own ik_not_converged, ik_singular or ik_joint_limit. report->iterations
// counts the damped least squares iterations (0: the closed form met the tolerances;
// its errors are 0, not measured, where the closed form was well conditioned).
template <typename S>
[[nodiscard]] inline Status spherical_wrist_inverse_kinematics(const SerialChain<S, 6>& model, ChainData<S, 6>& data,
                                                               const Pose<S>& target, const JointVector<S, 6>& seed,
                                                               const IkOptions<S>& options, JointVector<S, 6>& q_out,
                                                               IkReport<S>* report = nullptr) {
  if (!has_spherical_wrist(model)) return Status(StatusCode::invalid_argument);
  return detail::spherical_wrist_solve(model, data, target, seed, options, q_out, report);
}

// The solver for `model`: the closed form where the chain has a spherical wrist of the
// geometry above, damped least squares otherwise.
template <typename S, int Dof>
[[nodiscard]] inline Status solve_inverse_kinematics(const SerialChain<S, Dof>& model, ChainData<S, Dof>& data,
                                                     const Pose<S>& target, const JointVector<S, Dof>& seed,
                                                     const IkOptions<S>& options, JointVector<S, Dof>& q_out,
                                                     IkReport<S>* report = nullptr) {
  if constexpr (Dof == 6) {
    if (options.closed_form && has_spherical_wrist(model)) {
      return detail::spherical_wrist_solve(model, data, target, seed, options, q_out, report);
    }
  }
  return inverse_kinematics(model, data, target, seed, options, q_out, report);
}

}  // namespace contour
