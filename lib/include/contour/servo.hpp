// The 5 kHz servo runtime: the paper's C1 feedback (Section IV-B), a joint PID with
// gravity compensation for the arm of eq. (1), M(q) q'' + C(q, q') q' + G(q) = u, run
// against the hardware seam of hal/include/contour/hal/hal.hpp.
//
// One tick (tick(encoders, drives)), in this order:
//  1. encoders.latch(), then read every axis; the first axis (in axis order) whose
//     status is not ok faults with encoder_stale / encoder_comm_error / encoder_fault.
//  2. every drive axis must report ok (else drive_fault, index = axis) and the drives
//     must still be enabled (else drive_disabled, no index).
//  3. q_i = EncoderScale_i.joint_radians(counts_i); non-finite -> non_finite_input, axis.
//  4. the reference q_d, qd_d at this tick, interpolated on the joint reference grid
//     (joint_reference.hpp: cubic Hermite, Catmull-Rom tangents); after the pass's
//     last tick the servo holds the last sample (qd_d = 0).
//  5. e = q_d - q; |e_i| > following_error_limit_i -> out_of_range, index = axis.
//  6. measured velocity: backward difference of positions, taken on the counts
//     (exact in integers, modulo 2^32) then scaled, w_i = dcounts_i * rad/count / T,
//     then optionally a first-order low-pass 1 / (s / (2 pi f_c) + 1) discretized by
//     backward Euler: v += alpha (w - v), alpha = T / (T + 1 / (2 pi f_c)). On the
//     first tick of a pass the velocity is 0 (no earlier sample).
//  7. PID with the derivative on the error, taken with the reference velocity:
//         u_I <- clamp(u_I + ki T e, -integrator_limit, +integrator_limit)
//         tau = kp e + kd (qd_d - v) + u_I + G(q)
//     (rectangle rule including the current error; the clamp is the anti-windup;
//     G(q) at the measured q when gravity_compensation is on). A non-ok Status from
//     the gravity model is returned as is; a non-finite tau -> non_finite_input, axis.
//  8. tau_cmd = clamp(tau, -lim, +lim) with lim = drives.torque_limit(); each axis
//     clamped counts one saturated tick; the stuck-encoder watchdog (counts unchanged
//     for stuck_encoder_ticks ticks while |tau_cmd - G| >= stuck_encoder_torque ->
//     encoder_stale, axis); drives.command(tau_cmd).
//  9. at the grid instants of a pass (every ticks_per_sample ticks, tick 0 and the
//     last tick included) the measured q is appended to the log (what the learning
//     step reads); the per-tick hook, if any, sees the tick's data. The log holds q
//     itself (LogFormat::dense) or, in 12 bytes a sample for six axes, its deviation
//     q - q_d[k] from the reference sample of that instant as 16-bit codes
//     (LogFormat::compact, compact_log.hpp; lsb_i = following_error_limit_i /
//     code_limit, so the limit must then be finite). A code out of range (only
//     possible a rounding beyond the limit) faults with out_of_range, index = axis,
//     after the tick's command.
// A fault disables the drives in the tick that found it (no command is sent then),
// returns the status naming the axis, and marks the pass invalid; every later tick
// disables the drives again and returns pass_aborted (index = the axis of the fault)
// until start_pass() or stop().
//
// Nothing allocates; no virtual calls; a tick does no work proportional to the
// reference (a segment's polynomial is formed once when the tick enters it).
#pragma once

#include "contour/compact_log.hpp"
#include "contour/hal/hal.hpp"
#include "contour/joint_reference.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

namespace contour {

// The status code of a fault the servo reports for an encoder axis that reads `status`
// (ok -> ok, stale -> encoder_stale, comm_error -> encoder_comm_error, fault and any
// value outside the enumeration -> encoder_fault): tick step 1.
constexpr StatusCode encoder_fault_code(hal::AxisStatus status) noexcept {
  switch (status) {
    case hal::AxisStatus::ok: return StatusCode::ok;
    case hal::AxisStatus::stale: return StatusCode::encoder_stale;
    case hal::AxisStatus::comm_error: return StatusCode::encoder_comm_error;
    case hal::AxisStatus::fault: return StatusCode::encoder_fault;
  }
  return StatusCode::encoder_fault;
}

// The same for a drive axis (tick step 2): every non-ok drive status is a drive_fault
// (a drive that cannot be talked to cannot be trusted to apply the torque either).
constexpr StatusCode drive_fault_code(hal::AxisStatus status) noexcept {
  return status == hal::AxisStatus::ok ? StatusCode::ok : StatusCode::drive_fault;
}

// The constant description of the servo (the "model"). Gains are per axis, joint side.
template <typename S, int Dof>
struct ServoConfig {
  JointVector<S, Dof> kp = JointVector<S, Dof>::Zero();  // N m / rad
  JointVector<S, Dof> ki = JointVector<S, Dof>::Zero();  // N m / (rad s)
  JointVector<S, Dof> kd = JointVector<S, Dof>::Zero();  // N m s / rad
  // Bound on the integral term |u_I| = |ki int e dt|, N m (>= 0).
  JointVector<S, Dof> integrator_limit = JointVector<S, Dof>::Zero();
  // |q_d - q| beyond this is a fault, rad (> 0; +infinity switches the check off).
  // The default 0 is deliberately invalid: every application states its own limit.
  JointVector<S, Dof> following_error_limit = JointVector<S, Dof>::Zero();
  std::array<hal::EncoderScale<S>, Dof> encoder{};
  S tick_period = S(1) / S(5000);  // s
  std::int32_t ticks_per_sample = 1;  // ticks per joint reference grid interval
  S velocity_filter_hz = S(0);  // cut-off of the velocity low-pass, Hz; 0: unfiltered
  bool gravity_compensation = true;  // add G(q) of the gravity model
  // Stuck-encoder watchdog: an axis whose counts have not changed for
  // stuck_encoder_ticks consecutive ticks while its command less G(q) is at least
  // stuck_encoder_torque (N m: the axis's breakaway friction; more torque must move it)
  // is a frozen encoder
  // (encoder_stale, index = axis). A frozen reading is otherwise invisible: the error
  // stays constant, the integral winds up and the real joint runs away. 0 ticks: off.
  std::int32_t stuck_encoder_ticks = 0;
  JointVector<S, Dof> stuck_encoder_torque = JointVector<S, Dof>::Zero();
};

// invalid_argument unless the config makes sense, index = the axis for per-axis
// fields (gains, limits and encoder scales finite and >= 0, following_error_limit > 0,
// EncoderScale::valid()), no index for the scalars (tick_period finite > 0,
// ticks_per_sample >= 1, velocity_filter_hz finite >= 0).
template <typename S, int Dof>
[[nodiscard]] Status check_config(const ServoConfig<S, Dof>& c) {
  if (!std::isfinite(c.tick_period) || !(c.tick_period > S(0))) return Status(StatusCode::invalid_argument);
  if (c.ticks_per_sample < 1 || c.stuck_encoder_ticks < 0) return Status(StatusCode::invalid_argument);
  if (!std::isfinite(c.velocity_filter_hz) || !(c.velocity_filter_hz >= S(0))) {
    return Status(StatusCode::invalid_argument);
  }
  for (int i = 0; i < Dof; ++i) {
    const bool gains_ok = std::isfinite(c.kp[i]) && std::isfinite(c.ki[i]) && std::isfinite(c.kd[i]) &&
                          c.kp[i] >= S(0) && c.ki[i] >= S(0) && c.kd[i] >= S(0);
    const bool limits_ok = std::isfinite(c.integrator_limit[i]) && c.integrator_limit[i] >= S(0) &&
                           std::isfinite(c.stuck_encoder_torque[i]) && c.stuck_encoder_torque[i] >= S(0) &&
                           !std::isnan(c.following_error_limit[i]) && c.following_error_limit[i] > S(0);
    if (!gains_ok || !limits_ok || !c.encoder[static_cast<std::size_t>(i)].valid()) {
      return Status(StatusCode::invalid_argument, i);
    }
  }
  return Status::success();
}

// The summary of one pass, for the learning step and the logs.
template <typename S, int Dof>
struct PassReport {
  std::int32_t ticks_planned = 0;   // the reference's pass_ticks()
  std::int32_t ticks_run = 0;       // ticks that ended with a torque command
  std::int32_t samples_logged = 0;  // = log_size()
  std::array<std::int32_t, Dof> saturated_ticks{};  // ticks with |tau_i| > lim_i, per axis
  // max |q_d - q| over the pass, rad (the faulting tick's value included).
  JointVector<S, Dof> max_following_error = JointVector<S, Dof>::Zero();
  Status fault{};      // the fault that ended the pass, ok if none
  bool valid = false;  // every tick of the pass ran without a fault
};

// Everything one tick computed; the per-tick hook receives it (a host simulation
// records every 5 kHz tick through it).
template <typename S, int Dof>
struct ServoTickData {
  std::int32_t tick = -1;  // ticks since start_pass() (continues while holding)
  bool in_pass = false;    // false while holding after the pass
  bool logged = false;     // this tick appended q to the log
  std::array<std::int32_t, Dof> counts{};
  JointVector<S, Dof> q = JointVector<S, Dof>::Zero();         // measured, rad
  JointVector<S, Dof> qd = JointVector<S, Dof>::Zero();        // measured (filtered), rad/s
  JointSetpoint<S, Dof> reference{};                           // q_d, qd_d, qdd_d
  JointVector<S, Dof> error = JointVector<S, Dof>::Zero();     // q_d - q, rad
  JointVector<S, Dof> integral = JointVector<S, Dof>::Zero();  // u_I, N m
  JointVector<S, Dof> gravity = JointVector<S, Dof>::Zero();   // G(q) added, N m
  JointVector<S, Dof> tau = JointVector<S, Dof>::Zero();       // before the clamp, N m
  JointVector<S, Dof> tau_command = JointVector<S, Dof>::Zero();  // sent (0 on a fault), N m
  Status status{};
};

// A hook that does nothing (the default of tick()).
struct NoTickHook {
  template <typename T>
  void operator()(const T&) const noexcept {}
};

// A gravity model for arms without gravity load, or for tests.
struct NoGravity {
  template <typename S, int Dof>
  [[nodiscard]] Status gravity_torque(const JointVector<S, Dof>&, JointVector<S, Dof>& tau) const {
    tau.setZero();
    return Status::success();
  }
};

namespace detail {
template <typename G, typename V>
using gravity_torque_op = decltype(std::declval<G&>().gravity_torque(std::declval<const V&>(), std::declval<V&>()));
}  // namespace detail

// G has `Status gravity_torque(const JointVector<S, Dof>& q, JointVector<S, Dof>& tau)`:
// tau = G(q), N m, at the joint angles q (rad), in the robot convention.
template <typename G, typename S, int Dof>
inline constexpr bool is_gravity_model_v =
    std::is_same<Status, hal::detected_t<detail::gravity_torque_op, G, JointVector<S, Dof>>>::value;

enum class ServoState : std::uint8_t {
  unconfigured,  // configure() has not succeeded yet
  idle,          // configured, no pass (ticks return servo_not_ready)
  running,       // a pass is running
  holding,       // the pass is complete; the servo holds its last sample
  faulted,       // a fault stopped the servo; the drives are disabled
};

// What the servo's log keeps per grid sample (step 9 of the file comment).
enum class LogFormat : std::uint8_t {
  dense,    // the measured joint vector (Dof scalars)
  compact,  // q - q_d[k] as Dof 16-bit codes (compact_log.hpp)
};

// The servo of one arm: Gravity is held by reference (it may own a model and a
// workspace) and must outlive the servo; the reference given to start_pass() must
// outlive the pass and stay unchanged during it. The measured joint vector at each
// grid instant is kept in a log of LogCapacity samples (the reference of a pass may
// have at most that many samples), in the given format.
template <typename S, int Dof, std::int32_t LogCapacity, typename Gravity, LogFormat Format = LogFormat::dense>
class Servo {
  static_assert(Dof >= 1, "a servo needs at least one axis");
  static_assert(LogCapacity >= 2, "the log holds at least two samples");
  static_assert(is_gravity_model_v<Gravity, S, Dof>,
                "Gravity needs Status gravity_torque(const JointVector<S, Dof>&, JointVector<S, Dof>&)");

 public:
  using Vector = JointVector<S, Dof>;
  using Config = ServoConfig<S, Dof>;
  using Report = PassReport<S, Dof>;
  using TickData = ServoTickData<S, Dof>;
  using ReferenceView = JointReferenceView<S, Dof>;
  static constexpr std::int32_t log_capacity = LogCapacity;
  static constexpr LogFormat log_format = Format;
  // One log sample: the joint vector, or its codes.
  using LogSample = std::conditional_t<Format == LogFormat::dense, Vector, Code16<Dof>>;

  explicit Servo(Gravity& gravity) : gravity_(&gravity) {}
  Servo(const Servo&) = delete;
  Servo& operator=(const Servo&) = delete;
  ~Servo() = default;

  // Take a config (check_config(); with the compact log also a finite
  // following_error_limit, else invalid_argument with the axis); not while a pass runs
  // or holds (invalid_argument). On error the servo keeps its previous config and
  // state. A faulted servo stays faulted (only start_pass() or stop() leave that state).
  [[nodiscard]] Status configure(const Config& config) {
    if (state_ == ServoState::running || state_ == ServoState::holding) return Status(StatusCode::invalid_argument);
    CONTOUR_TRY(check_config(config));
    if constexpr (Format == LogFormat::compact) {
      for (int i = 0; i < Dof; ++i) {
        if (!std::isfinite(config.following_error_limit[i])) return Status(StatusCode::invalid_argument, i);
      }
      log_lsb_ = config.following_error_limit / S(code_limit);
      log_inv_lsb_ = log_lsb_.cwiseInverse();
    }
    config_ = config;
    for (int i = 0; i < Dof; ++i) radians_per_count_[i] = config.encoder[static_cast<std::size_t>(i)].radians_per_count();
    inv_tick_period_ = S(1) / config.tick_period;
    inv_ticks_per_sample_ = S(1) / S(config.ticks_per_sample);
    inv_dt_ = S(1) / (S(config.ticks_per_sample) * config.tick_period);
    filter_alpha_ = S(1);
    if (config.velocity_filter_hz > S(0)) {
      const S time_constant = S(1) / (S(2) * pi_v<S> * config.velocity_filter_hz);
      filter_alpha_ = config.tick_period / (config.tick_period + time_constant);
    }
    if (state_ == ServoState::unconfigured) state_ = ServoState::idle;
    return Status::success();
  }

  // invalid_argument unless the tick source's period is the configured one (to 1e-6
  // relative): a check for start-up code, the tick itself does not read the source.
  template <typename T>
  [[nodiscard]] Status check_tick_source(const T& source) const {
    static_assert(hal::is_tick_source_v<T, S>, "T must meet the tick source interface of hal.hpp");
    const S period = static_cast<S>(source.period());
    if (!(std::abs(period - config_.tick_period) <= S(1e-6) * config_.tick_period)) {
      return Status(StatusCode::invalid_argument);
    }
    return Status::success();
  }

  // Start a pass through `reference`: checks, then enables the drives. Errors, with
  // nothing changed: servo_not_ready (not configured, or fewer than two samples);
  // invalid_argument while a pass runs (stop() first), or when the
  // reference's ticks_per_sample or tick period differ from the config's;
  // capacity_exceeded (index = LogCapacity) when the reference has more samples than
  // the log holds; invalid_argument (index = axis) for a torque limit that is not
  // finite and > 0; the drives' own status if enable() fails (the drives are then
  // disabled again). Allowed while holding after a pass (the next pass starts from the
  // hold, drives enabled throughout: on hardware the arm stays held between passes
  // while the learning step runs) and after a fault (starting again is the operator's
  // call).
  // The first tick checks the following error like any other, so the arm must already
  // be within following_error_limit of the reference's first sample.
  template <typename D>
  [[nodiscard]] Status start_pass(const ReferenceView& reference, D& drives) {
    static_assert(hal::is_joint_drive_v<D, S, Dof>, "D must meet the joint drive interface of hal.hpp");
    if (state_ == ServoState::unconfigured) return Status(StatusCode::servo_not_ready);
    if (state_ == ServoState::running) return Status(StatusCode::invalid_argument);
    if (!reference.ready()) return Status(StatusCode::servo_not_ready);
    if (reference.ticks_per_sample() != config_.ticks_per_sample ||
        !(std::abs(reference.tick_period() - config_.tick_period) <= S(1e-6) * config_.tick_period)) {
      return Status(StatusCode::invalid_argument);
    }
    if (reference.size() > LogCapacity) return Status(StatusCode::capacity_exceeded, LogCapacity);
    const Vector& limit = drives.torque_limit();
    for (int i = 0; i < Dof; ++i) {
      if (!std::isfinite(limit[i]) || !(limit[i] > S(0))) return Status(StatusCode::invalid_argument, i);
    }
    const Status enabled = drives.enable();
    if (!enabled.ok()) {
      drives.disable();
      return enabled;
    }
    reference_ = &reference;
    pass_ticks_ = reference.pass_ticks();
    segment_index_ = 0;
    phase_ = 0;
    segment_ = reference.segment(0);
    hold_.q = reference.sample(reference.size() - 1);
    hold_.qd.setZero();
    hold_.qdd.setZero();
    has_previous_ = false;
    frozen_ticks_.fill(0);
    integral_.setZero();
    velocity_.setZero();
    log_size_ = 0;
    report_ = Report{};
    report_.ticks_planned = pass_ticks_;
    fault_ = Status::success();
    data_ = TickData{};
    state_ = ServoState::running;
    return Status::success();
  }

  // One servo period (file comment). Returns ok, the fault found in this tick,
  // pass_aborted after a fault, or servo_not_ready when no pass was started.
  template <typename E, typename D>
  [[nodiscard]] Status tick(E& encoders, D& drives) {
    return tick(encoders, drives, NoTickHook{});
  }

  // The same, calling hook(const ServoTickData<S, Dof>&) at the end of every tick that
  // ran (faulting ticks included; not for pass_aborted / servo_not_ready).
  template <typename E, typename D, typename Hook>
  [[nodiscard]] Status tick(E& encoders, D& drives, Hook&& hook) {
    static_assert(hal::is_encoder_v<E>, "E must meet the encoder interface of hal.hpp");
    static_assert(hal::is_joint_drive_v<D, S, Dof>, "D must meet the joint drive interface of hal.hpp");
    static_assert(std::is_invocable<Hook&, const TickData&>::value, "hook(const ServoTickData<S, Dof>&)");
    if (state_ == ServoState::faulted) {
      drives.disable();
      return Status(StatusCode::pass_aborted, fault_.index());
    }
    if (state_ != ServoState::running && state_ != ServoState::holding) return Status(StatusCode::servo_not_ready);
    const bool in_pass = state_ == ServoState::running;
    data_.tick += 1;
    data_.in_pass = in_pass;
    data_.logged = false;
    Status s = compute(encoders, drives, in_pass);
    const bool log_tick = in_pass && (phase_ == 0 || phase_ == config_.ticks_per_sample);
    if (s.ok() && log_tick) s = record();
    data_.status = s;
    if (!s.ok()) {
      drives.disable();
      data_.tau_command.setZero();
      fault_ = s;
      if (in_pass) {
        report_.fault = s;
        report_.valid = false;
      }
      state_ = ServoState::faulted;
      hook(static_cast<const TickData&>(data_));
      return s;
    }
    if (in_pass) {
      if (log_tick) {
        ++log_size_;
        report_.samples_logged = log_size_;
        data_.logged = true;
      }
      ++report_.ticks_run;
      advance();
    }
    hook(static_cast<const TickData&>(data_));
    return Status::success();
  }

  // Disable the drives and go idle; a running pass ends invalid with pass_aborted.
  template <typename D>
  void stop(D& drives) {
    static_assert(hal::is_joint_drive_v<D, S, Dof>, "D must meet the joint drive interface of hal.hpp");
    drives.disable();
    if (state_ == ServoState::running) {
      report_.fault = Status(StatusCode::pass_aborted);
      report_.valid = false;
    }
    if (state_ != ServoState::unconfigured) state_ = ServoState::idle;
  }

  [[nodiscard]] ServoState state() const { return state_; }
  // True once every tick of the last pass ran (the servo then holds the last sample).
  [[nodiscard]] bool pass_complete() const { return report_.valid; }
  // The fault that stopped the servo (ok if none since start_pass); it may come from
  // the hold after a complete pass, whose report then stays valid.
  [[nodiscard]] Status fault() const { return fault_; }
  [[nodiscard]] const Report& report() const { return report_; }
  // The measured q at the grid instants of the last pass: log()[k] at tick
  // k * ticks_per_sample, as many as the pass reached (the codes, for the compact log).
  [[nodiscard]] Span<const LogSample> log() const { return Span<const LogSample>(log_.data(), log_size_); }
  [[nodiscard]] std::int32_t log_size() const { return log_size_; }
  // The same samples, writable: the learning update may consume the log in place as its
  // work buffer (learning.hpp) instead of a copy. Valid until the next start_pass().
  [[nodiscard]] Span<LogSample> log_buffer() { return Span<LogSample>(log_.data(), log_size_); }
  // The compact log with its scale (LogFormat::compact only): codes[k] is
  // q[k] - reference.sample(k) of the pass's reference, in units of lsb.
  template <LogFormat F = Format, std::enable_if_t<F == LogFormat::compact, int> = 0>
  [[nodiscard]] CompactPassLog<S, Dof> compact_log() {
    CompactPassLog<S, Dof> out;
    out.codes = log_.data();
    out.size = log_size_;
    out.lsb = log_lsb_;
    return out;
  }
  // rad per code of the compact log (zero before configure()).
  [[nodiscard]] const Vector& log_lsb() const { return log_lsb_; }
  [[nodiscard]] const Config& config() const { return config_; }
  // What the last tick computed.
  [[nodiscard]] const TickData& last_tick() const { return data_; }

 private:
  // One tick's control, the steps of the file comment; the state is committed only for
  // a tick that ended with a command.
  template <typename E, typename D>
  [[nodiscard]] Status compute(E& encoders, D& drives, bool in_pass) {
    CONTOUR_TRY(read_axes(encoders, drives));        // steps 1-3
    CONTOUR_TRY(follow_reference(in_pass));          // steps 4-5
    measure_velocity();                              // step 6
    Vector integral;
    CONTOUR_TRY(feedback(integral));                 // step 7
    limit_torque(drives.torque_limit(), in_pass);    // step 8: the clamp,
    std::array<std::int32_t, Dof> frozen = frozen_ticks_;
    CONTOUR_TRY(watch_stuck_encoders(frozen));       // the watchdog,
    CONTOUR_TRY(send_command(drives));               // the command
    integral_ = integral;
    data_.integral = integral;
    previous_counts_ = data_.counts;
    frozen_ticks_ = frozen;
    has_previous_ = true;
    return Status::success();
  }

  // Steps 1-3: latch and read every encoder, every drive's status and enable, the joint
  // angles from the counts.
  template <typename E, typename D>
  [[nodiscard]] Status read_axes(E& encoders, D& drives) {
    TickData& t = data_;
    encoders.latch();
    for (int i = 0; i < Dof; ++i) {
      std::int32_t c = 0;
      const hal::AxisStatus st = encoders.read(i, c);
      if (st != hal::AxisStatus::ok) return Status(encoder_fault_code(st), i);
      t.counts[static_cast<std::size_t>(i)] = c;
    }
    for (int i = 0; i < Dof; ++i) {
      const hal::AxisStatus st = drives.status(i);
      if (st != hal::AxisStatus::ok) return Status(drive_fault_code(st), i);
    }
    if (!static_cast<bool>(drives.enabled())) return Status(StatusCode::drive_disabled);
    for (int i = 0; i < Dof; ++i) {
      const std::size_t a = static_cast<std::size_t>(i);
      t.q[i] = config_.encoder[a].joint_radians(t.counts[a]);
      if (!std::isfinite(t.q[i])) return Status(StatusCode::non_finite_input, i);
    }
    return Status::success();
  }

  // Steps 4-5: the reference at this tick (held outside a pass), the following error
  // and its limit.
  [[nodiscard]] Status follow_reference(bool in_pass) {
    TickData& t = data_;
    if (in_pass) {
      segment_.evaluate(S(phase_) * inv_ticks_per_sample_, inv_dt_, t.reference);
    } else {
      t.reference = hold_;
    }
    t.error = t.reference.q - t.q;
    for (int i = 0; i < Dof; ++i) {
      const S magnitude = std::abs(t.error[i]);
      if (in_pass && magnitude > report_.max_following_error[i]) report_.max_following_error[i] = magnitude;
      if (!(magnitude <= config_.following_error_limit[i])) return Status(StatusCode::out_of_range, i);
    }
    return Status::success();
  }

  // Step 6: the backward difference on the counts, exact in integers (modulo 2^32, so
  // a multi-turn wrap is a small step), one rounding when scaled; then the low-pass.
  void measure_velocity() {
    TickData& t = data_;
    for (int i = 0; i < Dof; ++i) {
      const std::size_t a = static_cast<std::size_t>(i);
      S raw = S(0);
      if (has_previous_) {
        const std::uint32_t du = static_cast<std::uint32_t>(t.counts[a]) - static_cast<std::uint32_t>(previous_counts_[a]);
        raw = static_cast<S>(static_cast<std::int32_t>(du)) * radians_per_count_[i] * inv_tick_period_;
      }
      velocity_[i] += filter_alpha_ * (raw - velocity_[i]);
    }
    t.qd = velocity_;
  }

  // Step 7: PID with the clamped integral (returned, committed with the tick) and G(q).
  [[nodiscard]] Status feedback(Vector& integral) {
    TickData& t = data_;
    integral = (integral_ + config_.ki.cwiseProduct(t.error) * config_.tick_period)
                   .cwiseMax(-config_.integrator_limit)
                   .cwiseMin(config_.integrator_limit);
    t.tau = config_.kp.cwiseProduct(t.error) + config_.kd.cwiseProduct(t.reference.qd - t.qd) + integral;
    if (config_.gravity_compensation) {
      CONTOUR_TRY(gravity_->gravity_torque(static_cast<const Vector&>(t.q), t.gravity));
      t.tau += t.gravity;
    } else {
      t.gravity.setZero();
    }
    for (int i = 0; i < Dof; ++i) {
      if (!std::isfinite(t.tau[i])) return Status(StatusCode::non_finite_input, i);
    }
    return Status::success();
  }

  // Step 8, the clamp to +-limit; a clamped axis counts a saturated tick in a pass.
  void limit_torque(const Vector& limit, bool in_pass) {
    TickData& t = data_;
    for (int i = 0; i < Dof; ++i) {
      const S lim = limit[i];
      S cmd = t.tau[i];
      if (cmd > lim) {
        cmd = lim;
      } else if (cmd < -lim) {
        cmd = -lim;
      } else {
        t.tau_command[i] = cmd;
        continue;
      }
      t.tau_command[i] = cmd;
      if (in_pass) ++report_.saturated_ticks[static_cast<std::size_t>(i)];
    }
  }

  // Step 8, the stuck-encoder watchdog (ServoConfig::stuck_encoder_ticks): `frozen`
  // counts the ticks each axis's counts have not moved while the feedback pushed.
  [[nodiscard]] Status watch_stuck_encoders(std::array<std::int32_t, Dof>& frozen) const {
    const TickData& t = data_;
    for (int i = 0; i < Dof; ++i) {
      const std::size_t a = static_cast<std::size_t>(i);
      // The feedback part of the command (what is left after gravity) accelerates the axis.
      const bool pushing =
          config_.stuck_encoder_ticks > 0 && std::abs(t.tau_command[i] - t.gravity[i]) >= config_.stuck_encoder_torque[i];
      frozen[a] = has_previous_ && pushing && t.counts[a] == previous_counts_[a] ? frozen[a] + 1 : 0;
      if (config_.stuck_encoder_ticks > 0 && frozen[a] >= config_.stuck_encoder_ticks) {
        return Status(StatusCode::encoder_stale, i);
      }
    }
    return Status::success();
  }

  // Step 8, the command; a drive whose command() returns a Status is checked.
  template <typename D>
  [[nodiscard]] Status send_command(D& drives) const {
    const Vector& command = data_.tau_command;
    using CommandResult = decltype(drives.command(command));
    if constexpr (std::is_same<CommandResult, Status>::value) {
      CONTOUR_TRY(drives.command(command));
    } else {
      drives.command(command);
    }
    return Status::success();
  }

  // Log sample log_size_ from this tick's measured q (the caller then counts it).
  [[nodiscard]] Status record() {
    const std::size_t k = static_cast<std::size_t>(log_size_);
    if constexpr (Format == LogFormat::dense) {
      log_[k] = data_.q;
    } else {
      const Vector deviation = data_.q - reference_->sample(log_size_);
      if (!encode16<S, Dof>(deviation, log_inv_lsb_, log_[k])) {
        int axis = 0;
        for (int i = 0; i < Dof; ++i) {
          if (!(std::abs(deviation[i] * log_inv_lsb_[i]) <= S(code_limit))) {
            axis = i;
            break;
          }
        }
        return Status(StatusCode::out_of_range, axis);
      }
    }
    return Status::success();
  }

  // To the next tick of the pass; completes it after its last tick.
  void advance() {
    if (report_.ticks_run == pass_ticks_) {
      report_.valid = true;
      state_ = ServoState::holding;
      return;
    }
    ++phase_;
    if (phase_ == config_.ticks_per_sample && segment_index_ + 1 < reference_->segments()) {
      ++segment_index_;
      phase_ = 0;
      segment_ = reference_->segment(segment_index_);
    }
  }

  Gravity* gravity_;
  Config config_{};
  ServoState state_ = ServoState::unconfigured;
  // Derived from the config by configure().
  Vector radians_per_count_ = Vector::Ones();
  S inv_tick_period_ = S(1);
  S inv_ticks_per_sample_ = S(1);
  S inv_dt_ = S(1);
  S filter_alpha_ = S(1);
  // The pass.
  const ReferenceView* reference_ = nullptr;
  std::int32_t pass_ticks_ = 0;
  std::int32_t segment_index_ = 0;
  std::int32_t phase_ = 0;  // ticks into the segment, 0 .. ticks_per_sample
  JointSegment<S, Dof> segment_{};
  JointSetpoint<S, Dof> hold_{};
  // Controller state.
  bool has_previous_ = false;
  std::array<std::int32_t, Dof> previous_counts_{};
  std::array<std::int32_t, Dof> frozen_ticks_{};  // stuck-encoder watchdog, per axis
  Vector velocity_ = Vector::Zero();
  Vector integral_ = Vector::Zero();
  // Outputs.
  TickData data_{};
  Report report_{};
  Status fault_{};
  std::array<LogSample, static_cast<std::size_t>(LogCapacity)> log_{};
  std::int32_t log_size_ = 0;
  Vector log_lsb_ = Vector::Zero();      // compact log: rad per code
  Vector log_inv_lsb_ = Vector::Zero();
};

}  // namespace contour
