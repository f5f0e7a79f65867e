// Rigid-body dynamics of a serial chain: inverse dynamics by the recursive Newton-Euler
// algorithm, the joint-space mass matrix by the composite rigid body algorithm, forward
// dynamics, gravity and bias torques, kinetic and potential energy:
//
//     M(q) q'' + C(q, q') q' + G(q) = tau                                   (*)
//
// the model behind the paper's C1 controller (joint PID with gravity
// compensation G(q)) and behind the host plant (sim_host/include/contour/sim/plant.hpp).
//
// References. Recursive Newton-Euler: J. Y. S. Luh, M. W. Walker, R. P. C. Paul, "On-line
// computational scheme for mechanical manipulators", ASME J. Dyn. Sys. Meas. Control 102
// (1980); composite rigid body algorithm: M. W. Walker, D. E. Orin, "Efficient dynamic
// computer simulation of robotic mechanisms", same journal 104 (1982), and R. Featherstone,
// "Rigid Body Dynamics Algorithms", Springer 2008, ch. 5-6. Here both are written with
// 3-vectors in the base frame (Featherstone's spatial algebra unrolled), which keeps every
// quantity in one frame and reuses one kinematic sweep for all of them.
//
// Conventions. The chain is the SerialChain of kinematics.hpp: standard DH, link i
// attached to DH frame i (the frame after T_i), joint i turning about z_{i-1} through
// o_{i-1}, theta_i = sign_i q_i + offset_i. Every q, q', q'' and tau here is in the robot
// controller's convention: tau_robot_i = sign_i tau_DH_i, so q' . tau is the power.
// Gravity is a base-frame acceleration vector ((0, 0, -9.81) for a z-up base). The tool
// of the chain carries no mass: put a payload into the inertia of the last link
// (racer3_dynamics.hpp does).
//
// Errors. Each function checks its inputs first (q, then q', q'', tau, armature) and
// returns non_finite_input with the joint index for a NaN or infinity, out_of_range for
// a negative armature, before writing anything; the output is written only on success.
// A mass matrix that is not positive definite (a model with massless, inertia-free
// links) makes forward_dynamics return invalid_argument.
//
// Cost: one kinematic sweep (the trig of forward_kinematics) plus O(Dof) 3-vector work
// for RNEA, O(Dof^2) for CRBA; no heap, no recursion.
#pragma once

#include "contour/kinematics.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <array>
#include <cmath>

namespace contour {

// Mass properties of one link, in its DH link frame i (the frame after T_i).
template <typename S>
struct LinkInertia {
  S mass = S(0);                           // kg, >= 0
  Vec3<S> com = Vec3<S>::Zero();           // centre of mass, m, in frame i
  Mat3<S> inertia = Mat3<S>::Zero();       // inertia tensor about the com, kg m^2, frame i axes
};

// The constant description of the arm for dynamics: kinematics, link masses, gravity.
template <typename S, int Dof>
struct RigidBodyModel {
  SerialChain<S, Dof> chain{};
  std::array<LinkInertia<S>, Dof> links{};
  Vec3<S> gravity = Vec3<S>(S(0), S(0), S(-9.81));  // m/s^2, base frame
};

// The workspace of the algorithms below (fixed size; everything in the base frame).
template <typename S, int Dof>
struct DynamicsData {
  using Matrix = Eigen::Matrix<S, Dof, Dof>;
  // Kinematic sweep at the last q: origin[i] = o_i (origin[0] = base origin),
  // axis[i] = z_{i-1} (the axis of joint i), com[i] and inertia[i] (about the com) of
  // link i; inertia[] only when the algorithm needs it.
  std::array<Vec3<S>, Dof + 1> origin{};
  std::array<Vec3<S>, Dof> axis{};
  std::array<Mat3<S>, Dof> rotation{};
  std::array<Vec3<S>, Dof> com{};
  std::array<Mat3<S>, Dof> inertia{};
  // Newton-Euler: angular velocity and acceleration of link i, linear acceleration of
  // its com; the net force and moment (about the com) that act on it.
  std::array<Vec3<S>, Dof> omega{};
  std::array<Vec3<S>, Dof> omega_dot{};
  std::array<Vec3<S>, Dof> com_acceleration{};
  std::array<Vec3<S>, Dof> link_force{};
  std::array<Vec3<S>, Dof> link_moment{};
  // Forward dynamics.
  Matrix mass_matrix = Matrix::Zero();
  JointVector<S, Dof> bias = JointVector<S, Dof>::Zero();
  Eigen::LLT<Matrix> llt{};
};

namespace dynamics_detail {

// Inputs: non_finite_input with the joint index.
template <typename S, int Dof>
[[nodiscard]] inline Status check(const JointVector<S, Dof>& v) {
  int bad = 0;
  if (!all_finite(v, &bad)) return Status(StatusCode::non_finite_input, bad);
  return Status::success();
}

// The kinematic sweep: frames, axes, origins and coms of every link in the base frame
// (dh_link of kinematics.hpp, as forward_kinematics); with_inertia also rotates
// each link's inertia into the base frame, I_base = R I R^T.
template <typename S, int Dof>
[[gnu::flatten]] inline void sweep(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                  const JointVector<S, Dof>& q, bool with_inertia) {
  const detail::JointTrig<S, Dof> trig(model.chain.joints, q);
  LinkFrame<S> f;
  data.origin[0] = f.o;
  for (int i = 0; i < Dof; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    data.axis[k] = f.z;
    S s, c;
    trig.get(i, s, c);
    dh_link(model.chain.joints[k], s, c, model.chain.cos_alpha[k], model.chain.sin_alpha[k], f);
    data.origin[k + 1] = f.o;
    Mat3<S>& r = data.rotation[k];
    r.col(0) = f.x;
    r.col(1) = f.y;
    r.col(2) = f.z;
    const LinkInertia<S>& link = model.links[k];
    data.com[k] = f.o + r * link.com;
    if (with_inertia) data.inertia[k] = r * link.inertia * r.transpose();
  }
}

// Recursive Newton-Euler on a swept configuration (Luh, Walker, Paul 1980), base frame:
//   forward, i = 1..n (theta' = sign q', theta'' = sign q''):
//     w_i  = w_{i-1} + z_{i-1} theta'_i
//     w'_i = w'_{i-1} + z_{i-1} theta''_i + w_{i-1} x z_{i-1} theta'_i
//     a_i  = a_{i-1} + w'_i x (o_i - o_{i-1}) + w_i x (w_i x (o_i - o_{i-1}))   (a_0 = -g)
//     a_ci = a_i + w'_i x (c_i - o_i) + w_i x (w_i x (c_i - o_i))
//     F_i = m_i a_ci,  N_i = I_i w'_i + w_i x I_i w_i
//   backward, i = n..1 (f_i, n_i: what link i-1 exerts on link i, n_i about o_{i-1}):
//     f_i = F_i + f_{i+1}
//     n_i = N_i + (c_i - o_{i-1}) x F_i + n_{i+1} + (o_i - o_{i-1}) x f_{i+1}
//     tau_i = sign_i z_{i-1} . n_i
template <typename S, int Dof>
inline void rnea(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                 const JointVector<S, Dof>& qd, const JointVector<S, Dof>& qdd, const Vec3<S>& gravity,
                 JointVector<S, Dof>& tau) {
  Vec3<S> w = Vec3<S>::Zero(), wd = Vec3<S>::Zero(), a = -gravity;
  for (int i = 0; i < Dof; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const S sign = model.chain.joints[k].sign;
    const Vec3<S>& z = data.axis[k];
    const Vec3<S> zthd = (sign * qd[i]) * z;
    wd += (sign * qdd[i]) * z + w.cross(zthd);
    w += zthd;
    const Vec3<S> r = data.origin[k + 1] - data.origin[k];
    a += wd.cross(r) + w.cross(w.cross(r));
    const Vec3<S> rc = data.com[k] - data.origin[k + 1];
    const Vec3<S> ac = a + wd.cross(rc) + w.cross(w.cross(rc));
    data.omega[k] = w;
    data.omega_dot[k] = wd;
    data.com_acceleration[k] = ac;
    const LinkInertia<S>& link = model.links[k];
    data.link_force[k] = link.mass * ac;
    const Mat3<S>& inertia = data.inertia[k];
    data.link_moment[k] = inertia * wd + w.cross(inertia * w);
  }
  Vec3<S> f = Vec3<S>::Zero(), n = Vec3<S>::Zero();
  for (int i = Dof - 1; i >= 0; --i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const Vec3<S>& o_prev = data.origin[k];
    n = data.link_moment[k] + (data.com[k] - o_prev).cross(data.link_force[k]) + n +
        (data.origin[k + 1] - o_prev).cross(f);
    f += data.link_force[k];
    tau[i] = model.chain.joints[k].sign * data.axis[k].dot(n);
  }
}

// Composite rigid body algorithm on a swept configuration (Walker and Orin 1982, method
// 3; Featherstone 2008 sec. 6.2). The composite body C_j = links j..n is kept as its mass
// m, first moment h = sum m_k (c_k - p) and inertia I_p = sum I_k + m_k(|r_k|^2 E - r_k
// r_k^T) about p = o_{j-1}, the point on joint j's axis; moving p to the next joint
// shifts them exactly (d = p_old - p_new):
//     I_p_new = I_p_old + (2 h.d + m |d|^2) E - (h d^T + d h^T + m d d^T),  h_new = h + m d
// A unit acceleration of joint j alone (zero velocity, zero gravity) needs the force
// F = z_{j-1} x h and the moment N_p = I_p z_{j-1} about p; its torque at joint i <= j is
//     M_ij = sign_i sign_j z_{i-1} . (N_p + (p - o_{i-1}) x F).
// Relative first moments (never absolute |c|^2 terms) keep float accurate on the wrist.
template <typename S, int Dof>
inline void crba(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                 Eigen::Matrix<S, Dof, Dof>& m_out) {
  Mat3<S> ip = Mat3<S>::Zero();
  Vec3<S> h = Vec3<S>::Zero();
  S m = S(0);
  for (int j = Dof - 1; j >= 0; --j) {
    const std::size_t k = static_cast<std::size_t>(j);
    const Vec3<S>& p = data.origin[k];
    if (j < Dof - 1) {
      const Vec3<S> d = data.origin[k + 1] - p;
      const Mat3<S> hd = h * d.transpose();
      ip.diagonal().array() += S(2) * h.dot(d) + m * d.squaredNorm();
      ip -= hd + hd.transpose() + m * (d * d.transpose());
      h += m * d;
    }
    const LinkInertia<S>& link = model.links[k];
    const Vec3<S> r = data.com[k] - p;
    ip += data.inertia[k] - link.mass * (r * r.transpose());
    ip.diagonal().array() += link.mass * r.squaredNorm();
    h += link.mass * r;
    m += link.mass;

    const Vec3<S>& zj = data.axis[k];
    const Vec3<S> force = zj.cross(h);
    const Vec3<S> moment = ip * zj;
    const S sj = model.chain.joints[k].sign;
    for (int i = j; i >= 0; --i) {
      const std::size_t l = static_cast<std::size_t>(i);
      const Vec3<S> n_i = moment + (p - data.origin[l]).cross(force);
      const S mij = model.chain.joints[l].sign * sj * data.axis[l].dot(n_i);
      m_out(i, j) = mij;
      m_out(j, i) = mij;
    }
  }
}

}  // namespace dynamics_detail

// Inverse dynamics, tau = M(q) q'' + C(q, q') q' + G(q), by recursive Newton-Euler.
template <typename S, int Dof>
[[nodiscard]] inline Status inverse_dynamics(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                             const JointVector<S, Dof>& q, const JointVector<S, Dof>& qd,
                                             const JointVector<S, Dof>& qdd, JointVector<S, Dof>& tau) {
  CONTOUR_TRY(dynamics_detail::check(q));
  CONTOUR_TRY(dynamics_detail::check(qd));
  CONTOUR_TRY(dynamics_detail::check(qdd));
  dynamics_detail::sweep(model, data, q, true);
  JointVector<S, Dof> out;
  dynamics_detail::rnea(model, data, qd, qdd, model.gravity, out);
  tau = out;
  return Status::success();
}

// Gravity torque G(q): the joint torque that holds the arm still at q (the gradient of
// potential_energy). One backward sweep over the subtree masses instead of a full RNEA:
//     G_i = sign_i z_{i-1} . ((sum_{k>=i} m_k (c_k - o_{i-1})) x (-g)).
// This is the C1 feed-forward of the servo (5 kHz): no velocities, no inertia rotation.
template <typename S, int Dof>
[[nodiscard]] inline Status gravity_torque(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                           const JointVector<S, Dof>& q, JointVector<S, Dof>& tau) {
  CONTOUR_TRY(dynamics_detail::check(q));
  dynamics_detail::sweep(model, data, q, false);
  JointVector<S, Dof> out;
  S mass = S(0);
  Vec3<S> moment = Vec3<S>::Zero();  // sum m_k c_k (absolute), kg m
  const Vec3<S> up = -model.gravity;
  for (int i = Dof - 1; i >= 0; --i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const S m = model.links[k].mass;
    mass += m;
    moment += m * data.com[k];
    const Vec3<S> lever = moment - mass * data.origin[k];
    out[i] = model.chain.joints[k].sign * data.axis[k].dot(lever.cross(up));
  }
  tau = out;
  return Status::success();
}

// Bias torque h(q, q') = C(q, q') q' + G(q): inverse dynamics with q'' = 0.
template <typename S, int Dof>
[[nodiscard]] inline Status bias_torque(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                        const JointVector<S, Dof>& q, const JointVector<S, Dof>& qd,
                                        JointVector<S, Dof>& h) {
  CONTOUR_TRY(dynamics_detail::check(q));
  CONTOUR_TRY(dynamics_detail::check(qd));
  dynamics_detail::sweep(model, data, q, true);
  JointVector<S, Dof> out;
  dynamics_detail::rnea(model, data, qd, JointVector<S, Dof>::Zero().eval(), model.gravity, out);
  h = out;
  return Status::success();
}

// The joint-space mass matrix M(q) (symmetric positive definite), by the composite
// rigid body algorithm.
template <typename S, int Dof>
[[nodiscard]] inline Status mass_matrix(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                        const JointVector<S, Dof>& q, Eigen::Matrix<S, Dof, Dof>& m) {
  CONTOUR_TRY(dynamics_detail::check(q));
  dynamics_detail::sweep(model, data, q, true);
  Eigen::Matrix<S, Dof, Dof> out;
  dynamics_detail::crba(model, data, out);
  m = out;
  return Status::success();
}

// Forward dynamics q'' = (M(q) + diag(armature))^-1 (tau - h(q, q')): M by CRBA, h by
// RNEA, one fixed-size Cholesky (LLT). `armature` is a joint-space inertia added to M's
// diagonal, kg m^2 (e.g. reflected rotor inertia J_m N^2 of a stiff drive); >= 0.
// data.mass_matrix (with the armature) and data.bias (h) hold the terms afterwards.
template <typename S, int Dof>
[[nodiscard]] inline Status forward_dynamics(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                             const JointVector<S, Dof>& q, const JointVector<S, Dof>& qd,
                                             const JointVector<S, Dof>& tau, const JointVector<S, Dof>& armature,
                                             JointVector<S, Dof>& qdd) {
  CONTOUR_TRY(dynamics_detail::check(q));
  CONTOUR_TRY(dynamics_detail::check(qd));
  CONTOUR_TRY(dynamics_detail::check(tau));
  CONTOUR_TRY(dynamics_detail::check(armature));
  for (int i = 0; i < Dof; ++i) {
    if (armature[i] < S(0)) return Status(StatusCode::out_of_range, i);
  }
  dynamics_detail::sweep(model, data, q, true);
  dynamics_detail::crba(model, data, data.mass_matrix);
  data.mass_matrix.diagonal() += armature;
  dynamics_detail::rnea(model, data, qd, JointVector<S, Dof>::Zero().eval(), model.gravity, data.bias);
  data.llt.compute(data.mass_matrix);
  if (data.llt.info() != Eigen::Success) return Status(StatusCode::invalid_argument);
  JointVector<S, Dof> out = tau - data.bias;
  data.llt.solveInPlace(out);
  int bad = 0;
  if (!all_finite(out, &bad)) return Status(StatusCode::invalid_argument, bad);
  qdd = out;
  return Status::success();
}

// Forward dynamics without armature.
template <typename S, int Dof>
[[nodiscard]] inline Status forward_dynamics(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                             const JointVector<S, Dof>& q, const JointVector<S, Dof>& qd,
                                             const JointVector<S, Dof>& tau, JointVector<S, Dof>& qdd) {
  return forward_dynamics(model, data, q, qd, tau, JointVector<S, Dof>::Zero().eval(), qdd);
}

// Kinetic energy T = sum_i 1/2 m_i |v_ci|^2 + 1/2 w_i . I_i w_i (= 1/2 q'^T M q'), J,
// from the forward velocity recursion of RNEA.
template <typename S, int Dof>
[[nodiscard]] inline Status kinetic_energy(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                           const JointVector<S, Dof>& q, const JointVector<S, Dof>& qd,
                                           S& energy) {
  CONTOUR_TRY(dynamics_detail::check(q));
  CONTOUR_TRY(dynamics_detail::check(qd));
  dynamics_detail::sweep(model, data, q, true);
  Vec3<S> w = Vec3<S>::Zero(), v = Vec3<S>::Zero();  // v: velocity of o_i
  S t = S(0);
  for (int i = 0; i < Dof; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    w += (model.chain.joints[k].sign * qd[i]) * data.axis[k];
    v += w.cross(data.origin[k + 1] - data.origin[k]);
    const Vec3<S> vc = v + w.cross(data.com[k] - data.origin[k + 1]);
    t += model.links[k].mass * vc.squaredNorm() + w.dot(data.inertia[k] * w);
    data.omega[k] = w;
  }
  energy = S(0.5) * t;
  return Status::success();
}

// Potential energy of gravity V = -sum_i m_i g . c_i (zero with every com at the base
// origin height), J. Its gradient in q is G(q).
template <typename S, int Dof>
[[nodiscard]] inline Status potential_energy(const RigidBodyModel<S, Dof>& model, DynamicsData<S, Dof>& data,
                                             const JointVector<S, Dof>& q, S& energy) {
  CONTOUR_TRY(dynamics_detail::check(q));
  dynamics_detail::sweep(model, data, q, false);
  S v = S(0);
  for (int i = 0; i < Dof; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    v -= model.links[k].mass * model.gravity.dot(data.com[k]);
  }
  energy = v;
  return Status::success();
}

// G(q) behind the servo's gravity-compensation interface: a model and its own
// workspace. The servo takes any type with exactly this gravity_torque member.
template <typename S, int Dof>
class RigidBodyGravity {
 public:
  explicit RigidBodyGravity(const RigidBodyModel<S, Dof>& model) : model_(model) {}

  // G(q), robot convention; non_finite_input (joint) and nothing written on a bad q.
  [[nodiscard]] Status gravity_torque(const JointVector<S, Dof>& q, JointVector<S, Dof>& tau) {
    return contour::gravity_torque(model_, data_, q, tau);
  }

  [[nodiscard]] const RigidBodyModel<S, Dof>& model() const { return model_; }

 private:
  RigidBodyModel<S, Dof> model_;
  DynamicsData<S, Dof> data_{};
};

}  // namespace contour
