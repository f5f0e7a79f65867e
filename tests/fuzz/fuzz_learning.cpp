// One learning update (lib/include/contour/learning.hpp), C2, C3 or C4, with S as it is
// or in 16-bit codes (JointStorage::compact), on an arbitrary pass log (NaN, infinities,
// huge or tiny deviations from the joint reference) and gain, dense or compact
// (arbitrary 16-bit codes, log lsb and code scales): a committed update leaves a finite
// joint reference within the joint limits; a refused one leaves it bit for bit as it was.
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>

#include "fuzz_input.hpp"

#include <array>
#include <cmath>
#include <cstring>

namespace {

constexpr std::int32_t n = 128;
using Sample = contour::LearningSample<double>;

struct Setup {
  contour::SampledReference<double, n> ref;
  std::array<Sample, n> q_d{};
  contour::SerialChain<double, 6> model = contour::racer3::model<double>();
  bool ok = false;

  Setup() {
    // The first 127 ms of Case 2 at 1 kHz: a cusp at t = 0, then the path.
    if (!ref.reset(0.0, 1e-3).ok()) return;
    const contour::paper::Case2Astroid<double> c;
    contour::ChainData<double, 6> data;
    contour::JointVector<double, 6> q = contour::racer3::contour_seed<double>();
    for (std::int32_t k = 0; k < n; ++k) {
      contour::PathPoint<double> p;
      if (!c.evaluate(k * 1e-3, p).ok()) return;
      if (!ref.push_back(p.position, p.velocity, c.orientation(k * 1e-3)).ok()) return;
      contour::Pose<double> target;
      target.position = p.position;
      target.rotation = c.rotation(k * 1e-3);
      if (!contour::inverse_kinematics(model, data, target, contour::JointVector<double, 6>(q), {}, q).ok()) return;
      q_d[std::size_t(k)] = q;
    }
    ok = ref.finalize().ok();
  }
};

// The update of the input on one pair of controllers (S as it is, or in codes).
template <typename Joint, typename Task>
void fuzz_update(const Setup& setup, contour::fuzz::Input& in, int controller, Joint& joint, Task& task) {
  const bool compact = in.byte() % 2 == 1;
  task.set_estimate(controller == 1 ? contour::TaskErrorEstimate::line : contour::TaskErrorEstimate::newton);
  const contour::Span<const Sample> q_d(setup.q_d.data(), n);
  if (!joint.reset(q_d).ok() || !task.reset(q_d).ok()) contour::fuzz::fail("learning", "reset failed");
  // S^0 as the controller holds it (q_d itself, or q_d decoded from its codes).
  static std::array<Sample, n> before;
  const contour::JointSamples<double, 6> s0 = controller == 2 ? joint.joint_samples() : task.joint_samples();
  for (std::int32_t k = 0; k < n; ++k) before[std::size_t(k)] = s0[k];
  contour::LearningOptions<double> options;
  if (in.byte() % 2) options.gain = in.real(4);
  options.apply_q = in.byte() % 4 != 0;
  static std::array<Sample, n> log;
  const double scale = std::pow(10.0, -(in.byte() % 8));
  for (std::int32_t k = 0; k < n && !compact; ++k) {
    Sample d = Sample::Zero();
    if (!in.empty()) {
      for (int i = 0; i < 6; ++i) d[i] = in.real(scale);
    }
    log[std::size_t(k)] = setup.q_d[std::size_t(k)] + d;
  }
  const contour::Span<Sample> log_span(log.data(), n);
  contour::LearningReport<double> r;
  if (compact) {
    // Codes of any value (beyond code_limit too), a log lsb of 1e-3 .. 1e-8 rad or 0, and
    // code scales that may be tiny (most updates then refuse with out_of_range).
    static std::array<contour::Code16<6>, n> codes;
    contour::CompactPassLog<double, 6> cl;
    cl.codes = codes.data();
    cl.size = n;
    for (int i = 0; i < 6; ++i) cl.lsb[i] = in.byte() % 16 == 0 ? 0.0 : std::pow(10.0, -3 - in.byte() % 6);
    if (in.byte() % 4 == 0) options.compact.position = std::pow(10.0, -4 - in.byte() % 8);
    if (in.byte() % 4 == 0) options.compact.orientation = std::pow(10.0, -4 - in.byte() % 8);
    if (in.byte() % 4 == 0) options.compact.correction = std::pow(10.0, -4 - in.byte() % 8);
    if (in.byte() % 4 == 0) options.compact.joint_error = std::pow(10.0, -4 - in.byte() % 8);
    for (std::int32_t k = 0; k < n; ++k) {
      for (std::size_t i = 0; i < 6; ++i) {
        const unsigned lo = in.byte(), hi = in.byte();
        codes[std::size_t(k)][i] = static_cast<std::int16_t>(static_cast<std::uint16_t>(lo | (hi << 8u)));
      }
    }
    r = controller == 2 ? joint.update(setup.model, setup.ref, q_d, cl, options)
                        : task.update(setup.model, setup.ref, cl, options);
  } else if (controller == 2) {
    r = joint.update(setup.model, setup.ref, q_d, log_span, options);
  } else {
    r = task.update(setup.model, setup.ref, log_span, options);
  }
  const contour::JointSamples<double, 6> s = controller == 2 ? joint.joint_samples() : task.joint_samples();
  if (s.size() != n) contour::fuzz::fail("learning", "the joint reference changed its size");
  for (std::int32_t k = 0; k < n; ++k) {
    const Sample q = s[k];
    if (r.committed) {
      if (!contour::fuzz::finite(q)) contour::fuzz::fail("learning", "committed a non-finite joint reference");
      if (!contour::check_joint_limits(setup.model, contour::JointVector<double, 6>(q)).ok()) {
        contour::fuzz::fail("learning", "committed a joint reference beyond the limits");
      }
    } else if (std::memcmp(q.data(), before[std::size_t(k)].data(), sizeof(Sample)) != 0) {
      contour::fuzz::fail("learning", "refused but the joint reference changed");
    }
  }
  if (r.committed != r.status.ok()) contour::fuzz::fail("learning", "committed does not match the status");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Setup setup;
  if (!setup.ok) contour::fuzz::fail("learning", "setup failed");
  contour::fuzz::Input in(data, size);
  // The first byte: the controller (C2, C3 or C4), and S as it is or in codes.
  const unsigned first = in.byte();
  const int controller = static_cast<int>(first % 3);
  if ((first / 3) % 2 == 0) {
    static contour::JointIlc<double, n, 64> joint;
    static contour::TaskIlc<double, n, 64> task;
    fuzz_update(setup, in, controller, joint, task);
  } else {
    static contour::JointIlc<double, n, 64, contour::JointStorage::compact> joint;
    static contour::TaskIlc<double, n, 64, contour::JointStorage::compact> task;
    fuzz_update(setup, in, controller, joint, task);
  }
  return 0;
}
