// pil, pil_load: processor-in-the-loop run of one simulated experiment on the target,
// in the board's scalar Real (float on the Cortex-M4F, double on the Cortex-M7),
// exactly as the host runs it in that precision
// (sim_host/include/contour/sim/experiment.hpp): per pass, from rest, servo ticks at
// 5 kHz against the lumped-model plant compiled for the target (LumpedPlant<Real, 6>,
// the racer3 parameter set and payload, the seed), the pass log, then the score (Newton
// CEE) and the learning update (pid: none, joint-ilc: JointIlc, ccilc / newton-ilc:
// TaskIlc). It prints summary.json's content and exits 0 (1 when the experiment could not
// run or the contour was refused, 2 for a bad command line).
//
// The two images are this file with two sources of the contour (pil_case_source.hpp,
// chosen by the image's include path): `pil` learns the paper's cases from tables
// generated into flash at build time (flash/); `pil_load` reads a CSV file at run time,
// checks it, and builds its task reference in RAM on the target (file/), and its q_d by
// IK into the learning state (reset_learner).
//
// Command line (semihosting SYS_GET_CMDLINE; qemu -append "..."):
//   --case astroid|ellipse (pil) or FILE.csv (pil_load)
//   --controller pid|joint-ilc|ccilc|newton-ilc --iterations N [--seed S] [--bench]
// --bench adds the target costs (SysTick counts; deterministic under -icount shift=0;
// what a count is depends on the board's SysTick clock, so the loop's line calibrates):
//   target_loop_200000_instructions_counts N    a loop of 200000 instructions
//   target_servo_tick_counts N                  median over the first pass of servo.tick()
//   target_learning_update_per_sample_counts N  the first learning update / samples
//   target_learning_stage_<fk|cee|so3|ik>_counts N  where a sample of the update goes:
//       each stage of C4's update timed on its own over the pass (the joint reference
//       the pass tracked, moved by smooth offsets of 0.1 mrad, as the host's
//       learning_stage_* figures), per sample, the clock's own cost taken off
//
// Memory (what lives where), per learning sample of the contour:
//   the contour  pil: the task reference (ReferenceSample<Real>) and q_d (6 Real) in flash,
//          generated at build time by sim_host/tools/pil_make_tables.cpp; pil_load: in
//          RAM, the task reference in codes (CompactReference), and q_d nowhere
//          but in S^0 (solved there by IK) and, for C2, solved again where it is read
//          (DesiredJoints; file/pil_case_source.hpp);
//   RAM    the learning controller's joint reference S^j (6 Real: 24 B, 48 in double;
//          pil_load: in 16-bit codes against 16-sample chords, 13.9 B, joint_samples.hpp),
//          which the servo tracks directly through a view (no per-pass copy), and the servo's compact
//          pass log (12 B: 16-bit codes of q - S^j[k], compact_log.hpp), which the
//          learning update consumes in place as its work buffer (the error, then the
//          correction, as codes): 36 B (pil_load: 25.9 B).
// Output between the lines "pil summary begin" and "pil summary end" is summary.json.
#include "pil_case_source.hpp"
#include "report_fields.hpp"

#include <contour/dynamics.hpp>
#include <contour/feasibility.hpp>
#include <contour/joint_reference.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/port/board.hpp>
#include <contour/port/cmdline.hpp>
#include <contour/port/console.hpp>
#include <contour/port/number_text.hpp>
#include <contour/port/systick.hpp>
#include <contour/racer3.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/servo.hpp>
#include <contour/sim/controller.hpp>
#include <contour/sim/plant.hpp>
#include <contour/sim/racer3_plant.hpp>
#include <contour/sim/racer3_setup.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <new>

#ifndef CONTOUR_PIL_CAPACITY
#error "CONTOUR_PIL_CAPACITY (grid samples of the largest contour the image holds) must be defined"
#endif

namespace {

namespace console = contour::port;
namespace sim = contour::sim;
namespace pil = contour::pil;
using contour::Span;
using contour::Status;

using Real = contour::port::Real;  // the board's scalar: float (Cortex-M4F), double (Cortex-M7)
constexpr int dof = 6;
constexpr std::int32_t capacity = CONTOUR_PIL_CAPACITY;
// Q's pad at a 500 Hz grid is 23 samples (three time constants), 12 at 1 kHz... the
// host's 256 would only cost RAM: any capacity above the suggestion gives the same pad.
constexpr std::int32_t pad_capacity = 64;
constexpr Real tick_rate_hz = 5000;
constexpr int max_passes = 64;

using Sample = contour::LearningSample<Real>;
using Vector = contour::JointVector<Real, dof>;
using Plant = sim::LumpedPlant<Real, dof>;
using Gravity = contour::RigidBodyGravity<Real, dof>;
using ServoType = contour::Servo<Real, dof, capacity, Gravity, contour::LogFormat::compact>;
using Joints = contour::JointSamples<Real, dof>;
// S^j as the case source's image keeps it: as it is (pil), in 16-bit codes (pil_load).
constexpr contour::JointStorage joint_storage = pil::CaseSource<capacity>::joint_storage;
using JointIlcType = contour::JointIlc<Real, capacity, pad_capacity, joint_storage>;
using TaskIlcType = contour::TaskIlc<Real, capacity, pad_capacity, joint_storage>;

using sim::Controller;
using sim::controller_name;

struct Options {
  bool have_case = false;
  Controller controller = Controller::newton_ilc;
  bool have_controller = false;
  int iterations = -1;
  std::uint64_t seed = 1;
  bool bench = false;
};

struct Figures {
  Real eps_p_rms = 0, eps_p_max = 0, dphi_rms = 0, dtheta_rms = 0, dpsi_rms = 0;  // m, rad
  bool refused = false;  // the update after this pass was refused (zero default: .bss)
  Status refusal{};
  std::int32_t saturated = 0;
};

// --- static state: everything is counted by the size report -----------------------------

const contour::SerialChain<Real, dof> model = contour::racer3::model<Real>();
// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables): the workspaces live in .bss by design
contour::ChainData<Real, dof> chain_data;
Gravity gravity(contour::racer3::rigid_body_model<Real>(sim::racer3::payload_kg<Real>()));
ServoType servo(gravity);
// The contour: the paper's cases in flash (pil), or a file read at run time (pil_load).
pil::CaseSource<capacity> case_source;
// The case's task reference where the case source keeps it (a view of flash tables, or
// the compact reference built in RAM from a file), and the joint reference the servo
// tracks, read where the learning controller keeps it (or q_d itself for pid).
const contour::ReferenceView<Real>* task_reference = nullptr;
contour::JointReferenceView<Real, dof> joint_reference;
// The plant (constructed with the run's seed) and the one learning controller the run
// uses share no storage; each is built in place at run time.
// Before the plant, the feasibility check's scratch lives there (check_contour).
alignas(Plant) alignas(contour::DynamicsData<Real, dof>) unsigned char plant_storage[sizeof(Plant)];
constexpr std::size_t ilc_bytes = std::max(sizeof(JointIlcType), sizeof(TaskIlcType));
constexpr std::size_t ilc_align = std::max(alignof(JointIlcType), alignof(TaskIlcType));
alignas(ilc_align) unsigned char ilc_storage[ilc_bytes];
Figures figures[max_passes];
// The feasibility check's figures (its scratch lives in plant_storage: the check runs
// before the plant is built there).
contour::FeasibilityReport<Real> feasibility;
char cmdline[256];
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

// --- command line --------------------------------------------------------------------------

bool parse_uint(const char* s, std::uint64_t limit, std::uint64_t& out) {
  if (s == nullptr || *s == '\0') return false;
  std::uint64_t v = 0;
  for (; *s != '\0'; ++s) {
    if (*s < '0' || *s > '9') return false;
    v = v * 10u + static_cast<std::uint64_t>(*s - '0');
    if (v > limit) return false;
  }
  out = v;
  return true;
}

int usage(const char* why) {
  console::write("pil: ");
  console::write_line(why);
  console::write("usage: pil --case ");
  console::write(pil::CaseSource<capacity>::words());
  console::write_line(" --controller pid|joint-ilc|ccilc|newton-ilc --iterations N [--seed S] [--bench]");
  return 2;
}

// Splits `line` in place at spaces into at most `max` words; returns their count.
int split_words(char* line, const char** words, int max) {
  int count = 0;
  for (char* p = line; *p != '\0' && count < max;) {
    while (*p == ' ') *p++ = '\0';
    if (*p == '\0') break;
    words[count++] = p;
    while (*p != '\0' && *p != ' ') ++p;
  }
  return count;
}

// One option `a` with the word after it `v` (nullptr at the end), which it consumes by
// advancing i: 0, or usage()'s exit code.
int parse_option(const char* a, const char* v, int& i, Options& o) {
  if (std::strcmp(a, "--case") == 0 && v != nullptr) {
    if (!case_source.choose(v)) return usage("unknown --case");
    o.have_case = true;
    ++i;
  } else if (std::strcmp(a, "--controller") == 0 && v != nullptr) {
    bool found = false;
    for (const Controller c : sim::all_controllers) {
      if (std::strcmp(v, controller_name(c)) == 0) {
        o.controller = c;
        found = true;
      }
    }
    if (!found) return usage("unknown --controller");
    o.have_controller = true;
    ++i;
  } else if (std::strcmp(a, "--iterations") == 0 && v != nullptr) {
    std::uint64_t n = 0;
    if (!parse_uint(v, max_passes - 1, n)) return usage("--iterations is 0 .. 63 on the target");
    o.iterations = static_cast<int>(n);
    ++i;
  } else if (std::strcmp(a, "--seed") == 0 && v != nullptr) {
    if (!parse_uint(v, (1ULL << 62), o.seed)) return usage("--seed needs a whole number >= 0");
    ++i;
  } else if (std::strcmp(a, "--bench") == 0) {
    o.bench = true;
  } else {
    return usage("unknown or incomplete argument");
  }
  return 0;
}

// The semihosting command line; the first word is the image path.
int parse(Options& o) {
  if (!console::semihosting_cmdline(cmdline, sizeof cmdline)) return usage("no semihosting command line");
  const char* words[32];
  const int count = split_words(cmdline, words, 32);
  for (int i = 1; i < count; ++i) {
    if (const int rc = parse_option(words[i], i + 1 < count ? words[i + 1] : nullptr, i, o); rc != 0) return rc;
  }
  if (!o.have_case || !o.have_controller || o.iterations < 0) {
    return usage("--case, --controller and --iterations are required");
  }
  return 0;
}

// --- reporting -----------------------------------------------------------------------------

int fail(const char* what, const Status& s, int pass = -1) {
  console::write("pil: error: ");
  console::write(what);
  if (pass >= 0) {
    console::write(" (pass ");
    console::write_int(pass);
    console::write(")");
  }
  console::write(": ");
  contour::firmware::write_status(s);
  console::write("\n");
  return 1;
}

// A JSON number as summary.json writes it: the index, in double, times 1e3.
void write_number(const char* key, Real si_value) {
  console::write("\"");
  console::write(key);
  console::write("\": ");
  console::write_scientific9(1e3 * static_cast<double>(si_value));
}

// summary.json's "feasibility" member, as the host writes it (report.hpp).
void write_feasibility() {
  const auto number = [](const char* key, Real v, const char* after) {
    console::write("\"");
    console::write(key);
    console::write("\": ");
    console::write_scientific9(static_cast<double>(v));
    console::write(after);
  };
  console::write("  \"feasibility\": {");
  number("worst_speed", feasibility.worst_speed, ", ");
  number("worst_acceleration", feasibility.worst_acceleration, ", ");
  number("worst_torque", feasibility.worst_torque, ", ");
  number("least_position_margin_rad", feasibility.least_position_margin, ", ");
  number("least_singular_value", feasibility.least_singular_value, ", ");
  console::write("\"torque_overload_samples\": ");
  console::write_int(feasibility.torque_overload_samples);
  console::write(", \"worst_torque_sample\": ");
  console::write_int(feasibility.worst_torque_sample);
  console::write(", \"worst_torque_joint\": ");
  console::write_int(feasibility.worst_torque_joint + 1);
  console::write("},\n");
}

// A q_d the arm cannot follow: the sample, the joint, the check, the value and the bound.
int refuse_contour() {
  const contour::FeasibilityReport<Real>& f = feasibility;
  if (f.status.code() != contour::StatusCode::infeasible_reference) return fail("feasibility check", f.status);
  console::write("pil: error: infeasible contour: sample ");
  console::write_int(f.sample);
  if (f.joint >= 0) {
    console::write(", joint ");
    console::write_int(f.joint + 1);
  }
  console::write(": ");
  console::write(contour::name(f.check));
  console::write(": ");
  console::write_scientific9(static_cast<double>(f.value));
  console::write(" ");
  console::write(contour::unit(f.check));
  console::write(", beyond +-");
  console::write_scientific9(static_cast<double>(f.bound));
  console::write("; nothing moved\n");
  return 1;
}

void write_summary(const Options& o, int passes, Real dt) {
  console::write_line("pil summary begin");
  console::write("{\n  \"case\": \"");
  console::write(case_source.name());
  console::write("\",\n  \"controller\": \"");
  console::write(controller_name(o.controller));
  console::write("\",\n  \"precision\": \"");
  console::write(contour::port::precision_name);
  console::write("\",\n  \"plant_precision\": \"");
  console::write(contour::port::precision_name);
  console::write("\",\n  \"reference\": \"");
  console::write(task_reference->compact() ? "compact" : "full");
  console::write("\",\n  \"seed\": ");
  console::write_unsigned(o.seed);
  console::write(",\n  \"grid_rate_hz\": ");
  console::write_scientific9(1.0 / static_cast<double>(dt));
  console::write(",\n  \"tick_rate_hz\": 5000,\n  \"target\": \"");
  console::write(contour::port::target_name);
  console::write(" (qemu ");
  console::write(contour::port::emulator_machine);
  console::write(")\",\n");
  write_feasibility();
  console::write("  \"iterations\": [\n");
  for (int p = 0; p < passes; ++p) {
    const Figures& f = figures[p];
    console::write("    {\"iteration\": ");
    console::write_int(p);
    console::write(", ");
    write_number("eps_p_rms_mm", f.eps_p_rms);
    console::write(", ");
    write_number("eps_p_max_mm", f.eps_p_max);
    console::write(", ");
    write_number("dphi_rms_mrad", f.dphi_rms);
    console::write(", ");
    write_number("dtheta_rms_mrad", f.dtheta_rms);
    console::write(", ");
    write_number("dpsi_rms_mrad", f.dpsi_rms);
    console::write(", \"update_accepted\": ");
    console::write(f.refused ? "false" : "true");
    console::write(", \"note\": \"");
    if (f.refused) {
      console::write("update refused: ");
      contour::firmware::write_status(f.refusal);
    }
    if (f.saturated > 0) {
      if (f.refused) console::write("; ");
      console::write_int(f.saturated);
      console::write(" saturated axis-ticks");
    }
    console::write(p + 1 < passes ? "\"},\n" : "\"}\n");
  }
  console::write("  ]\n}\n");
  console::write_line("pil summary end");
}

// --- the experiment ------------------------------------------------------------------------

// The learning step of one pass behind one out-of-line function, so that the audit
// (port/audit) finds the learning update's stack path by this name.
template <typename Joint, typename Task, typename Model, typename Ref, typename Work, typename Options>
[[gnu::noinline]] contour::LearningReport<Real> pil_learning_update(Joint* joint, Task* task, const Model& chain,
                                                                     const Ref& reference,
                                                                     const contour::DesiredJoints<Real>& joints_d,
                                                                     const Work& log, const Options& options) {
  return joint != nullptr ? joint->update(chain, reference, joints_d, log, options)
                          : task->update(chain, reference, log, options);
}

// The first pass's servo ticks in SysTick counts: a histogram of 1-count bins over a
// window centred on an early tick (the counts of a pass spread over a few hundred;
// ticks outside the window are counted and reported), for their median.
struct TickHistogram {
  static constexpr std::uint32_t bins = 1024;
  std::uint16_t count[bins] = {};
  std::uint32_t base = 0, below = 0, above = 0, total = 0;

  void add(std::int32_t tick, std::uint32_t spent) {
    if (tick == 8) base = spent > bins / 2 ? spent - bins / 2 : 0;
    if (tick < 8) return;
    if (spent < base) {
      ++below;
    } else if (spent - base >= bins) {
      ++above;
    } else {
      ++count[spent - base];
    }
    ++total;
  }

  [[nodiscard]] std::uint32_t median() const {
    std::uint32_t seen = below, at = 0;
    const std::uint32_t half = (total + 1u) / 2u;
    for (std::uint32_t b = 0; b < bins && seen < half; ++b) {
      seen += count[b];
      at = base + b;
    }
    return at;
  }
};

// What the bench measures and prints at the end.
struct Bench {
  std::uint64_t update_counts = 0;
  bool update_measured = false;
};

// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables): in .bss by design
TickHistogram tick_histogram;
Bench bench;
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

// The learning controller of the run, built in place (none for pid), the joint
// reference the servo tracks (its S^j, or q_d itself) and q_d as C2 reads it.
struct Learner {
  JointIlcType* joint = nullptr;
  TaskIlcType* task = nullptr;
  Joints tracked;
  contour::DesiredJoints<Real> q_d{Span<const Sample>()};
};

// S^0 of `ilc`: the table q_d, or (an empty table: a contour read at run time) the IK of
// the task reference solved straight into S, which then holds the only q_d there is.
template <typename Ilc>
int reset_learner(Ilc& ilc, Span<const Sample> q_d) {
  if (q_d.size() > 0) {
    if (const Status s = ilc.reset(q_d); !s.ok()) return fail("learning", s);
    return 0;
  }
  const Status ik = ilc.reset_by_ik(model, *task_reference, contour::racer3::contour_seed<Real>());
  if (ik.ok()) return 0;
  const contour::StatusCode c = ik.code();
  if (c != contour::StatusCode::ik_not_converged && c != contour::StatusCode::ik_singular &&
      c != contour::StatusCode::ik_joint_limit) {
    return fail("learning", ik);
  }
  console::write("pil: error: unreachable contour: sample ");
  console::write_int(ik.index());
  console::write(": ");
  console::write(ik.message());
  console::write("; nothing moved\n");
  return 1;
}

int make_learner(const Options& o, Span<const Sample> q_d, Learner& l) {
  l.tracked = q_d;
  l.q_d = q_d.size() > 0 ? contour::DesiredJoints<Real>(q_d) : contour::DesiredJoints<Real>(model, *task_reference);
  if (o.controller == Controller::joint_ilc) {
    // Placement new into static storage: nothing is owned, nothing is ever deleted.
    l.joint = new (ilc_storage) JointIlcType();  // NOLINT(cppcoreguidelines-owning-memory)
    if (const int rc = reset_learner(*l.joint, q_d); rc != 0) return rc;
    l.tracked = l.joint->joint_samples();
  } else if (o.controller != Controller::pid || q_d.size() == 0) {
    // NOLINTNEXTLINE(cppcoreguidelines-owning-memory): placement new into static storage, as above
    TaskIlcType* task = new (ilc_storage) TaskIlcType(
        o.controller == Controller::ccilc ? contour::TaskErrorEstimate::line : contour::TaskErrorEstimate::newton);
    if (const int rc = reset_learner(*task, q_d); rc != 0) return rc;
    l.tracked = task->joint_samples();
    // pid on a contour read at run time: the controller only holds q_d (S^0), never updated.
    if (o.controller != Controller::pid) l.task = task;
  }
  return 0;
}

// The start of every pass: at rest, the motors at q_d[0], the links sagging by G/K.
int rest_state(const sim::PlantParameters<Real, dof>& parameters, const Joints& q_d,
               Plant::State& start) {
  start.theta_m = q_d[0];
  start.q = start.theta_m;
  contour::DynamicsData<Real, dof> dyn;
  for (int it = 0; it < 3; ++it) {
    Vector g;
    if (const Status s = contour::gravity_torque(parameters.arm, dyn, start.q, g); !s.ok()) {
      return fail("gravity at the start", s);
    }
    start.q = start.theta_m - g.cwiseQuotient(parameters.drive.stiffness);
  }
  return 0;
}

// 4. One pass from rest; the first pass's ticks timed when benchmarking.
int run_ticks(const Options& o, int pass, Plant& plant, const Plant::State& start) {
  if (const Status s = plant.reset(start); !s.ok()) return fail("plant reset", s, pass);
  if (const Status s = servo.start_pass(joint_reference, plant.drives()); !s.ok()) return fail("start", s, pass);
  const std::int32_t ticks = joint_reference.pass_ticks();
  Status fault;
  for (std::int32_t t = 0; t < ticks; ++t) {
    if (o.bench && pass == 0) {
      const std::uint64_t before = console::systick_now();
      fault = servo.tick(plant.encoders(), plant.drives());
      tick_histogram.add(t, static_cast<std::uint32_t>(console::systick_now() - before));
    } else {
      fault = servo.tick(plant.encoders(), plant.drives());
    }
    if (!fault.ok()) break;
    if (const Status s = plant.advance(); !s.ok()) return fail("plant", s, pass);
  }
  servo.stop(plant.drives());
  if (!fault.ok() || servo.log_size() != joint_reference.size()) return fail("servo fault", fault, pass);
  return 0;
}

// 5. Score (every controller the same way) and learn; the log is the work buffer. A
// committed update changed S^j in place: the servo's view already shows S^{j+1}.
int score_or_learn(const Options& o, int pass, const Learner& l, const contour::LearningOptions<Real>& learning) {
  const bool last = pass == o.iterations;
  const contour::CompactPassLog<Real, dof> work = servo.compact_log();
  Figures& f = figures[pass];
  contour::PerformanceIndexes<Real> indexes;
  if (last || o.controller == Controller::pid) {
    const contour::Result<contour::PerformanceIndexes<Real>> scored =
        contour::score_pass(model, chain_data, *task_reference, work, l.tracked, learning.cee);
    if (!scored.ok()) return fail("score", scored.status(), pass);
    indexes = scored.value();
  } else {
    const std::uint64_t before = o.bench ? console::systick_now() : 0u;
    const contour::LearningReport<Real> r = pil_learning_update(l.joint, l.task, model, *task_reference, l.q_d, work, learning);
    if (o.bench && !bench.update_measured) {
      bench.update_counts = console::systick_now() - before;
      bench.update_measured = true;
    }
    indexes = r.indexes;
    f.refused = !r.committed;
    if (!r.committed) f.refusal = r.status;
  }
  f.eps_p_rms = indexes.eps_p_rms;
  f.eps_p_max = indexes.eps_p_max;
  f.dphi_rms = indexes.dphi_rms;
  f.dtheta_rms = indexes.dtheta_rms;
  f.dpsi_rms = indexes.dpsi_rms;
  for (int i = 0; i < dof; ++i) f.saturated += servo.report().saturated_ticks[static_cast<std::size_t>(i)];
  return 0;
}

void report_pass(int pass, const Figures& f) {
  console::write("pil pass ");
  console::write_int(pass);
  console::write(" eps_p_rms_mm ");
  console::write_scientific9(1e3 * static_cast<double>(f.eps_p_rms));
  console::write(" max_following_error_mrad ");
  console::write_scientific9(1e3 * static_cast<double>(servo.report().max_following_error.maxCoeff()));
  console::write(f.refused ? " (update refused)\n" : "\n");
}

// Counts of one stage a sample: the clock read around it, less the read's own cost.
struct StageClock {
  std::uint64_t total = 0;
  std::uint64_t started = 0;
  void start() { started = console::systick_now(); }
  void stop() { total += console::systick_now() - started; }
};

struct StageClocks {
  StageClock fk, cee, so3, ik;
};

// One sample of the stages below; false when one of them fails (the figures then stop).
bool time_sample(std::int32_t k, const Vector& q, contour::GridPoint<Real>& guess,
                 contour::WindowCertificate<Real>& certificate, StageClocks& clocks, Real& sink) {
  const contour::NewtonCeeOptions<Real> options;
  clocks.fk.start();
  const Status f = contour::forward_kinematics(model, chain_data, q);
  clocks.fk.stop();
  if (!f.ok()) return false;
  const contour::Pose<Real> tcp = chain_data.tcp;
  contour::ContourError<Real> e;
  clocks.cee.start();
  const Status c =
      contour::newton_contour_error(*task_reference, k, tcp.position, tcp.rotation, options, e, &guess, &certificate);
  clocks.cee.stop();
  if (!c.ok()) return false;
  guess = contour::next_guess(*task_reference, e.t_star);
  contour::Pose<Real> target;
  clocks.so3.start();
  const contour::Vec3<Real> w = contour::so3_log(e.rotation);
  target.position = tcp.position + e.position;
  target.rotation.noalias() = contour::so3_exp<Real>(w) * tcp.rotation;
  clocks.so3.stop();
  Vector solution;
  clocks.ik.start();
  const Status s = contour::solve_inverse_kinematics(model, chain_data, target, q, contour::IkOptions<Real>{}, solution);
  clocks.ik.stop();
  if (s.ok()) sink += solution[0];
  return true;
}

// The stages of C4's update (learning.hpp) one by one, sample by sample over the pass:
// forward kinematics of the measured joints, the Newton CEE from the previous sample's
// t*, the rotation log of the error and the exp of the correction, the inverse
// kinematics seeded from the measured joints. The measured joints are the tracked
// reference plus 1e-4 sin(0.003 k + i) rad, as the host bench's pass.
void report_stages(const Joints& tracked) {
  const std::int32_t n = tracked.size();
  StageClocks clocks;
  StageClock empty;
  for (int i = 0; i < 64; ++i) {
    empty.start();
    empty.stop();
  }
  const std::uint64_t overhead = empty.total / 64u;
  contour::GridPoint<Real> guess = task_reference->at_sample(0);
  contour::WindowCertificate<Real> certificate;  // as the update's pass carries it
  Real sink = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    Vector q = tracked[k];
    for (int i = 0; i < dof; ++i) q[i] += Real(1e-4) * std::sin(Real(0.003) * static_cast<Real>(k) + static_cast<Real>(i));
    if (!time_sample(k, q, guess, certificate, clocks, sink)) {
      console::write_line("pil bench: a stage failed; no stage figures");
      return;
    }
  }
  const auto line = [&](const char* name, const StageClock& clock) {
    const std::uint64_t net = clock.total > overhead * static_cast<std::uint64_t>(n)
                                  ? clock.total - overhead * static_cast<std::uint64_t>(n)
                                  : 0u;
    console::write(name);
    console::write_unsigned((net + static_cast<std::uint64_t>(n) / 2u) / static_cast<std::uint64_t>(n));
    console::write("\n");
  };
  line("target_learning_stage_fk_counts ", clocks.fk);
  line("target_learning_stage_cee_counts ", clocks.cee);
  line("target_learning_stage_so3_counts ", clocks.so3);
  line("target_learning_stage_ik_counts ", clocks.ik);
  if (sink == Real(12345)) console::write("\n");
}

void report_bench(std::int32_t n, const Joints& tracked) {
  // What a count is: a loop of 2 x 100000 instructions (subs + bne), timed the same way.
  std::uint32_t loops = 100000u;
  const std::uint64_t loop_start = console::systick_now();
  asm volatile(
      "1:\n\t"
      "subs %[n], %[n], #1\n\t"
      "bne 1b"
      : [n] "+r"(loops)
      :
      : "cc");
  const std::uint64_t loop_counts = console::systick_now() - loop_start;
  console::write("target_loop_200000_instructions_counts ");
  console::write_unsigned(loop_counts);
  console::write("\n");
  console::write("target_servo_tick_counts ");
  console::write_unsigned(tick_histogram.median());
  console::write("\n");
  if (tick_histogram.below + tick_histogram.above > 0u) {
    console::write("pil bench: ticks outside the histogram window: ");
    console::write_unsigned(tick_histogram.below + tick_histogram.above);
    console::write("\n");
  }
  if (!bench.update_measured) {
    console::write_line("pil bench: no learning update ran (pid, or --iterations 0)");
    return;
  }
  console::write("target_learning_update_per_sample_counts ");
  console::write_unsigned((bench.update_counts + static_cast<std::uint64_t>(n) / 2u) / static_cast<std::uint64_t>(n));
  console::write("\n");
  console::write("pil bench: learning update total counts ");
  console::write_unsigned(bench.update_counts);
  console::write(" over ");
  console::write_int(n);
  console::write(" samples\n");
  report_stages(tracked);
}

// q_d within the arm's limits (feasibility.hpp), as the host runner checks it; 0, or 1
// after the refusal's message.
int check_contour(const Joints& q_d, Real dt) {
  using Scratch = contour::DynamicsData<Real, dof>;
  static_assert(sizeof(Scratch) <= sizeof(Plant), "the check's scratch borrows the plant's storage");
  Scratch& dynamics_data = *new (plant_storage) Scratch();
  feasibility = contour::check_feasibility(model, chain_data, gravity.model(), dynamics_data,
                                           contour::racer3::motion_limits<Real>(), q_d, dt);
  dynamics_data.~Scratch();
  return feasibility.status.ok() ? 0 : refuse_contour();
}

int run(const Options& o) {
  // 1. The original task reference and q_d (pil_case_source.hpp: flash tables, or a file
  // read and checked at run time, whose q_d the learning state solves by IK, below).
  Span<const Sample> q_d;
  Real dt = 0;
  std::int32_t ticks_per_sample = 0;  // servo ticks a grid sample
  if (const int rc = case_source.load(tick_rate_hz, task_reference, q_d, dt, ticks_per_sample); rc != 0) return rc;
  // The learning state, S^0 = q_d, and the joint reference the servo tracks.
  Learner learner;
  if (const int rc = make_learner(o, q_d, learner); rc != 0) return rc;
  const Joints start_joints = learner.tracked;  // q_d (S^0: no pass has run)
  const std::int32_t n = start_joints.size();
  // 2. Before anything moves: q_d within the arm's limits.
  if (const int rc = check_contour(start_joints, dt); rc != 0) return rc;

  // 3. The plant, the servo and the learning state: one parameter set for everything.
  const sim::PlantParameters<Real, dof> plant_parameters =
      sim::racer3::plant_parameters<Real>(sim::racer3::payload_kg<Real>());
  Plant& plant = *new (plant_storage) Plant(plant_parameters, o.seed);
  if (const Status s = servo.configure(sim::racer3::servo_config<Real>(sim::racer3::pid_bandwidth_hz<Real>(),
                                                                         ticks_per_sample));
      !s.ok()) {
    return fail("servo configuration", s);
  }
  // The servo reads S^j where the learning controller keeps it.
  if (const Status s = joint_reference.attach(learner.tracked, ticks_per_sample, Real(1) / tick_rate_hz); !s.ok()) {
    return fail("joint reference", s);
  }
  const contour::LearningOptions<Real> learning{};
  Plant::State start;
  if (const int rc = rest_state(plant_parameters, start_joints, start); rc != 0) return rc;

  for (int pass = 0; pass <= o.iterations; ++pass) {
    if (const int rc = run_ticks(o, pass, plant, start); rc != 0) return rc;
    if (const int rc = score_or_learn(o, pass, learner, learning); rc != 0) return rc;
    report_pass(pass, figures[pass]);
  }
  write_summary(o, o.iterations + 1, dt);
  if (o.bench) report_bench(n, learner.tracked);
  return 0;
}

}  // namespace

int main() {
  Options o;
  if (const int rc = parse(o); rc != 0) return rc;
  if (o.bench) console::systick_start();
  return run(o);
}
