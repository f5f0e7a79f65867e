// The servo runtime (lib/include/contour/servo.hpp) against fake HAL types: a
// decoupled plant of six joints, each J q'' = tau - b q' - g (g a constant load),
// integrated exactly over each tick under the zero-order-held torque, read by
// quantized multi-turn encoders (2^17 counts/rev through 100:1, 4.8e-7 rad a count,
// with offsets and reversed directions), driven by a fake drive that clamps, counts
// and can fail.
//
// Independent expectations:
//  * closed-loop responses: the continuous-time error dynamics of PID + plant,
//        J e'' + (b + kd) e' + kp e + ki int e = J r'' + b r' + (g - G_comp),
//    solved exactly by a matrix exponential (Eigen's MatrixFunctions) and sampled at
//    the ticks. The sampled loop differs from it by the zero-order hold (a T/2 delay
//    of the torque) and the backward-difference velocity (another T/2 on the damping
//    term): within about one tick of delay, |y_n - y(nT)| <~ T sup|y'|. The tests allow
//    2 T sup|e'| plus two counts of quantization, and report the measured figure;
//  * steady states that the sampling does not change: a ramp under PD settles at
//    e = b v / kp exactly (the measured velocity of a ramp is exact), under PID at 0;
//    a constant load under PD at g / kp without compensation and at 0 with it;
//  * the first-order velocity filter: v_n = w (1 - (1 - alpha)^n) for a constant
//    count rate, by hand;
//  * the saturation phase of a large step: under a constant limit torque the plant is
//    a parabola, and the first unsaturated tick follows from the PD law in closed form;
//  * faults: for every status of every axis, the documented code and index, drives
//    disabled at once, no command after, the pass invalid and later ticks aborted;
//  * the log: the measured samples at the grid instants, within half a count of the
//    plant's true position;
//  * no heap in the servo's start_pass / tick / fault paths (counting allocator).
#include "contour/servo.hpp"

#include "support/alloc_counter.hpp"
#include "support/no_heap_region.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <Eigen/Core>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#if !defined(EIGEN_RUNTIME_NO_MALLOC)
#error "test_servo must be built with EIGEN_RUNTIME_NO_MALLOC (see tests/servo/CMakeLists.txt)"
#endif

namespace hal = contour::hal;
namespace alloc = contour::test::alloc;
using contour::JointReference;
using contour::JointVector;
using contour::PassReport;
using contour::Servo;
using contour::ServoConfig;
using contour::ServoState;
using contour::ServoTickData;
using contour::Status;
using contour::StatusCode;
using hal::AxisStatus;

namespace {

constexpr int kDof = 6;
constexpr std::int32_t kLog = 2048;
constexpr double kTick = 2e-4;     // 5 kHz
constexpr std::int32_t kTps = 5;   // 1 kHz reference grid
constexpr double kCountsPerRev = 131072.0;
constexpr double kGear = 100.0;
constexpr double kRadPerCount = 2.0 * 3.14159265358979323846 / (kCountsPerRev * kGear);  // 4.79e-7
constexpr double kPi = 3.14159265358979323846;

template <typename S> using V = JointVector<S, kDof>;
template <typename S> constexpr S eps = std::numeric_limits<S>::epsilon();
template <typename S> constexpr bool is_float = sizeof(S) == sizeof(float);

// --- The fake plant and HAL -----------------------------------------------------------
struct Axis {
  double J = 1.0;     // kg m^2
  double b = 0.5;     // N m s / rad
  double load = 0.0;  // N m, constant (a gravity load: the torque needed to hold)
  double x = 0.0;     // rad
  double v = 0.0;     // rad/s
  bool jammed = false;  // does not move (a blocked joint)
};

struct Plant {
  std::array<Axis, kDof> axes{};
  // Exact solution of J x'' = u - b x' for a constant u = tau - load over h.
  void step(const std::array<double, kDof>& tau, double h) {
    for (int i = 0; i < kDof; ++i) {
      Axis& a = axes[static_cast<std::size_t>(i)];
      if (a.jammed) continue;
      const double u = tau[static_cast<std::size_t>(i)] - a.load;
      if (a.b > 0.0) {
        const double rate = a.b / a.J;
        const double v_inf = u / a.b;
        const double one_minus = -std::expm1(-rate * h);
        a.x += v_inf * h + (a.v - v_inf) * one_minus / rate;
        a.v = v_inf + (a.v - v_inf) * (1.0 - one_minus);
      } else {
        a.x += a.v * h + 0.5 * u * h * h / a.J;
        a.v += u * h / a.J;
      }
    }
  }
};

std::array<hal::EncoderScale<double>, kDof> test_scales() {
  std::array<hal::EncoderScale<double>, kDof> s{};
  for (int i = 0; i < kDof; ++i) {
    s[static_cast<std::size_t>(i)] = {kCountsPerRev, kGear, 0.05 * i - 0.1, i % 2 == 0 ? 1.0 : -1.0};
  }
  return s;
}

struct FakeEncoder {
  const Plant* plant = nullptr;
  std::array<hal::EncoderScale<double>, kDof> scale = test_scales();
  std::array<std::int32_t, kDof> latched{};
  std::array<AxisStatus, kDof> status{};  // all ok
  std::array<bool, kDof> overridden{};
  std::array<std::int32_t, kDof> override_counts{};
  int latches = 0;

  void latch() {
    ++latches;
    for (std::size_t i = 0; i < kDof; ++i) {
      latched[i] = overridden[i] ? override_counts[i] : scale[i].counts(plant->axes[i].x);
    }
  }
  AxisStatus read(int axis, std::int32_t& c) const {
    const std::size_t a = static_cast<std::size_t>(axis);
    if (status[a] != AxisStatus::ok) return status[a];
    c = latched[a];
    return AxisStatus::ok;
  }
};

template <typename S>
struct FakeDrive {
  V<S> limit = V<S>::Constant(S(1e6));
  V<S> applied_torque = V<S>::Zero();
  std::array<AxisStatus, kDof> axis_status{};
  bool on = false;
  Status refuse{};  // returned by enable() when not ok
  int enables = 0, disables = 0, commands = 0, commands_while_disabled = 0;

  Status enable() {
    ++enables;
    if (!refuse.ok()) return refuse;
    on = true;
    return Status::success();
  }
  void disable() {
    ++disables;
    on = false;
    applied_torque.setZero();
  }
  bool enabled() const { return on; }
  void command(const V<S>& tau) {
    ++commands;
    if (!on) {
      ++commands_while_disabled;
      return;
    }
    applied_torque = tau.cwiseMax(-limit).cwiseMin(limit);
  }
  AxisStatus status(int axis) const { return axis_status[static_cast<std::size_t>(axis)]; }
  const V<S>& torque_limit() const { return limit; }
  std::array<double, kDof> applied() const {
    std::array<double, kDof> t{};
    for (int i = 0; i < kDof; ++i) t[static_cast<std::size_t>(i)] = on ? static_cast<double>(applied_torque[i]) : 0.0;
    return t;
  }
};

template <typename S>
struct TestGravity {
  V<S> g = V<S>::Zero();
  int nan_axis = -1;
  Status fail{};
  int calls = 0;
  Status gravity_torque(const V<S>&, V<S>& tau) {
    ++calls;
    if (!fail.ok()) return fail;
    tau = g;
    if (nan_axis >= 0) tau[nan_axis] = std::numeric_limits<S>::quiet_NaN();
    return Status::success();
  }
};

static_assert(hal::is_encoder_v<FakeEncoder>);
static_assert(hal::is_joint_drive_v<FakeDrive<float>, float, kDof>);
static_assert(hal::is_joint_drive_v<FakeDrive<double>, double, kDof>);
static_assert(contour::is_gravity_model_v<TestGravity<float>, float, kDof>);

// PD on a unit-inertia joint placed at natural frequency wn and damping zeta:
// kp = J wn^2, kd = 2 zeta wn J - b.
constexpr double kWn = 2.0 * kPi * 20.0;
constexpr double kZeta = 0.5;

template <typename S>
ServoConfig<S, kDof> make_config(double b = 0.5, double ki = 0.0) {
  ServoConfig<S, kDof> c;
  c.kp = V<S>::Constant(static_cast<S>(kWn * kWn));
  c.kd = V<S>::Constant(static_cast<S>(2.0 * kZeta * kWn - b));
  c.ki = V<S>::Constant(static_cast<S>(ki));
  c.integrator_limit = V<S>::Constant(S(1e5));
  c.following_error_limit = V<S>::Constant(S(10));
  const auto scales = test_scales();
  for (std::size_t i = 0; i < kDof; ++i) {
    c.encoder[i] = {static_cast<S>(scales[i].counts_per_motor_rev), static_cast<S>(scales[i].gear_ratio),
                    static_cast<S>(scales[i].offset), static_cast<S>(scales[i].direction)};
  }
  c.tick_period = static_cast<S>(kTick);
  c.ticks_per_sample = kTps;
  c.velocity_filter_hz = S(0);
  c.gravity_compensation = true;
  return c;
}

template <typename S, contour::LogFormat Format = contour::LogFormat::dense>
struct Rig {
  Plant plant;
  FakeEncoder encoder;
  FakeDrive<S> drive;
  TestGravity<S> gravity;
  Servo<S, kDof, kLog, TestGravity<S>, Format> servo{gravity};
  JointReference<S, kDof, kLog> reference;

  Rig() { encoder.plant = &plant; }

  template <typename Hook>
  Status step(Hook& hook) {
    const Status s = servo.tick(encoder, drive, hook);
    plant.step(drive.applied(), kTick);
    return s;
  }
  Status step() {
    contour::NoTickHook none;
    return step(none);
  }
};

template <typename S, contour::LogFormat Format = contour::LogFormat::dense>
std::unique_ptr<Rig<S, Format>> make_rig(const ServoConfig<S, kDof>& config) {
  auto rig = std::make_unique<Rig<S, Format>>();
  REQUIRE(rig->servo.configure(config).ok());
  return rig;
}

// The reference q_d(t_k) = f(k, axis) on the 1 kHz grid.
template <typename S, contour::LogFormat Format, typename F>
void fill_reference(Rig<S, Format>& rig, int samples, F f) {
  REQUIRE(rig.reference.reset(kTps, static_cast<S>(kTick)).ok());
  for (int k = 0; k < samples; ++k) {
    V<S> q;
    for (int i = 0; i < kDof; ++i) q[i] = static_cast<S>(f(k, i));
    REQUIRE(rig.reference.push_back(q).ok());
  }
}

template <typename S>
struct Recorder {
  std::vector<ServoTickData<S, kDof>> ticks;
  Recorder() { ticks.reserve(8192); }
  void operator()(const ServoTickData<S, kDof>& t) { ticks.push_back(t); }
};

// The continuous error dynamics with state [int e, e, e', 1]:
//     J e'' + c e' + kp e + ki int e = f,
// advanced by its exact transition matrix over one tick.
struct Analytic {
  Eigen::Matrix4d phi;
  Eigen::Vector4d x;
  Analytic(double J, double c, double kp, double ki, double f, double e0, double e_dot0, double h) {
    Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
    a(0, 1) = 1.0;
    a(1, 2) = 1.0;
    a(2, 0) = -ki / J;
    a(2, 1) = -kp / J;
    a(2, 2) = -c / J;
    a(2, 3) = f / J;
    phi = (a * h).exp();
    x << 0.0, e0, e_dot0, 1.0;
  }
  double e() const { return x[1]; }
  double e_dot() const { return x[2]; }
  void step() { x = phi * x; }
};

struct Comparison {
  double worst_deviation = 0;  // max |x_n - (r(nT) - e(nT))|
  double worst_rate = 0;       // sup |e'| of the analytic response
  double bound() const { return 2.0 * kTick * worst_rate + 2.0 * kRadPerCount; }
};

}  // namespace

// ----------------------------------------------------------------------------------------
TEST_CASE_TEMPLATE("servo: PD step against the analytic second-order response", S, float, double) {
  const int axis = 2;
  const double r = 0.1;
  auto rig = make_rig<S>(make_config<S>());
  fill_reference(*rig, 201, [&](int, int i) { return i == axis ? r : 0.0; });  // 0.2 s
  REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());

  const double J = 1.0, b = 0.5, kp = kWn * kWn, kd = 2.0 * kZeta * kWn - b;
  Analytic model(J, b + kd, kp, 0.0, 0.0, r, 0.0, kTick);
  Comparison cmp;
  double peak = 0, peak_model = 0;
  std::vector<double> x_meas, x_model, rate_model;
  for (std::int32_t n = 0; n < rig->reference.pass_ticks(); ++n) {
    const double x = rig->plant.axes[axis].x;
    const double y = r - model.e();
    x_meas.push_back(x);
    x_model.push_back(y);
    rate_model.push_back(model.e_dot());
    cmp.worst_deviation = std::max(cmp.worst_deviation, std::abs(x - y));
    cmp.worst_rate = std::max(cmp.worst_rate, std::abs(model.e_dot()));
    peak = std::max(peak, x);
    peak_model = std::max(peak_model, y);
    REQUIRE(rig->step().ok());
    model.step();
  }
  CHECK(rig->servo.pass_complete());
  const double overshoot = peak / r - 1.0, overshoot_model = peak_model / r - 1.0;
  const double overshoot_formula = std::exp(-kZeta * kPi / std::sqrt(1.0 - kZeta * kZeta));  // 16.3 %
  // Settling into 2 %: the deviation bound applied locally (2 T sup|e'| over one
  // period around the analytic settling time, plus two counts) moves the crossing by at
  // most that over the slope |e'| there.
  const double band = 0.02 * r;
  std::size_t settle_model = 0, settle = 0;
  for (std::size_t n = 0; n < x_meas.size(); ++n) {
    if (std::abs(x_model[n] - r) > band) settle_model = n + 1;
    if (std::abs(x_meas[n] - r) > band) settle = n + 1;
  }
  const double period = 2.0 * kPi / (kWn * std::sqrt(1.0 - kZeta * kZeta));
  const std::size_t window = static_cast<std::size_t>(period / kTick);
  double local_rate = 0;
  for (std::size_t n = settle_model - window / 2; n < settle_model + window / 2; ++n) {
    local_rate = std::max(local_rate, std::abs(rate_model[n]));
  }
  const double slope = std::abs(rate_model[settle_model - 1]);
  const double settle_tolerance = (2.0 * kTick * local_rate + 2.0 * kRadPerCount) / slope / kTick + 1.0;  // ticks
  MESSAGE("PD step: overshoot ", overshoot * 100, " % (continuous ", overshoot_model * 100, " %, formula ",
          overshoot_formula * 100, " %), settling (2 %) ", settle * kTick * 1e3, " ms (continuous ",
          settle_model * kTick * 1e3, " ms, tolerance ", settle_tolerance, " ticks), worst deviation ",
          cmp.worst_deviation, " rad, bound ", cmp.bound());
  CHECK(std::abs(overshoot_model - overshoot_formula) <= 1e-4);  // the sampled peak of the exact response
  CHECK(cmp.worst_deviation <= cmp.bound());
  CHECK(std::abs(overshoot - overshoot_model) <= cmp.bound() / r);
  CHECK(settle > 200);  // the band check is not vacuous (40 ms)
  CHECK(std::abs(static_cast<double>(settle) - static_cast<double>(settle_model)) <= settle_tolerance);
  const PassReport<S, kDof>& report = rig->servo.report();
  CHECK(report.valid);
  for (int i = 0; i < kDof; ++i) CHECK(report.saturated_ticks[static_cast<std::size_t>(i)] == 0);
  // The largest following error is the step itself, at tick 0 (to quantization).
  CHECK(std::abs(static_cast<double>(report.max_following_error[axis]) - r) <= kRadPerCount);
}

TEST_CASE_TEMPLATE("servo: PID step against the analytic third-order response", S, float, double) {
  const int axis = 4;
  const double r = -0.08;
  const double ki = kWn * kWn * 2.0 * kPi * 2.0;  // integral corner at 2 Hz
  auto rig = make_rig<S>(make_config<S>(0.5, ki));
  fill_reference(*rig, 301, [&](int, int i) { return i == axis ? r : 0.0; });
  REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
  const double J = 1.0, b = 0.5, kp = kWn * kWn, kd = 2.0 * kZeta * kWn - b;
  Analytic model(J, b + kd, kp, ki, 0.0, r, 0.0, kTick);
  Comparison cmp;
  double peak = 0, peak_model = 0;  // largest excursion beyond r (r < 0)
  for (std::int32_t n = 0; n < rig->reference.pass_ticks(); ++n) {
    const double x = rig->plant.axes[axis].x;
    const double y = r - model.e();
    cmp.worst_deviation = std::max(cmp.worst_deviation, std::abs(x - y));
    cmp.worst_rate = std::max(cmp.worst_rate, std::abs(model.e_dot()));
    peak = std::max(peak, (r - x) / -r);
    peak_model = std::max(peak_model, (r - y) / -r);
    REQUIRE(rig->step().ok());
    model.step();
  }
  MESSAGE("PID step: overshoot ", peak * 100, " % (continuous ", peak_model * 100, " %), worst deviation ",
          cmp.worst_deviation, " rad, bound ", cmp.bound());
  CHECK(peak_model > 0.15);  // the integral adds overshoot to the PD's 16.3 %
  CHECK(cmp.worst_deviation <= cmp.bound());
  CHECK(std::abs(peak - peak_model) <= cmp.bound() / std::abs(r));
}

TEST_CASE_TEMPLATE("servo: ramp steady error b v / kp under PD, zero under PID", S, float, double) {
  const int axis = 1;  // reversed encoder direction, non-zero offset
  const double v = 0.5;  // rad/s
  const double b = 5.0;  // a viscous joint, so that b v / kp = 1.6e-4 rad = 330 counts
  for (const double ki : {0.0, kWn * kWn * 2.0 * kPi * 2.0}) {
    CAPTURE(ki);
    auto rig = make_rig<S>(make_config<S>(b, ki));
    rig->plant.axes[axis].b = b;
    fill_reference(*rig, 1501, [&](int k, int i) { return i == axis ? v * k * kTps * kTick : 0.0; });  // 1.5 s
    REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
    const double kp = kWn * kWn, kd = 2.0 * kZeta * kWn - b;
    // r' = v from t = 0 while the joint starts at rest: e(0) = 0, e'(0) = v, f = b v.
    Analytic model(1.0, b + kd, kp, ki, b * v, 0.0, v, kTick);
    Comparison cmp;
    double sum = 0;
    int count = 0;
    for (std::int32_t n = 0; n < rig->reference.pass_ticks(); ++n) {
      const double t = n * kTick;
      const double x = rig->plant.axes[axis].x;
      const double e = v * t - x;
      cmp.worst_deviation = std::max(cmp.worst_deviation, std::abs(e - model.e()));
      cmp.worst_rate = std::max(cmp.worst_rate, std::abs(model.e_dot()));
      if (t >= 1.0) {
        sum += e;
        ++count;
      }
      REQUIRE(rig->step().ok());
      model.step();
    }
    const double mean = sum / count;
    const double expected = ki == 0.0 ? b * v / kp : 0.0;
    MESSAGE(std::string(ki == 0.0 ? "PD" : "PID"), " ramp: mean error over the last 0.5 s ", mean, " rad (expected ", expected,
            "), worst deviation from the continuous response ", cmp.worst_deviation, " rad, bound ", cmp.bound());
    // Quantization averages out over a ramp that sweeps 1e6 counts; allow one count
    // plus 1e-3 relative for the float angle rounding.
    CHECK(std::abs(mean - expected) <= kRadPerCount + 1e-3 * std::abs(expected));
    CHECK(cmp.worst_deviation <= cmp.bound());
    CHECK(rig->servo.report().valid);
  }
}

TEST_CASE_TEMPLATE("servo: gravity compensation removes the steady error of a constant load without ki", S, float,
                   double) {
  const int axis = 3;
  const double g = 30.0;  // N m to hold
  const double q0 = 0.2;
  for (const bool compensate : {true, false}) {
    CAPTURE(compensate);
    ServoConfig<S, kDof> config = make_config<S>();
    config.gravity_compensation = compensate;
    auto rig = make_rig<S>(config);
    rig->gravity.g[axis] = static_cast<S>(g);
    rig->plant.axes[axis].load = g;
    rig->plant.axes[axis].x = q0;
    fill_reference(*rig, 301, [&](int, int i) { return i == axis ? q0 : 0.0; });
    REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
    const double kp = kWn * kWn, kd = 2.0 * kZeta * kWn - 0.5;
    Analytic model(1.0, 0.5 + kd, kp, 0.0, compensate ? 0.0 : g, 0.0, 0.0, kTick);
    Comparison cmp;
    double worst = 0, sum = 0;
    int count = 0;
    for (std::int32_t n = 0; n < rig->reference.pass_ticks(); ++n) {
      const double e = q0 - rig->plant.axes[axis].x;
      cmp.worst_deviation = std::max(cmp.worst_deviation, std::abs(e - model.e()));
      cmp.worst_rate = std::max(cmp.worst_rate, std::abs(model.e_dot()));
      worst = std::max(worst, std::abs(e));
      if (n * kTick >= 0.2) {
        sum += e;
        ++count;
      }
      REQUIRE(rig->step().ok());
      model.step();
    }
    const double mean = sum / count;
    MESSAGE("constant load ", g, " N m, compensation ", std::string(compensate ? "on" : "off"), ": steady error ", mean,
            " rad (g / kp = ", g / kp, "), largest ", worst);
    if (compensate) {
      // Held from the first tick: the error never leaves the encoder's resolution.
      CHECK(worst <= 2.0 * kRadPerCount);
      CHECK(std::abs(mean) <= kRadPerCount);
      CHECK(rig->gravity.calls == rig->reference.pass_ticks());
    } else {
      CHECK(std::abs(mean - g / kp) <= kRadPerCount + 1e-3 * g / kp);
      CHECK(cmp.worst_deviation <= cmp.bound());
      CHECK(rig->gravity.calls == 0);
    }
  }
}

TEST_CASE_TEMPLATE("servo: measured velocity is the backward difference of counts, then the low-pass", S, float,
                   double) {
  // Jammed joints whose encoders are driven by hand: axis 1 (reversed) turns at exactly
  // 10 counts a tick; axis 5 crosses the int32 wrap of its multi-turn count.
  for (const double cutoff : {0.0, 200.0}) {
    CAPTURE(cutoff);
    ServoConfig<S, kDof> config = make_config<S>();
    config.velocity_filter_hz = static_cast<S>(cutoff);
    config.following_error_limit = V<S>::Constant(std::numeric_limits<S>::infinity());
    auto rig = make_rig<S>(config);
    for (Axis& a : rig->plant.axes) a.jammed = true;
    fill_reference(*rig, 11, [](int, int) { return 0.0; });
    rig->encoder.overridden[1] = true;
    rig->encoder.overridden[5] = true;
    REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
    const double w1 = -10.0 * kRadPerCount / kTick;  // direction -1
    const double w5 = -7.0 * kRadPerCount / kTick;   // axis 5 is reversed too
    const double alpha = cutoff > 0 ? kTick / (kTick + 1.0 / (2.0 * kPi * cutoff)) : 1.0;
    Recorder<S> rec;
    for (int n = 0; n < 40; ++n) {
      rig->encoder.override_counts[1] = 1000 + 10 * n;
      rig->encoder.override_counts[5] = static_cast<std::int32_t>(static_cast<std::uint32_t>(INT32_MAX - 20) +
                                                                  static_cast<std::uint32_t>(7 * n));  // wraps at n = 3
      REQUIRE(rig->step(rec).ok());
    }
    for (int n = 0; n < 40; ++n) {
      // v_0 = 0 (no earlier sample); after that w (1 - (1 - alpha)^n).
      const double gain = 1.0 - std::pow(1.0 - alpha, n);
      const double tol = 16.0 * static_cast<double>(eps<S>);
      CAPTURE(n);
      CHECK(std::abs(static_cast<double>(rec.ticks[static_cast<std::size_t>(n)].qd[1]) - w1 * gain) <=
            tol * std::abs(w1));
      CHECK(std::abs(static_cast<double>(rec.ticks[static_cast<std::size_t>(n)].qd[5]) - w5 * gain) <=
            tol * std::abs(w5));
      CHECK(rec.ticks[static_cast<std::size_t>(n)].qd[0] == S(0));
    }
  }
}

TEST_CASE_TEMPLATE("servo: the reference at the tick, the log at the grid instants, the hold after the pass", S,
                   float, double) {
  auto rig = make_rig<S>(make_config<S>());
  const int samples = 501;  // 0.5 s
  auto f = [](int k, int i) { return 0.3 * std::sin(2.0 * kPi * 2.0 * k * kTps * kTick + i) - 0.1 * i; };
  fill_reference(*rig, samples, f);
  for (int i = 0; i < kDof; ++i) rig->plant.axes[static_cast<std::size_t>(i)].x = f(0, i);
  REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
  CHECK(rig->servo.state() == ServoState::running);
  Recorder<S> rec;
  std::vector<std::array<double, kDof>> truth;
  const std::int32_t ticks = rig->reference.pass_ticks();
  CHECK(ticks == (samples - 1) * kTps + 1);
  for (std::int32_t n = 0; n < ticks; ++n) {
    std::array<double, kDof> x{};
    for (int i = 0; i < kDof; ++i) x[static_cast<std::size_t>(i)] = rig->plant.axes[static_cast<std::size_t>(i)].x;
    truth.push_back(x);
    REQUIRE(rig->step(rec).ok());
    CHECK(rig->servo.pass_complete() == (n == ticks - 1));
  }
  const PassReport<S, kDof>& report = rig->servo.report();
  CHECK(report.valid);
  CHECK(report.fault.ok());
  CHECK(report.ticks_planned == ticks);
  CHECK(report.ticks_run == ticks);
  CHECK(report.samples_logged == samples);
  REQUIRE(rig->servo.log_size() == samples);
  REQUIRE(rig->servo.log().size() == samples);
  CHECK(rig->servo.state() == ServoState::holding);

  // The reference each tick: the view's direct evaluation (the servo walks the same
  // segments incrementally), the sample itself at the grid ticks.
  double worst_ref = 0;
  for (std::int32_t n = 0; n < ticks; ++n) {
    const auto& t = rec.ticks[static_cast<std::size_t>(n)];
    CHECK(t.tick == n);
    CHECK(t.in_pass);
    CHECK(t.logged == (n % kTps == 0));
    const contour::JointSetpoint<S, kDof> direct = rig->reference.at_tick(n);
    worst_ref = std::max(worst_ref, static_cast<double>((t.reference.q - direct.q).cwiseAbs().maxCoeff()));
    if (n % kTps == 0 && n / kTps < samples - 1) CHECK(t.reference.q == rig->reference.sample(n / kTps));
  }
  CHECK(worst_ref <= 4.0 * static_cast<double>(eps<S>));
  // The log: the measured q of the grid ticks, bit for bit, and the plant's true
  // position there to half a count (plus the float rounding of an angle < 1 rad).
  double worst_truth = 0;
  for (int k = 0; k < samples; ++k) {
    const auto& t = rec.ticks[static_cast<std::size_t>(k * kTps)];
    CHECK(rig->servo.log()[k] == t.q);
    for (int i = 0; i < kDof; ++i) {
      worst_truth = std::max(worst_truth, std::abs(static_cast<double>(rig->servo.log()[k][i]) -
                                                   truth[static_cast<std::size_t>(k * kTps)][static_cast<std::size_t>(i)]));
    }
  }
  MESSAGE("log against the true joint positions: worst ", worst_truth, " rad (half a count ", 0.5 * kRadPerCount,
          ")");
  CHECK(worst_truth <= 0.5 * kRadPerCount * (1 + 1e-9) + 4.0 * static_cast<double>(eps<S>));

  // After the pass the servo holds the last sample, logs nothing and leaves the report.
  for (int n = 0; n < 20; ++n) REQUIRE(rig->step(rec).ok());
  const auto& held = rec.ticks.back();
  CHECK_FALSE(held.in_pass);
  CHECK(held.reference.q == rig->reference.sample(samples - 1));
  CHECK(held.reference.qd == V<S>::Zero());
  CHECK(rig->servo.log_size() == samples);
  CHECK(rig->servo.report().ticks_run == ticks);
  CHECK(rig->drive.enabled());
  CHECK(rig->servo.configure(make_config<S>()) == Status(StatusCode::invalid_argument));  // not while holding
  // The next pass may start straight from the hold, drives enabled throughout.
  REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
  CHECK(rig->drive.disables == 0);
  CHECK(rig->servo.log_size() == 0);
  CHECK_FALSE(rig->servo.pass_complete());
  CHECK(rig->step().ok());
  rig->servo.stop(rig->drive);
  CHECK_FALSE(rig->drive.enabled());
  CHECK(rig->servo.state() == ServoState::idle);
  CHECK_FALSE(rig->servo.report().valid);  // stopped one tick into the second pass
  CHECK(rig->servo.report().fault == Status(StatusCode::pass_aborted));
  CHECK(rig->step() == Status(StatusCode::servo_not_ready));
}

// ----------------------------------------------------------------------------------------
namespace {

// Runs 12 good ticks of a still pass, applies `inject` and runs tick 12, which must
// fail with `expected`; then checks the documented fault response.
template <typename S, typename Inject>
void check_fault(Rig<S>& rig, Inject inject, Status expected) {
  CAPTURE(expected.code());
  CAPTURE(expected.index());
  REQUIRE(rig.servo.start_pass(rig.reference, rig.drive).ok());
  REQUIRE(rig.drive.enabled());
  Recorder<S> rec;
  for (int n = 0; n < 12; ++n) REQUIRE(rig.step(rec).ok());
  const int commands = rig.drive.commands;
  const int disables = rig.drive.disables;
  inject(rig);
  CHECK(rig.step(rec) == expected);
  // Disabled in the faulting tick, and nothing commanded in it.
  CHECK_FALSE(rig.drive.enabled());
  CHECK(rig.drive.disables == disables + 1);
  CHECK(rig.drive.commands == commands);
  CHECK(rig.servo.state() == ServoState::faulted);
  CHECK(rig.servo.fault() == expected);
  const PassReport<S, kDof>& report = rig.servo.report();
  CHECK_FALSE(report.valid);
  CHECK_FALSE(rig.servo.pass_complete());
  CHECK(report.fault == expected);
  CHECK(report.ticks_run == 12);
  CHECK(rig.servo.log_size() == 3);  // ticks 0, 5, 10
  REQUIRE(rec.ticks.size() == 13);
  CHECK(rec.ticks.back().status == expected);
  CHECK(rec.ticks.back().tau_command == V<S>::Zero());
  // Later ticks: pass_aborted naming the same axis, drives kept disabled, no command.
  for (int n = 0; n < 3; ++n) {
    CHECK(rig.step(rec) == Status(StatusCode::pass_aborted, expected.index()));
    CHECK_FALSE(rig.drive.enabled());
  }
  CHECK(rig.drive.commands == commands);
  CHECK(rig.drive.commands_while_disabled == 0);
  CHECK(rec.ticks.size() == 13);  // the hook does not run for aborted ticks
  // A new config does not clear the fault.
  REQUIRE(rig.servo.configure(rig.servo.config()).ok());
  CHECK(rig.servo.state() == ServoState::faulted);
  CHECK(rig.step() == Status(StatusCode::pass_aborted, expected.index()));
}

template <typename S>
std::unique_ptr<Rig<S>> still_rig(const ServoConfig<S, kDof>& config) {
  auto rig = make_rig<S>(config);
  fill_reference(*rig, 21, [](int, int) { return 0.0; });
  return rig;
}

}  // namespace

TEST_CASE_TEMPLATE("servo faults: every encoder status on every axis", S, float, double) {
  for (const AxisStatus st : {AxisStatus::stale, AxisStatus::comm_error, AxisStatus::fault}) {
    for (int axis = 0; axis < kDof; ++axis) {
      auto rig = still_rig<S>(make_config<S>());
      check_fault(*rig, [&](Rig<S>& r) { r.encoder.status[static_cast<std::size_t>(axis)] = st; },
                  Status(contour::encoder_fault_code(st), axis));
      // Clearing the cause does not resume the pass; a new pass does.
      rig->encoder.status[static_cast<std::size_t>(axis)] = AxisStatus::ok;
      CHECK(rig->step() == Status(StatusCode::pass_aborted, axis));
      REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
      CHECK(rig->drive.enabled());
      CHECK(rig->step().ok());
    }
  }
  // Two failing axes: the first in axis order is named.
  auto rig = still_rig<S>(make_config<S>());
  check_fault(*rig,
              [](Rig<S>& r) {
                r.encoder.status[4] = AxisStatus::fault;
                r.encoder.status[2] = AxisStatus::stale;
              },
              Status(StatusCode::encoder_stale, 2));
}

TEST_CASE_TEMPLATE("servo faults: every drive status on every axis, and a drive that drops out", S, float, double) {
  for (const AxisStatus st : {AxisStatus::stale, AxisStatus::comm_error, AxisStatus::fault}) {
    for (int axis = 0; axis < kDof; ++axis) {
      auto rig = still_rig<S>(make_config<S>());
      check_fault(*rig, [&](Rig<S>& r) { r.drive.axis_status[static_cast<std::size_t>(axis)] = st; },
                  Status(StatusCode::drive_fault, axis));
    }
  }
  auto rig = still_rig<S>(make_config<S>());
  check_fault(*rig, [](Rig<S>& r) { r.drive.on = false; }, Status(StatusCode::drive_disabled));
  // Encoders are checked before drives.
  auto both = still_rig<S>(make_config<S>());
  check_fault(*both,
              [](Rig<S>& r) {
                r.drive.axis_status[0] = AxisStatus::fault;
                r.encoder.status[5] = AxisStatus::comm_error;
              },
              Status(StatusCode::encoder_comm_error, 5));
}

TEST_CASE_TEMPLATE("servo faults: non-finite measured angle and torque, gravity model errors", S, float, double) {
  // An encoder scale that is valid but overflows the angle at extreme counts
  // (rad/count 6e35 in float, 6e300 in double): INT32_MAX counts give +infinity.
  const S tiny = is_float<S> ? S(1e-20) : static_cast<S>(1e-150);
  const S tinier = is_float<S> ? S(1e-15) : static_cast<S>(1e-150);
  for (int axis = 0; axis < kDof; ++axis) {
    ServoConfig<S, kDof> config = make_config<S>();
    config.encoder[static_cast<std::size_t>(axis)] = {tiny, tinier, S(0), S(1)};
    REQUIRE(config.encoder[static_cast<std::size_t>(axis)].valid());
    auto rig = still_rig<S>(config);
    rig->encoder.overridden[static_cast<std::size_t>(axis)] = true;  // count 0 -> angle 0
    check_fault(*rig, [&](Rig<S>& r) { r.encoder.override_counts[static_cast<std::size_t>(axis)] = INT32_MAX; },
                Status(StatusCode::non_finite_input, axis));
  }
  for (int axis = 0; axis < kDof; ++axis) {
    auto rig = still_rig<S>(make_config<S>());
    check_fault(*rig, [&](Rig<S>& r) { r.gravity.nan_axis = axis; }, Status(StatusCode::non_finite_input, axis));
  }
  auto rig = still_rig<S>(make_config<S>());
  check_fault(*rig, [](Rig<S>& r) { r.gravity.fail = Status(StatusCode::out_of_range, 4); },
              Status(StatusCode::out_of_range, 4));
  // Without compensation the gravity model is not consulted, so it cannot fail.
  ServoConfig<S, kDof> off = make_config<S>();
  off.gravity_compensation = false;
  auto quiet = still_rig<S>(off);
  quiet->gravity.nan_axis = 1;
  REQUIRE(quiet->servo.start_pass(quiet->reference, quiet->drive).ok());
  for (int n = 0; n < 20; ++n) CHECK(quiet->step().ok());
}

TEST_CASE_TEMPLATE("servo faults: following error beyond its limit, at the predicted tick", S, float, double) {
  const double v = 0.5;  // rad/s on a jammed joint: e = v n T exactly (linear reference)
  const int n0 = 40;
  const double limit = v * (n0 + 0.5) * kTick;  // between ticks 40 and 41
  for (int axis = 0; axis < kDof; ++axis) {
    CAPTURE(axis);
    ServoConfig<S, kDof> config = make_config<S>();
    config.following_error_limit = V<S>::Constant(static_cast<S>(limit));
    auto rig = make_rig<S>(config);
    rig->plant.axes[static_cast<std::size_t>(axis)].jammed = true;
    fill_reference(*rig, 101, [&](int k, int i) { return i == axis ? v * k * kTps * kTick : 0.0; });
    REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
    for (int n = 0; n <= n0; ++n) REQUIRE(rig->step().ok());
    const int commands = rig->drive.commands;
    CHECK(rig->step() == Status(StatusCode::out_of_range, axis));
    CHECK_FALSE(rig->drive.enabled());
    CHECK(rig->drive.commands == commands);
    CHECK_FALSE(rig->servo.report().valid);
    CHECK(rig->servo.report().ticks_run == n0 + 1);
    CHECK(static_cast<double>(rig->servo.report().max_following_error[axis]) > limit);
    CHECK(rig->step() == Status(StatusCode::pass_aborted, axis));
  }
}

TEST_CASE_TEMPLATE("servo: torque saturation is clamped and counted per axis", S, float, double) {
  SUBCASE("jammed joints saturate every tick, with the sign of the error") {
    auto rig = make_rig<S>(make_config<S>());
    rig->drive.limit = V<S>::Constant(S(100));
    rig->plant.axes[1].jammed = true;
    rig->plant.axes[4].jammed = true;
    // kp * 0.05 = 790 N m > 100 N m.
    fill_reference(*rig, 41, [](int, int i) { return i == 1 ? 0.05 : (i == 4 ? -0.05 : 0.0); });
    REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
    Recorder<S> rec;
    for (std::int32_t n = 0; n < rig->reference.pass_ticks(); ++n) REQUIRE(rig->step(rec).ok());
    const PassReport<S, kDof>& report = rig->servo.report();
    CHECK(report.valid);
    CHECK(report.saturated_ticks[1] == report.ticks_run);
    CHECK(report.saturated_ticks[4] == report.ticks_run);
    for (const int i : {0, 2, 3, 5}) CHECK(report.saturated_ticks[static_cast<std::size_t>(i)] == 0);
    for (const auto& t : rec.ticks) {
      CHECK(t.tau_command[1] == S(100));
      CHECK(t.tau_command[4] == S(-100));
      CHECK(t.tau[1] > S(100));
    }
    rig->servo.stop(rig->drive);
    CHECK(rig->servo.report().valid);  // stopping after a complete pass keeps it valid
    CHECK_FALSE(rig->drive.enabled());
  }
  SUBCASE("a large step saturates for the predicted time") {
    // Axis 2 without friction: under +L the joint is the parabola x = L t^2 / (2 J),
    // and the backward difference reads L (t - T/2) / J. The PD demand
    // kp (r - x) + kd (0 - v) drops to L at the first tick n with
    // kp (r - L (nT)^2 / 2) - kd L (nT - T/2) <= L (hand-derived; J = 1).
    const int axis = 2;
    const double r = 0.05, L = 100.0;
    ServoConfig<S, kDof> config = make_config<S>(0.0);
    auto rig = make_rig<S>(config);
    rig->drive.limit = V<S>::Constant(static_cast<S>(L));
    rig->plant.axes[axis].b = 0.0;
    fill_reference(*rig, 101, [&](int, int i) { return i == axis ? r : 0.0; });
    REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
    const double kp = kWn * kWn, kd = 2.0 * kZeta * kWn;
    int predicted = 1;
    for (;; ++predicted) {
      const double t = predicted * kTick;
      if (kp * (r - 0.5 * L * t * t) - kd * L * (t - 0.5 * kTick) <= L) break;
    }
    Recorder<S> rec;
    for (std::int32_t n = 0; n < rig->reference.pass_ticks(); ++n) REQUIRE(rig->step(rec).ok());
    int first_free = -1, counted = 0;
    for (std::size_t n = 0; n < rec.ticks.size(); ++n) {
      const bool saturated = std::abs(rec.ticks[n].tau[axis]) > S(L);
      if (saturated) ++counted;
      if (!saturated && first_free < 0) first_free = static_cast<int>(n);
      CHECK(std::abs(rec.ticks[n].tau_command[axis]) <= S(L));
    }
    MESSAGE("saturated from tick 0 to ", first_free, " (predicted ", predicted, "), ",
            rig->servo.report().saturated_ticks[axis], " saturated ticks in all");
    // One tick of slack for the encoder quantization near the threshold.
    CHECK(std::abs(first_free - predicted) <= 1);
    CHECK(rig->servo.report().saturated_ticks[axis] == counted);
    CHECK(counted >= first_free);
  }
}

TEST_CASE_TEMPLATE("servo: configure and start_pass refuse what they cannot run", S, float, double) {
  using Config = ServoConfig<S, kDof>;
  auto rig = std::make_unique<Rig<S>>();
  fill_reference(*rig, 11, [](int, int) { return 0.0; });
  // Not configured.
  CHECK(rig->servo.state() == ServoState::unconfigured);
  CHECK(rig->servo.start_pass(rig->reference, rig->drive) == Status(StatusCode::servo_not_ready));
  CHECK(rig->step() == Status(StatusCode::servo_not_ready));
  CHECK(rig->drive.enables == 0);
  // Invalid configs name the axis where there is one.
  Config c = make_config<S>();
  CHECK(rig->servo.configure(Config{}) == Status(StatusCode::invalid_argument, 0));  // following limit 0
  c.kp[3] = S(-1);
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument, 3));
  c = make_config<S>();
  c.kd[5] = std::numeric_limits<S>::quiet_NaN();
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument, 5));
  c = make_config<S>();
  c.following_error_limit[2] = std::numeric_limits<S>::quiet_NaN();
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument, 2));
  c = make_config<S>();
  c.encoder[1].direction = S(0);
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument, 1));
  c = make_config<S>();
  c.tick_period = S(0);
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument));
  c = make_config<S>();
  c.ticks_per_sample = 0;
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument));
  c = make_config<S>();
  c.velocity_filter_hz = S(-1);
  CHECK(rig->servo.configure(c) == Status(StatusCode::invalid_argument));
  CHECK(rig->servo.state() == ServoState::unconfigured);
  REQUIRE(rig->servo.configure(make_config<S>()).ok());
  CHECK(rig->servo.state() == ServoState::idle);
  CHECK(rig->step() == Status(StatusCode::servo_not_ready));

  // No reference (empty, or a single sample).
  JointReference<S, kDof, 4> empty;
  CHECK(rig->servo.start_pass(empty, rig->drive) == Status(StatusCode::servo_not_ready));
  REQUIRE(empty.reset(kTps, static_cast<S>(kTick)).ok());
  REQUIRE(empty.push_back(V<S>::Zero()).ok());
  CHECK(rig->servo.start_pass(empty, rig->drive) == Status(StatusCode::servo_not_ready));
  // A grid that is not the config's.
  JointReference<S, kDof, 4> other;
  REQUIRE(other.reset(kTps + 1, static_cast<S>(kTick)).ok());
  REQUIRE(other.push_back(V<S>::Zero()).ok());
  REQUIRE(other.push_back(V<S>::Zero()).ok());
  CHECK(rig->servo.start_pass(other, rig->drive) == Status(StatusCode::invalid_argument));
  REQUIRE(other.reset(kTps, static_cast<S>(2 * kTick)).ok());
  REQUIRE(other.push_back(V<S>::Zero()).ok());
  REQUIRE(other.push_back(V<S>::Zero()).ok());
  CHECK(rig->servo.start_pass(other, rig->drive) == Status(StatusCode::invalid_argument));
  // More samples than the log holds.
  {
    auto big = std::make_unique<JointReference<S, kDof, kLog + 1>>();
    REQUIRE(big->reset(kTps, static_cast<S>(kTick)).ok());
    for (int k = 0; k <= kLog; ++k) REQUIRE(big->push_back(V<S>::Zero()).ok());
    CHECK(rig->servo.start_pass(*big, rig->drive) == Status(StatusCode::capacity_exceeded, kLog));
  }
  // Torque limits that are not finite and positive.
  rig->drive.limit[4] = S(0);
  CHECK(rig->servo.start_pass(rig->reference, rig->drive) == Status(StatusCode::invalid_argument, 4));
  rig->drive.limit[4] = std::numeric_limits<S>::infinity();
  CHECK(rig->servo.start_pass(rig->reference, rig->drive) == Status(StatusCode::invalid_argument, 4));
  rig->drive.limit[4] = S(50);
  // A drive that refuses to enable: its status, drives disabled again.
  rig->drive.refuse = Status(StatusCode::drive_fault, 3);
  CHECK(rig->servo.start_pass(rig->reference, rig->drive) == Status(StatusCode::drive_fault, 3));
  CHECK_FALSE(rig->drive.enabled());
  CHECK(rig->servo.state() == ServoState::idle);
  CHECK(rig->drive.enables == 1);  // nothing before was even tried
  rig->drive.refuse = Status::success();
  // A pass runs; a second start_pass or configure is refused while it does.
  REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
  CHECK(rig->drive.enabled());
  CHECK(rig->step().ok());
  CHECK(rig->servo.start_pass(rig->reference, rig->drive) == Status(StatusCode::invalid_argument));
  CHECK(rig->servo.configure(make_config<S>()) == Status(StatusCode::invalid_argument));
  CHECK(rig->servo.state() == ServoState::running);
  // stop() mid-pass: drives off, the pass invalid and marked aborted.
  rig->servo.stop(rig->drive);
  CHECK_FALSE(rig->drive.enabled());
  CHECK_FALSE(rig->servo.report().valid);
  CHECK(rig->servo.report().fault == Status(StatusCode::pass_aborted));
  CHECK(rig->servo.state() == ServoState::idle);
}

TEST_CASE_TEMPLATE("servo: the tick source check", S, float, double) {
  struct Ticks {
    double p;
    std::uint32_t ticks() const { return 0; }
    double period() const { return p; }
  };
  auto rig = make_rig<S>(make_config<S>());
  CHECK(rig->servo.check_tick_source(Ticks{kTick}).ok());
  CHECK(rig->servo.check_tick_source(Ticks{1e-3}) == Status(StatusCode::invalid_argument));
}

// ----------------------------------------------------------------------------------------
namespace {

using contour::test::NoHeapRegion;

template <typename S>
struct CountingHook {
  int calls = 0;
  S sum = S(0);
  void operator()(const ServoTickData<S, kDof>& t) {
    ++calls;
    sum += t.tau_command.sum();
  }
};

}  // namespace

TEST_CASE_TEMPLATE("servo: start_pass, tick, faults and the reference allocate nothing", S, float, double) {
  auto rig = make_rig<S>(make_config<S>(0.5, 1000.0));
  CountingHook<S> hook;
  Status s_reset, s_push, s_set, s_start, s_run, s_fault, s_abort, s_restart, s_hold, s_config;
  int completed = 0;
  alloc::Counts c;
  {
    NoHeapRegion region;
    s_reset = rig->reference.reset(kTps, static_cast<S>(kTick));
    s_push = Status::success();
    for (int k = 0; k < 101 && s_push.ok(); ++k) {
      V<S> q = V<S>::Constant(static_cast<S>(0.001 * k));
      s_push = rig->reference.push_back(q);
    }
    s_set = rig->reference.set(50, V<S>::Constant(S(0.05)));
    s_config = rig->servo.configure(make_config<S>(0.5, 1000.0));
    s_start = rig->servo.start_pass(rig->reference, rig->drive);
    s_run = Status::success();
    for (std::int32_t n = 0; n < rig->reference.pass_ticks() && s_run.ok(); ++n) s_run = rig->step(hook);
    completed = rig->servo.pass_complete() ? 1 : 0;
    s_hold = rig->step(hook);
    rig->servo.stop(rig->drive);
    s_restart = rig->servo.start_pass(rig->reference, rig->drive);
    for (int n = 0; n < 7; ++n) (void)rig->step(hook).ok();
    rig->encoder.status[3] = AxisStatus::comm_error;
    s_fault = rig->step(hook);
    s_abort = rig->step(hook);
    c = region.counts();
  }
  CHECK(c.allocations == 0);
  CHECK(c.releases == 0);
  CHECK(s_reset.ok());
  CHECK(s_push.ok());
  CHECK(s_set.ok());
  CHECK(s_config.ok());
  CHECK(s_start.ok());
  CHECK(s_run.ok());
  CHECK(completed == 1);
  CHECK(s_hold.ok());
  CHECK(s_restart.ok());
  CHECK(s_fault == Status(StatusCode::encoder_comm_error, 3));
  CHECK(s_abort == Status(StatusCode::pass_aborted, 3));
  CHECK(hook.calls == rig->reference.pass_ticks() + 1 + 7 + 1);
  CHECK(std::isfinite(hook.sum));
}

// --- The compact log (LogFormat::compact, compact_log.hpp) ------------------------------
// Two identical rigs run the same pass (a deterministic plant, the log does not feed
// back), one logging q, one logging q - q_d[k] as 16-bit codes. Decoded against the
// reference, every code must give the dense log's q to half an lsb (the rounding of the
// code) plus the rounding of one multiply-add in S.
TEST_CASE_TEMPLATE("servo: the compact log decodes to the dense log within half a code", S, float, double) {
  using contour::LogFormat;
  ServoConfig<S, kDof> config = make_config<S>();
  config.following_error_limit = V<S>::Constant(S(0.02));
  auto dense = make_rig<S>(config);
  auto compact = make_rig<S, LogFormat::compact>(config);
  const auto f = [](int k, int i) { return 0.3 * std::sin(2 * kPi * 1.5 * k * 1e-3 + 0.4 * i) + 0.1 * i; };
  const int samples = 800;
  fill_reference(*dense, samples, f);
  fill_reference(*compact, samples, f);
  // Start at the first sample, at rest.
  for (int i = 0; i < kDof; ++i) {
    dense->plant.axes[static_cast<std::size_t>(i)].x = f(0, i);
    compact->plant.axes[static_cast<std::size_t>(i)].x = f(0, i);
  }
  REQUIRE(dense->servo.start_pass(dense->reference, dense->drive).ok());
  REQUIRE(compact->servo.start_pass(compact->reference, compact->drive).ok());
  const std::int32_t ticks = dense->reference.pass_ticks();
  for (std::int32_t t = 0; t < ticks; ++t) {
    REQUIRE(dense->step().ok());
    REQUIRE(compact->step().ok());
  }
  REQUIRE(dense->servo.log_size() == samples);
  REQUIRE(compact->servo.log_size() == samples);
  const V<S> lsb = compact->servo.log_lsb();
  for (int i = 0; i < kDof; ++i) CHECK(lsb[i] == config.following_error_limit[i] / S(contour::code_limit));
  const contour::CompactPassLog<S, kDof> log = compact->servo.compact_log();
  REQUIRE(log.size == samples);
  double worst = 0, worst_code = 0;
  for (std::int32_t k = 0; k < samples; ++k) {
    const V<S> decoded = compact->reference.sample(k) + contour::decode16<S, kDof>(log.codes[k], lsb);
    const V<S>& q = dense->servo.log()[k];
    for (int i = 0; i < kDof; ++i) {
      const double tol = 0.5 * double(lsb[i]) * (1 + 1e-6) + 4 * double(eps<S>) * (std::abs(double(q[i])) + 1);
      const double d = std::abs(double(decoded[i]) - double(q[i]));
      worst = std::max(worst, d / double(lsb[i]));
      worst_code = std::max(worst_code, std::abs(double(log.codes[k][static_cast<std::size_t>(i)])));
      if (d > tol) {
        FAIL_CHECK("sample ", k, " axis ", i, ": decoded ", double(decoded[i]), " dense ", double(q[i]));
      }
    }
  }
  MESSAGE("compact log: worst |decoded - dense| ", worst, " lsb; largest |code| ", worst_code, " (lsb ",
          double(lsb[0]), " rad)");
  // The pass moved off the reference by many codes (the check above is not vacuous).
  CHECK(worst_code > 100);
  CHECK(worst_code <= contour::code_limit);
}

TEST_CASE_TEMPLATE("servo: the compact log needs a finite following-error limit (its code range)", S, float, double) {
  using contour::LogFormat;
  ServoConfig<S, kDof> config = make_config<S>();
  config.following_error_limit[3] = std::numeric_limits<S>::infinity();
  TestGravity<S> gravity;
  Servo<S, kDof, kLog, TestGravity<S>, LogFormat::compact> compact(gravity);
  const Status s = compact.configure(config);
  CHECK(s.code() == StatusCode::invalid_argument);
  CHECK(s.index() == 3);
  CHECK(compact.state() == contour::ServoState::unconfigured);
  Servo<S, kDof, kLog, TestGravity<S>> dense(gravity);
  CHECK(dense.configure(config).ok());  // +infinity switches the dense servo's check off
}

// check_config field by field: every per-axis field broken on every axis, one at a
// time, gives invalid_argument naming that axis; every scalar field gives it without an
// index (the contract written above check_config in servo.hpp). The expectation is the
// documented contract, not a run of the code: NaN, +inf and a negative value are each
// outside "finite and >= 0"; 0 is outside "> 0" for the following error limit.
TEST_CASE_TEMPLATE("servo: check_config names the axis of every bad per-axis field", S, float, double) {
  using Config = ServoConfig<S, kDof>;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const Config good = make_config<S>();
  REQUIRE(contour::check_config(good).ok());
  // Pointers to the per-axis vectors, with the bad values each one must refuse.
  struct Field {
    const char* name;
    V<S> Config::*member;
    bool zero_refused;  // > 0 required rather than >= 0
  };
  const Field fields[] = {{"kp", &Config::kp, false},
                          {"ki", &Config::ki, false},
                          {"kd", &Config::kd, false},
                          {"integrator_limit", &Config::integrator_limit, false},
                          {"stuck_encoder_torque", &Config::stuck_encoder_torque, false},
                          {"following_error_limit", &Config::following_error_limit, true}};
  for (const Field& f : fields) {
    for (int axis = 0; axis < kDof; ++axis) {
      for (const S bad : {nan, inf, -inf, S(-1), S(0)}) {
        Config c = good;
        (c.*(f.member))[axis] = bad;
        // +inf is allowed only where the field is a limit compared against (following
        // error: > 0 and not NaN, so +inf switches the check off).
        const bool refused = std::isnan(bad) || bad < S(0) || (bad == S(0) && f.zero_refused) ||
                             (std::isinf(bad) && f.member != &Config::following_error_limit);
        INFO(f.name << "[" << axis << "] = " << bad);
        CHECK(contour::check_config(c) ==
              (refused ? Status(StatusCode::invalid_argument, axis) : Status::success()));
      }
    }
  }
  // Encoder scales (EncoderScale::valid()).
  for (int axis = 0; axis < kDof; ++axis) {
    const std::size_t a = static_cast<std::size_t>(axis);
    for (int which = 0; which < 9; ++which) {
      Config c = good;
      auto& e = c.encoder[a];
      switch (which) {
        case 0: e.counts_per_motor_rev = nan; break;
        case 1: e.counts_per_motor_rev = S(0); break;
        case 2: e.counts_per_motor_rev = -e.counts_per_motor_rev; break;
        case 3: e.gear_ratio = inf; break;
        case 4: e.gear_ratio = S(0); break;
        case 5: e.offset = nan; break;
        case 6: e.direction = S(0.5); break;
        case 7: e.counts_per_motor_rev = std::numeric_limits<S>::max(); e.gear_ratio = std::numeric_limits<S>::max(); break;  // k underflows to 0
        default: e.offset = inf; break;
      }
      INFO("encoder[" << axis << "] case " << which);
      CHECK(contour::check_config(c) == Status(StatusCode::invalid_argument, axis));
    }
    Config c = good;
    c.encoder[a].direction = S(-1);  // a reversed encoder is valid
    CHECK(contour::check_config(c).ok());
  }
  // The scalars: no index.
  for (const S bad : {nan, inf, S(0), S(-1e-4)}) {
    Config c = good;
    c.tick_period = bad;
    INFO("tick_period = " << bad);
    CHECK(contour::check_config(c) == Status(StatusCode::invalid_argument));
  }
  for (const S bad : {nan, inf, S(-1)}) {
    Config c = good;
    c.velocity_filter_hz = bad;
    INFO("velocity_filter_hz = " << bad);
    CHECK(contour::check_config(c) == Status(StatusCode::invalid_argument));
  }
  Config c = good;
  c.stuck_encoder_ticks = -1;
  CHECK(contour::check_config(c) == Status(StatusCode::invalid_argument));
  c = good;
  c.ticks_per_sample = -3;
  CHECK(contour::check_config(c) == Status(StatusCode::invalid_argument));
}

// The compact log's one fault of its own (servo.hpp, step 9): a deviation exactly at the
// following-error limit passes the limit check (<=) but its code |e * (1 / lsb)|, with
// lsb = limit / code_limit, can round above code_limit. Such counts are found by brute
// force over the encoder counts of axis 2 (offset 0, direction +1), with the limit set to
// that very angle; the servo must then send the tick's command, fault with out_of_range
// naming axis 2, disable the drives and mark the pass invalid.
TEST_CASE_TEMPLATE("servo: a compact log code rounding past its range faults with the axis", S, float, double) {
  using contour::LogFormat;
  constexpr int axis = 2;
  const ServoConfig<S, kDof> base = make_config<S>();
  const hal::EncoderScale<S>& scale = base.encoder[static_cast<std::size_t>(axis)];
  REQUIRE(scale.offset == S(0));
  std::int32_t counts = 0;
  S limit = S(0);
  for (std::int32_t c = 1; c < 100000 && counts == 0; ++c) {
    const S q = scale.joint_radians(c);
    const S inv_lsb = S(1) / (q / S(contour::code_limit));
    if (!(std::abs(q * inv_lsb) <= S(contour::code_limit))) {
      counts = c;
      limit = q;
    }
  }
  REQUIRE_MESSAGE(counts != 0, "no count in 1..1e5 rounds past code_limit");
  MESSAGE("axis ", axis, ": counts ", counts, ", angle = limit ", limit, " rad");
  ServoConfig<S, kDof> config = base;
  config.following_error_limit[axis] = limit;
  auto rig = make_rig<S, LogFormat::compact>(config);
  fill_reference(*rig, 11, [](int, int) { return 0.0; });
  for (int i = 0; i < kDof; ++i) rig->encoder.overridden[static_cast<std::size_t>(i)] = true;
  // Every other axis at its zero angle (the count nearest to q = 0), axis 2 at the edge.
  for (int i = 0; i < kDof; ++i) {
    rig->encoder.override_counts[static_cast<std::size_t>(i)] = rig->encoder.scale[static_cast<std::size_t>(i)].counts(0.0);
  }
  rig->encoder.override_counts[axis] = counts;
  REQUIRE(rig->servo.start_pass(rig->reference, rig->drive).ok());
  const int commands = rig->drive.commands;
  CHECK(rig->step() == Status(StatusCode::out_of_range, axis));
  CHECK(rig->drive.commands == commands + 1);  // the command went out before the record
  CHECK_FALSE(rig->drive.enabled());
  CHECK(rig->servo.state() == ServoState::faulted);
  CHECK_FALSE(rig->servo.pass_complete());
  CHECK(rig->servo.fault() == Status(StatusCode::out_of_range, axis));
  // One count nearer zero, (counts - 1) / counts of the limit, is representable: the same
  // pass runs its first tick and logs it.
  auto near = make_rig<S, LogFormat::compact>(config);
  fill_reference(*near, 11, [](int, int) { return 0.0; });
  for (int i = 0; i < kDof; ++i) {
    near->encoder.overridden[static_cast<std::size_t>(i)] = true;
    near->encoder.override_counts[static_cast<std::size_t>(i)] = near->encoder.scale[static_cast<std::size_t>(i)].counts(0.0);
  }
  near->encoder.override_counts[axis] = counts - 1;
  REQUIRE(near->servo.start_pass(near->reference, near->drive).ok());
  CHECK(near->step().ok());
  CHECK(near->servo.log_size() == 1);
}
