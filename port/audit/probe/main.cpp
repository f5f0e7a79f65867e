// The audit's slope probe: the learning state of a contour of CONTOUR_AUDIT_CAPACITY grid
// samples, as a firmware would hold it, and the two paths whose stack the audit bounds.
// port/audit/audit.py links it twice, with two capacities and nothing else changed, and
// takes the RAM slope between the two images (bytes of RAM per learning sample); the
// stack of Servo<...>::tick and TaskIlc<...>::update is read from the same images.
//
// Held per sample (float, six joints):
//   SampledReference<float, N>    the task-space reference            40 B
//                                 (+ an anchor and a bound a block of 16 and one a
//                                 super-block of 256: 42.3 B in all)
//   TaskIlc<float, N>             the joint reference S^j              24 B
//   Servo<float, 6, N, ...>       the pass log (the update's work)     24 B
// The servo interpolates S^j itself through a JointReferenceView of the ILC's buffer
// (no copy), and the update consumes the servo's log in place, as learning.hpp intends.
// The image is never run: the HAL below reads and writes volatile words so that the
// compiler keeps every path, but no board register is behind them.
#include <contour/dynamics.hpp>
#include <contour/hal/hal.hpp>
#include <contour/joint_reference.hpp>
#include <contour/learning.hpp>
#include <contour/racer3.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/reference.hpp>
#include <contour/servo.hpp>

#include <cmath>
#include <cstdint>

#ifndef CONTOUR_AUDIT_CAPACITY
#error "build with -DCONTOUR_AUDIT_CAPACITY=<samples> (port/audit/probe/CMakeLists.txt)"
#endif

namespace {

using namespace contour;
constexpr std::int32_t sample_capacity = CONTOUR_AUDIT_CAPACITY;
constexpr int dof = 6;
using Vector = JointVector<float, dof>;

// Stand-ins for the encoder and drive registers.
// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables): registers are mutable globals
volatile std::int32_t encoder_counts[dof];
volatile float torque_out[dof];
volatile float contour_input[4];
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

struct ProbeEncoders {
  void latch() {}
  [[nodiscard]] hal::AxisStatus read(int axis, std::int32_t& counts) const {
    counts = encoder_counts[axis];
    return hal::AxisStatus::ok;
  }
};

struct ProbeDrives {
  Vector limit = Vector::Constant(100.0f);
  bool on = false;
  [[nodiscard]] Status enable() {
    on = true;
    return Status::success();
  }
  void disable() { on = false; }
  [[nodiscard]] bool enabled() const { return on; }
  void command(const Vector& tau) {
    for (int i = 0; i < dof; ++i) torque_out[i] = tau[i];
  }
  [[nodiscard]] hal::AxisStatus status(int) const { return hal::AxisStatus::ok; }
  [[nodiscard]] const Vector& torque_limit() const { return limit; }
};

using Gravity = RigidBodyGravity<float, dof>;

// Static, so that all of it is counted in .bss.
const SerialChain<float, dof> model = racer3::model<float>();
// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables): the state lives in .bss by design
Gravity gravity(racer3::rigid_body_model<float>());
SampledReference<float, sample_capacity> reference;
TaskIlc<float, sample_capacity> ilc;
JointReferenceView<float, dof> joint_reference;  // the servo's view of S^j: no storage of its own
Servo<float, dof, sample_capacity, Gravity> servo(gravity);
ProbeEncoders encoders;
ProbeDrives drives;
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

[[nodiscard]] Status load_contour(std::int32_t n) {
  CONTOUR_TRY(reference.reset(0.0f, 0.002f));
  for (std::int32_t k = 0; k < n; ++k) {
    const float a = contour_input[0] * static_cast<float>(k);
    const float z = contour_input[2];
    const Vec3<float> p(contour_input[1] + 0.1f * std::cos(a), 0.1f * std::sin(a), z);
    const Vec3<float> v(-0.1f * std::sin(a), 0.1f * std::cos(a), 0.0f);
    CONTOUR_TRY(reference.push_back(p, v, Quat<float>::Identity()));
  }
  CONTOUR_TRY(reference.set_metric_range(0, n));
  return reference.finalize();
}

[[nodiscard]] Status run_pass(std::int32_t n) {
  CONTOUR_TRY(joint_reference.attach(ilc.joint_reference().first(n), 10, 0.0002f));
  CONTOUR_TRY(servo.start_pass(joint_reference, drives));
  while (servo.state() == ServoState::running) CONTOUR_TRY(servo.tick(encoders, drives));
  return Status::success();
}

// The learning step after a pass: the update consumes the pass log as its work buffer
// (learning.hpp), here the servo's own log, written in place (the servo does not read
// it again before the next pass).
[[nodiscard]] Status learn(const LearningOptions<float>& options) {
  const Span<Vec6<float>> work = servo.log_buffer();
  return ilc.update(model, reference, work, options).status;
}

}  // namespace

int main() {
  const std::int32_t n = static_cast<std::int32_t>(contour_input[3]);
  if (!load_contour(n).ok()) return 1;
  ServoConfig<float, dof> config;
  config.kp.setConstant(100.0f);
  config.kd.setConstant(1.0f);
  config.following_error_limit.setConstant(0.1f);
  config.ticks_per_sample = 10;
  if (!servo.configure(config).ok()) return 2;
  // S^0: the reference's first pass reuses the log as the initial joints.
  std::array<Vec6<float>, 2> seed{Vec6<float>::Zero(), Vec6<float>::Zero()};
  if (!ilc.reset(Span<const Vec6<float>>(seed.data(), 2)).ok()) return 3;
  // Servo<...>::tick and TaskIlc<...>::update are each called from two places, as a
  // firmware would (pass and hold; first and later passes): so the compiler keeps them
  // out of line and the audit finds them as functions of their own in the call graph.
  for (int pass = 0; pass < 3; ++pass) {
    if (!run_pass(ilc.size()).ok()) return 4;
    for (int hold = 0; hold < 10; ++hold) {
      if (!servo.tick(encoders, drives).ok()) return 5;
    }
    LearningOptions<float> options;
    if (pass == 0) {
      options.gain = 0.5f;
      if (!learn(options).ok()) return 6;
    } else {
      if (!ilc.update(model, reference, servo.log_buffer(), options).status.ok()) {
        return 7;
      }
    }
  }
  return 0;
}
