// Whether the arm can follow a joint reference, checked before the first pass moves it.
//
// The joint reference q_d[k] (S^0: the task reference by inverse kinematics, sampled on
// the learning grid of step dt) is checked sample by sample against the arm's limits,
// each one used up to a fraction of itself (FeasibilityOptions), in this order:
//   1. finite, and inside each joint's position limits by `joint_margin` (rad);
//   2. the step to the next sample, |q_{k+1} - q_k| / dt, within the joint's speed limit:
//      a jump of the reference (a contour that is not continuous at the grid's scale)
//      is refused here, at the sample before it;
//   3. the second difference, |q_{k+1} - 2 q_k + q_{k-1}| / dt^2, within the joint's
//      acceleration limit (the drive's torque against its own motor's inertia: refused,
//      as the torque below, only when above it for longer than `overload_time`);
//   4. the smallest singular value of the geometric Jacobian J(q_k) (rows in m and rad,
//      kinematics.hpp: min_singular_value) at least `min_singular_value`: the distance to
//      the nearest singular configuration, where a task-space correction needs unbounded
//      joint rates;
//   5. the torque tau = M(q) q'' + C(q, q') q' + G(q) + B q'' + friction (dynamics.hpp,
//      inverse_dynamics, plus the drive's reflected motor inertia B = J_m N^2 and its
//      Coulomb and viscous friction, MotionLimits, against the motion) with q' the
//      central difference and q'' the second difference, within the joint's torque limit
//      (the fraction leaves the rest to the feedback). The drive's clamp is its peak
//      torque, and a reference may ask for more for an instant: where a path turns
//      sharply (the paper's Case 1 at its ellipse ends asks joints 1 and 2 of the Racer3
//      for up to 2.8 times their torque for a few ms) the servo saturates and the arm
//      cuts the corner by a transient error, which is what learning works on. So a joint
//      is refused only when it stays above the bound for more than `overload_time` (s)
//      in a row, taken as a whole number of samples, about a third of the closed loop's
//      time constant (a bandwidth of ~8 Hz: 20 ms); shorter excursions are counted in
//      the report (torque_overload_samples).
// The first failed check refuses the reference: its status is infeasible_reference with
// the sample as index, and the report names the check, the joint, the value and the
// bound, and where it began (run_start: for acceleration and torque the first sample of
// the run above the bound, for the others the sample itself). A reference that passes
// gets the worst use of each limit along it (FeasibilityReport), so a user sees how
// close it came.
//
// The differences are those of the grid the servo interpolates between, so they measure
// the reference the servo is given. The first and last samples use one-sided
// differences: the speed of the first step (and of the last), and the second difference
// of their neighbour, which counts once towards a run above the acceleration bound.
#pragma once

#include "contour/dynamics.hpp"
#include "contour/joint_samples.hpp"
#include "contour/kinematics.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace contour {

// The limits of an arm's joints beyond its position limits (SerialChain): speed rad/s,
// acceleration rad/s^2 and torque N m, each > 0 and finite, at the joint (output) side;
// and the drive's reflected motor inertia J_m N^2 (kg m^2, >= 0), which the rigid-body
// model does not hold but the torque must also accelerate.
template <typename S, int Dof>
struct MotionLimits {
  JointVector<S, Dof> speed = JointVector<S, Dof>::Constant(std::numeric_limits<S>::max());
  JointVector<S, Dof> acceleration = JointVector<S, Dof>::Constant(std::numeric_limits<S>::max());
  JointVector<S, Dof> torque = JointVector<S, Dof>::Constant(std::numeric_limits<S>::max());
  JointVector<S, Dof> reflected_inertia = JointVector<S, Dof>::Zero();
  JointVector<S, Dof> coulomb_friction = JointVector<S, Dof>::Zero();  // N m, >= 0
  JointVector<S, Dof> viscous_friction = JointVector<S, Dof>::Zero();  // N m s/rad, >= 0
};

template <typename S>
struct FeasibilityOptions {
  S joint_margin = S(0.034906585);   // rad (2 deg) kept inside each position limit
  S speed_fraction = S(0.9);         // of each speed limit
  S acceleration_fraction = S(0.9);  // of each acceleration limit
  S torque_fraction = S(0.95);       // of each torque limit: the rest for the feedback
  S min_singular_value = S(0.03);    // of J (m and rad rows); on the Racer3 ~6 deg of q_5
  S overload_time = S(0.007);        // s above the acceleration or torque bound in a row, at most
};

// What refused a reference (or none).
enum class FeasibilityCheck : std::uint8_t {
  none = 0,
  joint_position,      // outside a position limit less the margin
  joint_speed,         // a step to the next sample beyond the speed limit (a jump)
  joint_acceleration,  // the second difference beyond the acceleration limit
  singularity,         // the Jacobian's smallest singular value below the bound
  joint_torque,        // the rigid-body torque beyond the torque limit
};

constexpr const char* name(FeasibilityCheck c) noexcept {
  switch (c) {
    case FeasibilityCheck::none: return "none";
    case FeasibilityCheck::joint_position: return "joint position limit";
    case FeasibilityCheck::joint_speed: return "joint speed limit";
    case FeasibilityCheck::joint_acceleration: return "joint acceleration limit";
    case FeasibilityCheck::singularity: return "distance to singularity";
    case FeasibilityCheck::joint_torque: return "joint torque limit";
  }
  return "unknown";
}

// The unit of a check's value and bound, for messages.
constexpr const char* unit(FeasibilityCheck c) noexcept {
  switch (c) {
    case FeasibilityCheck::joint_position: return "rad";
    case FeasibilityCheck::joint_speed: return "rad/s";
    case FeasibilityCheck::joint_acceleration: return "rad/s^2";
    case FeasibilityCheck::joint_torque: return "N m";
    case FeasibilityCheck::singularity: return "(sigma of J)";
    case FeasibilityCheck::none: return "";
  }
  return "";
}

template <typename S>
struct FeasibilityReport {
  // success, infeasible_reference (index = the sample), non_finite_input (index = the
  // sample), empty_input (fewer than 2 samples; index = their count), invalid_argument
  // (options, limits or dt; index = the joint where one joint's limit is the cause).
  Status status{};
  FeasibilityCheck check = FeasibilityCheck::none;  // the check that refused
  std::int32_t sample = -1;
  std::int32_t run_start = -1;  // the first sample of the refused run (see the top)
  int joint = -1;  // -1 for the singularity check (a property of the whole arm)
  S value = S(0);  // the refused value (rad, rad/s, rad/s^2, N m, or sigma)
  S bound = S(0);  // the bound it broke: the limit times its fraction, or the margin's edge
  // Over the samples checked: the largest |q'| / speed limit, |q''| / acceleration
  // limit, |tau| / torque limit (each over every joint), the smallest distance to a
  // position limit (rad) and the smallest singular value of J.
  S worst_speed = S(0);
  S worst_acceleration = S(0);
  S worst_torque = S(0);
  S least_position_margin = std::numeric_limits<S>::infinity();
  S least_singular_value = std::numeric_limits<S>::infinity();
  std::int32_t torque_overload_samples = 0;  // samples with a joint above the torque bound
  std::int32_t worst_torque_sample = -1;      // where worst_torque is, and on which joint
  int worst_torque_joint = -1;
};

namespace feasibility_detail {

template <typename S>
[[nodiscard]] inline bool positive_finite(S v) {
  return v > S(0) && v <= std::numeric_limits<S>::max();
}

template <typename S>
[[nodiscard]] inline bool non_negative_finite(S v) {
  return v >= S(0) && v <= std::numeric_limits<S>::max();
}

template <typename S, int Dof>
[[nodiscard]] inline Status check_arguments(const MotionLimits<S, Dof>& limits, const FeasibilityOptions<S>& o,
                                            S dt) {
  for (int i = 0; i < Dof; ++i) {
    if (!positive_finite(limits.speed[i]) || !positive_finite(limits.acceleration[i]) ||
        !positive_finite(limits.torque[i]) ||
        !non_negative_finite(limits.reflected_inertia[i]) || !non_negative_finite(limits.coulomb_friction[i]) ||
        !non_negative_finite(limits.viscous_friction[i])) {
      return Status(StatusCode::invalid_argument, i);
    }
  }
  const auto fraction = [](S f) { return f > S(0) && f <= S(1); };
  if (!(o.joint_margin >= S(0) && o.joint_margin <= std::numeric_limits<S>::max()) ||
      !fraction(o.speed_fraction) || !fraction(o.acceleration_fraction) || !fraction(o.torque_fraction) ||
      !non_negative_finite(o.min_singular_value) || !non_negative_finite(o.overload_time) ||
      !positive_finite(dt)) {
    return Status(StatusCode::invalid_argument);
  }
  return Status::success();
}

// The whole samples in `time`: its quotient by dt, rounded to the nearest whole number
// where it lies within 1e-3 of one (7 ms over 1 ms is 7 in float and in double, though
// neither 0.007 nor 0.001 is exact), otherwise down.
template <typename S>
[[nodiscard]] inline std::int32_t whole_samples(S time, S dt) {
  const S ratio = std::min(time / dt, S(1e9));
  const S nearest = std::floor(ratio + S(0.5));
  return static_cast<std::int32_t>(std::abs(ratio - nearest) <= S(1e-3) ? nearest : std::floor(ratio));
}

// Record a refusal in r; always false (the caller returns it).
template <typename S>
[[nodiscard]] inline bool refuse(FeasibilityReport<S>& r, FeasibilityCheck check, std::int32_t k, int joint, S value,
                                 S bound, std::int32_t run = 1) {
  r.status = Status(StatusCode::infeasible_reference, k);
  r.check = check;
  r.sample = k;
  r.run_start = k - run + 1;
  r.joint = joint;
  r.value = value;
  r.bound = bound;
  return false;
}

}  // namespace feasibility_detail

namespace feasibility_detail {

// What every sample's checks share: the reference, its step, the arm, the limits, the
// options, the scratch, and the runs of samples above the acceleration and torque
// bounds per joint.
template <typename S, int Dof>
struct Checks {
  const SerialChain<S, Dof>& chain;
  ChainData<S, Dof>& chain_data;
  const RigidBodyModel<S, Dof>& body;
  DynamicsData<S, Dof>& dynamics_data;
  const MotionLimits<S, Dof>& limits;
  const FeasibilityOptions<S>& o;
  JointSamples<S, Dof> q_d;
  S dt;
  std::int32_t allowed_over = 0;  // samples in a row above a bound, at most
  std::array<std::int32_t, static_cast<std::size_t>(Dof)> over_acceleration{};
  std::array<std::int32_t, static_cast<std::size_t>(Dof)> over_torque{};
};

// 1. Position limits less the margin.
template <typename S, int Dof>
[[nodiscard]] inline bool check_position(const Checks<S, Dof>& c, std::int32_t k, FeasibilityReport<S>& r) {
  const JointVector<S, Dof> q = c.q_d[k];
  for (int i = 0; i < Dof; ++i) {
    const DhJoint<S>& j = c.chain.joints[static_cast<std::size_t>(i)];
    const S margin = std::min(q[i] - j.q_min, j.q_max - q[i]);
    r.least_position_margin = std::min(r.least_position_margin, margin);
    if (!(margin >= c.o.joint_margin)) {
      const S edge = q[i] < S(0.5) * (j.q_min + j.q_max) ? j.q_min + c.o.joint_margin : j.q_max - c.o.joint_margin;
      return refuse(r, FeasibilityCheck::joint_position, k, i, q[i], edge);
    }
  }
  return true;
}

// 2. The step to the next sample (the last sample: the step from the one before), and
// 3. the second difference about k (the ends: about their neighbour) into qdd.
template <typename S, int Dof>
[[nodiscard]] inline bool check_rates(Checks<S, Dof>& c, std::int32_t k, JointVector<S, Dof>& qdd,
                                      FeasibilityReport<S>& r) {
  const std::int32_t n = c.q_d.size();
  const std::int32_t a = k + 1 < n ? k : k - 1;
  const JointVector<S, Dof> step = (c.q_d[a + 1] - c.q_d[a]) / c.dt;
  for (int i = 0; i < Dof; ++i) {
    const S bound = c.o.speed_fraction * c.limits.speed[i];
    r.worst_speed = std::max(r.worst_speed, std::abs(step[i]) / c.limits.speed[i]);
    if (!(std::abs(step[i]) <= bound)) return refuse(r, FeasibilityCheck::joint_speed, k, i, step[i], bound);
  }
  const std::int32_t m = std::min(std::max<std::int32_t>(k, 1), n - 2);
  qdd.setZero();
  if (n >= 3) qdd = (c.q_d[m + 1] - S(2) * c.q_d[m] + c.q_d[m - 1]) / (c.dt * c.dt);
  for (int i = 0; i < Dof; ++i) {
    const S bound = c.o.acceleration_fraction * c.limits.acceleration[i];
    r.worst_acceleration = std::max(r.worst_acceleration, std::abs(qdd[i]) / c.limits.acceleration[i]);
    // The ends repeat their neighbour's second difference: it counts once, there.
    std::int32_t& run = c.over_acceleration[static_cast<std::size_t>(i)];
    if (k == m) run = std::abs(qdd[i]) <= bound ? 0 : run + 1;
    if (run > c.allowed_over || !std::isfinite(qdd[i])) {
      return refuse(r, FeasibilityCheck::joint_acceleration, k, i, qdd[i], bound, run);
    }
  }
  return true;
}

// 4. Distance to singularity.
template <typename S, int Dof>
[[nodiscard]] inline bool check_singularity(const Checks<S, Dof>& c, std::int32_t k, FeasibilityReport<S>& r) {
  if (!forward_kinematics_jacobian(c.chain, c.chain_data, c.q_d[k]).ok()) {
    r.status = Status(StatusCode::non_finite_input, k);
    r.sample = k;
    return false;
  }
  const S sigma = min_singular_value(c.chain_data.jacobian);
  r.least_singular_value = std::min(r.least_singular_value, sigma);
  if (!(sigma >= c.o.min_singular_value)) {
    return refuse(r, FeasibilityCheck::singularity, k, -1, sigma, c.o.min_singular_value);
  }
  return true;
}

// 5. The torque with the central difference as the speed and qdd as the acceleration.
template <typename S, int Dof>
[[nodiscard]] inline bool check_torque(Checks<S, Dof>& c, std::int32_t k, const JointVector<S, Dof>& qdd,
                                       FeasibilityReport<S>& r) {
  const std::int32_t n = c.q_d.size();
  const std::int32_t lo = std::max<std::int32_t>(k - 1, 0), hi = std::min(k + 1, n - 1);
  const JointVector<S, Dof> qd = (c.q_d[hi] - c.q_d[lo]) / (c.dt * S(hi - lo));
  JointVector<S, Dof> tau;
  if (!inverse_dynamics(c.body, c.dynamics_data, c.q_d[k], qd, qdd, tau).ok()) {
    r.status = Status(StatusCode::non_finite_input, k);
    r.sample = k;
    return false;
  }
  bool overloaded = false;
  for (int i = 0; i < Dof; ++i) {
    const S against = qd[i] > S(0) ? S(1) : (qd[i] < S(0) ? S(-1) : S(0));
    tau[i] += c.limits.reflected_inertia[i] * qdd[i] + against * c.limits.coulomb_friction[i] +
              c.limits.viscous_friction[i] * qd[i];
    const S bound = c.o.torque_fraction * c.limits.torque[i];
    if (std::abs(tau[i]) / c.limits.torque[i] > r.worst_torque) {
      r.worst_torque = std::abs(tau[i]) / c.limits.torque[i];
      r.worst_torque_sample = k;
      r.worst_torque_joint = i;
    }
    std::int32_t& run = c.over_torque[static_cast<std::size_t>(i)];
    run = std::abs(tau[i]) <= bound ? 0 : run + 1;
    overloaded = overloaded || run > 0;
    if (run > c.allowed_over || !std::isfinite(tau[i])) {
      return refuse(r, FeasibilityCheck::joint_torque, k, i, tau[i], bound, run);
    }
  }
  r.torque_overload_samples += overloaded ? 1 : 0;
  return true;
}

}  // namespace feasibility_detail

// The checks at the top of the file over q_d[0, n), grid step dt (s). `chain_data` and
// `dynamics_data` are scratch. Returns the report; report.status.ok() when every sample
// passes.
template <typename S, int Dof>
[[nodiscard]] inline FeasibilityReport<S> check_feasibility(const SerialChain<S, Dof>& chain,
                                                            ChainData<S, Dof>& chain_data,
                                                            const RigidBodyModel<S, Dof>& body,
                                                            DynamicsData<S, Dof>& dynamics_data,
                                                            const MotionLimits<S, Dof>& limits,
                                                            const detail::no_deduce<JointSamples<S, Dof>>& q_d, S dt,
                                                            const FeasibilityOptions<S>& o = {}) {
  namespace fd = feasibility_detail;
  FeasibilityReport<S> r;
  r.status = fd::check_arguments(limits, o, dt);
  if (!r.status.ok()) return r;
  const std::int32_t n = q_d.size();
  if (n < 2) {
    r.status = Status(StatusCode::empty_input, n);
    return r;
  }
  for (std::int32_t k = 0; k < n; ++k) {
    int bad = 0;
    if (!all_finite(q_d[k], &bad)) {
      r.status = Status(StatusCode::non_finite_input, k);
      r.sample = k;
      r.joint = bad;
      return r;
    }
  }
  fd::Checks<S, Dof> c{chain,  chain_data, body, dynamics_data, limits,
                       o,      q_d,        dt,   fd::whole_samples(o.overload_time, dt)};
  for (std::int32_t k = 0; k < n; ++k) {
    JointVector<S, Dof> qdd;
    if (!fd::check_position(c, k, r) || !fd::check_rates(c, k, qdd, r) || !fd::check_singularity(c, k, r) ||
        !fd::check_torque(c, k, qdd, r)) {
      return r;
    }
  }
  return r;
}

}  // namespace contour
