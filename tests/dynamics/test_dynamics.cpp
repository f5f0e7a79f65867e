// Rigid-body dynamics (lib/include/contour/dynamics.hpp) and the Racer3-class mass
// model (racer3_dynamics.hpp), in float and double.
//
// Independent references used here:
//  * closed-form torques of a one-link pendulum and of the two-link planar arm
//    (Spong, Hutchinson, Vidyasagar, "Robot Modeling and Control", sec. 7.4), typed in;
//  * link frames from the literal 4x4 DH product (long double), for kinetic and
//    potential energy: com velocities and link angular velocities by central
//    differences in time of those frames, no use of the library's recursions;
//  * Lagrange's equations by central differences of M(q) and of V(q): G = dV/dq and
//    C(q, q') q' = Mdot q' - 1/2 [q'^T dM/dq_i q']_i;
//  * conservation: dE/dt = q'^T tau along a trajectory, q'^T (Mdot - 2C) q' = 0;
//  * the TCP Jacobian of kinematics.hpp for the gravity torque of a payload.
//
// Tolerances are stated next to each check, relative to the scale of the quantity
// (N m, kg m^2, J). Algebraic identities (CRBA against RNEA, forward against inverse
// dynamics) hold to a few hundred eps of that scale; the finite-difference checks hold
// to their truncation plus rounding error: step h, error ~ h^2 |f'''| / 6 + eps |f| / h.
#include "contour/dynamics.hpp"
#include "contour/racer3_dynamics.hpp"

#include "support/approx.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

using contour::DynamicsData;
using contour::JointVector;
using contour::LinkInertia;
using contour::Mat3;
using contour::RigidBodyModel;
using contour::SerialChain;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::test::eps;
using contour::test::max_abs_diff;
using contour::test::str;

namespace {

template <typename S> constexpr bool is_double = std::is_same<S, double>::value;
template <typename S, int N> using Q = JointVector<S, N>;
template <typename S, int N> using M = Eigen::Matrix<S, N, N>;

constexpr double pi = 3.14159265358979323846;

// ----- Models -----------------------------------------------------------------------

template <typename S>
RigidBodyModel<S, 6> racer(double payload) {
  return contour::racer3::rigid_body_model<S>(S(payload));
}

// The Racer3 chain with random masses (0.3 .. 6 kg), coms anywhere within 0.15 m of
// the link frame origin and full inertia tensors (random principal frame, principal
// moments of a random box): exercises every term the structured Racer3 table leaves
// zero (products of inertia, off-axis coms).
template <typename S>
RigidBodyModel<S, 6> random_model(contour::test::Rng& rng) {
  RigidBodyModel<S, 6> m;
  m.chain = contour::racer3::model<S>();
  m.gravity = Vec3<S>(S(0), S(0), S(-9.81));
  for (auto& l : m.links) {
    l.mass = rng.uniform<S>(0.3, 6.0);
    l.com = Vec3<S>(rng.uniform<S>(-0.15, 0.15), rng.uniform<S>(-0.15, 0.15), rng.uniform<S>(-0.15, 0.15));
    const double a = rng.uniform(0.02, 0.3), b = rng.uniform(0.02, 0.3), c = rng.uniform(0.02, 0.3);
    const double mass = static_cast<double>(l.mass);
    Eigen::Matrix3d principal = Eigen::Matrix3d::Zero();
    principal(0, 0) = mass * (b * b + c * c) / 12;
    principal(1, 1) = mass * (a * a + c * c) / 12;
    principal(2, 2) = mass * (a * a + b * b) / 12;
    const Eigen::Matrix3d r = rng.rotation<double>();
    l.inertia = (r * principal * r.transpose()).cast<S>();
  }
  return m;
}

template <typename S, int N>
RigidBodyModel<S, N> without_gravity(RigidBodyModel<S, N> m) {
  m.gravity = Vec3<S>::Zero();
  return m;
}

template <typename S>
Q<S, 6> random_q(contour::test::Rng& rng) {
  Q<S, 6> q;
  const auto chain = contour::racer3::model<S>();
  for (int i = 0; i < 6; ++i) {
    const auto& j = chain.joints[static_cast<std::size_t>(i)];
    // Joint 6 over one turn only (its +-2700 deg would cost float its resolution).
    const double lo = i == 5 ? -pi : static_cast<double>(j.q_min);
    const double hi = i == 5 ? pi : static_cast<double>(j.q_max);
    q[i] = rng.uniform<S>(lo, hi);
  }
  return q;
}

template <typename S, int N>
Q<S, N> random_vector(contour::test::Rng& rng, double amplitude) {
  Q<S, N> v;
  for (int i = 0; i < N; ++i) v[i] = rng.uniform<S>(-amplitude, amplitude);
  return v;
}

// ----- Thin wrappers that REQUIRE success -------------------------------------------

template <typename S, int N>
Q<S, N> rnea(const RigidBodyModel<S, N>& m, const Q<S, N>& q, const Q<S, N>& qd, const Q<S, N>& qdd) {
  DynamicsData<S, N> d;
  Q<S, N> tau;
  REQUIRE(contour::inverse_dynamics(m, d, q, qd, qdd, tau).ok());
  return tau;
}
template <typename S, int N>
Q<S, N> gravity(const RigidBodyModel<S, N>& m, const Q<S, N>& q) {
  DynamicsData<S, N> d;
  Q<S, N> tau;
  REQUIRE(contour::gravity_torque(m, d, q, tau).ok());
  return tau;
}
template <typename S, int N>
Q<S, N> bias(const RigidBodyModel<S, N>& m, const Q<S, N>& q, const Q<S, N>& qd) {
  DynamicsData<S, N> d;
  Q<S, N> h;
  REQUIRE(contour::bias_torque(m, d, q, qd, h).ok());
  return h;
}
template <typename S, int N>
M<S, N> mass(const RigidBodyModel<S, N>& m, const Q<S, N>& q) {
  DynamicsData<S, N> d;
  M<S, N> out;
  REQUIRE(contour::mass_matrix(m, d, q, out).ok());
  return out;
}
template <typename S, int N>
S kinetic(const RigidBodyModel<S, N>& m, const Q<S, N>& q, const Q<S, N>& qd) {
  DynamicsData<S, N> d;
  S e = S(0);
  REQUIRE(contour::kinetic_energy(m, d, q, qd, e).ok());
  return e;
}
template <typename S, int N>
S potential(const RigidBodyModel<S, N>& m, const Q<S, N>& q) {
  DynamicsData<S, N> d;
  S e = S(0);
  REQUIRE(contour::potential_energy(m, d, q, e).ok());
  return e;
}

// ----- The independent energy reference (long double, literal DH products) ----------

using W = long double;
using M4 = Eigen::Matrix<W, 4, 4>;
using V3 = Eigen::Matrix<W, 3, 1>;
using R3 = Eigen::Matrix<W, 3, 3>;

M4 dh_link(W theta, W d, W a, W alpha) {
  M4 rz = M4::Identity(), tz = M4::Identity(), tx = M4::Identity(), rx = M4::Identity();
  rz(0, 0) = std::cos(theta);
  rz(0, 1) = -std::sin(theta);
  rz(1, 0) = std::sin(theta);
  rz(1, 1) = std::cos(theta);
  tz(2, 3) = d;
  tx(0, 3) = a;
  rx(1, 1) = std::cos(alpha);
  rx(1, 2) = -std::sin(alpha);
  rx(2, 1) = std::sin(alpha);
  rx(2, 2) = std::cos(alpha);
  return rz * tz * tx * rx;
}

// Frames of every link at q (W precision), from the chain's DH rows.
template <typename S, int N>
std::array<M4, N> frames(const RigidBodyModel<S, N>& m, const Eigen::Matrix<W, N, 1>& q) {
  std::array<M4, N> out;
  M4 t = M4::Identity();
  for (int i = 0; i < N; ++i) {
    const auto& j = m.chain.joints[static_cast<std::size_t>(i)];
    t = (t * dh_link(W(j.sign) * q[i] + W(j.offset), W(j.d), W(j.a), W(j.alpha))).eval();
    out[static_cast<std::size_t>(i)] = t;
  }
  return out;
}

template <typename S>
V3 com_of(const M4& t, const LinkInertia<S>& l) {
  return t.template block<3, 3>(0, 0) * l.com.template cast<W>() + t.template block<3, 1>(0, 3);
}

// V = -sum m g . c from the 4x4 frames.
template <typename S, int N>
W reference_potential(const RigidBodyModel<S, N>& m, const Q<S, N>& q) {
  const auto f = frames(m, Eigen::Matrix<W, N, 1>(q.template cast<W>()));
  W v = 0;
  for (std::size_t i = 0; i < N; ++i) v -= W(m.links[i].mass) * m.gravity.template cast<W>().dot(com_of(f[i], m.links[i]));
  return v;
}

// T = sum 1/2 m |v_c|^2 + 1/2 w . I_base w, velocities by central differences in time of
// the frames along q + t q' (step 1e-6 s in long double: error ~1e-12 relative).
template <typename S, int N>
W reference_kinetic(const RigidBodyModel<S, N>& m, const Q<S, N>& q, const Q<S, N>& qd) {
  const W h = 1e-6L;
  const Eigen::Matrix<W, N, 1> qw = q.template cast<W>(), qdw = qd.template cast<W>();
  const auto fp = frames(m, Eigen::Matrix<W, N, 1>(qw + h * qdw));
  const auto fm = frames(m, Eigen::Matrix<W, N, 1>(qw - h * qdw));
  const auto f0 = frames(m, qw);
  W t = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const LinkInertia<S>& l = m.links[i];
    const V3 v = (com_of(fp[i], l) - com_of(fm[i], l)) / (2 * h);
    const R3 dr = fp[i].template block<3, 3>(0, 0) * fm[i].template block<3, 3>(0, 0).transpose();
    const Eigen::AngleAxis<W> aa(dr);
    const V3 w = aa.axis() * aa.angle() / (2 * h);
    const R3 r0 = f0[i].template block<3, 3>(0, 0);
    const R3 ib = r0 * l.inertia.template cast<W>() * r0.transpose();
    t += W(0.5) * W(l.mass) * v.squaredNorm() + W(0.5) * w.dot(ib * w);
  }
  return t;
}

// Central difference of a function of q along direction e with step h, using the step
// actually taken in S.
template <typename S, int N, typename F>
auto central(const Q<S, N>& q, const Q<S, N>& e, S h, F&& f) {
  const Q<S, N> qp = q + h * e, qm = q - h * e;
  return ((f(qp) - f(qm)) / (S(2) * h)).eval();
}

}  // namespace

// ---------------------------------------------------------------------------------
// Closed-form cases
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("pendulum: one link against the closed-form torque", S, float, double) {
  // One revolute joint about the base z axis, gravity (0, -g, 0) (the base is on a wall),
  // link length L along x1, com at lc from the joint, inertia about the com with products
  // Ixz, Iyz that cannot act about z. theta = sign q + offset, sign = -1 to exercise the
  // robot convention:
  //   tau_theta = (Izz + m lc^2) theta'' + m g lc cos(theta),   tau_q = sign tau_theta.
  const double len = 0.4, lc = 0.25, m = 2.5, izz = 0.03, g = 9.81, offset = 0.3, sign = -1;
  RigidBodyModel<S, 1> model;
  contour::DhJoint<S> j;
  j.a = S(len);
  j.offset = S(offset);
  j.sign = S(sign);
  model.chain = SerialChain<S, 1>::make({{j}}, contour::Pose<S>::identity());
  model.links[0].mass = S(m);
  model.links[0].com = Vec3<S>(S(lc - len), S(0), S(0));
  model.links[0].inertia << S(0.02), S(0), S(0.004), S(0), S(0.025), S(-0.003), S(0.004), S(-0.003), S(izz);
  model.gravity = Vec3<S>(S(0), S(-g), S(0));

  contour::test::Rng rng(0xd1);
  const int count = contour::test::cases(200);
  CONTOUR_RANDOM_INFO(rng, count);
  // Tolerance: torques up to ~7 N m; 64 eps of that scale.
  const S tol = S(64) * eps<S> * S(10);
  for (int k = 0; k < count; ++k) {
    const double q = rng.uniform(-3, 3), qd = rng.uniform(-5, 5), qdd = rng.uniform(-20, 20);
    const double theta = sign * static_cast<double>(S(q)) + offset;
    const double expected_theta = (izz + m * lc * lc) * sign * static_cast<double>(S(qdd)) + m * g * lc * std::cos(theta);
    const double expected = sign * expected_theta;
    const Q<S, 1> vq = Q<S, 1>::Constant(S(q)), vqd = Q<S, 1>::Constant(S(qd)), vqdd = Q<S, 1>::Constant(S(qdd));
    CAPTURE(q);
    CAPTURE(qd);
    CAPTURE(qdd);
    CHECK(std::abs(static_cast<double>(rnea(model, vq, vqd, vqdd)[0]) - expected) <= static_cast<double>(tol));
    const double g_expected = sign * m * g * lc * std::cos(theta);
    CHECK(std::abs(static_cast<double>(gravity(model, vq)[0]) - g_expected) <= static_cast<double>(tol));
    CHECK(std::abs(static_cast<double>(mass(model, vq)(0, 0)) - (izz + m * lc * lc)) <= static_cast<double>(tol));
    // V = m g lc sin(theta) (com height along +y times g).
    CHECK(std::abs(static_cast<double>(potential(model, vq)) - m * g * lc * std::sin(theta)) <= static_cast<double>(tol));
    const double qdv = static_cast<double>(S(qd));
    CHECK(std::abs(static_cast<double>(kinetic(model, vq, vqd)) - 0.5 * (izz + m * lc * lc) * qdv * qdv) <=
          static_cast<double>(tol) * 10);
  }
}

TEST_CASE_TEMPLATE("two-link planar arm against the closed-form equations of motion", S, float, double) {
  // Spong, Hutchinson, Vidyasagar sec. 7.4.1 (angles theta, gravity -y, both axes along z):
  //   M11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 c2) + I1 + I2
  //   M12 = m2 (lc2^2 + l1 lc2 c2) + I2,   M22 = m2 lc2^2 + I2,   hh = -m2 l1 lc2 s2
  //   tau1 = M11 th1'' + M12 th2'' + hh (2 th1' th2' + th2'^2) + (m1 lc1 + m2 l1) g c1 + m2 lc2 g c12
  //   tau2 = M12 th1'' + M22 th2'' - hh th1'^2 + m2 lc2 g c12
  // Robot convention with signs (+1, -1) and offsets (0.2, -0.5): th = s q + o,
  // th' = s q', tau_q = s tau_th.
  const double l1 = 0.5, l2 = 0.35, lc1 = 0.2, lc2 = 0.15, m1 = 3.0, m2 = 1.7, i1 = 0.09, i2 = 0.04, g = 9.81;
  const double s1 = 1, s2 = -1, o1 = 0.2, o2 = -0.5;
  RigidBodyModel<S, 2> model;
  contour::DhJoint<S> j1, j2;
  j1.a = S(l1);
  j1.sign = S(s1);
  j1.offset = S(o1);
  j2.a = S(l2);
  j2.sign = S(s2);
  j2.offset = S(o2);
  model.chain = SerialChain<S, 2>::make({{j1, j2}}, contour::Pose<S>::identity());
  model.links[0].mass = S(m1);
  model.links[0].com = Vec3<S>(S(lc1 - l1), S(0), S(0));
  model.links[0].inertia = Vec3<S>(S(0.01), S(0.08), S(i1)).asDiagonal();
  model.links[1].mass = S(m2);
  model.links[1].com = Vec3<S>(S(lc2 - l2), S(0), S(0));
  model.links[1].inertia = Vec3<S>(S(0.005), S(0.03), S(i2)).asDiagonal();
  model.gravity = Vec3<S>(S(0), S(-g), S(0));

  contour::test::Rng rng(0xd2);
  const int count = contour::test::cases(200);
  CONTOUR_RANDOM_INFO(rng, count);
  const double tol = static_cast<double>(S(256) * eps<S>) * 50;  // torques up to ~50 N m
  for (int k = 0; k < count; ++k) {
    const Q<S, 2> q = random_vector<S, 2>(rng, 3.0), qd = random_vector<S, 2>(rng, 4.0),
                  qdd = random_vector<S, 2>(rng, 15.0);
    const double th1 = s1 * double(q[0]) + o1, th2 = s2 * double(q[1]) + o2;
    const double d1 = s1 * double(qd[0]), d2 = s2 * double(qd[1]);
    const double a1 = s1 * double(qdd[0]), a2 = s2 * double(qdd[1]);
    const double c1 = std::cos(th1), c2 = std::cos(th2), s2n = std::sin(th2), c12 = std::cos(th1 + th2);
    const double m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2 * l1 * lc2 * c2) + i1 + i2;
    const double m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
    const double m22 = m2 * lc2 * lc2 + i2;
    const double hh = -m2 * l1 * lc2 * s2n;
    const double g1 = (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12;
    const double g2 = m2 * lc2 * g * c12;
    const double t1 = m11 * a1 + m12 * a2 + hh * (2 * d1 * d2 + d2 * d2) + g1;
    const double t2 = m12 * a1 + m22 * a2 - hh * d1 * d1 + g2;
    CAPTURE(str(q.transpose()));
    CAPTURE(str(qd.transpose()));
    CAPTURE(str(qdd.transpose()));
    const Q<S, 2> tau = rnea(model, q, qd, qdd);
    CHECK(std::abs(double(tau[0]) - s1 * t1) <= tol);
    CHECK(std::abs(double(tau[1]) - s2 * t2) <= tol);
    const Q<S, 2> gt = gravity(model, q);
    CHECK(std::abs(double(gt[0]) - s1 * g1) <= tol);
    CHECK(std::abs(double(gt[1]) - s2 * g2) <= tol);
    const M<S, 2> mm = mass(model, q);
    CHECK(std::abs(double(mm(0, 0)) - m11) <= tol);
    CHECK(std::abs(double(mm(0, 1)) - s1 * s2 * m12) <= tol);
    CHECK(std::abs(double(mm(1, 0)) - s1 * s2 * m12) <= tol);
    CHECK(std::abs(double(mm(1, 1)) - m22) <= tol);
  }
}

// ---------------------------------------------------------------------------------
// The Racer3 mass model
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("racer3 mass model: 30 kg in all, payload merged at the TCP", S, float, double) {
  const RigidBodyModel<S, 6> m0 = racer<S>(0);
  S moving = S(0);
  for (const auto& l : m0.links) {
    moving += l.mass;
    // Each inertia is a physical one: symmetric, principal moments positive and
    // obeying the triangle inequality.
    CHECK(max_abs_diff(l.inertia, Mat3<S>(l.inertia.transpose())) == S(0));
    const Vec3<S> p = Eigen::SelfAdjointEigenSolver<Mat3<S>>(l.inertia).eigenvalues();
    CHECK(p.minCoeff() > S(0));
    CHECK(p[0] + p[1] >= p[2] * (S(1) - S(16) * eps<S>));
  }
  // Public figure: about 30 kg including the fixed base.
  CHECK(std::abs(moving + contour::racer3::base_mass_kg<S>() - S(30)) <= S(1e-5));
  CHECK(m0.gravity == Vec3<S>(S(0), S(0), S(-9.81)));
  // A 3 kg payload: link 6 gains the mass, the com moves toward the TCP (0, 0, 0.1) by
  // the lever rule, and G changes by the payload's own gravity torque, J_v(q)^T (-m g),
  // with J_v the linear TCP Jacobian of kinematics.hpp (independent of the RNEA).
  const RigidBodyModel<S, 6> m3 = racer<S>(3);
  CHECK(std::abs(m3.links[5].mass - (m0.links[5].mass + S(3))) <= S(4) * eps<S>);
  const Vec3<S> lever = (m0.links[5].mass * m0.links[5].com + S(3) * Vec3<S>(S(0), S(0), S(0.1))) / m3.links[5].mass;
  CHECK(max_abs_diff(m3.links[5].com, lever) <= S(8) * eps<S>);
  contour::test::Rng rng(0xd3);
  const int count = contour::test::cases(50);
  CONTOUR_RANDOM_INFO(rng, count);
  for (int k = 0; k < count; ++k) {
    const Q<S, 6> q = random_q<S>(rng);
    contour::ChainData<S, 6> cd;
    REQUIRE(contour::forward_kinematics_jacobian(m0.chain, cd, q).ok());
    const Q<S, 6> expected = cd.jacobian.template topRows<3>().transpose() * (-S(3) * m0.gravity);
    const Q<S, 6> got = gravity(m3, q) - gravity(m0, q);
    CAPTURE(str(q.transpose()));
    // Payload torques up to ~25 N m, differences of ~60 N m values: 256 eps * 100.
    CHECK(max_abs_diff(got, expected) <= S(256) * eps<S> * S(100));
  }
  // The checked factory rejects what the plain one asserts on, and writes nothing.
  RigidBodyModel<S, 6> out = m3;
  CHECK(contour::racer3::make_rigid_body_model(S(-0.1), out) == Status(StatusCode::out_of_range, 0));
  CHECK(contour::racer3::make_rigid_body_model(S(3.5), out) == Status(StatusCode::out_of_range, 0));
  CHECK(contour::racer3::make_rigid_body_model(std::numeric_limits<S>::quiet_NaN(), out) ==
        Status(StatusCode::non_finite_input, 0));
  CHECK(out.links[5].mass == m3.links[5].mass);
  CHECK(contour::racer3::make_rigid_body_model(S(0), out).ok());
  CHECK(out.links[5].mass == m0.links[5].mass);
}

// ---------------------------------------------------------------------------------
// Properties on the Racer3 model (with payload) and on random full-inertia models
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("mass matrix: symmetric positive definite, equal to RNEA columns", S, float, double) {
  contour::test::Rng rng(0xd4);
  const int count = contour::test::cases(100);
  CONTOUR_RANDOM_INFO(rng, count);
  double worst_column = 0, worst_sym = 0, min_eig = 1e9;
  for (int k = 0; k < count; ++k) {
    const RigidBodyModel<S, 6> m = k % 2 == 0 ? racer<S>(rng.uniform(0.0, 3.0)) : random_model<S>(rng);
    const RigidBodyModel<S, 6> m_free = without_gravity(m);
    const Q<S, 6> q = random_q<S>(rng);
    const M<S, 6> mm = mass(m, q);
    CAPTURE(k);
    CAPTURE(str(q.transpose()));
    // Scale: the largest diagonal element (kg m^2).
    const S scale = mm.diagonal().maxCoeff();
    // Symmetric by construction (each element written once, mirrored): exactly.
    worst_sym = std::max(worst_sym, double(max_abs_diff(mm, M<S, 6>(mm.transpose()))));
    CHECK(max_abs_diff(mm, M<S, 6>(mm.transpose())) == S(0));
    // Positive definite: the smallest eigenvalue (double solver) is positive.
    const Eigen::Matrix<double, 6, 1> ev =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(mm.template cast<double>()).eigenvalues();
    min_eig = std::min(min_eig, ev[0]);
    CHECK(ev[0] > 0);
    // Column j = RNEA(q, 0, e_j) with zero gravity. CRBA and RNEA share only the
    // kinematic sweep; they agree to rounding: 128 eps of the scale.
    for (int j = 0; j < 6; ++j) {
      const Q<S, 6> e = Q<S, 6>::Unit(j);
      const Q<S, 6> col = rnea(m_free, q, Q<S, 6>::Zero().eval(), e);
      const S d = max_abs_diff(col, mm.col(j));
      worst_column = std::max(worst_column, double(d / scale));
      CHECK(d <= S(128) * eps<S> * scale);
    }
  }
  MESSAGE("CRBA vs RNEA columns: worst ", worst_column, " of max diag; smallest eigenvalue ", min_eig, " kg m^2");
}

TEST_CASE_TEMPLATE("gravity: RNEA(q, 0, 0) = gravity_torque = dV/dq", S, float, double) {
  contour::test::Rng rng(0xd5);
  const int count = contour::test::cases(100);
  CONTOUR_RANDOM_INFO(rng, count);
  // Central differences of V: double h = 1e-5 rad (truncation ~h^2/6 * 100 N m = 2e-9,
  // rounding 2e-16 * 200 J / 1e-5 = 4e-9); float h = 1e-2 rad (truncation 2e-3 N m at
  // worst, rounding 1.2e-7 * 200 J / 1e-2 = 2.4e-3 N m). Tolerances 2e-7 and 2e-4 of the
  // torque scale max(|G|, 10 N m).
  const S h = is_double<S> ? S(1e-5) : S(1e-2);
  const S fd_tol = is_double<S> ? S(2e-7) : S(2e-4);
  double worst_fd = 0;
  for (int k = 0; k < count; ++k) {
    const RigidBodyModel<S, 6> m = k % 2 == 0 ? racer<S>(rng.uniform(0.0, 3.0)) : random_model<S>(rng);
    const Q<S, 6> q = random_q<S>(rng);
    CAPTURE(k);
    CAPTURE(str(q.transpose()));
    const Q<S, 6> g = gravity(m, q);
    const S scale = std::max(S(10), g.cwiseAbs().maxCoeff());
    const Q<S, 6> zero = Q<S, 6>::Zero();
    CHECK(max_abs_diff(rnea(m, q, zero, zero), g) <= S(64) * eps<S> * scale);
    CHECK(max_abs_diff(bias(m, q, zero), g) <= S(64) * eps<S> * scale);
    for (int i = 0; i < 6; ++i) {
      const Q<S, 6> e = Q<S, 6>::Unit(i);
      const S fd = central<S, 6>(q, e, h, [&](const Q<S, 6>& x) { return Eigen::Matrix<S, 1, 1>(potential(m, x)); })(0);
      worst_fd = std::max(worst_fd, double(std::abs(fd - g[i]) / scale));
      CHECK(std::abs(fd - g[i]) <= fd_tol * scale);
    }
  }
  MESSAGE("dV/dq vs G: worst ", worst_fd, " of the torque scale");
}

TEST_CASE_TEMPLATE("energy: against 4x4 DH frames, and T = 1/2 q'^T M q'", S, float, double) {
  contour::test::Rng rng(0xd6);
  const int count = contour::test::cases(60);
  CONTOUR_RANDOM_INFO(rng, count);
  for (int k = 0; k < count; ++k) {
    const RigidBodyModel<S, 6> m = k % 2 == 0 ? racer<S>(rng.uniform(0.0, 3.0)) : random_model<S>(rng);
    const Q<S, 6> q = random_q<S>(rng);
    const Q<S, 6> qd = random_vector<S, 6>(rng, 2.0);
    CAPTURE(k);
    CAPTURE(str(q.transpose()));
    CAPTURE(str(qd.transpose()));
    // Potential: |V| up to ~250 J; 64 eps of 300 J.
    const W v_ref = reference_potential(m, q);
    CHECK(std::abs(double(potential(m, q)) - double(v_ref)) <= double(S(64) * eps<S>) * 300);
    // Kinetic: the reference's time differences (h = 1e-6 s in long double) are
    // accurate to ~1e-11 of the scale (1 + T) J; the library's value to rounding:
    // tolerance 1e-10 + 64 eps of that scale.
    const W t_ref = reference_kinetic(m, q, qd);
    const S t = kinetic(m, q, qd);
    CHECK(std::abs(double(t) - double(t_ref)) <= (1e-10 + double(S(64) * eps<S>)) * (1 + double(t_ref)));
    const S quad = S(0.5) * qd.dot(mass(m, q) * qd);
    CHECK(std::abs(t - quad) <= S(64) * eps<S> * (S(1) + t));
  }
}

TEST_CASE_TEMPLATE("bias torque: Lagrange's equations by differences of M, and Mdot - 2C skew", S, float, double) {
  // C(q, q') q' = Mdot q' - 1/2 [q'^T (dM/dq_i) q']_i,  Mdot = dM/dt along q' (central
  // differences of the CRBA): then h - G must equal it, and q'^T (Mdot - 2C) q' = 0.
  // Steps: double 1e-6 (errors ~1e-11 of the scale), float 3e-3 (M entries ~2 kg m^2:
  // rounding 1.2e-7 * 2 / 3e-3 ~ 1e-4, truncation ~1e-5). Tolerances 1e-7 and 2e-3 of the
  // scale |q'|^2 max|M| + 1 N m.
  const S h = is_double<S> ? S(1e-6) : S(3e-3);
  const S tol = is_double<S> ? S(1e-7) : S(2e-3);
  contour::test::Rng rng(0xd7);
  const int count = contour::test::cases(60);
  CONTOUR_RANDOM_INFO(rng, count);
  double worst = 0, worst_skew = 0;
  for (int k = 0; k < count; ++k) {
    const RigidBodyModel<S, 6> m = k % 2 == 0 ? racer<S>(rng.uniform(0.0, 3.0)) : random_model<S>(rng);
    const Q<S, 6> q = random_q<S>(rng);
    const Q<S, 6> qd = random_vector<S, 6>(rng, 2.0);
    CAPTURE(k);
    CAPTURE(str(q.transpose()));
    CAPTURE(str(qd.transpose()));
    const auto mass_of = [&](const Q<S, 6>& x) { return mass(m, x); };
    const M<S, 6> mdot = central<S, 6>(q, qd, h, mass_of);
    Q<S, 6> half_grad;
    for (int i = 0; i < 6; ++i) {
      const M<S, 6> dmi = central<S, 6>(q, Q<S, 6>::Unit(i), h, mass_of);
      half_grad[i] = S(0.5) * qd.dot(dmi * qd);
    }
    const Q<S, 6> cqd_expected = mdot * qd - half_grad;
    const Q<S, 6> cqd = bias(m, q, qd) - gravity(m, q);
    const S scale = qd.squaredNorm() * mass(m, q).cwiseAbs().maxCoeff() + S(1);
    worst = std::max(worst, double(max_abs_diff(cqd, cqd_expected) / scale));
    CHECK(max_abs_diff(cqd, cqd_expected) <= tol * scale);
    const S skew = qd.dot(mdot * qd) - S(2) * qd.dot(cqd);
    worst_skew = std::max(worst_skew, double(std::abs(skew) / scale));
    CHECK(std::abs(skew) <= tol * scale);
  }
  MESSAGE("C q' vs Lagrange: worst ", worst, "; q'^T (Mdot - 2C) q': worst ", worst_skew, " of the scale");
}

TEST_CASE_TEMPLATE("power balance: dE/dt = q'^T tau along a trajectory", S, float, double) {
  // q(t) = q0 + A sin(w t + phi) per joint; tau(t) = RNEA(q, q', q''); E = T + V. The
  // time derivative of E by central differences (double h = 1e-5 s, float 2e-3 s)
  // must equal the power q'^T tau. Tolerances: double 1e-7, float 3e-3 of the power
  // scale sum |q'_i tau_i| + 1 W (float: E ~ 200 J rounds to 2.4e-5 J, / 4e-3 s).
  const S h = is_double<S> ? S(1e-5) : S(2e-3);
  const S tol = is_double<S> ? S(1e-7) : S(3e-3);
  contour::test::Rng rng(0xd8);
  const int count = contour::test::cases(20);
  CONTOUR_RANDOM_INFO(rng, count);
  double worst = 0;
  for (int k = 0; k < count; ++k) {
    const RigidBodyModel<S, 6> m = k % 2 == 0 ? racer<S>(rng.uniform(0.0, 3.0)) : random_model<S>(rng);
    Q<S, 6> q0 = random_q<S>(rng), amp, w, phase;
    for (int i = 0; i < 6; ++i) {
      amp[i] = rng.uniform<S>(0.1, 0.8);
      w[i] = rng.uniform<S>(1.0, 6.0);
      phase[i] = rng.uniform<S>(-3.0, 3.0);
    }
    const auto at = [&](S t, Q<S, 6>& q, Q<S, 6>& qd, Q<S, 6>& qdd) {
      for (int i = 0; i < 6; ++i) {
        const S a = w[i] * t + phase[i];
        q[i] = q0[i] + amp[i] * std::sin(a);
        qd[i] = amp[i] * w[i] * std::cos(a);
        qdd[i] = -amp[i] * w[i] * w[i] * std::sin(a);
      }
    };
    const auto energy = [&](S t) {
      Q<S, 6> q, qd, qdd;
      at(t, q, qd, qdd);
      return kinetic(m, q, qd) + potential(m, q);
    };
    for (int n = 0; n < 10; ++n) {
      const S t = S(0.1) * S(n);
      Q<S, 6> q, qd, qdd;
      at(t, q, qd, qdd);
      const Q<S, 6> tau = rnea(m, q, qd, qdd);
      const S power = qd.dot(tau);
      const S scale = qd.cwiseProduct(tau).cwiseAbs().sum() + S(1);
      const S de = (energy(t + h) - energy(t - h)) / (S(2) * h);
      CAPTURE(k);
      CAPTURE(t);
      worst = std::max(worst, double(std::abs(de - power) / scale));
      CHECK(std::abs(de - power) <= tol * scale);
    }
  }
  MESSAGE("power balance: worst ", worst, " of the power scale");
}

TEST_CASE_TEMPLATE("forward dynamics inverts inverse dynamics, with and without armature", S, float, double) {
  contour::test::Rng rng(0xd9);
  const int count = contour::test::cases(100);
  CONTOUR_RANDOM_INFO(rng, count);
  double worst = 0;
  for (int k = 0; k < count; ++k) {
    const RigidBodyModel<S, 6> m = k % 2 == 0 ? racer<S>(rng.uniform(0.0, 3.0)) : random_model<S>(rng);
    const Q<S, 6> q = random_q<S>(rng), qd = random_vector<S, 6>(rng, 2.0), qdd = random_vector<S, 6>(rng, 10.0);
    Q<S, 6> armature;
    for (int i = 0; i < 6; ++i) armature[i] = k % 3 == 0 ? S(0) : rng.uniform<S>(0.0, 1.0);
    // tau = RNEA(q, q', q'') + armature .* q''  =>  forward_dynamics gives q'' back.
    const Q<S, 6> tau = rnea(m, q, qd, qdd) + armature.cwiseProduct(qdd);
    DynamicsData<S, 6> d;
    Q<S, 6> out;
    REQUIRE(contour::forward_dynamics(m, d, q, qd, tau, armature, out).ok());
    // Error: rounding of tau (scale |tau|) amplified by the condition of M (the wrist's
    // 1.5e-4 kg m^2 against 2 kg m^2 on J1): compare M (qdd_out - qdd) instead, the
    // torque residual, to 512 eps of the torque scale.
    const M<S, 6> mm = mass(m, q) + M<S, 6>(armature.asDiagonal());
    const S scale = tau.cwiseAbs().maxCoeff() + S(1);
    const S residual = (mm * (out - qdd)).cwiseAbs().maxCoeff();
    worst = std::max(worst, double(residual / scale));
    CAPTURE(k);
    CHECK(residual <= S(512) * eps<S> * scale);
    CHECK(max_abs_diff(d.mass_matrix, mm) <= S(64) * eps<S> * mm.cwiseAbs().maxCoeff());
    // The two-argument overload is the zero-armature case.
    if (k % 3 == 0) {
      Q<S, 6> out2;
      REQUIRE(contour::forward_dynamics(m, d, q, qd, tau, out2).ok());
      CHECK(out2 == out);
    }
  }
  MESSAGE("forward/inverse round trip: worst torque residual ", worst, " of the torque scale");
}

TEST_CASE_TEMPLATE("RigidBodyGravity: the servo's adapter is gravity_torque", S, float, double) {
  contour::RigidBodyGravity<S, 6> g(racer<S>(1.5));
  contour::test::Rng rng(0xda);
  for (int k = 0; k < 20; ++k) {
    const Q<S, 6> q = random_q<S>(rng);
    Q<S, 6> tau;
    REQUIRE(g.gravity_torque(q, tau).ok());
    CHECK(tau == gravity(g.model(), q));
  }
  Q<S, 6> q = Q<S, 6>::Zero(), tau = Q<S, 6>::Constant(S(7));
  q[2] = std::numeric_limits<S>::infinity();
  CHECK(g.gravity_torque(q, tau) == Status(StatusCode::non_finite_input, 2));
  CHECK(tau == Q<S, 6>::Constant(S(7)));
}

// ---------------------------------------------------------------------------------
// Bad input
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("non-finite inputs: non_finite_input with the joint, nothing written", S, float, double) {
  const RigidBodyModel<S, 6> m = racer<S>(1);
  DynamicsData<S, 6> d;
  const Q<S, 6> good = Q<S, 6>::Constant(S(0.3));
  const Q<S, 6> sentinel = Q<S, 6>::Constant(S(-123.5));
  const M<S, 6> msentinel = M<S, 6>::Constant(S(-123.5));
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  for (int joint = 0; joint < 6; ++joint) {
    for (const S badv : {nan, inf, -inf}) {
      Q<S, 6> bad = good;
      bad[joint] = badv;
      const Status want(StatusCode::non_finite_input, joint);
      CAPTURE(joint);
      CAPTURE(badv);
      Q<S, 6> out = sentinel;
      // inverse_dynamics: each of q, q', q''.
      CHECK(contour::inverse_dynamics(m, d, bad, good, good, out) == want);
      CHECK(contour::inverse_dynamics(m, d, good, bad, good, out) == want);
      CHECK(contour::inverse_dynamics(m, d, good, good, bad, out) == want);
      CHECK(contour::gravity_torque(m, d, bad, out) == want);
      CHECK(contour::bias_torque(m, d, bad, good, out) == want);
      CHECK(contour::bias_torque(m, d, good, bad, out) == want);
      // forward_dynamics: each of q, q', tau, armature.
      CHECK(contour::forward_dynamics(m, d, bad, good, good, out) == want);
      CHECK(contour::forward_dynamics(m, d, good, bad, good, out) == want);
      CHECK(contour::forward_dynamics(m, d, good, good, bad, out) == want);
      CHECK(contour::forward_dynamics(m, d, good, good, good, bad, out) == want);
      CHECK(std::memcmp(out.data(), sentinel.data(), sizeof(S) * 6) == 0);
      M<S, 6> mout = msentinel;
      CHECK(contour::mass_matrix(m, d, bad, mout) == want);
      CHECK(std::memcmp(mout.data(), msentinel.data(), sizeof(S) * 36) == 0);
      S e = S(-1);
      CHECK(contour::kinetic_energy(m, d, bad, good, e) == want);
      CHECK(contour::kinetic_energy(m, d, good, bad, e) == want);
      CHECK(contour::potential_energy(m, d, bad, e) == want);
      CHECK(e == S(-1));
    }
    // A negative armature is out of range for that joint.
    Q<S, 6> arm = Q<S, 6>::Zero();
    arm[joint] = S(-0.01);
    Q<S, 6> out = sentinel;
    CHECK(contour::forward_dynamics(m, d, good, good, good, arm, out) == Status(StatusCode::out_of_range, joint));
    CHECK(out == sentinel);
  }
  // A massless chain has no positive definite M: invalid_argument, nothing written.
  RigidBodyModel<S, 6> empty = m;
  for (auto& l : empty.links) l = LinkInertia<S>{};
  Q<S, 6> out = sentinel;
  CHECK(contour::forward_dynamics(empty, d, good, good, good, out).code() == StatusCode::invalid_argument);
  CHECK(out == sentinel);
}

// ---------------------------------------------------------------------------------
// No heap: the counting allocator of tests/support/alloc_counter.cpp (linked into this
// executable) and Eigen's own check (built with EIGEN_RUNTIME_NO_MALLOC) armed around
// every entry point, success and failure paths. No doctest macro inside the region.
// ---------------------------------------------------------------------------------

#include "support/alloc_counter.hpp"

#if !defined(EIGEN_RUNTIME_NO_MALLOC)
#error "test_dynamics must be built with EIGEN_RUNTIME_NO_MALLOC (see tests/dynamics/CMakeLists.txt)"
#endif

TEST_CASE_TEMPLATE("dynamics allocate nothing", S, float, double) {
  namespace alloc = contour::test::alloc;
  const Q<S, 6> q = Q<S, 6>::Constant(S(0.4)), qd = Q<S, 6>::Constant(S(-0.7)), qdd = Q<S, 6>::Constant(S(2));
  Q<S, 6> nan_q = q;
  nan_q[4] = std::numeric_limits<S>::quiet_NaN();
  S acc = S(0);
  bool all_ok = true;
  Status s_nan_id, s_nan_fd;
  alloc::Counts c;
  {
    alloc::Guard guard;
    Eigen::internal::set_is_malloc_allowed(false);
    const RigidBodyModel<S, 6> m = contour::racer3::rigid_body_model<S>(S(2));
    DynamicsData<S, 6> d;
    Q<S, 6> tau = Q<S, 6>::Zero(), h = Q<S, 6>::Zero(), g = Q<S, 6>::Zero(), out = Q<S, 6>::Zero();
    M<S, 6> mm = M<S, 6>::Zero();
    S t = S(0), v = S(0);
    all_ok = all_ok && contour::inverse_dynamics(m, d, q, qd, qdd, tau).ok();
    all_ok = all_ok && contour::gravity_torque(m, d, q, g).ok();
    all_ok = all_ok && contour::bias_torque(m, d, q, qd, h).ok();
    all_ok = all_ok && contour::mass_matrix(m, d, q, mm).ok();
    all_ok = all_ok && contour::forward_dynamics(m, d, q, qd, tau, out).ok();
    all_ok = all_ok && contour::forward_dynamics(m, d, q, qd, tau, Q<S, 6>::Constant(S(0.1)).eval(), out).ok();
    all_ok = all_ok && contour::kinetic_energy(m, d, q, qd, t).ok();
    all_ok = all_ok && contour::potential_energy(m, d, q, v).ok();
    contour::RigidBodyGravity<S, 6> adapter(m);
    all_ok = all_ok && adapter.gravity_torque(q, g).ok();
    s_nan_id = contour::inverse_dynamics(m, d, nan_q, qd, qdd, tau);
    s_nan_fd = contour::forward_dynamics(m, d, q, qd, nan_q, out);
    acc = tau.sum() + h.sum() + g.sum() + mm.sum() + out.sum() + t + v;
    Eigen::internal::set_is_malloc_allowed(true);
    c = guard.counts();
  }
  CHECK(c.allocations == 0);
  CHECK(c.releases == 0);
  CHECK(all_ok);
  CHECK(std::isfinite(acc));
  CHECK(s_nan_id == Status(StatusCode::non_finite_input, 4));
  CHECK(s_nan_fd == Status(StatusCode::non_finite_input, 4));
}
