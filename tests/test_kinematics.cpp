// Serial-chain kinematics on the Racer3 model (lib/include/contour/kinematics.hpp,
// racer3.hpp): forward kinematics, the geometric Jacobian, singularity measures and
// damped-least-squares inverse kinematics, in float and double.
//
// Independent references used here:
//  * the DH table of /work/shared/REFERENCE.md, typed in below (not read from
//    racer3.hpp), evaluated as a literal product of 4x4 homogeneous transforms
//    Rz(theta) Tz(d) Tx(a) Rx(alpha) in long double;
//  * poses derived by hand from that table (comments at each configuration);
//  * central finite differences of forward kinematics for the Jacobian;
//  * Eigen::JacobiSVD (in double) for singular values and |det J|;
//  * round trips for inverse kinematics, with the pose residual measured independently
//    of the library's so3_log (Frobenius norm of the rotation difference).
//
// Tolerances are stated per precision next to each check, in units of eps (float
// 1.19e-7, double 2.22e-16) times the length scale of the arm (1 m: the TCP is at most
// 1.13 m from the base).
#include "contour/racer3.hpp"

#include "support/approx.hpp"
#include "support/kinematics_checks.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

using contour::ChainData;
using contour::IkOptions;
using contour::IkReport;
using contour::JointVector;
using contour::Mat3;
using contour::Pose;
using contour::SerialChain;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::test::eps;
using contour::test::fk_tcp;
using contour::test::rotation_distance;
using contour::test::max_abs_diff;
using contour::test::str;

namespace {

template <typename S> using Model = SerialChain<S, 6>;
template <typename S> using Data = ChainData<S, 6>;
template <typename S> using Q = JointVector<S, 6>;
template <typename S> using Jac = contour::Jacobian<S, 6>;

template <typename S> constexpr bool is_double = std::is_same<S, double>::value;
template <typename S> std::string precision_name() { return is_double<S> ? "double" : "float"; }

using W = long double;
constexpr W wpi = 3.141592653589793238462643383279502884L;
constexpr double pi = 3.14159265358979323846;

// ----- The Racer3 DH table of REFERENCE.md, typed in independently ---------------------
// | joint | a m | d m | alpha | offset | sign | limits deg |
struct RefRow {
  W a, d, alpha, offset, sign, min_deg, max_deg;
};
constexpr std::array<RefRow, 6> reference_table{{
    {0.050L, 0.365L, -wpi / 2, 0, -1, -170, 170},
    {0.270L, 0, 0, -wpi / 2, 1, -95, 135},
    {0.050L, 0, -wpi / 2, -wpi / 2, -1, -155, 90},
    {0, 0.30594L, wpi / 2, 0, -1, -200, 200},
    {0, 0, -wpi / 2, 0, 1, -125, 125},
    {0, 0.080L, 0, 0, -1, -2700, 2700},
}};
constexpr W tool_length = 0.100L;  // the default 100 mm spindle along the flange z axis

using M4 = Eigen::Matrix<W, 4, 4>;

// One standard DH link as the literal product Rz(theta) Tz(d) Tx(a) Rx(alpha).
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

// Flange (tool = false) or default-tool TCP (tool = true) transform in long double.
template <typename S>
M4 reference_fk(const Q<S>& q, bool tool) {
  M4 t = M4::Identity();
  for (std::size_t i = 0; i < 6; ++i) {
    const RefRow& r = reference_table[i];
    t = (t * dh_link(r.sign * W(q[static_cast<Eigen::Index>(i)]) + r.offset, r.d, r.a, r.alpha)).eval();
  }
  if (tool) {
    M4 tt = M4::Identity();
    tt(2, 3) = tool_length;
    t = (t * tt).eval();
  }
  return t;
}

// ----- Helpers ----------------------------------------------------------------------

template <typename S>
Q<S> random_q(contour::test::Rng& rng, const Model<S>& model, double margin) {
  Q<S> q;
  for (int i = 0; i < 6; ++i) {
    const auto& j = model.joints[static_cast<std::size_t>(i)];
    q[i] = rng.uniform<S>(static_cast<double>(j.q_min) + margin, static_cast<double>(j.q_max) - margin);
  }
  return q;
}

template <typename S>
Q<S> make_q(double q1, double q2, double q3, double q4, double q5, double q6) {
  Q<S> q;
  q << S(q1), S(q2), S(q3), S(q4), S(q5), S(q6);
  return q;
}

template <typename S>
Mat3<S> mat(double a00, double a01, double a02, double a10, double a11, double a12, double a20,
            double a21, double a22) {
  Mat3<S> m;
  m << S(a00), S(a01), S(a02), S(a10), S(a11), S(a12), S(a20), S(a21), S(a22);
  return m;
}

template <typename S>
Jac<S> jacobian(const Model<S>& model, const Q<S>& q) {
  Data<S> data;
  const Status s = contour::forward_kinematics_jacobian(model, data, q);
  REQUIRE(s.ok());
  return data.jacobian;
}

// Singular values of J by Eigen's JacobiSVD in double (descending).
template <typename S>
Eigen::Matrix<double, 6, 1> singular_values(const Jac<S>& j) {
  const Eigen::Matrix<double, 6, 6> jd = j.template cast<double>();
  return Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>>(jd).singularValues();
}

// Central finite differences of forward kinematics, column i:
//   linear:  (p(q + h e_i) - p(q - h e_i)) / 2h
//   angular: so3_log(R(q + h e_i) R(q - h e_i)^T) / 2h
// with the step actually taken, h = ((q_i + h) - (q_i - h)) / 2 in S (q6 reaches 47 rad,
// where the float ulp is 3.8e-6, a visible fraction of a 1e-3 step).
template <typename S>
Jac<S> finite_difference_jacobian(const Model<S>& model, const Q<S>& q, S h) {
  Jac<S> out;
  for (int i = 0; i < 6; ++i) {
    Q<S> qp = q, qm = q;
    qp[i] += h;
    qm[i] -= h;
    const S two_h = qp[i] - qm[i];
    const Pose<S> tp = fk_tcp(model, qp);
    const Pose<S> tm = fk_tcp(model, qm);
    out.template block<3, 1>(0, i) = (tp.position - tm.position) / two_h;
    const Mat3<S> delta = tp.rotation * tm.rotation.transpose();
    out.template block<3, 1>(3, i) = contour::so3_log<S>(delta) / two_h;
  }
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------
// The model
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("racer3: DH rows, limits and tool match REFERENCE.md", S, float, double) {
  const auto rows = contour::racer3::dh_rows<S>();
  // Lengths, twists, offsets and signs are the REFERENCE values rounded to S: half an
  // ulp (0.5 eps relative). Limits are deg * pi / 180 computed in S: <= 2 roundings.
  for (std::size_t i = 0; i < 6; ++i) {
    const RefRow& r = reference_table[i];
    CAPTURE(i);
    CHECK(rows[i].a == S(r.a));
    CHECK(rows[i].d == S(r.d));
    CHECK(std::abs(rows[i].alpha - S(r.alpha)) <= eps<S>);
    CHECK(std::abs(rows[i].offset - S(r.offset)) <= eps<S>);
    CHECK(rows[i].sign == S(r.sign));
    CHECK(std::abs(rows[i].q_min - S(r.min_deg * wpi / 180)) <= S(2) * eps<S> * std::abs(S(r.min_deg * wpi / 180)));
    CHECK(std::abs(rows[i].q_max - S(r.max_deg * wpi / 180)) <= S(2) * eps<S> * std::abs(S(r.max_deg * wpi / 180)));
  }
  const Model<S> model = contour::racer3::model<S>();
  CHECK(model.tool.rotation == Mat3<S>::Identity());
  CHECK(model.tool.position == Vec3<S>(S(0), S(0), S(tool_length)));
  const Model<S> bare = contour::racer3::flange_model<S>();
  CHECK(bare.tool.rotation == Mat3<S>::Identity());
  CHECK(bare.tool.position == Vec3<S>::Zero());
  // The precomputed twist trigonometry of make().
  for (std::size_t i = 0; i < 6; ++i) {
    CHECK(std::abs(model.cos_alpha[i] - S(std::cos(reference_table[i].alpha))) <= eps<S>);
    CHECK(std::abs(model.sin_alpha[i] - S(std::sin(reference_table[i].alpha))) <= eps<S>);
  }
  // The documented reach to the wrist centre, a1 + a2 + sqrt(a3^2 + d4^2) = 0.630 m.
  const S reach = rows[0].a + rows[1].a + std::sqrt(rows[2].a * rows[2].a + rows[3].d * rows[3].d);
  CHECK(std::abs(reach - S(0.630)) <= S(1e-4));  // 0.63000... to the 4 printed digits
}

// ---------------------------------------------------------------------------------
// Forward kinematics
// ---------------------------------------------------------------------------------

namespace {
struct HandPose {
  const char* name;
  std::array<double, 6> q;
  std::array<double, 9> rotation;  // row-major, flange = TCP rotation (tool is parallel)
  std::array<double, 3> flange;
  std::array<double, 3> tcp;
};

// Hand derivation from the DH table, frame by frame as columns (x, y, z) and origin o
// of frame i in the base frame. One link: theta = sign q + offset;
//   x' = c x + s y,  y' = c y - s x,  o_i = o + d z + a x';
//   x_i = x',  y_i = cos(alpha) y' + sin(alpha) z,  z_i = cos(alpha) z - sin(alpha) y'.
// alpha = -pi/2 gives y_i = -z, z_i = y'; alpha = +pi/2 gives y_i = z, z_i = -y'.
//
// A. q = 0: theta = (0, -pi/2, -pi/2, 0, 0, 0).
//   1: x1 = (1,0,0), o1 = (0.05, 0, 0.365), y1 = -z0 = (0,0,-1), z1 = y0 = (0,1,0).
//   2: c = 0, s = -1: x2 = -y1 = (0,0,1), y2 = x1 = (1,0,0), z2 = (0,1,0);
//      o2 = o1 + 0.27 x2 = (0.05, 0, 0.635).
//   3: c = 0, s = -1: x' = -y2 = (-1,0,0), y' = x2 = (0,0,1); o3 = o2 + 0.05 x' =
//      (0, 0, 0.635); y3 = -z2 = (0,-1,0), z3 = y' = (0,0,1).
//   4: theta 0: o4 = o3 + 0.30594 z3 = (0, 0, 0.94094); y4 = z3, z4 = -y3 = (0,1,0),
//      x4 = (-1,0,0).
//   5: theta 0: y5 = -z4 = (0,-1,0), z5 = y4 = (0,0,1), x5 = (-1,0,0).
//   6: o6 = o5 + 0.08 z5 = (0, 0, 1.02094).
//   Flange R = diag(-1, -1, 1), p = (0, 0, 1.02094); TCP = p + 0.1 z = (0, 0, 1.12094).
//   The arm stands straight up ("candle"): q = 0 is a shoulder and a wrist singularity.
// B. q2 = +pi/2: theta2 = 0, so frame 2 = frame 1 turned by nothing:
//   x2 = (1,0,0), y2 = (0,0,-1), z2 = (0,1,0), o2 = (0.32, 0, 0.365).
//   3: x' = -y2 = (0,0,1), y' = x2 = (1,0,0); o3 = (0.32, 0, 0.415); y3 = (0,-1,0),
//      z3 = (1,0,0). 4: o4 = (0.62594, 0, 0.415); y4 = z3 = (1,0,0), z4 = (0,1,0),
//      x4 = (0,0,1). 5: y5 = -z4 = (0,-1,0), z5 = y4 = (1,0,0), x5 = (0,0,1).
//   Flange R = [x y z] = [0 0 1; 0 -1 0; 1 0 0], p = (0.70594, 0, 0.415);
//   TCP = (0.80594, 0, 0.415).
// C. q5 = +pi/2 (from A, frame 4: x4 = (-1,0,0), y4 = (0,0,1), z4 = (0,1,0)):
//   theta5 = pi/2: x' = y4 = (0,0,1), y' = -x4 = (1,0,0); y5 = -z4 = (0,-1,0),
//   z5 = y' = (1,0,0). Flange R = [0 0 1; 0 -1 0; 1 0 0], p = o4 + 0.08 z5 =
//   (0.08, 0, 0.94094); TCP = (0.18, 0, 0.94094).
// D. q1 = q2 = +pi/2: theta1 = -pi/2 turns the whole of B about the base z axis by
//   -pi/2, (x, y, z) -> (y, -x, z): flange p = (0, -0.70594, 0.415), TCP =
//   (0, -0.80594, 0.415), R columns (0,0,1), (-1,0,0), (0,-1,0) =
//   [0 -1 0; 0 0 -1; 1 0 0].
// E. q3 = +pi/2: theta3 = -pi. From A's frame 2: x' = -x2 = (0,0,-1), y' = -y2 =
//   (-1,0,0); o3 = o2 + 0.05 x' = (0.05, 0, 0.585); y3 = -z2 = (0,-1,0), z3 = y' =
//   (-1,0,0). 4: o4 = o3 + 0.30594 z3 = (-0.25594, 0, 0.585); y4 = z3, z4 = -y3 =
//   (0,1,0), x4 = (0,0,-1). 5: y5 = (0,-1,0), z5 = y4 = (-1,0,0), x5 = (0,0,-1).
//   Flange R = [0 0 -1; 0 -1 0; -1 0 0], p = (-0.33594, 0, 0.585); TCP = (-0.43594, 0, 0.585).
// F. q6 = +pi/2: theta6 = -pi/2 on A's frame 5 (x5 = (-1,0,0), y5 = (0,-1,0)):
//   x6 = -y5 = (0,1,0), y6 = x5 = (-1,0,0), z6 = (0,0,1): R = [0 -1 0; 1 0 0; 0 0 1],
//   positions as A.
// G. q2 = q4 = +pi/2: theta4 = -pi/2 on B's frame 3 (x3 = (0,0,1), y3 = (0,-1,0),
//   z3 = (1,0,0)): x' = -y3 = (0,1,0), y' = x3 = (0,0,1); y4 = z3 = (1,0,0),
//   z4 = -y' = (0,0,-1), x4 = (0,1,0). 5: y5 = -z4 = (0,0,1), z5 = y4 = (1,0,0).
//   R = [x y z] = [0 0 1; 1 0 0; 0 1 0]; positions as B (a roll about the forearm).
// H. q2 = q5 = +pi/2: theta5 = pi/2 on B's frame 4 (x4 = (0,0,1), y4 = (1,0,0),
//   z4 = (0,1,0)): x' = y4 = (1,0,0), y' = -x4 = (0,0,-1); y5 = -z4 = (0,-1,0),
//   z5 = y' = (0,0,-1). R = diag(1, -1, -1) (tool pointing down), flange p =
//   o4 + 0.08 z5 = (0.62594, 0, 0.335); TCP = (0.62594, 0, 0.235).
const HandPose hand_poses[] = {
    {"A: q = 0", {0, 0, 0, 0, 0, 0}, {-1, 0, 0, 0, -1, 0, 0, 0, 1}, {0, 0, 1.02094}, {0, 0, 1.12094}},
    {"B: q2 = pi/2", {0, pi / 2, 0, 0, 0, 0}, {0, 0, 1, 0, -1, 0, 1, 0, 0}, {0.70594, 0, 0.415}, {0.80594, 0, 0.415}},
    {"C: q5 = pi/2", {0, 0, 0, 0, pi / 2, 0}, {0, 0, 1, 0, -1, 0, 1, 0, 0}, {0.08, 0, 0.94094}, {0.18, 0, 0.94094}},
    {"D: q1 = q2 = pi/2", {pi / 2, pi / 2, 0, 0, 0, 0}, {0, -1, 0, 0, 0, -1, 1, 0, 0}, {0, -0.70594, 0.415}, {0, -0.80594, 0.415}},
    {"E: q3 = pi/2", {0, 0, pi / 2, 0, 0, 0}, {0, 0, -1, 0, -1, 0, -1, 0, 0}, {-0.33594, 0, 0.585}, {-0.43594, 0, 0.585}},
    {"F: q6 = pi/2", {0, 0, 0, 0, 0, pi / 2}, {0, -1, 0, 1, 0, 0, 0, 0, 1}, {0, 0, 1.02094}, {0, 0, 1.12094}},
    {"G: q2 = q4 = pi/2", {0, pi / 2, 0, pi / 2, 0, 0}, {0, 0, 1, 1, 0, 0, 0, 1, 0}, {0.70594, 0, 0.415}, {0.80594, 0, 0.415}},
    {"H: q2 = q5 = pi/2", {0, pi / 2, 0, 0, pi / 2, 0}, {1, 0, 0, 0, -1, 0, 0, 0, -1}, {0.62594, 0, 0.335}, {0.62594, 0, 0.235}},
};
}  // namespace

TEST_CASE_TEMPLATE("forward_kinematics: hand-derived poses", S, float, double) {
  // Tolerance 16 eps (x 1 m for positions): each link updates the frame vectors by two
  // multiply-adds of unit-size terms (~1.5 eps a link, ~9 eps over six) and adds
  // lever arms < 0.37 m; pi/2 is rounded to S in the twists, offsets and q (float:
  // cos(S(pi/2)) = -4.4e-8 = 0.37 eps). A wrong sign, offset or length moves an entry
  // by >= 0.05 (m), i.e. by 10^4 (float) to 10^13 (double) times the tolerance.
  const S tol = S(16) * eps<S>;
  const Model<S> model = contour::racer3::model<S>();
  const Model<S> bare = contour::racer3::flange_model<S>();
  for (const HandPose& h : hand_poses) {
    INFO("pose ", std::string(h.name));
    const Q<S> q = make_q<S>(h.q[0], h.q[1], h.q[2], h.q[3], h.q[4], h.q[5]);
    const Mat3<S> r = mat<S>(h.rotation[0], h.rotation[1], h.rotation[2], h.rotation[3], h.rotation[4],
                             h.rotation[5], h.rotation[6], h.rotation[7], h.rotation[8]);
    const Vec3<S> flange(S(h.flange[0]), S(h.flange[1]), S(h.flange[2]));
    const Vec3<S> tcp(S(h.tcp[0]), S(h.tcp[1]), S(h.tcp[2]));
    Data<S> data;
    REQUIRE(contour::forward_kinematics(model, data, q).ok());
    INFO("flange R = ", str(data.flange.rotation), " p = ", str(data.flange.position));
    CHECK(max_abs_diff(data.flange.rotation, r) <= tol);
    CHECK(max_abs_diff(data.flange.position, flange) <= tol);
    CHECK(max_abs_diff(data.tcp.rotation, r) <= tol);
    CHECK(max_abs_diff(data.tcp.position, tcp) <= tol);
    Data<S> bare_data;
    REQUIRE(contour::forward_kinematics(bare, bare_data, q).ok());
    CHECK(max_abs_diff(bare_data.tcp.position, flange) <= tol);
    CHECK(max_abs_diff(bare_data.tcp.rotation, r) <= tol);
  }
}

TEST_CASE_TEMPLATE("forward_kinematics: equals the 4x4 DH product at random configurations", S, float, double) {
  contour::test::Rng rng(201);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<S> model = contour::racer3::model<S>();
  // Same 16 eps argument as the hand poses; the long double reference adds nothing.
  const S tol = S(16) * eps<S>;
  S worst = S(0);
  for (int k = 0; k < n; ++k) {
    const Q<S> q = random_q(rng, model, 0.0);
    INFO("q = ", str(q));
    Data<S> data;
    REQUIRE(contour::forward_kinematics(model, data, q).ok());
    const M4 tf = reference_fk(q, false);
    const M4 tt = reference_fk(q, true);
    const Mat3<S> rf = tf.template block<3, 3>(0, 0).template cast<S>();
    const Vec3<S> pf = tf.template block<3, 1>(0, 3).template cast<S>();
    const Vec3<S> pt = tt.template block<3, 1>(0, 3).template cast<S>();
    const S e = std::max({max_abs_diff(data.flange.rotation, rf), max_abs_diff(data.flange.position, pf),
                          max_abs_diff(data.tcp.rotation, rf), max_abs_diff(data.tcp.position, pt)});
    CHECK(e <= tol);
    worst = std::max(worst, e);
    // Invariants: orthonormal rotation, TCP = flange * tool (100 mm along flange z).
    CHECK(max_abs_diff((data.tcp.rotation * data.tcp.rotation.transpose()).eval(), Mat3<S>::Identity()) <= tol);
    CHECK(std::abs(data.tcp.rotation.determinant() - S(1)) <= tol);
    CHECK(max_abs_diff(data.tcp.position, (data.flange.position + S(0.1) * data.flange.rotation.col(2)).eval()) <= S(4) * eps<S>);
    // Joint 1 turns about the base z axis through the origin.
    CHECK(data.axis[0] == Vec3<S>(S(0), S(0), S(1)));
    CHECK(data.origin[0] == Vec3<S>::Zero());
  }
  MESSAGE("FK (", precision_name<S>(), ") worst deviation from the 4x4 DH product: ", worst / eps<S>, " eps");
}

TEST_CASE_TEMPLATE("forward_kinematics_pose: the same flange and TCP bits, the frames left as they were", S, float,
                   double) {
  contour::test::Rng rng(202);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<S> model = contour::racer3::model<S>();
  for (int k = 0; k < n; ++k) {
    const Q<S> q = random_q(rng, model, 0.0);
    const Q<S> before = random_q(rng, model, 0.0);
    INFO("q = ", str(q));
    Data<S> full, pose;
    REQUIRE(contour::forward_kinematics(model, full, q).ok());
    REQUIRE(contour::forward_kinematics(model, pose, before).ok());
    const Data<S> frames = pose;
    REQUIRE(contour::forward_kinematics_pose(model, pose, q).ok());
    CHECK(pose.flange.rotation == full.flange.rotation);
    CHECK(pose.flange.position == full.flange.position);
    CHECK(pose.tcp.rotation == full.tcp.rotation);
    CHECK(pose.tcp.position == full.tcp.position);
    for (int i = 0; i < 6; ++i) {
      CHECK(pose.axis[i] == frames.axis[i]);
      CHECK(pose.origin[i] == frames.origin[i]);
    }
  }
  Q<S> q = make_q<S>(0.1, 0.2, -0.3, 0.4, 0.5, 0.6);
  q[3] = std::numeric_limits<S>::quiet_NaN();
  Data<S> data;
  CHECK(contour::forward_kinematics_pose(model, data, q) == Status(StatusCode::non_finite_input, 3));
}

TEST_CASE_TEMPLATE("forward_kinematics: non-finite joints are rejected with their index", S, float, double) {
  const Model<S> model = contour::racer3::model<S>();
  for (int i = 0; i < 6; ++i) {
    for (S bad : {std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity(),
                  -std::numeric_limits<S>::infinity()}) {
      CAPTURE(i);
      CAPTURE(bad);
      Q<S> q = make_q<S>(0.1, 0.2, -0.3, 0.4, 0.5, 0.6);
      q[i] = bad;
      Data<S> data;
      CHECK(contour::forward_kinematics(model, data, q) == Status(StatusCode::non_finite_input, i));
      CHECK(contour::forward_kinematics_jacobian(model, data, q) == Status(StatusCode::non_finite_input, i));
      CHECK(contour::check_joints(q) == Status(StatusCode::non_finite_input, i));
    }
  }
  // The first bad joint is reported.
  Q<S> q = make_q<S>(0.1, 0.2, -0.3, 0.4, 0.5, 0.6);
  q[2] = std::numeric_limits<S>::quiet_NaN();
  q[4] = std::numeric_limits<S>::quiet_NaN();
  Data<S> data;
  CHECK(contour::forward_kinematics(model, data, q) == Status(StatusCode::non_finite_input, 2));
}

TEST_CASE_TEMPLATE("check_joint_limits: first joint outside its limits", S, float, double) {
  const Model<S> model = contour::racer3::model<S>();
  const Q<S> inside = make_q<S>(0.1, 0.2, -0.3, 0.4, 0.5, 0.6);
  CHECK(contour::check_joint_limits(model, inside).ok());
  for (int i = 0; i < 6; ++i) {
    CAPTURE(i);
    const auto& j = model.joints[static_cast<std::size_t>(i)];
    Q<S> q = inside;
    q[i] = j.q_max;  // the limits themselves are allowed
    CHECK(contour::check_joint_limits(model, q).ok());
    q[i] = j.q_min;
    CHECK(contour::check_joint_limits(model, q).ok());
    q[i] = j.q_max + S(0.01);
    CHECK(contour::check_joint_limits(model, q) == Status(StatusCode::out_of_range, i));
    q[i] = j.q_min - S(0.01);
    CHECK(contour::check_joint_limits(model, q) == Status(StatusCode::out_of_range, i));
    q[i] = std::numeric_limits<S>::quiet_NaN();  // NaN is not inside any range
    CHECK(contour::check_joint_limits(model, q) == Status(StatusCode::out_of_range, i));
  }
}

// ---------------------------------------------------------------------------------
// Jacobian
// ---------------------------------------------------------------------------------

namespace {
// Step and tolerance of the finite-difference check per precision. The error of a
// central difference is roundoff + truncation:
//   roundoff   <= 2 delta / 2h, delta = the rounding of one FK evaluation, bounded by
//                 8 eps m (measured worst against the long double product: 3.4 eps)
//   truncation <= h^2 / 6 * |d^3 p / dq^3| <= h^2 / 6 * 1.2 m = 0.2 h^2
//                 (zero for the angular rows: moving one joint rotates the distal
//                 links about a fixed axis, so R(q+h) R(q-h)^T is exactly a rotation
//                 by 2h about it)
// double: h = 1e-6 -> 1.8e-9 + 2e-13;  float: h = 1e-3 -> 9.5e-4 + 2e-7.
template <typename S> constexpr double fd_step() { return is_double<S> ? 1e-6 : 1e-3; }
template <typename S> S fd_tolerance() {
  const double h = fd_step<S>();
  return S(8 * static_cast<double>(eps<S>) / h + 0.2 * h * h);
}
}  // namespace

TEST_CASE_TEMPLATE("jacobian: central finite differences of forward kinematics", S, float, double) {
  contour::test::Rng rng(202);
  const int n = contour::test::cases(500);
  CONTOUR_RANDOM_INFO(rng, n);
  const S h = S(fd_step<S>());
  const S tol = fd_tolerance<S>();
  S worst_linear = S(0), worst_angular = S(0);
  for (const Model<S>& model : {contour::racer3::model<S>(), contour::racer3::flange_model<S>()}) {
    for (int k = 0; k < n; ++k) {
      const Q<S> q = random_q(rng, model, 0.0);
      INFO("q = ", str(q), ", tool z = ", model.tool.position.z());
      const Jac<S> j = jacobian(model, q);
      const Jac<S> fd = finite_difference_jacobian(model, q, h);
      INFO("J = ", str(j));
      INFO("FD = ", str(fd));
      const S el = max_abs_diff(j.template topRows<3>(), fd.template topRows<3>());
      const S ea = max_abs_diff(j.template bottomRows<3>(), fd.template bottomRows<3>());
      CHECK(el <= tol);
      CHECK(ea <= tol);
      worst_linear = std::max(worst_linear, el);
      worst_angular = std::max(worst_angular, ea);
    }
  }
  MESSAGE("Jacobian vs central FD (", precision_name<S>(), ", h = ", h, ", tol = ", tol,
          "): worst linear ", worst_linear, ", worst angular ", worst_angular);
}

TEST_CASE("jacobian: float agrees with the FD-checked double Jacobian") {
  // The float FD check above is limited by float roundoff / h. This one is not: the
  // double Jacobian (checked to 2e-9 by finite differences) at the same float-valued q
  // is the reference, and the float one must match it to float rounding: frame
  // vectors and origins <= 4 eps (FK, measured 3.4), then one cross product of unit
  // axis and lever arm < 1.2 m (2 roundings): 8 eps_float (x 1 m).
  contour::test::Rng rng(203);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<float> mf = contour::racer3::model<float>();
  const Model<double> md = contour::racer3::model<double>();
  float worst = 0.0f;
  for (int k = 0; k < n; ++k) {
    const Q<float> qf = random_q(rng, mf, 0.0);
    const Q<double> qd = qf.cast<double>();
    INFO("q = ", str(qf));
    const Jac<float> jf = jacobian(mf, qf);
    const Jac<double> jd = jacobian(md, qd);
    const float e = max_abs_diff(jf, jd.cast<float>().eval());
    CHECK(e <= 8.0f * eps<float>);
    worst = std::max(worst, e);
  }
  MESSAGE("float Jacobian vs double Jacobian: worst ", worst, " (", worst / eps<float>, " eps_float)");
}

// ---------------------------------------------------------------------------------
// Singularity measures
// ---------------------------------------------------------------------------------

namespace {
// manipulability goes through det(J J^T): the products carry an absolute error of
// ~n eps sigma_max^2, so at a singular J its smallest factor is <= sqrt(16 eps) sigma_max
// (float: 1.4e-3 sigma_max, double 6e-8 sigma_max) rather than ~eps sigma_max.
template <typename S>
S sigma_floor(double sigma_max) {
  return S(std::sqrt(16 * static_cast<double>(eps<S>)) * sigma_max);
}
// min_singular_value works on J itself by one-sided Jacobi rotations, each backward
// stable: every singular value comes out within a small multiple of eps sigma_max (1.3
// eps measured over 20,000 random configurations); 16 eps sigma_max is the bound held.
template <typename S>
double sigma_tolerance(double sigma_max) {
  return 16 * static_cast<double>(eps<S>) * sigma_max;
}

// Known singular configurations, derived from the DH table:
//  * wrist: q5 = 0 gives theta5 = 0, z5 = y4 = z3, and o5 - o3 = d4 z3: axes 4 and 6
//    are one line, so J columns 4 and 6 are equal (both signs are -1): rank 5.
//  * elbow stretched: wrist centre, o1 and o2 on one line. In frame 2 the forearm
//    vector is a3 x3 + d4 z3 = (a3 c3 - d4 s3) x2 + (a3 s3 + d4 c3) y2 (theta3 = -q3 -
//    pi/2); it is along x2 (the upper arm) when tan(theta3) = -d4/a3, i.e. theta3 =
//    -atan2(d4, a3), q3 = atan2(d4, a3) - pi/2 = -atan2(a3, d4) = -9.28 deg.
//  * shoulder: the wrist centre on the joint-1 axis, e.g. q = 0 (the candle pose).
struct SingularCase {
  const char* name;
  std::array<double, 6> q;
};
const SingularCase singular_cases[] = {
    {"wrist q5 = 0", {0.3, 0.4, -0.6, 0.7, 0.0, -0.2}},
    {"wrist q5 = 0, other arm pose", {-1.2, -0.5, 0.9, -2.5, 0.0, 1.0}},
    {"elbow stretched q3 = -atan2(a3, d4)", {0.2, 0.5, -std::atan2(0.05, 0.30594), 0.3, 0.8, 0.1}},
    {"elbow stretched, other pose", {-0.7, -0.3, -std::atan2(0.05, 0.30594), -1.0, -1.1, 2.0}},
    {"shoulder and wrist q = 0", {0, 0, 0, 0, 0, 0}},
};
}  // namespace

TEST_CASE_TEMPLATE("singularity measures: near zero at known singular configurations", S, float, double) {
  const Model<S> model = contour::racer3::model<S>();
  for (const SingularCase& c : singular_cases) {
    INFO("case ", std::string(c.name));
    const Q<S> q = make_q<S>(c.q[0], c.q[1], c.q[2], c.q[3], c.q[4], c.q[5]);
    const Jac<S> j = jacobian(model, q);
    const auto sv = singular_values(j);
    INFO("singular values (JacobiSVD) = ", str(sv));
    // The reference agrees that J is singular to rounding: sigma_min <= 64 eps sigma_max
    // (the configuration is exactly singular up to pi/2 and the table rounded to S).
    CHECK(sv[5] <= 64 * static_cast<double>(eps<S>) * sv[0]);
    const S smin = contour::min_singular_value(j);
    const S m = contour::manipulability(j);
    CAPTURE(smin);
    CAPTURE(m);
    CHECK(smin >= S(0));
    CHECK(static_cast<double>(smin) <= sv[5] + sigma_tolerance<S>(sv[0]));
    // manipulability^2 = det(J J^T + E), |E| <= 16 eps sigma_max^2: at most
    // prod_i (sigma_i^2 + 16 eps sigma_max^2), the smallest factor being the floor^2.
    double bound = static_cast<double>(sigma_floor<S>(sv[0]));
    for (int i = 0; i < 5; ++i) bound *= std::sqrt(sv[i] * sv[i] + 16 * static_cast<double>(eps<S>) * sv[0] * sv[0]);
    CHECK(m >= S(0));
    CHECK(static_cast<double>(m) <= bound);
  }
  // The wrist case by its structure: columns 4 and 6 of J coincide (16 eps: the two
  // columns are built from the same axis z3 = z5 up to the rounding of pi/2 in theta5).
  const Jac<S> jw = jacobian(model, make_q<S>(0.3, 0.4, -0.6, 0.7, 0.0, -0.2));
  CHECK(max_abs_diff(jw.col(3), jw.col(5)) <= S(16) * eps<S>);
}

TEST_CASE_TEMPLATE("singularity measures: against JacobiSVD at random configurations", S, float, double) {
  contour::test::Rng rng(204);
  const int n = contour::test::cases(2000);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<S> model = contour::racer3::model<S>();
  int positive = 0;
  double worst_sigma = 0, worst_det = 0;
  for (int k = 0; k < n; ++k) {
    const Q<S> q = random_q(rng, model, 0.0);
    const Jac<S> j = jacobian(model, q);
    const auto sv = singular_values(j);
    INFO("q = ", str(q), "  singular values = ", str(sv));
    const double smax = sv[0], sref = sv[5];
    const double smin = static_cast<double>(contour::min_singular_value(j));
    // |sigma_computed - sigma| <= 16 eps sigma_max (see sigma_tolerance).
    const double e_sigma = std::abs(smin - sref) / smax;
    CHECK(e_sigma <= sigma_tolerance<S>(1.0));
    worst_sigma = std::max(worst_sigma, e_sigma / static_cast<double>(eps<S>));
    if (sref > 2 * static_cast<double>(sigma_floor<S>(smax))) {
      CHECK(smin > 0);
      // manipulability = sqrt(det(J J^T)) = |det J| = prod sigma_i. det of J J^T (an
      // LU in S) has relative error <= sum_i (16 eps sigma_max^2 / sigma_i^2), the
      // square root halves it.
      const double m = static_cast<double>(contour::manipulability(j));
      const double det_ref = sv.prod();
      double rel = 0;
      for (int i = 0; i < 6; ++i) rel += smax * smax / (sv[i] * sv[i]);
      const double tol = 8 * static_cast<double>(eps<S>) * rel;
      CHECK(std::abs(m - det_ref) <= tol * det_ref);
      // And |det J| by a full-pivoting LU in double, a second reference.
      const double det_lu = std::abs(j.template cast<double>().eval().fullPivLu().determinant());
      CHECK(std::abs(m - det_lu) <= tol * det_lu);
      worst_det = std::max(worst_det, std::abs(m - det_ref) / det_ref / tol);
      ++positive;
    }
  }
  MESSAGE("singularity measures (", precision_name<S>(), "): worst |smin - sigma| / sigma_max = ",
          worst_sigma, " eps; worst manipulability error = ", worst_det, " of its tolerance; ", positive,
          " of ", n, " configurations regular");
  CHECK(positive > n * 9 / 10);
}

// ---------------------------------------------------------------------------------
// Inverse kinematics
// ---------------------------------------------------------------------------------

TEST_CASE_TEMPLATE("inverse_kinematics: seeded random round trips", S, float, double) {
  // q_true uniform inside the joint limits shrunk by 0.1 rad, kept when J(q_true) is
  // well conditioned (sigma_min >= 0.05, measured by JacobiSVD); target = FK(q_true);
  // seed = q_true + uniform(-0.1, 0.1) rad per joint. Expected: ok, q_out inside the
  // limits, FK(q_out) within the IK tolerances of the target, q_out close to q_true.
  contour::test::Rng rng(205);
  const int n = contour::test::cases(is_double<S> ? 10000 : 2000);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<S> model = contour::racer3::model<S>();
  const IkOptions<S> options;
  // The independent orientation measure (Frobenius) and the library's (so3_log of
  // R_t R^T, one 3x3 product and a log: ~8 eps) differ by rounding: 16 eps slack on the
  // orientation; the position residual is the same difference the library takes.
  const S orientation_slack = S(16) * eps<S>;
  int accepted = 0, attempts = 0, max_iterations = 0;
  S worst_p = S(0), worst_o = S(0);
  double worst_dq = 0;
  long total_iterations = 0;
  while (accepted < n) {
    REQUIRE(++attempts < 4 * n);  // the well-conditioned share is ~60 %, never < 25 %
    const Q<S> q_true = random_q(rng, model, 0.1);
    Q<S> seed = q_true;
    for (int i = 0; i < 6; ++i) seed[i] += rng.uniform<S>(-0.1, 0.1);
    const Jac<S> j_true = jacobian(model, q_true);
    const auto sv = singular_values(j_true);
    if (sv[5] < 0.05) continue;
    ++accepted;
    const Pose<S> target = fk_tcp(model, q_true);
    Data<S> data;
    Q<S> q_out = Q<S>::Constant(S(-99));
    IkReport<S> report;
    const Status s = contour::inverse_kinematics(model, data, target, seed, options, q_out, &report);
    INFO("q_true = ", str(q_true));
    INFO("seed   = ", str(seed));
    INFO("status = ", std::string(s.message()), " index ", s.index(), ", iterations ", report.iterations,
         ", position error ", report.position_error, ", orientation error ", report.orientation_error);
    REQUIRE(s.ok());
    CHECK(contour::check_joint_limits(model, q_out).ok());
    const Pose<S> reached = fk_tcp(model, q_out);
    const S ep = (reached.position - target.position).norm();
    const S eo = rotation_distance(reached.rotation, target.rotation);
    CHECK(ep <= options.position_tolerance);
    CHECK(eo <= options.orientation_tolerance + orientation_slack);
    CHECK(report.position_error <= options.position_tolerance);
    CHECK(report.orientation_error <= options.orientation_tolerance);
    CHECK(report.iterations <= options.max_iterations);
    // Same branch, same q: |q_out - q_true| <= |e| / sigma_min with sigma_min >= 0.05
    // at q_true (a factor 2 for its change on the way), e = the residual (<= the two
    // tolerances) plus the rounding of the target itself (<= 32 eps m, see FK), plus
    // the rounding of q (8 eps |q|, q6 reaches 47 rad).
    const double dq = (q_out - q_true).template cast<double>().cwiseAbs().maxCoeff();
    const double e_bound = static_cast<double>(options.position_tolerance) +
                           static_cast<double>(options.orientation_tolerance) + 32 * static_cast<double>(eps<S>);
    const double dq_tol = 2 * e_bound / 0.05 +
                          8 * static_cast<double>(eps<S>) * std::max(1.0, q_true.template cast<double>().cwiseAbs().maxCoeff());
    CHECK(dq <= dq_tol);
    worst_dq = std::max(worst_dq, dq);
    worst_p = std::max(worst_p, ep);
    worst_o = std::max(worst_o, eo);
    max_iterations = std::max(max_iterations, report.iterations);
    total_iterations += report.iterations;
  }
  MESSAGE("IK round trips (", precision_name<S>(), "): ", accepted, " poses (", attempts - accepted,
          " ill-conditioned draws skipped); max iterations ", max_iterations, ", mean ",
          static_cast<double>(total_iterations) / accepted, "; worst residual position ", worst_p,
          " m (tol ", options.position_tolerance, "), orientation ", worst_o, " rad (tol ",
          options.orientation_tolerance, "); worst |q_out - q_true| ", worst_dq, " rad");
}

TEST_CASE_TEMPLATE("inverse_kinematics: other tools and exact seeds", S, float, double) {
  contour::test::Rng rng(206);
  const int n = contour::test::cases(200);
  CONTOUR_RANDOM_INFO(rng, n);
  const IkOptions<S> options;
  Pose<S> odd_tool;  // a bent tool: 40 mm off axis, 150 mm out, turned 30 deg about x
  odd_tool.rotation = contour::rotation_x(S(pi / 6));
  odd_tool.position = Vec3<S>(S(0.04), S(0), S(0.15));
  const Model<S> models[] = {contour::racer3::flange_model<S>(), contour::racer3::model<S>().with_tool(odd_tool)};
  for (const Model<S>& model : models) {
    for (int k = 0; k < n; ++k) {
      const Q<S> q_true = random_q(rng, model, 0.1);
      if (singular_values(jacobian(model, q_true))[5] < 0.05) continue;
      const Pose<S> target = fk_tcp(model, q_true);
      INFO("q_true = ", str(q_true), ", tool = ", str(model.tool.position));
      // Seeded at the answer: converged before the first step, q_out == seed exactly.
      Data<S> data;
      Q<S> q_out = Q<S>::Zero();
      IkReport<S> report;
      REQUIRE(contour::inverse_kinematics(model, data, target, q_true, options, q_out, &report).ok());
      CHECK(report.iterations == 0);
      CHECK(q_out == q_true);
      // Seeded nearby: converges to the target.
      Q<S> seed = q_true;
      for (int i = 0; i < 6; ++i) seed[i] += rng.uniform<S>(-0.1, 0.1);
      INFO("seed = ", str(seed));
      REQUIRE(contour::inverse_kinematics(model, data, target, seed, options, q_out, &report).ok());
      const Pose<S> reached = fk_tcp(model, q_out);
      CHECK((reached.position - target.position).norm() <= options.position_tolerance);
      CHECK(rotation_distance(reached.rotation, target.rotation) <= options.orientation_tolerance + S(16) * eps<S>);
      // data holds the last iterate's kinematics.
      CHECK(data.tcp.position == reached.position);
    }
  }
}

TEST_CASE_TEMPLATE("inverse_kinematics: unreachable target fails without touching q_out", S, float, double) {
  // Targets 2 m from the base; the TCP reaches at most 1.13 m (q = 0, hand pose A).
  contour::test::Rng rng(207);
  const int n = contour::test::cases(20);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<S> model = contour::racer3::model<S>();
  const IkOptions<S> options;
  for (int k = 0; k < n; ++k) {
    Pose<S> target;
    const Vec3<S> dir = rng.unit_vector<S>();
    target.position = (S(2) * dir).eval();
    target.rotation = rng.rotation<S>();
    const Q<S> seed = random_q(rng, model, 0.1);
    const Q<S> sentinel = make_q<S>(0.125, -0.25, 0.375, -0.5, 0.625, -0.75);
    Q<S> q_out = sentinel;
    Data<S> data;
    IkReport<S> report;
    INFO("target p = ", str(target.position), " seed = ", str(seed));
    const Status s = contour::inverse_kinematics(model, data, target, seed, options, q_out, &report);
    INFO("status ", std::string(s.message()));
    CHECK((s.code() == StatusCode::ik_not_converged || s.code() == StatusCode::ik_singular));
    CHECK(q_out == sentinel);  // bit for bit: no partial write
    CHECK(report.iterations == options.max_iterations);
    // The residual stays at least the distance beyond reach (2 - 1.13 m).
    CHECK(report.position_error >= S(0.8));
    // The status follows the documented rule on the reported sigma_min.
    CHECK(std::isfinite(report.min_singular_value));
    CHECK((s.code() == StatusCode::ik_singular) == (report.min_singular_value < options.singular_threshold));
  }
  // A reachable target with too few iterations fails the same way.
  const Q<S> q_true = make_q<S>(0.3, 0.4, -0.6, 0.7, 0.9, -0.2);
  const Pose<S> target = fk_tcp(model, q_true);
  IkOptions<S> one_step = options;
  one_step.max_iterations = 1;
  const Q<S> sentinel = Q<S>::Constant(S(7));
  Q<S> q_out = sentinel;
  Data<S> data;
  IkReport<S> report;
  const Status s = contour::inverse_kinematics(model, data, target, (q_true + Q<S>::Constant(S(0.3))).eval(),
                                               one_step, q_out, &report);
  CHECK(s == Status(StatusCode::ik_not_converged));
  CHECK(report.iterations == 1);
  CHECK(q_out == sentinel);
}

TEST_CASE_TEMPLATE("inverse_kinematics: solution outside a joint limit", S, float, double) {
  // Targets built from q outside one limit (joint 5 at 130 deg > 125, joint 1 at
  // 175 deg > 170, joint 3 at 95 deg > 90, joint 2 at -100 deg < -95), seeded there and
  // seeded 0.02 rad away. The local solver converges to that q and must report
  // ik_joint_limit with the (0-based) joint index, leaving q_out untouched.
  const Model<S> model = contour::racer3::model<S>();
  const IkOptions<S> options;
  struct LimitCase {
    int joint;
    double value_deg;
  };
  for (const LimitCase c : {LimitCase{4, 130}, LimitCase{0, 175}, LimitCase{2, 95}, LimitCase{1, -100},
                            LimitCase{4, -131}}) {
    CAPTURE(c.joint);
    CAPTURE(c.value_deg);
    Q<S> q = make_q<S>(0.3, 0.4, -0.6, 0.7, 0.9, -0.2);
    q[c.joint] = S(c.value_deg * pi / 180);
    REQUIRE(contour::check_joint_limits(model, q) == Status(StatusCode::out_of_range, c.joint));
    REQUIRE(singular_values(jacobian(model, q))[5] > 0.02);
    const Pose<S> target = fk_tcp(model, q);
    for (double offset : {0.0, 0.02}) {
      CAPTURE(offset);
      const Q<S> seed = (q + Q<S>::Constant(S(offset))).eval();
      const Q<S> sentinel = Q<S>::Constant(S(-3));
      Q<S> q_out = sentinel;
      Data<S> data;
      IkReport<S> report;
      const Status s = contour::inverse_kinematics(model, data, target, seed, options, q_out, &report);
      CHECK(s == Status(StatusCode::ik_joint_limit, c.joint));
      CHECK(q_out == sentinel);
      // It did converge: the report's residual is within the tolerances.
      CHECK(report.position_error <= options.position_tolerance);
      CHECK(report.orientation_error <= options.orientation_tolerance);
    }
  }
  // Two joints outside: the one reported is one of them.
  Q<S> q = make_q<S>(0.3, 0.4, -0.6, 0.7, 0.9, -0.2);
  q[0] = S(175 * pi / 180);
  q[4] = S(130 * pi / 180);
  const Pose<S> target = fk_tcp(model, q);
  Q<S> q_out = Q<S>::Zero();
  Data<S> data;
  const Status s = contour::inverse_kinematics(model, data, target, q, options, q_out);
  CHECK(s.code() == StatusCode::ik_joint_limit);
  CHECK((s.index() == 0 || s.index() == 4));
  CHECK(q_out == Q<S>::Zero());
}

TEST_CASE_TEMPLATE("inverse_kinematics: non-finite input, invalid options, an overflowing step", S, float,
                   double) {
  const Model<S> model = contour::racer3::model<S>();
  const IkOptions<S> options;
  const Q<S> q_true = make_q<S>(0.3, 0.4, -0.6, 0.7, 0.9, -0.2);
  const Pose<S> good = fk_tcp(model, q_true);
  const Q<S> sentinel = Q<S>::Constant(S(5));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();

  auto run = [&](const Pose<S>& target, const Q<S>& seed, const IkOptions<S>& opt) {
    Q<S> q_out = sentinel;
    Data<S> data;
    const Status s = contour::inverse_kinematics(model, data, target, seed, opt, q_out);
    CHECK(q_out == sentinel);
    return s;
  };

  // NaN or infinity in the target position: index = the element (0..2).
  for (int i = 0; i < 3; ++i) {
    for (S bad : {nan, inf}) {
      CAPTURE(i);
      Pose<S> t = good;
      t.position[i] = bad;
      CHECK(run(t, q_true, options) == Status(StatusCode::non_finite_input, i));
    }
  }
  // In the target rotation: non_finite_input, index past the three position elements.
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      CAPTURE(r);
      CAPTURE(c);
      Pose<S> t = good;
      t.rotation(r, c) = nan;
      const Status s = run(t, q_true, options);
      CHECK(s.code() == StatusCode::non_finite_input);
      CHECK(s.index() >= 3);
      CHECK(s.index() <= 11);
    }
  }
  // In the seed: non_finite_input with the joint index.
  for (int i = 0; i < 6; ++i) {
    CAPTURE(i);
    Q<S> seed = q_true;
    seed[i] = nan;
    CHECK(run(good, seed, options) == Status(StatusCode::non_finite_input, i));
  }
  // Invalid options.
  std::array<IkOptions<S>, 15> bad_options;
  bad_options.fill(options);
  bad_options[0].max_iterations = 0;
  bad_options[1].max_iterations = -5;
  bad_options[2].position_tolerance = S(0);
  bad_options[3].position_tolerance = S(-1e-6);
  bad_options[4].position_tolerance = nan;
  bad_options[5].orientation_tolerance = S(0);
  bad_options[6].orientation_tolerance = nan;
  bad_options[7].damping_bias = S(-1e-6);
  bad_options[8].damping_bias = nan;
  bad_options[9].max_step = S(0);
  bad_options[10].max_step = nan;
  bad_options[11].max_step = S(-0.1);
  bad_options[12].orientation_tolerance = S(-1e-6);
  bad_options[13].singular_threshold = S(-1e-9);
  bad_options[14].singular_threshold = nan;
  for (std::size_t i = 0; i < bad_options.size(); ++i) {
    CAPTURE(i);
    CHECK(run(good, q_true, bad_options[i]) == Status(StatusCode::invalid_argument));
  }
  // Zero damping is allowed (Gauss-Newton near the target).
  IkOptions<S> undamped = options;
  undamped.damping_bias = S(0);
  Q<S> q_out = sentinel;
  Data<S> data;
  CHECK(contour::inverse_kinematics(model, data, good, (q_true + Q<S>::Constant(S(0.01))).eval(), undamped, q_out).ok());

  // A target so far away that the damped normal equations overflow: |e|^2 = inf on the
  // diagonal of J^T J + (|e|^2 + lambda) I, whose LDLT then has no finite step
  // (inf - 0 * inf = NaN). Expected: ik_singular (the documented status for a step that
  // is not finite), q_out untouched, and the report's smallest singular value filled
  // from the finite Jacobian of the seed. |e| = 1e30 m in float (|e|^2 = 1e60 >
  // FLT_MAX 3.4e38), 1e200 m in double (1e400 > DBL_MAX 1.8e308).
  Pose<S> far = good;
  far.position.x() = std::numeric_limits<S>::digits > 30 ? S(1e200) : S(1e30);
  REQUIRE(std::isfinite(far.position.x()));
  REQUIRE_FALSE(std::isfinite(far.position.squaredNorm()));
  IkReport<S> report;
  q_out = sentinel;
  CHECK(contour::inverse_kinematics(model, data, far, q_true, options, q_out, &report) ==
        Status(StatusCode::ik_singular));
  CHECK(q_out == sentinel);
  CHECK(report.iterations == 0);
  // The smallest singular value of the seed's Jacobian, against Eigen's SVD of it.
  Data<S> at_seed;
  REQUIRE(contour::forward_kinematics_jacobian(model, at_seed, q_true).ok());
  const Eigen::JacobiSVD<Jac<S>> svd(at_seed.jacobian);
  CHECK(report.min_singular_value == doctest::Approx(static_cast<double>(svd.singularValues().minCoeff())).epsilon(1e-3));
}

