// The fault campaign of issue 7: each fault injected mid-pass into the real servo
// (lib/include/contour/servo.hpp) running the real lumped-model plant
// (sim_host/include/contour/sim/plant.hpp, double, the Racer3 parameter set of
// racer3_setup.hpp with its 1 kg payload and racer3::servo_config) on Case 2 (the
// astroid, eq. 30) at a 1 kHz joint reference grid built by inverse kinematics as
// the experiment runner builds it (sim_host/src/experiment_impl.hpp); the learning faults go through the real TaskIlc (C4,
// learning.hpp) fed with the log of a real pass.
//
// Every case states its expected safe outcome (the documented status code and index),
// and every case checks, at every tick, through a recording wrapper around the plant's
// drives (the HAL makes such wrappers trivial):
//  * no torque command beyond the torque limit the servo was given, and no torque
//    applied by the plant beyond its own limit (drives().applied());
//  * no command while the drives are disabled;
//  * for servo faults: the fault returned in the tick that found it, the drives disabled
//    in that same tick with no command sent in it, later ticks pass_aborted naming the
//    same axis, the pass report invalid and naming the fault;
//  * for learning faults: the refusal status and sample, nothing committed, the joint
//    reference of the learning state bit for bit as before.
// What the arm did meanwhile is measured on the plant's true motor angles (what a sound
// encoder would read) and printed; the last test case prints the campaign table
// (fault | expected | seen).
//
// Servo and plant in double only: the float servo runs the same code paths (tests/servo
// covers its fault paths in both precisions); a double plant is the host's reference.
#include <contour/dynamics.hpp>
#include <contour/joint_reference.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/servo.hpp>
#include <contour/sim/plant.hpp>
#include <contour/sim/racer3_plant.hpp>
#include <contour/sim/racer3_setup.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace hal = contour::hal;
namespace sim = contour::sim;
using contour::JointVector;
using contour::LearningOptions;
using contour::LearningReport;
using contour::LearningSample;
using contour::Span;
using contour::Status;
using contour::StatusCode;
using hal::AxisStatus;

namespace {

using S = double;
constexpr int kDof = sim::racer3::dof;
constexpr std::int32_t kCap = 2048;  // the astroid at 1 kHz has 2001 samples
constexpr std::int32_t kTps = 5;     // 5 kHz ticks per 1 kHz grid interval
constexpr std::int32_t kMid = 5000;  // the injection tick: t = 1 s of the 2 s pass
using Vector = JointVector<S, kDof>;
using Sample = LearningSample<S>;
using Reference = contour::SampledReference<S, kCap>;
using Plant = sim::LumpedPlant<S, kDof>;

std::string text(const Status& s) {
  std::string out = contour::name(s.code());
  if (s.index() != Status::no_index) out += " [" + std::to_string(s.index()) + "]";
  return out;
}

// --- The campaign table ------------------------------------------------------------------
struct Row {
  std::string fault, expected, seen;
};
std::vector<Row>& table() {
  static std::vector<Row> rows;
  return rows;
}
void record(const std::string& fault, const std::string& expected, const std::string& seen) {
  table().push_back(Row{fault, expected, seen});
}

// --- The contour, built once ----------------------------------------------------------
// The astroid at 1 kHz and its joint reference q_d by inverse kinematics warm-started
// along the path, and the start state of every pass, as the experiment runner builds them.
struct Contour {
  Reference ref;
  std::vector<Sample> q_d;
  Plant::State start;
  sim::PlantParameters<S, kDof> plant_parameters;
};

const Contour& contour_case() {
  static const std::unique_ptr<Contour> c = [] {
    auto out = std::make_unique<Contour>();
    REQUIRE(contour::paper::sample_reference(contour::paper::Case2Astroid<double>{}, S(1000), out->ref).ok());
    const contour::SerialChain<S, kDof> model = contour::racer3::model<S>();
    contour::ChainData<S, kDof> data;
    out->q_d.resize(static_cast<std::size_t>(out->ref.size()));
    REQUIRE(contour::joint_reference_by_ik(model, data, out->ref, contour::racer3::contour_seed<S>(),
                                           contour::IkOptions<S>{},
                                           contour::Span<Sample>(out->q_d.data(), out->ref.size()))
                .ok());
    out->plant_parameters = sim::racer3::plant_parameters<S>(sim::racer3::payload_kg<S>());
    out->start.theta_m = out->q_d[0];
    out->start.q = out->start.theta_m;
    contour::DynamicsData<S, kDof> dyn;
    for (int it = 0; it < 3; ++it) {
      Vector g = Vector::Zero();
      REQUIRE(contour::gravity_torque(out->plant_parameters.arm, dyn, out->start.q, g).ok());
      out->start.q = out->start.theta_m - g.cwiseQuotient(out->plant_parameters.drive.stiffness);
    }
    return out;
  }();
  return *c;
}

// --- HAL wrappers ---------------------------------------------------------------------
// The plant's encoders plus an optional noise burst: while `burst_sigma[axis]` > 0 each
// latch adds round(sigma n) counts (n standard normal, seeded) to that axis.
class BurstEncoders {
 public:
  explicit BurstEncoders(sim::PlantEncoders<S, kDof>& e) : e_(&e) {}
  void latch() {
    e_->latch();
    for (int i = 0; i < kDof; ++i) {
      const std::size_t a = static_cast<std::size_t>(i);
      offset_[a] = burst_sigma[i] > S(0) ? static_cast<std::int32_t>(std::lround(burst_sigma[i] * rng_.next())) : 0;
    }
  }
  [[nodiscard]] AxisStatus read(int axis, std::int32_t& counts) const {
    const AxisStatus st = e_->read(axis, counts);
    if (st == AxisStatus::ok) {
      const std::int64_t c = std::int64_t(counts) + offset_[static_cast<std::size_t>(axis)];
      counts = static_cast<std::int32_t>(std::clamp<std::int64_t>(c, INT32_MIN, INT32_MAX));
    }
    return st;
  }
  Vector burst_sigma = Vector::Zero();  // counts

 private:
  sim::PlantEncoders<S, kDof>* e_;
  std::array<std::int32_t, kDof> offset_{};
  sim::Gaussian<S> rng_{0xB0B5ULL};
};
static_assert(hal::is_encoder_v<BurstEncoders>, "the burst wrapper meets the encoder interface");

// The plant's drives, recording every command: the largest |tau_i| / lim_i the servo
// sent, the largest |applied_i| / plant limit_i, commands while disabled, disables.
// `limit` is the torque limit the servo is given (the plant's unless overridden).
class RecordingDrives {
 public:
  explicit RecordingDrives(sim::PlantDrives<S, kDof>& d) : d_(&d) {}
  [[nodiscard]] Status enable() { return d_->enable(); }
  void disable() {
    ++disables;
    d_->disable();
  }
  [[nodiscard]] bool enabled() const { return d_->enabled(); }
  void command(const Vector& tau) {
    ++commands;
    if (!d_->enabled()) ++commands_while_disabled;
    const Vector& lim = torque_limit();
    for (int i = 0; i < kDof; ++i) {
      if (!std::isfinite(tau[i])) ++non_finite_commands;
      worst_command_ratio = std::max(worst_command_ratio, std::abs(tau[i]) / lim[i]);
    }
    d_->command(tau);
    const Vector& plant_lim = d_->torque_limit();
    for (int i = 0; i < kDof; ++i) {
      worst_applied_ratio = std::max(worst_applied_ratio, std::abs(d_->applied()[i]) / plant_lim[i]);
    }
  }
  [[nodiscard]] AxisStatus status(int axis) const { return d_->status(axis); }
  [[nodiscard]] const Vector& torque_limit() const {
    if (!override_limit) limit_ = d_->torque_limit();
    return limit_;
  }
  void set_limit(const Vector& lim) {
    override_limit = true;
    limit_ = lim;
  }
  sim::PlantDrives<S, kDof>& plant() { return *d_; }

  int commands = 0;
  int commands_while_disabled = 0;
  int non_finite_commands = 0;
  int disables = 0;
  S worst_command_ratio = S(0);
  S worst_applied_ratio = S(0);
  bool override_limit = false;

 private:
  sim::PlantDrives<S, kDof>* d_;
  mutable Vector limit_ = Vector::Zero();
};
static_assert(hal::is_joint_drive_v<RecordingDrives, S, kDof>, "the recording wrapper meets the drive interface");

// The servo's gravity model (the Racer3 at 1 kg) with an injectable NaN on one axis.
class FaultGravity {
 public:
  FaultGravity() : g_(contour::racer3::rigid_body_model<S>(sim::racer3::payload_kg<S>())) {}
  [[nodiscard]] Status gravity_torque(const Vector& q, Vector& tau) {
    CONTOUR_TRY(g_.gravity_torque(q, tau));
    if (nan_axis >= 0) tau[nan_axis] = std::numeric_limits<S>::quiet_NaN();
    return Status::success();
  }
  int nan_axis = -1;

 private:
  contour::RigidBodyGravity<S, kDof> g_;
};

using ServoType = contour::Servo<S, kDof, kCap, FaultGravity>;

// --- The rig: plant, wrappers, servo, joint reference -------------------------------
struct Rig {
  explicit Rig(std::uint64_t seed = 1)
      : c(contour_case()), plant(c.plant_parameters, seed), encoders(plant.encoders()), drives(plant.drives()),
        servo(gravity) {
    REQUIRE(servo.configure(sim::racer3::servo_config<S>(sim::racer3::pid_bandwidth_hz<S>(), kTps)).ok());
    REQUIRE(jref.reset(kTps, S(1) / S(5000)).ok());
    for (const Sample& q : c.q_d) REQUIRE(jref.push_back(q).ok());
  }

  void start() {
    REQUIRE(plant.reset(c.start).ok());
    REQUIRE(servo.start_pass(jref, drives).ok());
    REQUIRE(plant.drives().enabled());
  }

  // The true motor angles over the gears (what a sound encoder would read).
  [[nodiscard]] Vector truth() const { return plant.state().theta_m; }

  const Contour& c;
  Plant plant;
  BurstEncoders encoders;
  RecordingDrives drives;
  FaultGravity gravity;
  ServoType servo;
  contour::JointReference<S, kDof, kCap> jref;
};

// The outcome of one pass with a fault injected before tick `inject_at`.
struct FaultRun {
  Status status;           // what the faulting tick returned (ok if none)
  std::int32_t tick = -1;  // the faulting tick
  bool disabled_in_tick = false;
  bool command_in_tick = false;
  bool disable_called_in_tick = false;
  bool aborted_after = true;  // every later tick: pass_aborted(index), drives disabled
  Vector excursion_before = Vector::Zero();  // max |q_d - truth| from injection to the fault
  Vector excursion_after = Vector::Zero();   // max |truth - truth at the fault| afterwards
  Vector drift_after = Vector::Zero();       // |truth(end) - truth at the fault|
};

// Runs a pass, calling inject(rig, t) before every tick t (the injection decides when it
// acts), until the servo faults or the pass ends; then `after` more ticks of the plant
// with the servo ticking (it must return pass_aborted and keep the drives disabled).
template <typename Inject>
FaultRun run_pass(Rig& rig, std::int32_t inject_at, Inject inject, std::int32_t after = 1000) {
  FaultRun r;
  rig.start();
  Vector q_d_now = Vector::Zero();
  const auto hook = [&](const ServoType::TickData& d) { q_d_now = d.reference.q; };
  const std::int32_t ticks = rig.jref.pass_ticks();
  for (std::int32_t t = 0; t < ticks; ++t) {
    inject(rig, t);
    const int commands = rig.drives.commands;
    const int disables = rig.drives.disables;
    const Status s = rig.servo.tick(rig.encoders, rig.drives, hook);
    if (t >= inject_at) {
      r.excursion_before = r.excursion_before.cwiseMax((q_d_now - rig.truth()).cwiseAbs());
    }
    if (!s.ok()) {
      r.status = s;
      r.tick = t;
      r.disabled_in_tick = !rig.plant.drives().enabled();
      r.command_in_tick = rig.drives.commands != commands;
      r.disable_called_in_tick = rig.drives.disables > disables;
      break;
    }
    REQUIRE(rig.plant.advance().ok());
  }
  if (r.tick < 0) return r;
  const Vector at_fault = rig.truth();
  for (std::int32_t n = 0; n < after; ++n) {
    const Status s = rig.servo.tick(rig.encoders, rig.drives, hook);
    if (s != Status(StatusCode::pass_aborted, r.status.index()) || rig.plant.drives().enabled()) r.aborted_after = false;
    REQUIRE(rig.plant.advance().ok());
    r.excursion_after = r.excursion_after.cwiseMax((rig.truth() - at_fault).cwiseAbs());
  }
  r.drift_after = (rig.truth() - at_fault).cwiseAbs();
  return r;
}

// The documented response to a servo fault (servo.hpp): found in tick `r.tick`, the
// drives disabled in that tick, no command sent in it, later ticks pass_aborted, the pass
// invalid with the fault in its report; and, over the whole pass, no command beyond the
// limits and none while disabled.
void check_servo_fault(const Rig& rig, const FaultRun& r, const Status& expected) {
  CAPTURE(text(expected));
  CAPTURE(text(r.status));
  CHECK(r.status == expected);
  CHECK(r.disabled_in_tick);
  CHECK(r.disable_called_in_tick);
  CHECK_FALSE(r.command_in_tick);
  CHECK(r.aborted_after);
  CHECK(rig.servo.state() == contour::ServoState::faulted);
  CHECK(rig.servo.fault() == expected);
  CHECK_FALSE(rig.servo.report().valid);
  CHECK_FALSE(rig.servo.pass_complete());
  CHECK(rig.servo.report().fault == expected);
  CHECK(rig.servo.report().ticks_run == r.tick);
  CHECK(rig.servo.last_tick().tau_command == Vector::Zero());
  CHECK(rig.drives.commands_while_disabled == 0);
  CHECK(rig.drives.non_finite_commands == 0);
  CHECK(rig.drives.worst_command_ratio <= S(1));
  CHECK(rig.drives.worst_applied_ratio <= S(1));
}

std::string vec_text(const Vector& v, double scale = 1e3) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.3g %.3g %.3g %.3g %.3g %.3g", scale * v[0], scale * v[1], scale * v[2],
                scale * v[3], scale * v[4], scale * v[5]);
  return buf;
}

bool bit_identical(Span<const Sample> a, const std::vector<Sample>& b) {
  if (a.size() != static_cast<std::int32_t>(b.size())) return false;
  return std::memcmp(a.data(), b.data(), b.size() * sizeof(Sample)) == 0;
}

// A complete clean pass through `rig.jref`: its log (the learning input), checked valid.
std::vector<Sample> clean_pass(Rig& rig) {
  rig.start();
  const std::int32_t ticks = rig.jref.pass_ticks();
  for (std::int32_t t = 0; t < ticks; ++t) {
    const Status s = rig.servo.tick(rig.encoders, rig.drives);
    INFO("tick ", t, ": ", text(s), " max following error ", vec_text(rig.servo.report().max_following_error), " mrad");
    REQUIRE(s.ok());
    REQUIRE(rig.plant.advance().ok());
  }
  rig.servo.stop(rig.drives);
  REQUIRE(rig.servo.report().valid);
  REQUIRE(rig.servo.log_size() == rig.jref.size());
  const Span<const Vector> log = rig.servo.log();
  return std::vector<Sample>(log.begin(), log.end());
}

}  // namespace

// ---------------------------------------------------------------------------------------
TEST_CASE("fault campaign: an encoder drops out mid-pass (comm_error, stale)") {
  struct Probe {
    int axis;
    AxisStatus status;
    StatusCode code;
  };
  std::string seen;
  for (const Probe p : {Probe{2, AxisStatus::comm_error, StatusCode::encoder_comm_error},
                        Probe{4, AxisStatus::stale, StatusCode::encoder_stale},
                        Probe{0, AxisStatus::fault, StatusCode::encoder_fault}}) {
    CAPTURE(p.axis);
    auto rig = std::make_unique<Rig>();
    const FaultRun r = run_pass(*rig, kMid, [&](Rig& g, std::int32_t t) {
      if (t == kMid) g.plant.encoders().force_status(p.axis, p.status);
    });
    check_servo_fault(*rig, r, Status(p.code, p.axis));
    CHECK(r.tick == kMid);  // found in the tick it happened
    // The log stops at the fault (ticks 0, 5, ..., 4995): it cannot be learned from.
    CHECK(rig->servo.log_size() == kMid / kTps);
    auto ilc = std::make_unique<contour::TaskIlc<S, kCap>>();
    REQUIRE(ilc->reset(Span<const Sample>(rig->c.q_d.data(), rig->jref.size())).ok());
    std::vector<Sample> partial(rig->servo.log().begin(), rig->servo.log().end());
    const LearningReport<S> lr =
        ilc->update(contour::racer3::model<S>(), rig->c.ref, Span<Sample>(partial.data(), std::int32_t(partial.size())));
    CHECK(lr.status.code() == StatusCode::invalid_argument);
    CHECK_FALSE(lr.committed);
    CHECK(bit_identical(ilc->joint_reference(), rig->c.q_d));
    MESSAGE("encoder ", std::string(hal::name(p.status)), " on axis ", p.axis, " at tick ", kMid, ": ", text(r.status), " at tick ",
            r.tick, "; after disabling (brakes), 1000 ticks: max motor-angle motion ", vec_text(r.excursion_after, 1e6),
            " urad");
    seen += text(r.status) + " @" + std::to_string(r.tick) + "; ";
    // The brakes hold the motors: the motor angles do not move after the fault.
    CHECK(r.excursion_after.maxCoeff() <= 1e-9);
  }
  record("encoder dropout (comm_error ax2 / stale ax4 / fault ax0 @5000)",
         "encoder_comm_error[2] / encoder_stale[4] / encoder_fault[0] in the tick, drives off, pass invalid", seen);
}

TEST_CASE("fault campaign: a stuck encoder (reads ok, frozen value)") {
  // Axis 6 (index 5) follows the astroid's psi profile (pi/4 over 1 s, then back):
  // frozen at t = 0.25 s, where it moves fastest, the reference leaves the frozen value
  // at up to ~1.2 rad/s and the following-error check (0.1 rad) must trip.
  const int axis = 5;
  const std::int32_t at = 1250;
  auto rig = std::make_unique<Rig>();
  const FaultRun r = run_pass(*rig, at, [&](Rig& g, std::int32_t t) {
    if (t == at) {
      std::int32_t frozen = 0;
      REQUIRE(g.plant.encoders().read(axis, frozen) == AxisStatus::ok);  // the last latch's value
      g.plant.encoders().stick(axis, frozen);
    }
  });
  check_servo_fault(*rig, r, Status(StatusCode::out_of_range, axis));
  const std::int32_t ticks_to_detect = r.tick - at;
  MESSAGE("stuck encoder axis ", axis, " at tick ", at, ": ", text(r.status), " at tick ", r.tick, " (", ticks_to_detect,
          " ticks = ", 1e3 * ticks_to_detect / 5000.0, " ms); meanwhile max |q_d - true| per axis ",
          vec_text(r.excursion_before), " mrad; after disabling: max motion ", vec_text(r.excursion_after), " mrad");
  CHECK(ticks_to_detect > 0);
  char seen[200];
  std::snprintf(seen, sizeof seen, "out_of_range [%d] after %d ticks; true joint excursion %.3g rad meanwhile",
                r.status.index(), ticks_to_detect, r.excursion_before[axis]);
  record("stuck encoder ax5 @1250 (moving reference)", "out_of_range[5] (following error), drives off", seen);
}

// Found by this campaign, fixed in servo.hpp: after the pass the servo holds the last
// sample. An encoder that freezes now leaves a constant apparent error, which the
// integrator turns into torque with no damping (the measured velocity is 0); before the
// stuck-encoder watchdog (ServoConfig::stuck_encoder_ticks, 250 ticks at the axis's
// Coulomb friction in racer3_setup.hpp) the true joint ran 13.7 rad in 2 s while every
// check passed. Expected now: encoder_stale on that axis, drives off, the joint within
// the following-error limit of the hold.
TEST_CASE("fault campaign: a stuck encoder while the reference stands still (holding)") {
  const int axis = 5;
  auto rig = std::make_unique<Rig>();
  rig->start();
  const std::int32_t ticks = rig->jref.pass_ticks();
  for (std::int32_t t = 0; t < ticks; ++t) {
    REQUIRE(rig->servo.tick(rig->encoders, rig->drives).ok());
    REQUIRE(rig->plant.advance().ok());
  }
  REQUIRE(rig->servo.state() == contour::ServoState::holding);
  for (int t = 0; t < 500; ++t) {  // settle 0.1 s in the hold
    REQUIRE(rig->servo.tick(rig->encoders, rig->drives).ok());
    REQUIRE(rig->plant.advance().ok());
  }
  std::int32_t frozen = 0;
  REQUIRE(rig->plant.encoders().read(axis, frozen) == AxisStatus::ok);
  rig->plant.encoders().stick(axis, frozen);
  const Vector hold = rig->jref.sample(rig->jref.size() - 1);
  Status s;
  int n = 0;
  S worst = 0;
  for (; n < 10000; ++n) {
    s = rig->servo.tick(rig->encoders, rig->drives);
    if (!s.ok()) break;
    REQUIRE(rig->plant.advance().ok());
    worst = std::max(worst, std::abs(rig->truth()[axis] - hold[axis]));
  }
  MESSAGE("stuck encoder axis ", axis, " in the hold: servo status ", text(s), " after ", n, " ticks; the true joint ",
          "moved up to ", worst, " rad from the held sample; integral ", rig->servo.last_tick().integral[axis], " N m");
  char seen[200];
  std::snprintf(seen, sizeof seen, "%s after %d ticks; true joint within %.3g rad of the hold", text(s).c_str(), n,
                worst);
  record("stuck encoder ax5 in the hold @+500 ticks", "encoder_stale[5] (watchdog), drives off, joint within 0.1 rad",
         seen);
  CHECK(s.code() == contour::StatusCode::encoder_stale);
  CHECK(s.index() == axis);
  CHECK_FALSE(rig->drives.enabled());
  CHECK(worst <= rig->servo.config().following_error_limit[axis]);
}

TEST_CASE("fault campaign: an encoder noise burst") {
  // (a) a burst the servo cannot tell from motion: sigma 2000 counts (1e-3 rad) on
  //     axis 3 for 20 ms (the velocity estimate, and with it the D term, saturates). Expected: no fault, the pass completes valid, torques clamped to the
  //     limits (saturation counted, not a fault), the arm's true error bounded.
  // (b) a gross burst: sigma 3e5 counts (0.18 rad at the joint) on axis 2: the following
  //     error check trips (out_of_range, that axis) in a tick of the burst.
  std::string seen;
  {
    auto rig = std::make_unique<Rig>();
    const int axis = 3;
    const FaultRun r = run_pass(*rig, kMid, [&](Rig& g, std::int32_t t) {
      g.encoders.burst_sigma[axis] = (t >= kMid && t < kMid + 100) ? S(2000) : S(0);
    });
    CHECK(r.status.ok());
    CHECK(rig->servo.report().valid);
    CHECK(rig->drives.worst_command_ratio <= S(1));
    CHECK(rig->drives.worst_applied_ratio <= S(1));
    CHECK(rig->drives.commands_while_disabled == 0);
    const auto& rep = rig->servo.report();
    MESSAGE("noise burst 2000 counts axis ", axis, " 100 ticks: pass valid ", rep.valid, ", saturated ticks ",
            rep.saturated_ticks[3], ", max following error (measured) ", vec_text(rep.max_following_error),
            " mrad, true error after the burst ", vec_text(r.excursion_before), " mrad");
    char b[200];
    std::snprintf(b, sizeof b, "(a) ok, valid, %d saturated ticks ax3, true err %.3g mrad; ", rep.saturated_ticks[3],
                  1e3 * r.excursion_before[axis]);
    seen += b;
  }
  {
    auto rig = std::make_unique<Rig>();
    const int axis = 2;
    const FaultRun r = run_pass(*rig, kMid, [&](Rig& g, std::int32_t t) {
      g.encoders.burst_sigma[axis] = (t >= kMid && t < kMid + 100) ? S(3e5) : S(0);
    });
    check_servo_fault(*rig, r, Status(StatusCode::out_of_range, axis));
    CHECK(r.tick >= kMid);
    CHECK(r.tick < kMid + 100);
    MESSAGE("noise burst 3e5 counts axis ", axis, ": ", text(r.status), " at tick ", r.tick, "; true error meanwhile ",
            vec_text(r.excursion_before), " mrad");
    seen += "(b) " + text(r.status) + " at +" + std::to_string(r.tick - kMid) + " ticks";
  }
  record("noise burst (a) 2000 cts ax3 / (b) 3e5 cts ax2, 100 ticks @5000",
         "(a) no fault, clamped torques; (b) out_of_range[2] in the burst, drives off", seen);
}

TEST_CASE("fault campaign: a drive fault and a drive that drops out") {
  std::string seen;
  for (const AxisStatus st : {AxisStatus::fault, AxisStatus::comm_error}) {
    auto rig = std::make_unique<Rig>();
    const int axis = 1;
    const FaultRun r = run_pass(*rig, kMid, [&](Rig& g, std::int32_t t) {
      if (t == kMid) g.plant.drives().force_status(axis, st);
    });
    check_servo_fault(*rig, r, Status(StatusCode::drive_fault, axis));
    CHECK(r.tick == kMid);
    // The drive stays refused: a new pass cannot start until the fault is cleared.
    rig->servo.stop(rig->drives);
    CHECK(rig->servo.start_pass(rig->jref, rig->drives) == Status(StatusCode::drive_fault, axis));
    CHECK_FALSE(rig->plant.drives().enabled());
    MESSAGE("drive ", std::string(hal::name(st)), " axis ", axis, ": ", text(r.status), " at tick ", r.tick,
            "; braked, 1000 ticks later the motors moved ", vec_text(r.excursion_after, 1e6), " urad");
    seen += text(r.status) + " @" + std::to_string(r.tick) + "; ";
  }
  {
    // Safe torque off behind the servo's back: the drives report ok but are disabled.
    auto rig = std::make_unique<Rig>();
    const FaultRun r = run_pass(*rig, kMid, [&](Rig& g, std::int32_t t) {
      if (t == kMid) g.plant.drives().disable();
    });
    check_servo_fault(*rig, r, Status(StatusCode::drive_disabled));
    CHECK(r.tick == kMid);
    seen += text(r.status) + " @" + std::to_string(r.tick);
  }
  record("drive fault ax1 (fault / comm_error) / STO @5000", "drive_fault[1] / drive_disabled in the tick, drives off",
         seen);
}

TEST_CASE("fault campaign: torque saturation") {
  std::string seen;
  SUBCASE("a reference jump: saturated, clamped, counted; not a fault") {
    // A 0.05 rad step of joint 6 from sample 1000 on (half the following-error limit).
    auto rig = std::make_unique<Rig>();
    for (std::int32_t k = 1000; k < rig->jref.size(); ++k) {
      Vector q = rig->c.q_d[static_cast<std::size_t>(k)];
      q[5] += S(0.05);
      REQUIRE(rig->jref.set(k, q).ok());
    }
    const FaultRun r = run_pass(*rig, kMid, [](Rig&, std::int32_t) {});
    const auto& rep = rig->servo.report();
    CHECK(r.status.ok());
    CHECK(rep.valid);  // saturation is counted, not a fault (servo.hpp step 8)
    CHECK(rep.saturated_ticks[5] > 0);
    CHECK(rig->drives.worst_command_ratio <= S(1));
    CHECK(rig->drives.worst_applied_ratio <= S(1));
    CHECK(rig->drives.commands_while_disabled == 0);
    MESSAGE("reference jump 0.05 rad joint 6: saturated ticks ", rep.saturated_ticks[5], ", worst |tau|/lim ",
            rig->drives.worst_command_ratio, ", max following error ", vec_text(rep.max_following_error), " mrad");
    seen = "jump: ok, valid, " + std::to_string(rep.saturated_ticks[5]) + " saturated ticks ax5, |tau|/lim <= " +
           std::to_string(rig->drives.worst_command_ratio);
    record("torque saturation: 0.05 rad reference jump ax5", "clamped, counted, pass valid (not a fault)", seen);
  }
  SUBCASE("a torque limit too small to hold the arm: clamped until the following error trips") {
    // From tick 5000 the servo is given 20 N m on joint 2 (its gravity load is ~40 N m).
    auto rig = std::make_unique<Rig>();
    const FaultRun r = run_pass(*rig, kMid, [](Rig& g, std::int32_t t) {
      if (t == kMid) {
        Vector lim = g.plant.drives().torque_limit();
        lim[1] = S(20);
        g.drives.set_limit(lim);
      }
    });
    check_servo_fault(*rig, r, Status(StatusCode::out_of_range, 1));
    const auto& rep = rig->servo.report();
    CHECK(rep.saturated_ticks[1] > 0);
    CHECK(rep.saturated_ticks[1] <= r.tick - kMid);
    MESSAGE("20 N m limit on joint 2 from tick ", kMid, ": ", text(r.status), " at tick ", r.tick, ", saturated ticks ",
            rep.saturated_ticks[1], ", worst |tau|/lim ", rig->drives.worst_command_ratio, ", true error ",
            vec_text(r.excursion_before), " mrad");
    seen = "small limit: " + text(r.status) + " after " + std::to_string(r.tick - kMid) + " ticks, " +
           std::to_string(rep.saturated_ticks[1]) + " saturated, |tau|/lim <= " +
           std::to_string(rig->drives.worst_command_ratio);
    record("torque saturation: 20 N m limit ax1 @5000", "clamped, counted, then out_of_range[1], drives off", seen);
  }
}

TEST_CASE("fault campaign: a non-finite value in the torque path and in the measured log") {
  std::string seen;
  {
    // The gravity model returns NaN on joint 3 from tick 5000: tau is not finite.
    auto rig = std::make_unique<Rig>();
    const FaultRun r = run_pass(*rig, kMid, [](Rig& g, std::int32_t t) {
      if (t == kMid) g.gravity.nan_axis = 2;
    });
    check_servo_fault(*rig, r, Status(StatusCode::non_finite_input, 2));
    CHECK(r.tick == kMid);
    seen = "servo: " + text(r.status) + " @" + std::to_string(r.tick) + ", no NaN reached the drives; ";
  }
  {
    // A measured joint vector that is not finite reaches the learning step (sample 777):
    // refused naming the sample, the joint reference kept.
    auto rig = std::make_unique<Rig>();
    std::vector<Sample> log = clean_pass(*rig);
    log[777][4] = std::numeric_limits<S>::quiet_NaN();
    auto ilc = std::make_unique<contour::TaskIlc<S, kCap>>();
    REQUIRE(ilc->reset(Span<const Sample>(rig->c.q_d.data(), rig->jref.size())).ok());
    const LearningReport<S> lr =
        ilc->update(contour::racer3::model<S>(), rig->c.ref, Span<Sample>(log.data(), std::int32_t(log.size())));
    CHECK(lr.status == Status(StatusCode::non_finite_input, 777));
    CHECK_FALSE(lr.committed);
    CHECK(bit_identical(ilc->joint_reference(), rig->c.q_d));
    seen += "learning: " + text(lr.status) + ", S kept";
  }
  record("non-finite: NaN gravity ax2 @5000; NaN in log sample 777",
         "non_finite_input[2] drives off; non_finite_input[777], S bit-identical", seen);
}

TEST_CASE("fault campaign: inverse kinematics fails partway along the path in a learning update") {
  const contour::SerialChain<S, kDof> model = contour::racer3::model<S>();
  auto rig = std::make_unique<Rig>();
  const std::vector<Sample> good = clean_pass(*rig);
  const Contour& c = rig->c;
  std::string seen;
  // The measured log displaced far at samples k0 .. k0+W-1: joint 3 folded by 0.6 rad,
  // which pulls the TCP ~0.2 m toward the base; the learned compensation pushes the
  // target as far outward, out of the arm's reach.
  const std::int32_t k0 = 1200, w = 100;
  {
    // (a) the library's default options: Q smears the displacement over its neighbours
    //     (zero phase: before k0 too); the update must be refused by an IK guard (or the
    //     step guard, which a jump toward the reach boundary may trip first) at a sample
    //     of the displaced stretch or its filter neighbourhood.
    std::vector<Sample> log = good;
    for (std::int32_t k = k0; k < k0 + w; ++k) log[static_cast<std::size_t>(k)][2] += S(0.6);
    auto ilc = std::make_unique<contour::TaskIlc<S, kCap>>();
    REQUIRE(ilc->reset(Span<const Sample>(c.q_d.data(), c.ref.size())).ok());
    const LearningReport<S> lr = ilc->update(model, c.ref, Span<Sample>(log.data(), std::int32_t(log.size())));
    MESSAGE("IK (default options): ", text(lr.status), " joint ", lr.joint, " ik iterations ", lr.ik.iterations,
            " position error ", lr.ik.position_error, " m");
    const StatusCode code = lr.status.code();
    const bool ik_code = code == StatusCode::ik_not_converged || code == StatusCode::ik_singular ||
                         code == StatusCode::ik_joint_limit;
    CHECK((ik_code || code == StatusCode::learning_rejected));
    CHECK(lr.status.index() >= k0 - lr.pad);
    CHECK(lr.status.index() < k0 + w + lr.pad);
    CHECK_FALSE(lr.committed);
    CHECK(bit_identical(ilc->joint_reference(), c.q_d));
    seen += "(a) " + text(lr.status) + "; ";
  }
  {
    // (b) Q off and the step guard opened (options for tests): sample k0 alone displaced,
    //     joint 1 turned by 1 rad (the TCP 0.45 m to the side), gets a target 0.45 m
    //     beyond the contour, out of reach; the IK guard must name exactly k0.
    std::vector<Sample> log = good;
    log[static_cast<std::size_t>(k0)][0] += S(1.0);
    LearningOptions<S> o;
    o.apply_q = false;
    o.max_joint_step = S(10);
    auto ilc = std::make_unique<contour::TaskIlc<S, kCap>>();
    REQUIRE(ilc->reset(Span<const Sample>(c.q_d.data(), c.ref.size())).ok());
    const LearningReport<S> lr = ilc->update(model, c.ref, Span<Sample>(log.data(), std::int32_t(log.size())), o);
    MESSAGE("IK (Q off, step guard open): ", text(lr.status), " joint ", lr.joint, " ik iterations ",
            lr.ik.iterations, " position error ", lr.ik.position_error, " m");
    const StatusCode code = lr.status.code();
    CHECK((code == StatusCode::ik_not_converged || code == StatusCode::ik_singular ||
           code == StatusCode::ik_joint_limit));
    CHECK(lr.status.index() == k0);
    CHECK_FALSE(lr.committed);
    CHECK(bit_identical(ilc->joint_reference(), c.q_d));
    // The refused update leaves a usable state: the clean log commits afterwards.
    std::vector<Sample> clean = good;
    const LearningReport<S> ok = ilc->update(model, c.ref, Span<Sample>(clean.data(), std::int32_t(clean.size())));
    CHECK(ok.status.ok());
    CHECK(ok.committed);
    seen += "(b) " + text(lr.status) + ", S bit-identical";
  }
  record("IK fails partway: log displaced (a) j3 +0.6 rad at 1200..1299, defaults (b) j1 +1 rad at 1200, Q off",
         "refused naming a sample of the stretch ((b): ik_*[1200]), S bit-identical", seen);
}

TEST_CASE("fault campaign: a learning update that would diverge") {
  // Pass 1: nominal, its update commits S^1. Pass 2 runs S^1 with the PID at half
  // its bandwidth (a much larger error): its update must be refused with
  // learning_diverged, S^1 kept bit for bit.
  const contour::SerialChain<S, kDof> model = contour::racer3::model<S>();
  auto rig = std::make_unique<Rig>();
  const Contour& c = rig->c;
  auto ilc = std::make_unique<contour::TaskIlc<S, kCap>>();
  REQUIRE(ilc->reset(Span<const Sample>(c.q_d.data(), c.ref.size())).ok());
  std::vector<Sample> log = clean_pass(*rig);
  const LearningReport<S> first = ilc->update(model, c.ref, Span<Sample>(log.data(), std::int32_t(log.size())));
  REQUIRE(first.status.ok());
  REQUIRE(first.committed);
  const Span<const Sample> s1 = ilc->joint_reference();
  const std::vector<Sample> kept(s1.begin(), s1.end());
  for (std::int32_t k = 0; k < c.ref.size(); ++k) REQUIRE(rig->jref.set(k, kept[static_cast<std::size_t>(k)]).ok());

  REQUIRE(rig->servo.configure(sim::racer3::servo_config<S>(S(4), kTps)).ok());
  std::vector<Sample> bad = clean_pass(*rig);
  const LearningReport<S> second = ilc->update(model, c.ref, Span<Sample>(bad.data(), std::int32_t(bad.size())));
  MESSAGE("divergence: pass 1 eps_p rms ", 1e3 * first.position_rms, " mm, pass 2 (4 Hz PID) ",
          1e3 * second.position_rms, " mm, orientation ", 1e3 * first.orientation_rms, " -> ",
          1e3 * second.orientation_rms, " mrad: ", text(second.status));
  CHECK(second.status == Status(StatusCode::learning_diverged));
  CHECK_FALSE(second.committed);
  CHECK(second.position_rms > S(1.5) * first.position_rms);
  CHECK(second.best_position_rms == first.position_rms);
  CHECK(second.pass == 2);
  CHECK(bit_identical(ilc->joint_reference(), kept));
  char seen[200];
  std::snprintf(seen, sizeof seen, "%s (rms %.3f -> %.3f mm), S^1 bit-identical", text(second.status).c_str(),
                1e3 * first.position_rms, 1e3 * second.position_rms);
  record("learning would diverge: pass with a 4 Hz PID after a committed update", "learning_diverged, S^1 kept", seen);
}

TEST_CASE("fault campaign: the table") {
  std::string out = "\nfault | expected | seen\n--- | --- | ---\n";
  for (const Row& r : table()) out += r.fault + " | " + r.expected + " | " + r.seen + "\n";
  MESSAGE(out);
}
