// Closed-form inverse kinematics of the spherical-wrist arm (lib/include/contour/
// ik_spherical.hpp) on the Racer3, in float and double, against independent checks:
//  * forward kinematics of the returned q (the residual, measured by the Frobenius
//    distance of the rotations, not by the library's so3_log);
//  * the configuration the target was made from: seeded near it, the solver must return
//    it (the same branch); seeded anywhere, it must return a solution no farther from the
//    seed than that configuration (it is one of the branches the solver compares);
//  * the wrist-flip identity of this geometry, (q4 + pi, -q5, q6 + pi) in DH angles has
//    the same pose, whose branch the solver must find from a seed near it;
//  * the damped least squares solver from the same seed (same q where both converge on
//    the seed's branch).
#include "contour/ik_spherical.hpp"
#include "contour/racer3.hpp"

#include "support/approx.hpp"
#include "support/kinematics_checks.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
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
using contour::test::eps;
using contour::test::fk_tcp;
using contour::test::rotation_distance;
using contour::test::str;

namespace {

template <typename S> using Model = SerialChain<S, 6>;
template <typename S> using Q = JointVector<S, 6>;
template <typename S> constexpr bool is_double = std::is_same<S, double>::value;

template <typename S>
Q<S> random_q(contour::test::Rng& rng, const Model<S>& model, double margin) {
  Q<S> q;
  for (int i = 0; i < 6; ++i) {
    const auto& j = model.joints[static_cast<std::size_t>(i)];
    // Joint 6 turns +-2700 deg: draw it within one turn of 0, as the others.
    const double lo = i == 5 ? -3.0 : static_cast<double>(j.q_min) + margin;
    const double hi = i == 5 ? 3.0 : static_cast<double>(j.q_max) - margin;
    q[i] = rng.uniform<S>(lo, hi);
  }
  return q;
}

// |sin theta_5| and the distance of W from the shoulder's and the elbow's singular sets
// are what the closed form divides by: draws are kept away from them, as the DLS tests
// keep sigma_min(J) >= 0.05.
template <typename S>
bool well_posed(const Model<S>& model, const Q<S>& q) {
  ChainData<S, 6> data;
  REQUIRE(contour::forward_kinematics_jacobian(model, data, q).ok());
  return contour::min_singular_value(data.jacobian) >= S(0.05);
}

// The branch of q for the target's wrist centre W, from DH angles (standard DH:
// theta = sign q + offset): shoulder side cos(theta_1 - atan2(W_y, W_x)) < 0, elbow
// sin(theta_3 + beta) < 0 with beta = atan2(-sin(alpha_3) d_4, a_3), wrist
// sin(-sin(alpha_4) theta_5) < 0; one bit each.
template <typename S>
int branch_of(const Model<S>& model, const Q<S>& q, const Pose<S>& target) {
  const auto theta = [&](int i) {
    return double(model.joints[static_cast<std::size_t>(i)].sign) * double(q[i]) +
           double(model.joints[static_cast<std::size_t>(i)].offset);
  };
  const Eigen::Vector3d flange_z = target.rotation.template cast<double>() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d w = target.position.template cast<double>() - 0.1 * flange_z - 0.08 * flange_z;
  const double beta = std::atan2(-double(model.sin_alpha[2]) * double(model.joints[3].d), double(model.joints[2].a));
  const int shoulder = std::cos(theta(0) - std::atan2(w.y(), w.x())) < 0 ? 1 : 0;
  const int elbow = std::sin(theta(2) + beta) < 0 ? 1 : 0;
  const int wrist = std::sin(-double(model.sin_alpha[3]) * theta(4)) < 0 ? 1 : 0;
  return shoulder | elbow << 1 | wrist << 2;
}

}  // namespace

TEST_CASE("has_spherical_wrist: the Racer3 has it, a changed geometry has not") {
  CHECK(contour::has_spherical_wrist(contour::racer3::model<double>()));
  CHECK(contour::has_spherical_wrist(contour::racer3::model<float>()));
  CHECK(contour::has_spherical_wrist(contour::racer3::flange_model<double>()));
  // The forearm make() derives for the closed form: from joint 3 to the wrist centre,
  // (a_3, -sin(alpha_3) d_4) in frame 3, by hand from the rows.
  {
    const Model<double> m = contour::racer3::model<double>();
    const double a3 = m.joints[2].a, along = -std::sin(contour::racer3::dh_rows<double>()[2].alpha) * m.joints[3].d;
    CHECK(std::abs(m.forearm_length - std::hypot(a3, along)) <= 1e-15);
    CHECK(std::abs(m.forearm_angle - std::atan2(along, a3)) <= 1e-15);
  }
  auto rows = contour::racer3::dh_rows<double>();
  rows[3].a = 0.01;  // joint 4's axis no longer through the wrist centre
  CHECK_FALSE(contour::has_spherical_wrist(Model<double>::make(rows, contour::racer3::default_tool<double>())));
  CHECK(Model<double>::make(rows, contour::racer3::default_tool<double>()).forearm_length == 0.0);
  rows = contour::racer3::dh_rows<double>();
  rows[4].alpha = rows[3].alpha;  // alpha_5 = alpha_4: another wrist
  CHECK_FALSE(contour::has_spherical_wrist(Model<double>::make(rows, contour::racer3::default_tool<double>())));
  rows = contour::racer3::dh_rows<double>();
  rows[1].d = 0.02;  // an offset along joint 2's axis
  CHECK_FALSE(contour::has_spherical_wrist(Model<double>::make(rows, contour::racer3::default_tool<double>())));
  // Such a chain is refused by the closed form, and solve_inverse_kinematics uses DLS.
  const Model<double> other = Model<double>::make(rows, contour::racer3::default_tool<double>());
  ChainData<double, 6> data;
  const Q<double> seed = contour::racer3::contour_seed<double>();
  const Pose<double> target = fk_tcp(other, seed);
  Q<double> q = Q<double>::Constant(-9);
  CHECK(contour::spherical_wrist_inverse_kinematics(other, data, target, seed, IkOptions<double>{}, q) ==
        Status(StatusCode::invalid_argument));
  CHECK(q == Q<double>::Constant(-9));
  CHECK(contour::solve_inverse_kinematics(other, data, target, seed, IkOptions<double>{}, q).ok());
  CHECK((q - seed).cwiseAbs().maxCoeff() <= 1e-8);
}

TEST_CASE_TEMPLATE("closed-form IK: round trips, the seed's branch, the nearest branch, and DLS", S, float, double) {
  contour::test::Rng rng(211);
  const int n = contour::test::cases(is_double<S> ? 5000 : 1000);
  CONTOUR_RANDOM_INFO(rng, n);
  const Model<S> model = contour::racer3::model<S>();
  const IkOptions<S> options;
  const S orientation_slack = S(16) * eps<S>;
  int accepted = 0, attempts = 0, polished = 0, flips = 0, same_branch = 0, seed_branch_kept = 0;
  S worst_p = S(0), worst_o = S(0);
  double worst_same = 0, worst_vs_dls = 0;
  while (accepted < n) {
    REQUIRE(++attempts < 4 * n);
    const Q<S> q_true = random_q(rng, model, 0.1);
    if (!well_posed(model, q_true)) continue;
    ++accepted;
    const Pose<S> target = fk_tcp(model, q_true);
    ChainData<S, 6> data;
    IkReport<S> report;
    INFO("q_true = ", str(q_true));

    // 1. Seeded near q_true: q_true itself (its branch, its turn of each joint).
    Q<S> seed = q_true;
    for (int i = 0; i < 6; ++i) seed[i] += rng.uniform<S>(-0.1, 0.1);
    Q<S> q = Q<S>::Constant(S(-99));
    Status s = contour::spherical_wrist_inverse_kinematics(model, data, target, seed, options, q, &report);
    INFO("seed = ", str(seed), " status ", std::string(s.message()));
    REQUIRE(s.ok());
    polished += report.iterations > 0 ? 1 : 0;
    const Pose<S> reached = fk_tcp(model, q);
    const S ep = (reached.position - target.position).norm();
    const S eo = rotation_distance(reached.rotation, target.rotation);
    CHECK(ep <= options.position_tolerance);
    CHECK(eo <= options.orientation_tolerance + orientation_slack);
    CHECK(contour::check_joint_limits(model, q).ok());
    // Same bound as the DLS round trips: |e| / sigma_min, sigma_min >= 0.05 (x 2), plus
    // the rounding of the target and of q.
    const double e_bound = double(options.position_tolerance) + double(options.orientation_tolerance) + 32 * double(eps<S>);
    const double dq_tol = 2 * e_bound / 0.05 + 8 * double(eps<S>) * 3.2;
    const double same = (q - q_true).template cast<double>().cwiseAbs().maxCoeff();
    CHECK(same <= dq_tol);
    worst_same = std::max(worst_same, same);
    worst_p = std::max(worst_p, ep);
    worst_o = std::max(worst_o, eo);

    // 2. The same seed under DLS: the same q.
    Q<S> q_dls = seed;
    if (contour::inverse_kinematics(model, data, target, seed, options, q_dls).ok()) {
      const double d = (q_dls - q).template cast<double>().cwiseAbs().maxCoeff();
      CHECK(d <= 2 * dq_tol);
      worst_vs_dls = std::max(worst_vs_dls, d);
    }

    // 3. Any seed: a solution on the seed's branch. Where that is q_true's branch, q_true
    // itself at the 2 pi turn of each joint nearest the seed inside the limits.
    const Q<S> far = random_q(rng, model, 0.0);
    s = contour::spherical_wrist_inverse_kinematics(model, data, target, far, options, q, &report);
    REQUIRE(s.ok());
    const Pose<S> reached_far = fk_tcp(model, q);
    CHECK((reached_far.position - target.position).norm() <= options.position_tolerance);
    CHECK(rotation_distance(reached_far.rotation, target.rotation) <= options.orientation_tolerance + orientation_slack);
    const int far_class = branch_of(model, far, target), true_class = branch_of(model, q_true, target);
    if (far_class == true_class) {
      Q<S> q_true_near = q_true;
      for (int i = 0; i < 6; ++i) {
        const auto& jt = model.joints[static_cast<std::size_t>(i)];
        const S two_pi = S(2) * contour::pi_v<S>;
        for (int turn = -3; turn <= 3; ++turn) {
          const S c = q_true[i] + S(turn) * two_pi;
          if (c >= jt.q_min && c <= jt.q_max && std::abs(c - far[i]) < std::abs(q_true_near[i] - far[i])) q_true_near[i] = c;
        }
      }
      CHECK((q - q_true_near).template cast<double>().cwiseAbs().maxCoeff() <= dq_tol);
      ++same_branch;
    }
    seed_branch_kept += branch_of(model, q, target) == far_class ? 1 : 0;

    // 4. The wrist flip: DH (theta4 + pi, -theta5, theta6 + pi), the same pose. In the
    // robot's convention (theta = sign q + offset, sign -1, +1, -1 for joints 4-6):
    // q4 - pi, -q5, q6 - pi.
    Q<S> flipped = q_true;
    flipped[3] -= contour::pi_v<S>;
    flipped[4] = -flipped[4];
    flipped[5] -= contour::pi_v<S>;
    if (contour::check_joint_limits(model, flipped).ok()) {
      const Pose<S> flipped_pose = fk_tcp(model, flipped);
      CHECK((flipped_pose.position - target.position).norm() <= S(32) * eps<S>);
      CHECK(rotation_distance(flipped_pose.rotation, target.rotation) <= S(32) * eps<S>);
      Q<S> near_flip = flipped;
      for (int i = 0; i < 6; ++i) near_flip[i] += rng.uniform<S>(-0.05, 0.05);
      REQUIRE(contour::spherical_wrist_inverse_kinematics(model, data, target, near_flip, options, q).ok());
      CHECK((q - flipped).template cast<double>().cwiseAbs().maxCoeff() <= dq_tol);
      ++flips;
    }
  }
  MESSAGE("closed-form IK (", std::string(is_double<S> ? "double" : "float"), "): ", accepted, " poses; polished by DLS ",
          polished, "; worst residual ", worst_p, " m, ", worst_o, " rad; worst |q - q_true| ", worst_same,
          " rad; worst |q - q_DLS| ", worst_vs_dls, " rad; ", flips, " wrist flips inside the limits found; ", same_branch, " far seeds on q_true's branch; the far seed's branch kept ", seed_branch_kept, " times (else outside a limit)");
}

TEST_CASE_TEMPLATE("closed-form IK: unreachable, outside the limits, bad input: q_out untouched", S, float, double) {
  const Model<S> model = contour::racer3::model<S>();
  ChainData<S, 6> data;
  const Q<S> seed = contour::racer3::contour_seed<S>();
  const Q<S> sentinel = Q<S>::Constant(S(-99));
  Q<S> q = sentinel;
  Pose<S> target = fk_tcp(model, seed);
  SUBCASE("out of reach: the wrist centre 2 m away; DLS from the seed reports it") {
    target.position = contour::Vec3<S>(S(2), S(0), S(0.5));
    IkReport<S> report;
    const Status s = contour::spherical_wrist_inverse_kinematics(model, data, target, seed, IkOptions<S>{}, q, &report);
    CHECK((s.code() == StatusCode::ik_not_converged || s.code() == StatusCode::ik_singular));
    CHECK(report.iterations == IkOptions<S>{}.max_iterations);
    CHECK(report.position_error > S(1));
  }
  SUBCASE("every branch outside a joint limit: joint 5 narrowed to [0.1, 0.2] rad") {
    // The contour seed has q5 = -1.6; the wrist's two branches have q5 = -1.6 and +1.6.
    auto rows = contour::racer3::dh_rows<S>();
    rows[4].q_min = S(0.1);
    rows[4].q_max = S(0.2);
    const Model<S> narrow = Model<S>::make(rows, contour::racer3::default_tool<S>());
    CHECK(contour::spherical_wrist_inverse_kinematics(narrow, data, target, seed, IkOptions<S>{}, q).code() ==
          StatusCode::ik_joint_limit);
  }
  SUBCASE("non-finite target and seed, bad options") {
    Pose<S> nan_target = target;
    nan_target.position.y() = std::numeric_limits<S>::quiet_NaN();
    CHECK(contour::spherical_wrist_inverse_kinematics(model, data, nan_target, seed, IkOptions<S>{}, q) ==
          Status(StatusCode::non_finite_input, 1));
    nan_target = target;
    nan_target.rotation(2, 1) = std::numeric_limits<S>::infinity();
    CHECK(contour::spherical_wrist_inverse_kinematics(model, data, nan_target, seed, IkOptions<S>{}, q) ==
          Status(StatusCode::non_finite_input, 3 + 5));
    Q<S> bad_seed = seed;
    bad_seed[4] = std::numeric_limits<S>::quiet_NaN();
    CHECK(contour::spherical_wrist_inverse_kinematics(model, data, target, bad_seed, IkOptions<S>{}, q) ==
          Status(StatusCode::non_finite_input, 4));
    IkOptions<S> bad;
    bad.position_tolerance = S(0);
    CHECK(contour::spherical_wrist_inverse_kinematics(model, data, target, seed, bad, q) ==
          Status(StatusCode::invalid_argument));
  }
  CHECK(q == sentinel);
}
