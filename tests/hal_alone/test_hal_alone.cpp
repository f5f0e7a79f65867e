// contour::hal on contour::core alone: a driver written against the HAL, compiled in a
// translation unit whose include path holds hal/include and lib/core/include only
// (tests/CMakeLists.txt links this executable with contour::hal and nothing of lib/).
// The encoder scale is checked against hand-derived values; the traits against a
// driver-like type defined here.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <contour/hal/hal.hpp>

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

// The proof that nothing of lib/ is reachable: the algorithms' headers are not on the
// include path, only the core's.
#if __has_include(<contour/servo.hpp>) || __has_include(<contour/kinematics.hpp>)
#error "lib/include is on the include path of a contour::hal-only translation unit"
#endif
#if !__has_include(<contour/status.hpp>) || !__has_include(<contour/types.hpp>)
#error "contour::hal must bring contour::core's headers"
#endif

namespace {

using contour::JointVector;
using contour::Status;
using contour::StatusCode;
using contour::hal::AxisStatus;
using contour::hal::EncoderScale;

// A three-axis drive board as a driver would write it: no lib/ type in sight.
struct BoardEncoders {
  std::int32_t latched[3] = {0, 0, 0};
  std::int32_t live[3] = {0, 0, 0};
  void latch() {
    for (int i = 0; i < 3; ++i) latched[i] = live[i];
  }
  [[nodiscard]] AxisStatus read(int axis, std::int32_t& c) const {
    c = latched[axis];
    return AxisStatus::ok;
  }
};

struct BoardDrives {
  bool on = false;
  JointVector<float, 3> limit = JointVector<float, 3>::Constant(10.0f);
  JointVector<float, 3> last = JointVector<float, 3>::Zero();
  [[nodiscard]] Status enable() {
    on = true;
    return Status::success();
  }
  void disable() { on = false; }
  [[nodiscard]] bool enabled() const { return on; }
  void command(const JointVector<float, 3>& tau) { last = tau; }
  [[nodiscard]] AxisStatus status(int) const { return AxisStatus::ok; }
  [[nodiscard]] const JointVector<float, 3>& torque_limit() const { return limit; }
};

static_assert(contour::hal::is_encoder_v<BoardEncoders>);
static_assert(contour::hal::is_joint_drive_v<BoardDrives, float, 3>);
static_assert(!contour::hal::is_joint_drive_v<BoardDrives, float, 6>);
static_assert(!contour::hal::is_joint_drive_v<BoardDrives, double, 3>);

}  // namespace

TEST_CASE_TEMPLATE("encoder scale without the library: hand-derived counts and angles", S, float, double) {
  // 4096 counts a motor revolution through 50:1: 204,800 counts a joint revolution,
  // 2 pi / 204800 = 3.0679615757712823e-5 rad a count; direction -1, offset 0.25 rad.
  EncoderScale<S> scale;
  scale.counts_per_motor_rev = S(4096);
  scale.gear_ratio = S(50);
  scale.direction = S(-1);
  scale.offset = S(0.25);
  REQUIRE(scale.valid());
  const double per_count = 2.0 * 3.14159265358979323846 / 204800.0;
  // Tolerance: a few ulps of the result in S.
  const double tol = 8.0 * static_cast<double>(std::numeric_limits<S>::epsilon());
  CHECK(static_cast<double>(scale.radians_per_count()) == doctest::Approx(-per_count).epsilon(tol));
  // A quarter joint revolution the robot's way is -51,200 counts the encoder's way.
  CHECK(static_cast<double>(scale.joint_radians(-51200)) ==
        doctest::Approx(0.25 + 3.14159265358979323846 / 2.0).epsilon(tol));
  CHECK(scale.counts(S(0.25) + S(3.14159265358979323846 / 2.0)) == -51200);
  CHECK(scale.counts(S(0.25)) == 0);
  // Saturation and NaN, as hal.hpp states.
  CHECK(scale.counts(S(1e12)) == INT32_MIN);  // direction -1: a large angle is a large negative count
  CHECK(scale.counts(-std::numeric_limits<S>::infinity()) == INT32_MAX);
  CHECK(scale.counts(std::numeric_limits<S>::quiet_NaN()) == 0);
}

TEST_CASE("a driver against the HAL alone: latch, read, enable, command") {
  BoardEncoders enc;
  enc.live[1] = 1234;
  std::int32_t c = -1;
  REQUIRE(enc.read(1, c) == AxisStatus::ok);
  CHECK(c == 0);  // not latched yet
  enc.latch();
  REQUIRE(enc.read(1, c) == AxisStatus::ok);
  CHECK(c == 1234);
  BoardDrives drv;
  CHECK(drv.enable().ok());
  CHECK(drv.enabled());
  drv.command(JointVector<float, 3>(1.0f, -2.0f, 3.0f));
  CHECK(drv.last[1] == -2.0f);
  CHECK(std::strcmp(contour::hal::name(AxisStatus::comm_error), "communication error") == 0);
  CHECK(std::strcmp(contour::name(StatusCode::drive_fault), "drive fault") == 0);
}
