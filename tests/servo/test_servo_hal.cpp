// The HAL contract (hal/include/contour/hal/hal.hpp): the detection traits accept the
// types that meet each interface and refuse those that miss or mistype a member
// (checked at compile time), the status names and codes, and the encoder scale
// against hand-computed counts and angles, in float and double.
#include "contour/hal/hal.hpp"
#include "contour/servo.hpp"

#include "support/random.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace hal = contour::hal;
using contour::JointVector;
using contour::Status;
using contour::StatusCode;
using hal::AxisStatus;

namespace {

// --- Encoders ---------------------------------------------------------------------
struct GoodEncoder {
  void latch() {}
  AxisStatus read(int, std::int32_t& c) const {
    c = 0;
    return AxisStatus::ok;
  }
};
struct EncoderLatchReturnsBool {  // the result of latch() is unused: still an encoder
  bool latch() { return true; }
  AxisStatus read(int, std::int32_t&) const { return AxisStatus::ok; }
};
struct EncoderWithoutLatch {
  AxisStatus read(int, std::int32_t&) const { return AxisStatus::ok; }
};
struct EncoderWithoutRead {
  void latch() {}
};
struct EncoderReadReturnsInt {
  void latch() {}
  int read(int, std::int32_t&) const { return 0; }
};
struct EncoderReadNotConst {  // reading must not need a mutable encoder
  void latch() {}
  AxisStatus read(int, std::int32_t&) { return AxisStatus::ok; }
};
struct EncoderReadsFloat {  // counts are int32, not an angle
  void latch() {}
  AxisStatus read(int, float&) const { return AxisStatus::ok; }
};

static_assert(hal::is_encoder_v<GoodEncoder>);
static_assert(hal::is_encoder_v<EncoderLatchReturnsBool>);
static_assert(!hal::is_encoder_v<EncoderWithoutLatch>);
static_assert(!hal::is_encoder_v<EncoderWithoutRead>);
static_assert(!hal::is_encoder_v<EncoderReadReturnsInt>);
static_assert(!hal::is_encoder_v<EncoderReadNotConst>);
static_assert(!hal::is_encoder_v<EncoderReadsFloat>);
static_assert(!hal::is_encoder_v<void>);

// --- Drives -----------------------------------------------------------------------
template <typename S, int Dof>
struct GoodDrive {
  JointVector<S, Dof> limit = JointVector<S, Dof>::Ones();
  Status enable() { return Status::success(); }
  void disable() {}
  bool enabled() const { return true; }
  void command(const JointVector<S, Dof>&) {}
  AxisStatus status(int) const { return AxisStatus::ok; }
  const JointVector<S, Dof>& torque_limit() const { return limit; }
};
template <typename S, int Dof>
struct DriveCommandReturnsStatus : GoodDrive<S, Dof> {  // tolerated; the servo checks it
  Status command(const JointVector<S, Dof>&) { return Status::success(); }
};
template <typename S, int Dof>
struct DriveWithoutTorqueLimit {
  Status enable() { return Status::success(); }
  void disable() {}
  bool enabled() const { return true; }
  void command(const JointVector<S, Dof>&) {}
  AxisStatus status(int) const { return AxisStatus::ok; }
};
template <typename S, int Dof>
struct DriveWithoutDisable {
  JointVector<S, Dof> limit;
  Status enable() { return Status::success(); }
  bool enabled() const { return true; }
  void command(const JointVector<S, Dof>&) {}
  AxisStatus status(int) const { return AxisStatus::ok; }
  const JointVector<S, Dof>& torque_limit() const { return limit; }
};
template <typename S, int Dof>
struct DriveEnableReturnsBool {
  JointVector<S, Dof> limit;
  bool enable() { return true; }
  void disable() {}
  bool enabled() const { return true; }
  void command(const JointVector<S, Dof>&) {}
  AxisStatus status(int) const { return AxisStatus::ok; }
  const JointVector<S, Dof>& torque_limit() const { return limit; }
};
template <typename S, int Dof>
struct DriveStatusReturnsInt {
  JointVector<S, Dof> limit;
  Status enable() { return Status::success(); }
  void disable() {}
  bool enabled() const { return true; }
  void command(const JointVector<S, Dof>&) {}
  int status(int) const { return 0; }
  const JointVector<S, Dof>& torque_limit() const { return limit; }
};
template <typename S, int Dof>
struct DriveWithoutCommand {
  JointVector<S, Dof> limit;
  Status enable() { return Status::success(); }
  void disable() {}
  bool enabled() const { return true; }
  AxisStatus status(int) const { return AxisStatus::ok; }
  const JointVector<S, Dof>& torque_limit() const { return limit; }
};

static_assert(hal::is_joint_drive_v<GoodDrive<float, 6>, float, 6>);
static_assert(hal::is_joint_drive_v<GoodDrive<double, 6>, double, 6>);
static_assert(hal::is_joint_drive_v<DriveCommandReturnsStatus<float, 6>, float, 6>);
static_assert(!hal::is_joint_drive_v<GoodDrive<float, 6>, double, 6>, "scalar mismatch");
static_assert(!hal::is_joint_drive_v<GoodDrive<float, 6>, float, 5>, "axis count mismatch");
static_assert(!hal::is_joint_drive_v<DriveWithoutTorqueLimit<float, 6>, float, 6>);
static_assert(!hal::is_joint_drive_v<DriveWithoutDisable<float, 6>, float, 6>);
static_assert(!hal::is_joint_drive_v<DriveEnableReturnsBool<float, 6>, float, 6>);
static_assert(!hal::is_joint_drive_v<DriveStatusReturnsInt<float, 6>, float, 6>);
static_assert(!hal::is_joint_drive_v<DriveWithoutCommand<float, 6>, float, 6>);

// --- Tick sources -----------------------------------------------------------------
struct GoodTicks {
  std::uint32_t ticks() const { return 0; }
  float period() const { return 2e-4f; }
};
struct TicksSigned {
  int ticks() const { return 0; }
  float period() const { return 2e-4f; }
};
struct TicksWithoutPeriod {
  std::uint32_t ticks() const { return 0; }
};

static_assert(hal::is_tick_source_v<GoodTicks, float>);
static_assert(hal::is_tick_source_v<GoodTicks, double>);
static_assert(!hal::is_tick_source_v<TicksSigned, float>);
static_assert(!hal::is_tick_source_v<TicksWithoutPeriod, float>);

// --- Gravity models (servo.hpp) ---------------------------------------------------
struct GoodGravity {
  Status gravity_torque(const JointVector<float, 6>&, JointVector<float, 6>& tau) {
    tau.setZero();
    return Status::success();
  }
};
struct GravityReturnsVoid {
  void gravity_torque(const JointVector<float, 6>&, JointVector<float, 6>&) {}
};
static_assert(contour::is_gravity_model_v<GoodGravity, float, 6>);
static_assert(!contour::is_gravity_model_v<GoodGravity, double, 6>);
static_assert(!contour::is_gravity_model_v<GravityReturnsVoid, float, 6>);
static_assert(contour::is_gravity_model_v<contour::NoGravity, float, 6>);
static_assert(contour::is_gravity_model_v<contour::NoGravity, double, 3>);

}  // namespace

TEST_CASE("axis status names and status codes") {
  CHECK(std::strcmp(hal::name(AxisStatus::ok), "ok") == 0);
  CHECK(std::strcmp(hal::name(AxisStatus::stale), "stale") == 0);
  CHECK(std::strcmp(hal::name(AxisStatus::comm_error), "communication error") == 0);
  CHECK(std::strcmp(hal::name(AxisStatus::fault), "fault") == 0);
  static_assert(contour::encoder_fault_code(AxisStatus::ok) == StatusCode::ok);
  static_assert(contour::encoder_fault_code(AxisStatus::stale) == StatusCode::encoder_stale);
  static_assert(contour::encoder_fault_code(AxisStatus::comm_error) == StatusCode::encoder_comm_error);
  static_assert(contour::encoder_fault_code(AxisStatus::fault) == StatusCode::encoder_fault);
  static_assert(contour::drive_fault_code(AxisStatus::ok) == StatusCode::ok);
  static_assert(contour::drive_fault_code(AxisStatus::stale) == StatusCode::drive_fault);
  static_assert(contour::drive_fault_code(AxisStatus::comm_error) == StatusCode::drive_fault);
  static_assert(contour::drive_fault_code(AxisStatus::fault) == StatusCode::drive_fault);
  // The same at run time (the static_asserts above are evaluated by the compiler only).
  const AxisStatus all[] = {AxisStatus::ok, AxisStatus::stale, AxisStatus::comm_error, AxisStatus::fault};
  const StatusCode encoder_codes[] = {StatusCode::ok, StatusCode::encoder_stale, StatusCode::encoder_comm_error,
                                      StatusCode::encoder_fault};
  for (int i = 0; i < 4; ++i) {
    CHECK(contour::encoder_fault_code(all[i]) == encoder_codes[i]);
    CHECK(contour::drive_fault_code(all[i]) == (i == 0 ? StatusCode::ok : StatusCode::drive_fault));
  }
  // A corrupted status byte from a driver (no enumerator) is a fault, never ok.
  const auto corrupted = static_cast<AxisStatus>(0x5a);  // defined: the underlying type is uint8_t
  CHECK(std::strcmp(hal::name(corrupted), "unknown axis status") == 0);
  CHECK(contour::encoder_fault_code(corrupted) == StatusCode::encoder_fault);
  CHECK(contour::drive_fault_code(corrupted) == StatusCode::drive_fault);
}

TEST_CASE_TEMPLATE("encoder scale: counts to joint radians by hand", S, float, double) {
  // 1000 counts/rev through 10:1 -> 10000 counts per joint revolution.
  hal::EncoderScale<S> scale{S(1000), S(10), S(0.5), S(-1)};
  REQUIRE(scale.valid());
  const S pi = contour::pi_v<S>;
  const S tol = S(4) * std::numeric_limits<S>::epsilon();  // a few roundings of values <= 2
  CHECK(std::abs(scale.joint_radians(0) - S(0.5)) <= tol);
  CHECK(std::abs(scale.joint_radians(2500) - (S(0.5) - pi / S(2))) <= tol);    // a quarter turn, reversed
  CHECK(std::abs(scale.joint_radians(-5000) - (S(0.5) + pi)) <= S(2) * tol);   // half a turn back
  CHECK(std::abs(scale.radians_per_count() - (-S(2) * pi / S(10000))) <= tol * S(1e-3));
  // The inverse rounds to the nearest count: 10.4 and 10.6 counts from the offset.
  const S per_count = S(2) * pi / S(10000);
  CHECK(scale.counts(S(0.5)) == 0);
  CHECK(scale.counts(S(0.5) - S(10.4) * per_count) == 10);
  CHECK(scale.counts(S(0.5) - S(10.6) * per_count) == 11);
  CHECK(scale.counts(S(0.5) + S(10.6) * per_count) == -11);
  CHECK(scale.counts(S(0.5) - pi / S(2)) == 2500);
  // Saturation and non-finite angles.
  CHECK(scale.counts(S(-1e12)) == INT32_MAX);
  CHECK(scale.counts(S(1e12)) == INT32_MIN);
  CHECK(scale.counts(std::numeric_limits<S>::quiet_NaN()) == 0);
  CHECK(scale.counts(-std::numeric_limits<S>::infinity()) == INT32_MAX);
  CHECK(scale.counts(std::numeric_limits<S>::infinity()) == INT32_MIN);  // direction -1
}

TEST_CASE_TEMPLATE("encoder scale: round trip of counts", S, float, double) {
  // Racer3-like: 2^17 counts/rev through 100:1 (4.8e-7 rad a count). In float a count
  // is resolved to about 0.5 rad (2^20 counts) from the offset (hal.hpp).
  hal::EncoderScale<S> scale{S(131072), S(100), S(-0.25), S(1)};
  contour::test::Rng rng(401);
  const int count = contour::test::cases(20000);
  CONTOUR_RANDOM_INFO(rng, count);
  const int limit = sizeof(S) == 4 ? (1 << 20) : INT32_MAX / 2;
  for (int i = 0; i < count; ++i) {
    const std::int32_t c = rng.integer(-limit, limit);
    INFO("counts ", c);
    REQUIRE(scale.counts(scale.joint_radians(c)) == c);
  }
}

TEST_CASE_TEMPLATE("encoder scale: validity", S, float, double) {
  using E = hal::EncoderScale<S>;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  CHECK(E{}.valid());
  CHECK(E{S(4096), S(80), S(1), S(-1)}.valid());
  CHECK_FALSE(E{S(0), S(80), S(0), S(1)}.valid());
  CHECK_FALSE(E{S(-4096), S(80), S(0), S(1)}.valid());
  CHECK_FALSE(E{S(4096), S(0), S(0), S(1)}.valid());
  CHECK_FALSE(E{S(4096), S(-80), S(0), S(1)}.valid());
  CHECK_FALSE(E{S(4096), S(80), nan, S(1)}.valid());
  CHECK_FALSE(E{nan, S(80), S(0), S(1)}.valid());
  CHECK_FALSE(E{S(4096), S(80), S(0), S(0.5)}.valid());
  CHECK_FALSE(E{S(4096), S(80), S(0), S(0)}.valid());
  // A factor that overflows (rad/count infinite) or underflows to zero.
  const S tiny = std::numeric_limits<S>::min();
  CHECK_FALSE(E{tiny, tiny, S(0), S(1)}.valid());
  const S huge = std::numeric_limits<S>::max();
  CHECK_FALSE(E{huge, huge, S(0), S(1)}.valid());
}
