// The learning laws (lib/include/contour/learning.hpp) on synthetic plants whose
// convergence can be computed, in float and double.
//
// Plants (exact static maps, repeated identically every pass):
//  * joint offset:  q^j = S^j - delta, delta smooth. For C2 the error obeys
//        e^{j+1} = q_d - q^{j+1} = (I - L Q) e^j,
//    so a constant component of e shrinks by (1 - L) per pass (Q's DC gain is 1) and a
//    sinusoid of frequency f (away from the ends) by (1 - L |Q_d(f)|^2), |Q_d|^2 the
//    zero-phase response of the bilinear Q, evaluated here from the continuous formula
//    at the warped frequency (q_filter.hpp; test_q_filter.cpp checks it).
//  * pose offset:   q^j = IK(F(S^j) (+) D(t)), the TCP displaced from the commanded pose
//    by a smooth repetitive offset D (position added, rotation composed on the left),
//    solved by the library's IK (which test_kinematics checks by round trips).
// The paper cases are sampled at 1 kHz by paper::sample_reference; the original joint
// reference q_d is the IK of every sample warm-started along the path.
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>

#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "learning_cases.hpp"

namespace {

// Least-squares fit of y ~ a + b sin(wt) + c cos(wt) over [lo, hi): returns a and sqrt(b^2 + c^2).
struct Fit3 {
  double mean, amplitude;
};
Fit3 fit3(const std::vector<double>& y, const std::vector<double>& t, int lo, int hi, double w) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d aty = Eigen::Vector3d::Zero();
  for (int k = lo; k < hi; ++k) {
    const Eigen::Vector3d row(1, std::sin(w * t[static_cast<std::size_t>(k)]), std::cos(w * t[static_cast<std::size_t>(k)]));
    ata += row * row.transpose();
    aty += row * y[static_cast<std::size_t>(k)];
  }
  const Eigen::Vector3d x = ata.ldlt().solve(aty);
  return Fit3{x[0], std::hypot(x[1], x[2])};
}

double q2_zero_phase(double f, double rate) {
  const double wn = 2 * pi * 15, zeta = 0.7, T = 1 / rate;
  const double w = wn * std::tan(pi * f * T) / std::tan(wn * T / 2);
  const double a = wn * wn - w * w, b = 2 * zeta * wn * w;
  return wn * wn * wn * wn / (a * a + b * b);
}

}  // namespace

TEST_CASE_TEMPLATE("C2 joint ILC converges geometrically at the rate (1 - L |Q|^2) on a joint-offset plant", S, float,
                   double) {
  auto c = make_case<S>(2, 1000);
  const std::int32_t n = c->ref.size();
  auto ilc = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  // delta_i(t) = c_i + A_i sin(2 pi f t): constants and a 2 Hz sinusoid, mrad scale.
  const double f = 2, w = 2 * pi * f;
  const double constants[6] = {1e-3, -8e-4, 6e-4, 1.2e-3, -5e-4, 7e-4};
  const double amplitudes[6] = {5e-4, 4e-4, -3e-4, 6e-4, 2e-4, -4e-4};
  std::vector<double> t(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) t[static_cast<std::size_t>(k)] = static_cast<double>(c->ref.time(k));
  auto delta = [&](std::int32_t k) {
    V6<S> d;
    for (int i = 0; i < 6; ++i) d[i] = static_cast<S>(constants[i] + amplitudes[i] * std::sin(w * t[static_cast<std::size_t>(k)]));
    return d;
  };
  LearningOptions<S> options;
  options.gain = S(0.5);
  const double g = q2_zero_phase(f, 1000);
  const double rate_const = 1 - 0.5, rate_sine = 1 - 0.5 * g;
  MESSAGE(precision<S>(), ": predicted per-pass factors: constant ", rate_const, ", 2 Hz sinusoid ", rate_sine,
          " (|Q_d(2 Hz)|^2 = ", g, ")");
  // Relative tolerance of the fitted components against the prediction: double 1e-6
  // (edge effects of the filter do not reach the middle half); float 2e-3 (the joint
  // error is formed as q_d - q with |q| ~ 2 rad: float ulp 2.4e-7 against mrad errors
  // shrinking by 2^j).
  const double tol = is_double<S> ? 1e-6 : 2e-3;
  std::vector<V6<S>> log(static_cast<std::size_t>(n));
  double previous_rms = 1e300;
  for (int pass = 0; pass <= 6; ++pass) {
    CAPTURE(pass);
    const Span<const V6<S>> s = ilc->joint_reference();
    for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)] = s[k] - delta(k);
    // The joint error of this pass, fitted over the middle half per joint.
    for (int i = 0; i < 6; ++i) {
      std::vector<double> e(static_cast<std::size_t>(n));
      for (std::int32_t k = 0; k < n; ++k) {
        e[static_cast<std::size_t>(k)] = static_cast<double>(c->q_d[static_cast<std::size_t>(k)][i] - log[static_cast<std::size_t>(k)][i]);
      }
      const Fit3 fit = fit3(e, t, n / 4, 3 * n / 4, w);
      const double want_mean = constants[i] * std::pow(rate_const, pass);
      const double want_amp = std::abs(amplitudes[i]) * std::pow(rate_sine, pass);
      CHECK(std::abs(fit.mean - want_mean) <= tol * std::abs(constants[i]) * std::max(std::pow(rate_const, pass), 1e-2));
      CHECK(std::abs(fit.amplitude - want_amp) <= tol * std::abs(amplitudes[i]) * std::max(std::pow(rate_sine, pass), 1e-2));
    }
    const LearningReport<S> r = ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
    REQUIRE_MESSAGE(r.status.ok(), std::string(r.status.message()), " at ", r.status.index());
    CHECK(r.committed);
    CHECK(r.pass == pass + 1);
    CHECK(r.indexes.count == c->ref.metric_end() - c->ref.metric_begin());
    MESSAGE(precision<S>(), " pass ", pass, ": Newton eps_p rms ", static_cast<double>(r.indexes.eps_p_rms) * 1e3, " mm, max ",
            static_cast<double>(r.indexes.eps_p_max) * 1e3, " mm, orientation rms ", static_cast<double>(r.orientation_rms) * 1e3, " mrad");
    CHECK(static_cast<double>(r.position_rms) < previous_rms);
    previous_rms = static_cast<double>(r.position_rms);
  }
}

TEST_CASE_TEMPLATE("C2 with L = 1 and no filter cancels a joint offset in one pass; score_pass agrees", S, float, double) {
  auto c = make_case<S>(2, 1000);
  const std::int32_t n = c->ref.size();
  auto ilc = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  LearningOptions<S> options;
  options.apply_q = false;
  std::vector<V6<S>> log(static_cast<std::size_t>(n)), copy;
  V6<S> delta;
  delta << S(1e-3), S(-2e-3), S(1.5e-3), S(3e-3), S(-1e-3), S(2e-3);
  for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)] = c->q_d[static_cast<std::size_t>(k)] - delta;
  copy = log;
  ChainData<S, 6> data;
  const Result<PerformanceIndexes<S>> scored = score_pass(c->model, data, c->ref, cspan(copy));
  REQUIRE(scored.ok());
  // A visitor sees every sample once, in order, with the Newton error of F(log[k]).
  std::int32_t visits = 0, out_of_order = 0;
  double sum2 = 0;
  const std::int32_t mb = c->ref.metric_begin(), me = c->ref.metric_end();
  auto visit = [&](std::int32_t k, const Pose<S>& tcp, const ContourError<S>& e) {
    if (k != visits) ++out_of_order;
    ++visits;
    if (k >= mb && k < me) sum2 += static_cast<double>(e.position.squaredNorm());
    ChainData<S, 6> d;
    if (!forward_kinematics(c->model, d, JointVector<S, 6>(copy[static_cast<std::size_t>(k)])).ok() ||
        !(d.tcp.position - tcp.position).isZero(S(0))) {
      ++out_of_order;
    }
  };
  const LearningReport<S> r = ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log), options, visit);
  REQUIRE(r.status.ok());
  CHECK(visits == n);
  CHECK(out_of_order == 0);
  CHECK(std::abs(std::sqrt(sum2 / (me - mb)) - static_cast<double>(r.indexes.eps_p_rms)) <=
        (is_double<S> ? 1e-12 : 1e-6) * static_cast<double>(r.indexes.eps_p_rms));
  // The update scores the pass exactly as score_pass does.
  CHECK(r.indexes.eps_p_rms == scored.value().eps_p_rms);
  CHECK(r.indexes.eps_p_max == scored.value().eps_p_max);
  CHECK(r.indexes.dpsi_rms == scored.value().dpsi_rms);
  // S^1 = q_d + delta, so the next pass measures q_d: bit for bit up to one rounding.
  double worst = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    const V6<S> measured = ilc->joint_reference(k) - delta;
    worst = std::max(worst, static_cast<double>((measured - c->q_d[static_cast<std::size_t>(k)]).cwiseAbs().maxCoeff()));
  }
  CHECK(worst <= (is_double<S> ? 1e-15 : 1e-6));  // |q| < 3 rad: two roundings
  // A perfect pass scores at the IK floor (q_d solves each sample to 1e-11 m / 2e-6 m).
  std::vector<V6<S>> perfect = c->q_d;
  const Result<PerformanceIndexes<S>> zero = score_pass(c->model, data, c->ref, cspan(perfect));
  REQUIRE(zero.ok());
  CHECK(static_cast<double>(zero.value().eps_p_max) <= (is_double<S> ? 1e-10 : 3e-6));
  MESSAGE(precision<S>(), ": pass with a joint offset scored eps_p rms ", static_cast<double>(scored.value().eps_p_rms) * 1e3,
          " mm; a perfect pass ", zero.value().eps_p_rms, " m");
}

TEST_CASE_TEMPLATE("C4 Newton-ILC drives the Newton contour error down on both paper cases (pose-offset plant)", S,
                   float, double) {
  // D(t): a smooth repetitive TCP displacement of a few tenths of a millimetre and a
  // rotation of about a milliradian, slow against Q's 15 Hz.
  const auto offset = [](double t, Vec3<S>& dp, Vec3<S>& dw) {
    dp = Vec3<S>(static_cast<S>(2e-4 * std::sin(2 * pi * 0.7 * t) + 1e-4), static_cast<S>(3e-4 * std::cos(2 * pi * 0.5 * t)),
                 static_cast<S>(-1.5e-4 + 1e-4 * std::sin(2 * pi * 1.3 * t)));
    dw = Vec3<S>(static_cast<S>(8e-4 * std::cos(2 * pi * 0.4 * t)), static_cast<S>(-5e-4), static_cast<S>(6e-4 * std::sin(2 * pi * 0.9 * t)));
  };
  for (const int which : {1, 2}) {
    auto c = make_case<S>(which, 1000);
    CAPTURE(c->name);
    for (const TaskErrorEstimate estimate : {TaskErrorEstimate::newton, TaskErrorEstimate::line}) {
      const bool newton = estimate == TaskErrorEstimate::newton;
      auto ilc = std::make_unique<TaskIlc<S, capacity>>(estimate);
      REQUIRE(ilc->reset(cspan(c->q_d)).ok());
      std::vector<V6<S>> log;
      std::vector<double> rms, ori;
      double last_max = 0;
      const int passes = 8;
      for (int pass = 0; pass <= passes; ++pass) {
        pose_offset_plant(*c, ilc->joint_reference(), offset, log);
        const LearningReport<S> r = ilc->update(c->model, c->ref, mspan(log));
        REQUIRE_MESSAGE(r.status.ok(), std::string(r.status.message()), " at ", r.status.index());
        rms.push_back(static_cast<double>(r.position_rms));
        ori.push_back(static_cast<double>(r.orientation_rms));
        last_max = static_cast<double>(r.indexes.eps_p_max);
        CHECK(r.pad == 46);  // 3 time constants of Q at 1 kHz
      }
      std::string line, oline;
      for (std::size_t j = 0; j < rms.size(); ++j) line += " " + std::to_string(rms[j] * 1e3);
      for (std::size_t j = 0; j < ori.size(); ++j) oline += " " + std::to_string(ori[j] * 1e3);
      MESSAGE("orientation per pass (mrad):", oline);
      MESSAGE(precision<S>(), " ", c->name, (newton ? " C4" : " C3"), ": eps_p rms per pass (mm):", line,
              "; last max ", last_max * 1e3, " mm; orientation rms ", ori.front() * 1e3, " -> ", ori.back() * 1e3,
              " mrad");
      if (newton) {
        // Position: monotone over the first passes and down by more than 10x (the offset
        // is slow; what is left is the part of the normal direction's turn at the ellipse
        // ends and at the cusps that lies above Q's 15 Hz).
        for (int j = 1; j <= 3; ++j) CHECK(rms[static_cast<std::size_t>(j)] < rms[static_cast<std::size_t>(j) - 1]);
        CHECK(rms.back() <= rms.front() / 10);
        if (which == 1) {
          // Constant reference orientation: cancelled to the IK floor at the first update.
          CHECK(ori.back() <= ori.front() / 100);
        } else {
          // Case 2: slower. Near the cusps the path stalls, the residual position error lets
          // t* slide along it, and the synchronized orientation error then includes
          // R_o(t*) R_o(t)^T (psi moves fastest there, 1.2 rad/s): the target moves as the
          // position error shrinks. Still monotone and down by more than 8x in 8 passes.
          for (std::size_t j = 1; j < ori.size(); ++j) CHECK(ori[j] < ori[j - 1]);
          CHECK(ori.back() <= ori.front() / 8);
        }
      }
    }
  }
}

TEST_CASE_TEMPLATE("Task ILC orientation sign: one update with L = 1, no Q, cancels a pure rotation offset", S, float,
                   double) {
  auto c = make_case<S>(1, 1000);  // Case 1: constant reference orientation
  auto ilc = std::make_unique<TaskIlc<S, capacity>>(TaskErrorEstimate::newton);
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  LearningOptions<S> options;
  options.apply_q = false;
  const Vec3<S> axis = Vec3<S>(S(0.3), S(-0.5), S(0.8)).normalized();
  const auto offset = [&](double, Vec3<S>& dp, Vec3<S>& dw) {
    dp.setZero();
    dw = S(2e-3) * axis;
  };
  std::vector<V6<S>> log;
  pose_offset_plant(*c, ilc->joint_reference(), offset, log);
  const LearningReport<S> first = ilc->update(c->model, c->ref, mspan(log), options);
  REQUIRE(first.status.ok());
  pose_offset_plant(*c, ilc->joint_reference(), offset, log);
  const LearningReport<S> second = ilc->update(c->model, c->ref, mspan(log), options);
  REQUIRE(second.status.ok());
  MESSAGE(precision<S>(), ": orientation rms before ", static_cast<double>(first.orientation_rms) * 1e3, " mrad, after one update ",
          static_cast<double>(second.orientation_rms) * 1e3, " mrad (a wrong sign would double it); position rms ", second.position_rms, " m");
  CHECK(std::abs(static_cast<double>(first.orientation_rms) - 2e-3) <= 2e-5);  // XYZ angles of a 2 mrad rotation
  // What is left is the IK tolerance of the plant and of the regeneration.
  CHECK(static_cast<double>(second.orientation_rms) <= (is_double<S> ? 1e-9 : 2e-5));
  CHECK(static_cast<double>(second.position_rms) <= (is_double<S> ? 1e-9 : 5e-6));
  // The compensated task reference is the reference rotated by the inverse offset.
  Pose<S> xc;
  REQUIRE(ilc->compensated_pose(c->model, 2000, xc).ok());
  const Mat3<S> expected = so3_exp<S>(Vec3<S>(-S(2e-3) * axis)) * reference_pose(c->ref, 2000).rotation;
  CHECK(static_cast<double>((xc.rotation - expected).cwiseAbs().maxCoeff()) <= (is_double<S> ? 1e-10 : 1e-5));
  CHECK(ilc->compensated_pose(c->model, c->ref.size(), xc) == Status(StatusCode::out_of_range, c->ref.size()));
}

TEST_CASE_TEMPLATE("Guard: an unreachable compensation is refused at its sample, S kept bit for bit", S, float, double) {
  auto c = make_case<S>(2, 1000);
  const std::int32_t n = c->ref.size();
  auto ilc = std::make_unique<TaskIlc<S, capacity>>(TaskErrorEstimate::newton);
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  LearningOptions<S> options;
  options.apply_q = false;  // so that only the one sample carries the large error
  const std::int32_t bad = 1234;
  std::vector<V6<S>> log = c->q_d;
  // At one sample the measured TCP is far on the base side of the reference (a
  // reachable pose): eps_p then points away from the base by as much, and F(S) + eps_p
  // lies beyond the arm's reach (0.58 m shoulder to wrist centre plus 0.18 m wrist to
  // TCP = 0.76 m from the shoulder). The first displacement of the list whose pose the
  // IK reaches is used.
  ChainData<S, 6> data;
  const Vec3<S> r = c->ref.sample_position(bad);
  const Vec3<S> shoulder(S(0.05), S(0), S(0.365));
  const double displacements[][3] = {{-0.35, 0, 0.2}, {-0.3, 0, 0.25}, {-0.35, 0, 0.1}, {-0.25, 0, 0.3}};
  bool placed = false;
  for (const auto& d : displacements) {
    Pose<S> inward = reference_pose(c->ref, bad);
    inward.position += Vec3<S>(static_cast<S>(d[0]), static_cast<S>(d[1]), static_cast<S>(d[2]));
    IkOptions<S> far;
    far.max_iterations = 300;
    JointVector<S, 6> q_in = c->q_d[static_cast<std::size_t>(bad)];
    const Status st = inverse_kinematics(c->model, data, inward, JointVector<S, 6>(c->q_d[static_cast<std::size_t>(bad)]), far, q_in);
    const double target_reach = static_cast<double>((r + (r - inward.position) - shoulder).norm());
    MESSAGE(precision<S>(), ": measured TCP displaced by (", d[0], ", ", d[1], ", ", d[2], ") m: IK ",
            std::string(st.message()), "; compensated target ", target_reach, " m from the shoulder");
    if (st.ok() && target_reach > 0.8) {
      log[static_cast<std::size_t>(bad)] = q_in;
      placed = true;
      break;
    }
  }
  REQUIRE(placed);
  const auto before = joint_reference_copy<TaskIlc<S, capacity>, S>(*ilc);
  const LearningReport<S> rep = ilc->update(c->model, c->ref, mspan(log), options);
  MESSAGE("refused with '", std::string(rep.status.message()), "' at sample ", rep.status.index(), " after ", rep.ik.iterations,
          " IK iterations, residual ", rep.ik.position_error, " m");
  CHECK(!rep.committed);
  CHECK(rep.status.index() == bad);
  CHECK((rep.status.code() == StatusCode::ik_not_converged || rep.status.code() == StatusCode::ik_singular));
  CHECK(bit_identical(before, ilc->joint_reference()));
  CHECK(rep.pass == 1);  // the pass was measured and scored
  CHECK(rep.indexes.count == n);
  // The same pass with the sample repaired is accepted.
  log = c->q_d;
  log[static_cast<std::size_t>(bad)][2] += S(1e-4);
  const LearningReport<S> ok = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(ok.status.ok());
  CHECK(!bit_identical(before, ilc->joint_reference()));
}

TEST_CASE_TEMPLATE("Guard: joint limits and joint jumps are refused naming sample and joint", S, float, double) {
  auto c = make_case<S>(2, 1000);
  const std::int32_t n = c->ref.size();
  // C2 with a bump of +20 mrad on joint 1 around sample 900, against a limit 10 mrad
  // above q_d's largest joint-1 value: the first sample over it is computed here.
  S q1_max = -1e9;
  std::int32_t k_max = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    if (c->q_d[static_cast<std::size_t>(k)][0] > q1_max) q1_max = c->q_d[static_cast<std::size_t>(k)][0], k_max = k;
  }
  SerialChain<S, 6> tight = c->model;
  tight.joints[0].q_max = q1_max + S(0.01);
  // The bump sits where joint 1 is largest.
  auto bump = [k_max](std::int32_t k) {
    return S(0.02) * static_cast<S>(std::exp(-0.5 * std::pow((k - k_max) / 60.0, 2)));
  };
  MESSAGE("joint 1 is largest at sample ", k_max, ": ", static_cast<double>(q1_max), " rad");
  std::int32_t expected = -1;
  for (std::int32_t k = 0; k < n && expected < 0; ++k) {
    if (c->q_d[static_cast<std::size_t>(k)][0] + bump(k) > tight.joints[0].q_max) expected = k;
  }
  REQUIRE(expected >= 0);
  auto joint = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(joint->reset(cspan(c->q_d)).ok());
  LearningOptions<S> options;
  options.apply_q = false;
  std::vector<V6<S>> log = c->q_d;
  for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)][0] -= bump(k);  // q = S - bump
  const auto before = joint_reference_copy<JointIlc<S, capacity>, S>(*joint);
  const LearningReport<S> r = joint->update(tight, c->ref, cspan(c->q_d), mspan(log), options);
  CHECK(r.status == Status(StatusCode::ik_joint_limit, expected));
  CHECK(r.joint == 0);
  CHECK(bit_identical(before, joint->joint_reference()));
  // The margin: with 15 mrad kept inside every limit, the first bad sample comes earlier.
  options.joint_limit_margin = S(0.015);
  std::int32_t expected_margin = -1;
  for (std::int32_t k = 0; k < n && expected_margin < 0; ++k) {
    if (c->q_d[static_cast<std::size_t>(k)][0] + bump(k) > tight.joints[0].q_max - S(0.015)) expected_margin = k;
  }
  log = c->q_d;
  for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)][0] -= bump(k);
  const LearningReport<S> rm = joint->update(tight, c->ref, cspan(c->q_d), mspan(log), options);
  CHECK(rm.status == Status(StatusCode::ik_joint_limit, expected_margin));
  CHECK(bit_identical(before, joint->joint_reference()));

  // A jump: max_joint_step below the bump's peak change: learning_rejected at the first
  // sample whose change exceeds it.
  options.joint_limit_margin = S(0);
  options.max_joint_step = S(0.015);
  std::int32_t expected_jump = -1;
  for (std::int32_t k = 0; k < n && expected_jump < 0; ++k) {
    if (bump(k) > S(0.015)) expected_jump = k;
  }
  log = c->q_d;
  for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)][0] -= bump(k);
  const LearningReport<S> rj = joint->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
  CHECK(rj.status == Status(StatusCode::learning_rejected, expected_jump));
  CHECK(rj.joint == 0);
  CHECK(bit_identical(before, joint->joint_reference()));

  // Task ILC: the IK solution crossing a (tightened) limit is reported with its sample and joint.
  auto task = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(task->reset(cspan(c->q_d)).ok());
  log = c->q_d;
  for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)][0] -= bump(k);
  LearningOptions<S> task_options;
  task_options.apply_q = false;
  const LearningReport<S> rt = task->update(tight, c->ref, mspan(log), task_options);
  CHECK(rt.status.code() == StatusCode::ik_joint_limit);
  CHECK(rt.joint == 0);
  CHECK(rt.status.index() >= expected - 60);  // the task-space correction of the bump maps back onto joint 1
  CHECK(rt.status.index() <= k_max + 60);
  MESSAGE("task ILC: joint limit at sample ", rt.status.index(), " (C2: ", expected, ")");
  CHECK(bit_identical(before, task->joint_reference()));
}

TEST_CASE_TEMPLATE("Guard: a diverging error is refused (L = 3 on a joint-offset plant, and an outlier pass)", S, float,
                   double) {
  // Case 1 (no cusps, constant orientation), where the task-space error of a joint
  // offset maps back onto it without the cusp effect described in the C4 test.
  auto c = make_case<S>(1, 1000);
  const std::int32_t n = c->ref.size();
  V6<S> delta;
  delta << S(1e-3), S(-1e-3), S(5e-4), S(1e-3), S(-5e-4), S(8e-4);
  for (const bool task : {false, true}) {
    CAPTURE(task);
    auto joint_ilc = std::make_unique<JointIlc<S, capacity>>();
    auto task_ilc = std::make_unique<TaskIlc<S, capacity>>();
    REQUIRE(joint_ilc->reset(cspan(c->q_d)).ok());
    REQUIRE(task_ilc->reset(cspan(c->q_d)).ok());
    LearningOptions<S> options;
    options.gain = S(3);  // 1 - L = -2: the low band doubles every pass
    std::vector<V6<S>> log(static_cast<std::size_t>(n));
    std::vector<double> rms;
    bool refused = false;
    for (int pass = 0; pass < 6 && !refused; ++pass) {
      const Span<const V6<S>> s = task ? task_ilc->joint_reference() : joint_ilc->joint_reference();
      for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)] = s[k] - delta;
      const std::vector<V6<S>> before(s.begin(), s.end());
      const LearningReport<S> r = task ? task_ilc->update(c->model, c->ref, mspan(log), options)
                                       : joint_ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
      rms.push_back(static_cast<double>(r.position_rms));
      if (!r.status.ok()) MESSAGE("status ", std::string(r.status.message()), " at ", r.status.index(), " joint ", r.joint);
      if (!r.status.ok()) {
        refused = true;
        CHECK(r.status == Status(StatusCode::learning_diverged));
        CHECK(r.position_rms > S(1.5) * r.best_position_rms);
        CHECK(bit_identical(before, task ? task_ilc->joint_reference() : joint_ilc->joint_reference()));
      }
    }
    std::string line;
    for (const double v : rms) line += " " + std::to_string(v * 1e3);
    MESSAGE(precision<S>(), (task ? " C4" : " C2"), " with L = 3: eps_p rms per pass (mm):", line);
    CHECK(refused);
    CHECK(rms.size() == 2);  // pass 1 has twice the error of pass 0: refused at once
  }
  // An outlier: after a good pass, a pass with three times the error is refused, and the
  // next normal pass is accepted again.
  auto ilc = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  std::vector<V6<S>> log(static_cast<std::size_t>(n));
  auto fill = [&](S scale) {
    const Span<const V6<S>> s = ilc->joint_reference();
    for (std::int32_t k = 0; k < n; ++k) log[static_cast<std::size_t>(k)] = s[k] - scale * delta;
  };
  fill(S(1));
  REQUIRE(ilc->update(c->model, c->ref, mspan(log)).status.ok());
  const auto before = joint_reference_copy<TaskIlc<S, capacity>, S>(*ilc);
  fill(S(3));
  const LearningReport<S> outlier = ilc->update(c->model, c->ref, mspan(log));
  CHECK(outlier.status == Status(StatusCode::learning_diverged));
  CHECK(bit_identical(before, ilc->joint_reference()));
  fill(S(1));
  CHECK(ilc->update(c->model, c->ref, mspan(log)).status.ok());
  CHECK(ilc->passes() == 3);
}

TEST_CASE_TEMPLATE("Learning: bad input is refused before anything is written", S, float, double) {
  auto c = make_case<S>(2, 1000);
  const std::int32_t n = c->ref.size();
  auto ilc = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  const auto before = joint_reference_copy<TaskIlc<S, capacity>, S>(*ilc);
  std::vector<V6<S>> log = c->q_d;
  log[777][4] = std::numeric_limits<S>::quiet_NaN();
  LearningReport<S> r = ilc->update(c->model, c->ref, mspan(log));
  CHECK(r.status == Status(StatusCode::non_finite_input, 777));
  CHECK(ilc->passes() == 0);  // not a measured pass
  log = c->q_d;
  r = ilc->update(c->model, c->ref, Span<V6<S>>(log.data(), n - 1));
  CHECK(r.status.code() == StatusCode::invalid_argument);
  LearningOptions<S> options;
  options.gain = S(-1);
  r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status.code() == StatusCode::invalid_argument);
  options = LearningOptions<S>{};
  options.pad = 100000;  // above PadCapacity
  r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status == Status(StatusCode::invalid_argument, 256));
  options = LearningOptions<S>{};
  options.q_cutoff_hz = S(600);  // above the 1 kHz grid's Nyquist
  r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status == Status(StatusCode::invalid_argument, 0));
  CHECK(bit_identical(before, ilc->joint_reference()));
  // reset: capacity and finiteness.
  std::vector<V6<S>> big(static_cast<std::size_t>(capacity) + 1, V6<S>::Zero());
  CHECK(ilc->reset(cspan(big)) == Status(StatusCode::capacity_exceeded, capacity));
  big.resize(10);
  big[3][1] = std::numeric_limits<S>::infinity();
  CHECK(ilc->reset(cspan(big)) == Status(StatusCode::non_finite_input, 3));
  CHECK(bit_identical(before, ilc->joint_reference()));
  // A joint ILC needs q_d of the same length.
  auto joint = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(joint->reset(cspan(c->q_d)).ok());
  CHECK(joint->update(c->model, c->ref, Span<const V6<S>>(c->q_d.data(), n - 1), mspan(log)).status.code() ==
        StatusCode::invalid_argument);
  // Bytes of per-sample state.
  CHECK(TaskIlc<S, capacity>::bytes_per_sample == 6 * sizeof(S));
  MESSAGE(precision<S>(), ": per-sample learning state ", TaskIlc<S, capacity>::bytes_per_sample,
          " bytes (joint reference) + the pass log of ", sizeof(V6<S>), " bytes consumed as work; sizeof(TaskIlc<S, ",
          capacity, ">) = ", sizeof(TaskIlc<S, capacity>), " bytes");
}

TEST_CASE_TEMPLATE("Time-shift removal: the fraction beta of a correction's time shift, hand-derived on a line", S, float,
                   double) {
  // A straight line at constant speed v along u, turning about z at a constant rate w:
  // r' = v u and r'' = 0, so delta_t = beta u . w_p / v and the correction loses
  // beta (u . w_p) u of its position and beta w (u . w_p) / v z of its orientation.
  const double v = 0.2, rate = 1000, w = 0.5;
  const Vec3<S> u = Vec3<S>(S(0.6), S(0), S(0.8));
  SampledReference<S, 64> line;
  REQUIRE(line.reset(S(0), S(1 / rate)).ok());
  for (int k = 0; k < 20; ++k) {
    const double t = k / rate;
    const Quat<S> o(Eigen::AngleAxis<S>(S(w * t), Vec3<S>::UnitZ()));
    REQUIRE(line.push_back(Vec3<S>(Vec3<S>(S(0.4), S(0.1), S(0.3)) + S(v * t) * u), S(v) * u, o).ok());
  }
  REQUIRE(line.finalize().ok());
  const Vec3<S> normal(S(0), S(1), S(0));  // perpendicular to u
  const double along = 3e-4, across = 1e-4;
  LearningSample<S> e;
  e.template head<3>() = S(along) * u + S(across) * normal;
  e.template tail<3>() = Vec3<S>(S(1e-4), S(-2e-4), S(3e-4));
  // Float, relative to what is removed: the samples' rounding (3e-8 m at 0.4 m) twice
  // differentiated over 1 ms gives the Hermite an r'' of ~0.03 m/s^2, which enters the
  // denominator (|r''| |w_p| / |r'|^2 ~ 3e-4), and the turn rate comes from the log of a
  // 0.5 mrad quaternion step (1e-4). Double: 1e-13 m or rad.
  const double rel = is_double<S> ? 0.0 : 2e-3;
  for (const double beta : {0.0, 0.002, 0.25, 1.0}) {
    for (const bool orientation : {true, false}) {
      CAPTURE(beta);
      CAPTURE(orientation);
      LearningSample<S> x = e;
      detail::remove_time_shift<S>(line, 7, S(beta), orientation, x);
      const Vec3<S> p_expected = S((1 - beta) * along) * u + S(across) * normal;
      Vec3<S> o_expected = e.template tail<3>();
      if (orientation) o_expected.z() -= S(beta * w * along / v);
      CHECK(static_cast<double>((x.template head<3>() - p_expected).norm()) <= 1e-13 + rel * beta * along);
      CHECK(static_cast<double>((x.template tail<3>() - o_expected).norm()) <= 1e-13 + rel * beta * w * along / v);
    }
  }
}
