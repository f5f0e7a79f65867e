// Serial-chain kinematics from standard Denavit-Hartenberg parameters: forward
// kinematics of the TCP (paper eq. 2, X = F(q)), the 6 x Dof geometric Jacobian
// (Xdot = J(q) qdot), singularity measures, and inverse kinematics by damped least
// squares warm-started from a seed.
//
// Model/Data split: a SerialChain is the constant description of the robot (it can
// live in flash); a ChainData is the preallocated workspace an algorithm writes. The
// algorithms are free functions algo(model, data, q, ...).
//
// Joint convention. Each link follows standard DH, T_i = Rz(theta_i) Tz(d_i) Tx(a_i)
// Rx(alpha_i), with theta_i = sign_i * q_i + offset_i, where q is the joint vector in
// the robot controller's convention. Joint limits and every q in this API are in the
// robot's convention; the Jacobian is with respect to that q.
#pragma once

#include "contour/rotation.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <Eigen/Cholesky>

#include <array>
#include <cmath>
#include <limits>

namespace contour {

template <typename S>
struct DhJoint {
  S a = S(0);       // link length along x_i, m
  S d = S(0);       // offset along z_{i-1}, m
  S alpha = S(0);   // twist about x_i, rad
  S offset = S(0);  // theta_i = sign * q_i + offset, rad
  S sign = S(1);    // +1 or -1
  S q_min = -pi_v<S>;  // joint limits in the robot's convention, rad
  S q_max = pi_v<S>;
};

template <typename S, int Dof>
struct SerialChain;

// Whether a chain has the geometry of ik_spherical.hpp's closed form (6 joints;
// |alpha_1| = |alpha_3| = |alpha_4| = pi/2, alpha_2 = 0, alpha_5 = -alpha_4, alpha_6 = 0;
// d_2 = d_3 = d_5 = 0; a_4 = a_5 = a_6 = 0; a_2 != 0; signs +-1), to 1e-6 in the twists'
// sines and cosines and the joint signs, 1e-9 m in the lengths. SerialChain::make()
// stores it.
template <typename S, int Dof>
[[nodiscard]] inline bool spherical_wrist_geometry(const SerialChain<S, Dof>& model) {
  if constexpr (Dof != 6) {
    return false;
  } else {
    const S tol = S(1e-6);
    const auto right = [&](int i) {
      return std::abs(std::abs(model.sin_alpha[i]) - S(1)) <= tol && std::abs(model.cos_alpha[i]) <= tol;
    };
    const auto zero_twist = [&](int i) { return std::abs(model.sin_alpha[i]) <= tol && model.cos_alpha[i] > S(0); };
    const auto zero = [&](S v) { return std::abs(v) <= S(1e-9); };
    const auto& j = model.joints;
    bool signs = true;
    for (int i = 0; i < 6; ++i) signs = signs && std::abs(std::abs(j[i].sign) - S(1)) <= tol;
    return right(0) && zero_twist(1) && right(2) && right(3) && right(4) &&
           std::abs(model.sin_alpha[3] + model.sin_alpha[4]) <= tol && zero_twist(5) && zero(j[1].d) &&
           zero(j[2].d) && zero(j[4].d) && zero(j[3].a) && zero(j[4].a) && zero(j[5].a) &&
           std::abs(j[1].a) > S(1e-6) && signs;
  }
}

template <typename S, int Dof>
struct SerialChain {
  static_assert(Dof >= 1 && Dof <= 12, "a serial chain has 1 to 12 joints");
  std::array<DhJoint<S>, Dof> joints{};
  Pose<S> tool{};  // flange to TCP

  // Derived from the rows by make(), once, not at every call of the algorithms: the
  // cos/sin of each twist, so forward kinematics evaluates only the joint's own trig,
  // and whether the geometry is that of a 6R arm with a spherical wrist, which the
  // closed-form inverse kinematics needs (ik_spherical.hpp; false for other chains and
  // for a chain assembled by hand without make()). A change of a row's a, d, alpha or
  // sign after make() needs a new make(); the joint limits and offsets may change.
  std::array<S, Dof> cos_alpha{};
  std::array<S, Dof> sin_alpha{};
  bool spherical_wrist = false;
  // With a spherical wrist, the forearm from joint 3 to the wrist centre in frame 3:
  // its length |(a_3, d_4)| and its angle atan2(-sin(alpha_3) d_4, a_3) (0 otherwise).
  S forearm_length = S(0);
  S forearm_angle = S(0);

  // Build from DH rows and a tool.
  [[nodiscard]] static SerialChain make(const std::array<DhJoint<S>, Dof>& rows, const Pose<S>& tool) {
    SerialChain chain;
    chain.joints = rows;
    chain.tool = tool;
    for (int i = 0; i < Dof; ++i) {
      chain.cos_alpha[i] = std::cos(rows[i].alpha);
      chain.sin_alpha[i] = std::sin(rows[i].alpha);
    }
    chain.spherical_wrist = spherical_wrist_geometry(chain);
    if (chain.spherical_wrist) {
      const S a3 = rows[2].a, d4 = rows[3].d;
      chain.forearm_length = std::sqrt(a3 * a3 + d4 * d4);
      chain.forearm_angle = arctan2(-chain.sin_alpha[2] * d4, a3);
    }
    return chain;
  }

  [[nodiscard]] SerialChain with_tool(const Pose<S>& new_tool) const {
    SerialChain chain = *this;
    chain.tool = new_tool;
    return chain;
  }
};

template <typename S, int Dof>
struct ChainData {
  // axis[i], origin[i]: z_{i-1} and o_{i-1}, the axis and origin of joint i in the base
  // frame (frame i-1 of DH), written by forward kinematics for the Jacobian.
  std::array<Vec3<S>, Dof> axis{};
  std::array<Vec3<S>, Dof> origin{};
  Pose<S> flange{};
  Pose<S> tcp{};
  Jacobian<S, Dof> jacobian = Jacobian<S, Dof>::Zero();
};

// Status non_finite_input (index = joint) unless every q_i is finite.
template <typename S, int Dof>
[[nodiscard]] inline Status check_joints(const JointVector<S, Dof>& q) {
  int bad = 0;
  if (!all_finite(q, &bad)) return Status(StatusCode::non_finite_input, bad);
  return Status::success();
}

// Status out_of_range (index = first joint outside its limits) or success.
template <typename S, int Dof>
[[nodiscard]] inline Status check_joint_limits(const SerialChain<S, Dof>& model,
                                               const JointVector<S, Dof>& q) {
  for (int i = 0; i < Dof; ++i) {
    if (!(q[i] >= model.joints[i].q_min && q[i] <= model.joints[i].q_max)) {
      return Status(StatusCode::out_of_range, i);
    }
  }
  return Status::success();
}

// The frame of one link in the base frame, as columns x, y, z of its rotation and its
// origin o.
template <typename S>
struct LinkFrame {
  Vec3<S> x = Vec3<S>(S(1), S(0), S(0));
  Vec3<S> y = Vec3<S>(S(0), S(1), S(0));
  Vec3<S> z = Vec3<S>(S(0), S(0), S(1));
  Vec3<S> o = Vec3<S>::Zero();
};

// One DH step, the frame of link i-1 to that of link i (Rz(theta) Tz(d) Tx(a) Rx(alpha),
// theta = sign q + offset, s and c its sine and cosine; ca, sa the cosine and sine of
// alpha), composed as columns:
// x_i = c x + s y, y' = -s x + c y, y_i = ca y' + sa z, z_i = -sa y' + ca z,
// o_i = o_{i-1} + d z_{i-1} + a x_i; 30 multiplications a link instead of a 4x4 product.
// The one home of the link step: forward kinematics and the dynamics' sweep use it.
template <typename S>
inline void dh_link(const DhJoint<S>& j, S s, S c, S ca, S sa, LinkFrame<S>& f) {
  const Vec3<S> x_new = c * f.x + s * f.y;
  const Vec3<S> y_rot = c * f.y - s * f.x;
  f.o += j.d * f.z + j.a * x_new;
  f.y = ca * y_rot + sa * f.z;
  f.z = ca * f.z - sa * y_rot;
  f.x = x_new;
}

namespace detail {
// The sines and cosines of the DH angles theta_i = sign_i q_i + offset_i of a chain,
// as the link steps ask for them. They depend on q alone, not on the link before: on a
// machine with vector registers (sin_cos_lanes) all joints are made at once
// (sin_cos_batch); on the Cortex-M targets each is made where its link step asks, which
// keeps them in registers (the values are the same bits either way). It holds the
// joints and q by reference, so both must outlive it (a temporary q is refused).
template <typename S, int Dof>
class JointTrig {
 public:
  using Joints = std::array<DhJoint<S>, static_cast<std::size_t>(Dof)>;

  JointTrig(const Joints& joints, const JointVector<S, Dof>& q) : joints_(joints), q_(q) {
    if constexpr (sin_cos_lanes) {
      S theta[Dof];
      for (int i = 0; i < Dof; ++i) theta[i] = angle(i);
      sin_cos_batch(theta, s_, c_);
    }
  }
  JointTrig(const Joints&, JointVector<S, Dof>&&) = delete;
  JointTrig(Joints&&, const JointVector<S, Dof>&) = delete;

  void get(int i, S& s, S& c) const {
    if constexpr (sin_cos_lanes) {
      s = s_[i];
      c = c_[i];
    } else {
      sin_cos(angle(i), s, c);
    }
  }

 private:
  [[nodiscard]] S angle(int i) const {
    const DhJoint<S>& j = joints_[static_cast<std::size_t>(i)];
    return j.sign * q_[i] + j.offset;
  }

  const Joints& joints_;
  const JointVector<S, Dof>& q_;
  S s_[Dof]{};
  S c_[Dof]{};
};

// The link chain of forward kinematics, for finite q: data.flange and data.tcp, and with
// Frames also each joint's axis and origin (data.axis, data.origin) for the Jacobian.
template <bool Frames, typename S, int Dof>
inline void chain_pose(const SerialChain<S, Dof>& model, ChainData<S, Dof>& data, const JointVector<S, Dof>& q) {
  const JointTrig<S, Dof> trig(model.joints, q);
  LinkFrame<S> f;
  for (int i = 0; i < Dof; ++i) {
    if constexpr (Frames) {
      data.axis[i] = f.z;
      data.origin[i] = f.o;
    }
    S s, c;
    trig.get(i, s, c);
    dh_link(model.joints[i], s, c, model.cos_alpha[i], model.sin_alpha[i], f);
  }
  data.flange.rotation.col(0) = f.x;
  data.flange.rotation.col(1) = f.y;
  data.flange.rotation.col(2) = f.z;
  data.flange.position = f.o;
  data.tcp = data.flange.compose(model.tool);
}
}  // namespace detail

// Forward kinematics of flange and TCP, F(q) of eq. (2), by dh_link link by link.
// Writes data.axis, data.origin, data.flange and data.tcp.
template <typename S, int Dof>
[[nodiscard, gnu::flatten]] inline Status forward_kinematics(const SerialChain<S, Dof>& model,
                                               ChainData<S, Dof>& data,
                                               const JointVector<S, Dof>& q) {
  CONTOUR_TRY(check_joints(q));
  detail::chain_pose<true>(model, data, q);
  return Status::success();
}

// The same pose, bit for bit, for callers that need only the pose (the learning
// update's passes, the inverse kinematics' check): writes data.flange and data.tcp and
// leaves data.axis and data.origin as they were, so jacobian_from_frames still sees the
// configuration of the last forward_kinematics call, not this one.
template <typename S, int Dof>
[[nodiscard, gnu::flatten]] inline Status forward_kinematics_pose(const SerialChain<S, Dof>& model,
                                                    ChainData<S, Dof>& data,
                                                    const JointVector<S, Dof>& q) {
  CONTOUR_TRY(check_joints(q));
  detail::chain_pose<false>(model, data, q);
  return Status::success();
}

// The geometric Jacobian at the configuration of the last forward_kinematics call:
// column i = sign_i [z_{i-1} x (p_tcp - o_{i-1}); z_{i-1}], linear and angular velocity
// of the TCP in the base frame per unit robot joint rate.
template <typename S, int Dof>
inline void jacobian_from_frames(const SerialChain<S, Dof>& model, ChainData<S, Dof>& data) {
  for (int i = 0; i < Dof; ++i) {
    const S sign = model.joints[i].sign;
    data.jacobian.template block<3, 1>(0, i) = sign * data.axis[i].cross(data.tcp.position - data.origin[i]);
    data.jacobian.template block<3, 1>(3, i) = sign * data.axis[i];
  }
}

// Forward kinematics and the geometric Jacobian in one call.
template <typename S, int Dof>
[[nodiscard]] inline Status forward_kinematics_jacobian(const SerialChain<S, Dof>& model,
                                                        ChainData<S, Dof>& data,
                                                        const JointVector<S, Dof>& q) {
  CONTOUR_TRY(forward_kinematics(model, data, q));
  jacobian_from_frames(model, data);
  return Status::success();
}

// Yoshikawa's manipulability sqrt(det(J J^T)); 0 at a singularity. For a square
// Jacobian it is |det J|.
template <typename S, int Dof>
[[nodiscard]] inline S manipulability(const Jacobian<S, Dof>& j) {
  const Mat6<S> jjt = j * j.transpose();
  return std::sqrt(std::max(S(0), jjt.determinant()));
}

// Smallest singular value of J (rows in m and rad, as J is): the distance to the
// nearest singular Jacobian in the 2-norm, the singularity measure the IK reports.
//
// One-sided Jacobi (Hestenes 1958): plane rotations applied to the columns of A = J
// make them mutually orthogonal, A V = U Sigma, and the singular values are then the
// column norms. Each rotation zeroes the inner product gamma = a_p . a_q of one pair,
// with alpha = |a_p|^2, beta = |a_q|^2, zeta = (beta - alpha) / (2 gamma),
// t = sign(zeta) / (|zeta| + sqrt(1 + zeta^2)), c = 1 / sqrt(1 + t^2), s = c t
// (Golub & Van Loan, Sec. 8.6.3). A pair counts as orthogonal when |gamma| <=
// eps sqrt(alpha beta); the sweeps over all pairs converge quadratically (6 to 8 for a
// 6 x 6 J). Working on J itself, not on J^T J, keeps the absolute error of each sigma
// near eps sigma_max instead of sqrt(eps) sigma_max at a singular J, and needs no
// dense eigensolver (small code on the target). A non-finite J gives NaN.
template <typename S, int Dof>
[[nodiscard]] inline S min_singular_value(const Jacobian<S, Dof>& j) {
  static_assert(Dof <= 6, "for redundant chains use the 6x6 J J^T instead");
  constexpr S eps = std::numeric_limits<S>::epsilon();
  if (!all_finite(j)) return std::numeric_limits<S>::quiet_NaN();
  Jacobian<S, Dof> a = j;
  for (int sweep = 0; sweep < 30; ++sweep) {
    bool rotated = false;
    for (int p = 0; p + 1 < Dof; ++p) {
      for (int q = p + 1; q < Dof; ++q) {
        const S alpha = a.col(p).squaredNorm();
        const S beta = a.col(q).squaredNorm();
        const S gamma = a.col(p).dot(a.col(q));
        if (!(std::abs(gamma) > eps * std::sqrt(alpha * beta))) continue;
        rotated = true;
        const S zeta = (beta - alpha) / (S(2) * gamma);
        // For |zeta| beyond 1 / eps, zeta^2 could overflow and t = 1 / (2 zeta) is exact.
        const S t = std::abs(zeta) > S(1) / eps
                        ? S(1) / (S(2) * zeta)
                        : std::copysign(S(1), zeta) / (std::abs(zeta) + std::sqrt(S(1) + zeta * zeta));
        const S c = S(1) / std::sqrt(S(1) + t * t);
        const S s = c * t;
        for (int r = 0; r < 6; ++r) {
          const S ap = a(r, p);
          const S aq = a(r, q);
          a(r, p) = c * ap - s * aq;
          a(r, q) = s * ap + c * aq;
        }
      }
    }
    if (!rotated) break;
  }
  S smallest = a.col(0).norm();
  for (int i = 1; i < Dof; ++i) smallest = std::min(smallest, a.col(i).norm());
  return smallest;
}

// The 6-vector pose error that takes `actual` to `target`: [p_t - p; log(R_t R^T)], in
// the base frame, the same frame as the Jacobian's rows.
template <typename S>
[[nodiscard]] inline Vec6<S> pose_error(const Pose<S>& target, const Pose<S>& actual) {
  Vec6<S> e;
  e.template head<3>() = target.position - actual.position;
  e.template tail<3>() = so3_log<S>(orientation_error<S>(target.rotation, actual.rotation));
  return e;
}

template <typename S>
struct IkOptions {
  int max_iterations = 30;
  // Converged when |position error| <= position_tolerance (m) and |rotation error| <=
  // orientation_tolerance (rad). The defaults sit a decade above the roundoff floor of
  // forward kinematics at the Racer3's reach in each precision.
  S position_tolerance = std::numeric_limits<S>::digits > 30 ? S(1e-11) : S(2e-6);
  S orientation_tolerance = std::numeric_limits<S>::digits > 30 ? S(1e-11) : S(4e-6);
  // Levenberg-Marquardt damping lambda = |e|^2 + damping_bias (Sugihara 2011): large
  // far from the target, negligible near it, so the last steps are Gauss-Newton.
  S damping_bias = S(1e-6);
  S max_step = S(0.3);  // rad per joint per iteration, keeps a far seed on its branch
  // Below this smallest singular value of J a stall is reported as ik_singular.
  S singular_threshold = S(1e-3);
  // solve_inverse_kinematics (ik_spherical.hpp): the closed form where the chain has a
  // spherical wrist, else (or when false) the damped least squares of inverse_kinematics.
  bool closed_form = true;
};

// Whether every field of `o` is usable (NaN fails every comparison).
template <typename S>
[[nodiscard]] inline bool valid(const IkOptions<S>& o) {
  return o.max_iterations >= 1 && o.position_tolerance > S(0) && o.orientation_tolerance > S(0) &&
         o.damping_bias >= S(0) && o.max_step > S(0) && o.singular_threshold >= S(0);
}

template <typename S>
struct IkReport {
  int iterations = 0;
  S position_error = S(0);     // m, at the returned q
  S orientation_error = S(0);  // rad, at the returned q
  S min_singular_value = S(0); // of J at the returned q, only filled on failure
};

// One damped least squares step, (J^T J + lambda I) dq = J^T e with
// lambda = |e|^2 + damping_bias, scaled down to options.max_step in its largest joint.
// False when the solve is not finite (a singular J with no damping left).
template <typename S, int Dof>
[[nodiscard]] inline bool damped_step(const Jacobian<S, Dof>& jacobian, const Vec6<S>& e,
                                      const IkOptions<S>& options, JointVector<S, Dof>& dq) {
  Eigen::Matrix<S, Dof, Dof> h;
  h.noalias() = jacobian.transpose() * jacobian;
  h.diagonal().array() += e.squaredNorm() + options.damping_bias;
  JointVector<S, Dof> g;
  g.noalias() = jacobian.transpose() * e;
  dq = h.ldlt().solve(g);
  const S largest = dq.cwiseAbs().maxCoeff();
  if (!std::isfinite(largest)) return false;
  if (largest > options.max_step) dq *= options.max_step / largest;
  return true;
}

// Inverse kinematics by damped least squares, warm-started from `seed`:
//     (J^T J + lambda I) dq = J^T e,   e = pose_error(target, F(q)).
// On success q_out is the converged joint vector within the joint limits. On any
// failure q_out is left exactly as it was (no partial write) and the status says why:
// ik_not_converged, ik_singular, ik_joint_limit (index = joint), non_finite_input.
// data holds the kinematics of the last iterate afterwards.
template <typename S, int Dof>
[[nodiscard]] inline Status inverse_kinematics(const SerialChain<S, Dof>& model,
                                               ChainData<S, Dof>& data, const Pose<S>& target,
                                               const JointVector<S, Dof>& seed,
                                               const IkOptions<S>& options,
                                               JointVector<S, Dof>& q_out,
                                               IkReport<S>* report = nullptr) {
  int bad = 0;
  if (!all_finite(target.position, &bad)) return Status(StatusCode::non_finite_input, bad);
  if (!all_finite(target.rotation, &bad)) return Status(StatusCode::non_finite_input, 3 + bad);
  if (!valid(options)) return Status(StatusCode::invalid_argument);
  JointVector<S, Dof> q = seed;
  CONTOUR_TRY(forward_kinematics_jacobian(model, data, q));
  IkReport<S> local;
  IkReport<S>& rep = report != nullptr ? *report : local;
  rep = IkReport<S>{};
  for (int iter = 0;; ++iter) {
    const Vec6<S> e = pose_error(target, data.tcp);
    rep.iterations = iter;
    rep.position_error = e.template head<3>().norm();
    rep.orientation_error = e.template tail<3>().norm();
    if (rep.position_error <= options.position_tolerance &&
        rep.orientation_error <= options.orientation_tolerance) {
      break;
    }
    if (iter == options.max_iterations) {
      rep.min_singular_value = min_singular_value(data.jacobian);
      return Status(rep.min_singular_value < options.singular_threshold ? StatusCode::ik_singular
                                                                         : StatusCode::ik_not_converged);
    }
    JointVector<S, Dof> dq;
    if (!damped_step(data.jacobian, e, options, dq)) {
      rep.min_singular_value = min_singular_value(data.jacobian);
      return Status(StatusCode::ik_singular);
    }
    q += dq;
    CONTOUR_TRY(forward_kinematics_jacobian(model, data, q));
  }
  for (int i = 0; i < Dof; ++i) {
    if (q[i] < model.joints[i].q_min || q[i] > model.joints[i].q_max) {
      return Status(StatusCode::ik_joint_limit, i);
    }
  }
  q_out = q;
  return Status::success();
}

}  // namespace contour
