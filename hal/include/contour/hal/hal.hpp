// The hardware seam of the servo runtime: encoders, joint drives and a tick source.
//
// The servo (lib/include/contour/servo.hpp) is a template over these types, so the
// same control code runs against the simulated plant on the host (sim_host/) and
// against real drives on a target, with no virtual call in the 5 kHz path. A type
// meets an interface when the expressions listed below compile with the stated
// result types; the detection traits at the end of this file check exactly that, for
// use in static_assert:
//
//     static_assert(hal::is_encoder_v<E>, "E must meet the encoder interface of hal.hpp");
//
// hal/README.md describes the same contract with the timing of one servo tick.
//
// Conventions shared by every interface:
//  * axis: 0 .. Dof-1, joint i of the robot (joint 1 is axis 0). Callers pass only
//    valid axes; an implementation may assert on others.
//  * joint side, robot convention: positions in rad and torques in N m are those of
//    the joint in the robot controller's convention (kinematics.hpp), after the gear
//    and the direction sign, never motor-side values.
//  * nothing here allocates, throws or blocks; every call returns in bounded time
//    (a few microseconds at most on a target: the whole tick has 200 us).
#pragma once

// Only contour::core (lib/core): Status for the drive's enable(), JointVector, pi_v.
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <cmath>
#include <cstdint>
#include <type_traits>
#include <utility>

namespace contour::hal {

// ---------------------------------------------------------------------------------
// Per-axis health, as an encoder or a drive reports it.
// ---------------------------------------------------------------------------------
enum class AxisStatus : std::uint8_t {
  ok = 0,      // fresh, valid data (encoder) / operational (drive)
  stale,       // encoder: no new position since the previous latch (the value is old)
  comm_error,  // the link to the device failed for this latch (CRC, timeout, lost frame)
  fault,       // the device reports an internal fault (encoder: signal/battery/
               // multi-turn error; drive: overcurrent, overtemperature, STO, ...)
};

constexpr const char* name(AxisStatus status) noexcept {
  switch (status) {
    case AxisStatus::ok: return "ok";
    case AxisStatus::stale: return "stale";
    case AxisStatus::comm_error: return "communication error";
    case AxisStatus::fault: return "fault";
  }
  return "unknown axis status";
}

// ---------------------------------------------------------------------------------
// Encoder counts to joint radians.
// ---------------------------------------------------------------------------------
// One axis: a motor-side encoder of counts_per_motor_rev counts per motor revolution,
// behind a gear of gear_ratio motor revolutions per joint revolution:
//
//     q = direction * 2 pi * counts / (counts_per_motor_rev * gear_ratio) + offset
//
// counts are the raw multi-turn count (signed, 32 bits); offset (rad) is the joint
// angle at count 0 (the calibration); direction is +1 or -1 (encoder sense against the
// robot's joint sense). Valid when counts_per_motor_rev > 0, gear_ratio > 0, direction
// is +1 or -1, offset finite and the factor rad/count finite and non-zero (valid()).
// In float the angle carries 24 bits: at 2^17 counts/rev through 100:1 (4.8e-7 rad a
// count) one count stays resolved (round trip counts(joint_radians(c)) == c) to about
// 0.5 rad from the offset, and the angle's rounding grows to a count near 2 rad. The
// servo therefore takes velocities from count differences, never from float angles.
template <typename S>
struct EncoderScale {
  S counts_per_motor_rev = S(1);
  S gear_ratio = S(1);
  S offset = S(0);     // rad
  S direction = S(1);  // +1 or -1

  // rad per count, with its sign.
  [[nodiscard]] S radians_per_count() const {
    return direction * (S(2) * pi_v<S>) / (counts_per_motor_rev * gear_ratio);
  }

  [[nodiscard]] bool valid() const {
    if (!std::isfinite(counts_per_motor_rev) || !std::isfinite(gear_ratio) || !std::isfinite(offset)) return false;
    if (!(counts_per_motor_rev > S(0)) || !(gear_ratio > S(0))) return false;
    if (direction != S(1) && direction != S(-1)) return false;
    const S k = radians_per_count();
    return std::isfinite(k) && k != S(0);
  }

  // Joint angle, rad, of a raw count (the formula above).
  [[nodiscard]] S joint_radians(std::int32_t counts) const {
    return direction * (S(2) * pi_v<S> * static_cast<S>(counts) / (counts_per_motor_rev * gear_ratio)) + offset;
  }

  // The inverse, rounded to the nearest count (halves away from zero), for simulated
  // encoders. Saturates at the int32 range (an infinite angle too, by its sign);
  // NaN gives 0.
  [[nodiscard]] std::int32_t counts(S joint_radians_value) const {
    const S c = std::round((joint_radians_value - offset) * direction * counts_per_motor_rev * gear_ratio /
                           (S(2) * pi_v<S>));
    if (!std::isfinite(c)) return c > S(0) ? INT32_MAX : (c < S(0) ? INT32_MIN : 0);
    if (c >= S(2147483647.0)) return INT32_MAX;
    if (c <= S(-2147483648.0)) return INT32_MIN;
    return static_cast<std::int32_t>(c);
  }
};

// ---------------------------------------------------------------------------------
// The interfaces. With `E& e; const E& ce; D& d; const D& cd; const T& ct;`
// `int axis; std::int32_t c; JointVector<S, Dof> tau;`:
//
// Encoder E (all axes of the arm behind one object):
//   e.latch();
//       Sample every axis at one instant (the servo calls it first in each tick), so
//       that all axes of a logged joint vector belong to the same time. Result unused.
//   AxisStatus st = ce.read(axis, c);
//       The raw multi-turn count of `axis` at the last latch, into c. c is written only
//       when st == ok; otherwise it is left untouched and st says why (stale: the
//       device gave no new value for this latch; comm_error; fault). Reading twice
//       without a latch gives the same value. Const: reading does not sample.
//
// Joint drive D (all axes; torque mode, joint side):
//   Status s = d.enable();
//       Power the stages and accept commands; ok, or a status naming the axis that
//       refused (drive_fault). Idempotent. Called by the servo when a pass starts.
//   d.disable();
//       Remove torque on every axis at once (the safe state; brakes are the drive's
//       business). Never fails, idempotent, callable in any state and from a fault path.
//   bool b = cd.enabled();
//       True when every axis is enabled and applies the commanded torque. A drive may
//       drop out on its own (safe torque off, e-stop): enabled() then reads false.
//   d.command(tau);
//       The joint torque, N m per axis, to apply from now until the next command
//       (zero-order hold over the tick). The drive clamps each axis to
//       +-torque_limit() itself as well. Result type void (a Status is tolerated: the
//       servo then checks it). Ignored while disabled.
//   AxisStatus st = cd.status(axis);
//       ok or fault (comm_error when the drive cannot be reached; stale is not used).
//   const JointVector<S, Dof>& lim = cd.torque_limit();
//       The symmetric torque limit of each axis, N m, > 0 and finite: |tau_i| <= lim_i.
//
// Tick source T:
//   std::uint32_t n = ct.ticks();
//       Ticks since start, incremented once per servo period; wraps modulo 2^32
//       (9.9 days at 5 kHz): compare with unsigned differences.
//   S p = ct.period();
//       The tick period, s (1/5000 on the Racer3 controller), constant.
// ---------------------------------------------------------------------------------

namespace detail {

template <typename...>
using void_t = void;

// The C++17 detection idiom (Library Fundamentals TS v2 std::experimental::is_detected).
struct nonesuch {
  nonesuch() = delete;
  ~nonesuch() = delete;
  nonesuch(const nonesuch&) = delete;
  void operator=(const nonesuch&) = delete;
};

template <typename Default, typename AlwaysVoid, template <typename...> class Op, typename... Args>
struct detector {
  using value_t = std::false_type;
  using type = Default;
};
template <typename Default, template <typename...> class Op, typename... Args>
struct detector<Default, void_t<Op<Args...>>, Op, Args...> {
  using value_t = std::true_type;
  using type = Op<Args...>;
};

}  // namespace detail

template <template <typename...> class Op, typename... Args>
using is_detected = typename detail::detector<detail::nonesuch, void, Op, Args...>::value_t;
template <template <typename...> class Op, typename... Args>
using detected_t = typename detail::detector<detail::nonesuch, void, Op, Args...>::type;
template <typename Expected, template <typename...> class Op, typename... Args>
using is_detected_exact = std::is_same<Expected, detected_t<Op, Args...>>;
template <typename To, template <typename...> class Op, typename... Args>
using is_detected_convertible = std::is_convertible<detected_t<Op, Args...>, To>;

namespace ops {

template <typename E> using latch = decltype(std::declval<E&>().latch());
template <typename E>
using read = decltype(std::declval<const E&>().read(std::declval<int>(), std::declval<std::int32_t&>()));

template <typename D> using enable = decltype(std::declval<D&>().enable());
template <typename D> using disable = decltype(std::declval<D&>().disable());
template <typename D> using enabled = decltype(std::declval<const D&>().enabled());
template <typename D, typename V> using command = decltype(std::declval<D&>().command(std::declval<const V&>()));
template <typename D> using drive_status = decltype(std::declval<const D&>().status(std::declval<int>()));
template <typename D> using torque_limit = decltype(std::declval<const D&>().torque_limit());

template <typename T> using ticks = decltype(std::declval<const T&>().ticks());
template <typename T> using period = decltype(std::declval<const T&>().period());

}  // namespace ops

// E meets the encoder interface.
template <typename E>
inline constexpr bool is_encoder_v =
    is_detected<ops::latch, E>::value && is_detected_exact<AxisStatus, ops::read, E>::value;

// D meets the joint-drive interface for Dof axes of scalar S.
template <typename D, typename S, int Dof>
inline constexpr bool is_joint_drive_v =
    is_detected_exact<Status, ops::enable, D>::value && is_detected<ops::disable, D>::value &&
    is_detected_convertible<bool, ops::enabled, D>::value &&
    is_detected<ops::command, D, JointVector<S, Dof>>::value &&
    is_detected_exact<AxisStatus, ops::drive_status, D>::value &&
    std::is_same<JointVector<S, Dof>, std::decay_t<detected_t<ops::torque_limit, D>>>::value;

// T meets the tick-source interface with a period of scalar S.
template <typename T, typename S>
inline constexpr bool is_tick_source_v =
    is_detected_exact<std::uint32_t, ops::ticks, T>::value && is_detected_convertible<S, ops::period, T>::value;

// ---------------------------------------------------------------------------------
// Archetypes: the smallest types that meet each interface, declared only (never
// defined, never to be used at run time). They are the interface written as code, and
// the static_asserts below keep the traits and this documentation in step.
// ---------------------------------------------------------------------------------
namespace archetype {

struct Encoder {
  void latch();
  [[nodiscard]] AxisStatus read(int axis, std::int32_t& counts) const;
};

template <typename S, int Dof>
struct JointDrive {
  [[nodiscard]] Status enable();
  void disable();
  [[nodiscard]] bool enabled() const;
  void command(const JointVector<S, Dof>& tau);
  [[nodiscard]] AxisStatus status(int axis) const;
  [[nodiscard]] const JointVector<S, Dof>& torque_limit() const;
};

template <typename S>
struct TickSource {
  [[nodiscard]] std::uint32_t ticks() const;
  [[nodiscard]] S period() const;
};

}  // namespace archetype

static_assert(is_encoder_v<archetype::Encoder>, "the encoder archetype meets the encoder interface");
static_assert(is_joint_drive_v<archetype::JointDrive<float, 6>, float, 6>, "the drive archetype meets its interface");
static_assert(is_joint_drive_v<archetype::JointDrive<double, 6>, double, 6>, "the drive archetype meets its interface");
static_assert(!is_joint_drive_v<archetype::JointDrive<float, 6>, float, 5>, "a drive is for its own number of axes");
static_assert(is_tick_source_v<archetype::TickSource<float>, float>, "the tick archetype meets its interface");
static_assert(!is_encoder_v<int> && !is_joint_drive_v<int, float, 6> && !is_tick_source_v<int, float>,
              "a type without the members meets no interface");

}  // namespace contour::hal
