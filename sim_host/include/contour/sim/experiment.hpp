// One simulated experiment of the paper (Section IV): an arm repeats a contour N + 1
// times under one controller, C1 (pid), C2 (joint-ilc), C3 (ccilc) or C4 (newton-ilc),
// and every pass is scored the same way, with the Newton contouring error and the
// synchronized orientation error against the original reference (learning.hpp).
//
// The loop of one pass, at the 5 kHz tick:
//     servo.tick(plant.encoders(), drives)   latch, PID + G(q), command (servo.hpp)
//     plant.advance()                         4 RK4 substeps of the lumped model (plant.hpp)
// Every pass starts from rest at the first sample of the original joint reference
// (the paper's Assumption 1, eq. 12). The servo logs the measured joints at the grid
// samples; the learning update (C2-C4) reads them and writes the next joint reference.
//
// The measured pose is F(q) of the measured joints (the motor-side encoders over the
// gears), as on the real arm: what the controller can see is what is scored and learned.
// The link side of the transmissions (their deflection, tens of microradians) is not
// seen by either.
//
// Precision: the library (servo, contour error, learning, kinematics) runs in S (float
// or double); the plant, the simulated physics, runs in double, and the drive adapter
// below converts the servo's torque command. Option plant_float runs the plant in float
// too, as the processor-in-the-loop image runs it on the Cortex-M4F (port/firmware/pil):
// the float plant draws its noise with other words of the random stream (24-bit
// uniforms, plant.hpp) and resolves the motor angle to ~2e-7 rad, so its figures differ
// from the double plant's by about 1-2 %, not by rounding.
#pragma once

#include "contour/contour_error.hpp"
#include "contour/dynamics.hpp"
#include "contour/joint_reference.hpp"
#include "contour/kinematics.hpp"
#include "contour/learning.hpp"
#include "contour/paper_cases.hpp"
#include "contour/racer3.hpp"
#include "contour/racer3_dynamics.hpp"
#include "contour/servo.hpp"
#include "contour/sim/csv_reference.hpp"
#include "contour/sim/plant.hpp"
#include "contour/sim/racer3_plant.hpp"
#include "contour/sim/racer3_setup.hpp"
#include "contour/sim/report.hpp"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace contour::sim {

enum class Controller { pid, joint_ilc, ccilc, newton_ilc };

inline const char* controller_name(Controller c) {
  switch (c) {
    case Controller::pid: return "pid";
    case Controller::joint_ilc: return "joint-ilc";
    case Controller::ccilc: return "ccilc";
    case Controller::newton_ilc: return "newton-ilc";
  }
  return "?";
}

// The paper's label of each controller.
inline const char* controller_label(Controller c) {
  switch (c) {
    case Controller::pid: return "C1";
    case Controller::joint_ilc: return "C2";
    case Controller::ccilc: return "C3";
    case Controller::newton_ilc: return "C4";
  }
  return "?";
}

inline bool parse_controller(const std::string& s, Controller& out) {
  for (const Controller c : {Controller::pid, Controller::joint_ilc, Controller::ccilc, Controller::newton_ilc}) {
    if (s == controller_name(c) || s == controller_label(c)) {
      out = c;
      return true;
    }
  }
  return false;
}

struct ExperimentOptions {
  std::string case_name = "ellipse";  // ellipse | astroid | a CSV file
  Controller controller = Controller::newton_ilc;
  int iterations = 10;  // learning iterations: passes 0 .. iterations
  std::uint64_t seed = 1;
  bool use_float = false;
  bool plant_float = false;  // the plant in float too (as on the PIL target)
  double grid_rate_hz = 1000;  // learning grid; the 5 kHz tick must be a multiple of it
  std::string out_dir;         // empty: write nothing
  bool progress = true;        // a line per pass on stderr
  bool plots = true;
  // The PID bandwidth, Hz; 0 = racer3::pid_bandwidth_hz(), the one parameter set. Other
  // values are for calibration studies only.
  double pid_bandwidth_hz = 0;
  // Multipliers of the plant's seeded torque disturbance and encoder noise (1 = the
  // parameter set); 0 switches them off, to see what limits the learned error.
  double disturbance_scale = 1;
  // Also score every pass at each 5 kHz tick in double, against the case sampled at
  // 5 kHz (paper cases only): the evidence that the learning grid does not distort the
  // figures (IterationFigures::tick_*).
  bool evaluate_ticks = false;
  double noise_scale = 1;
  // The firmware's storage (port/firmware/pil): the servo's compact 16-bit log and the
  // learning update from it (compact_log.hpp). Float only (use_float).
  bool compact_log = false;
};

struct ExperimentResult {
  int exit_code = 0;  // 0 ok; 1 the experiment could not run (message in error)
  std::string error;
  std::vector<IterationFigures> passes;
  double seconds = 0;  // wall time
  std::int32_t samples = 0;
  std::int32_t scored_samples = 0;
};

inline constexpr double tick_rate_hz = 5000;
// Grid samples a contour may have on the host: 60 s at 1 kHz, 12 s at 5 kHz.
inline constexpr std::int32_t host_grid_capacity = 60001;

// The plant's drives (scalar P) seen with the servo's scalar type S.
template <typename S, typename P = double>
class DriveAdapter {
 public:
  using Vector = JointVector<S, racer3::dof>;
  explicit DriveAdapter(PlantDrives<P, racer3::dof>& drives) : drives_(&drives) {}
  [[nodiscard]] Status enable() { return drives_->enable(); }
  void disable() { drives_->disable(); }
  [[nodiscard]] bool enabled() const { return drives_->enabled(); }
  void command(const Vector& tau) { drives_->command(tau.template cast<P>()); }
  [[nodiscard]] hal::AxisStatus status(int axis) const { return drives_->status(axis); }
  // The plant sets its limits at reset(): read them each time.
  [[nodiscard]] const Vector& torque_limit() const {
    limit_ = drives_->torque_limit().template cast<S>();
    return limit_;
  }

 private:
  PlantDrives<P, racer3::dof>* drives_;
  mutable Vector limit_ = Vector::Zero();
};

namespace detail {

inline std::string status_text(const Status& s) {
  std::string out = s.message();
  if (s.index() != Status::no_index) out += " (index " + std::to_string(s.index()) + ")";
  return out;
}

// The task reference of a case at the grid rate; an error message on failure.
template <typename S, std::int32_t N>
std::string load_case(const std::string& name, double rate, SampledReference<S, N>& ref) {
  Status s;
  if (name == "ellipse") {
    s = paper::sample_reference(paper::Case1Ellipse<double>{}, S(rate), ref);
  } else if (name == "astroid") {
    s = paper::sample_reference(paper::Case2Astroid<double>{}, S(rate), ref);
  } else {
    const CsvReferenceReport r = load_csv_reference(name, ref);
    if (!r.ok()) return name + ": " + r.message;
    const double ticks = double(ref.dt()) * tick_rate_hz;
    if (std::abs(ticks - std::round(ticks)) > 1e-3 || std::round(ticks) < 1) {
      return name + ": sample spacing " + std::to_string(double(ref.dt())) +
             " s is not a whole number of 0.2 ms servo ticks";
    }
    return "";
  }
  if (!s.ok()) return "case " + name + ": " + status_text(s);
  return "";
}

}  // namespace detail

// Runs the experiment in scalar type S, the plant in P. Writes DIR/summary.json,
// DIR/trace.csv (the last pass), DIR/trace_iteration0.csv and the plots when
// opt.out_dir is set.
template <typename S, typename P = double, LogFormat Format = LogFormat::dense>
ExperimentResult run_experiment(const ExperimentOptions& opt) {
  using Sample = LearningSample<S>;
  constexpr int dof = racer3::dof;
  constexpr std::int32_t capacity = host_grid_capacity;
  using Vector = JointVector<S, dof>;
  ExperimentResult result;
  const auto started = std::chrono::steady_clock::now();
  const auto fail = [&](const std::string& message) {
    result.exit_code = 1;
    result.error = message;
    return result;
  };

  // 1. The original task reference, on the learning grid (or the CSV's own grid).
  auto ref = std::make_unique<SampledReference<S, capacity>>();
  if (const std::string e = detail::load_case(opt.case_name, opt.grid_rate_hz, *ref); !e.empty()) return fail(e);
  const double ticks_real = double(ref->dt()) * tick_rate_hz;
  const std::int32_t ticks_per_sample = static_cast<std::int32_t>(std::lround(ticks_real));
  if (ticks_per_sample < 1 || std::abs(ticks_real - ticks_per_sample) > 1e-3) {
    return fail("grid rate " + std::to_string(opt.grid_rate_hz) + " Hz does not divide the 5 kHz tick");
  }
  const std::int32_t n = ref->size();
  result.samples = n;
  result.scored_samples = ref->metric_end() - ref->metric_begin();

  // 2. The original joint reference q_d by inverse kinematics, warm-started along the path.
  const SerialChain<S, dof> model = contour::racer3::model<S>();
  ChainData<S, dof> data;
  std::vector<Sample> q_d(static_cast<std::size_t>(n));
  if (const Status s = joint_reference_by_ik(model, data, *ref, contour::racer3::contour_seed<S>(), IkOptions<S>{},
                                             Span<Sample>(q_d.data(), n));
      !s.ok()) {
    const std::int32_t k = s.index();
    const Vec3<S> p = k >= 0 && k < n ? ref->sample_position(k) : Vec3<S>::Zero();
    return fail("unreachable contour: sample " + std::to_string(k) + " (t = " + std::to_string(double(ref->time(k))) +
                " s, x y z = " + std::to_string(double(p.x())) + " " + std::to_string(double(p.y())) + " " +
                std::to_string(double(p.z())) + "): " + detail::status_text(Status(s.code())));
  }

  // 3. The plant, the servo and the learning state. One parameter set for everything.
  PlantParameters<P, dof> plant_parameters = racer3::plant_parameters<P>(racer3::payload_kg<P>());
  plant_parameters.disturbance_rms *= static_cast<P>(opt.disturbance_scale);
  plant_parameters.encoder_noise_counts *= static_cast<P>(opt.noise_scale);
  LumpedPlant<P, dof> plant(plant_parameters, opt.seed);
  DriveAdapter<S, P> drives(plant.drives());
  RigidBodyGravity<S, dof> gravity(contour::racer3::rigid_body_model<S>(racer3::payload_kg<S>()));
  using ServoType = Servo<S, dof, capacity, RigidBodyGravity<S, dof>, Format>;
  constexpr bool compact = Format == LogFormat::compact;
  auto servo = std::make_unique<ServoType>(gravity);
  if (const Status s = servo->configure(racer3::servo_config<S>(
          opt.pid_bandwidth_hz > 0 ? S(opt.pid_bandwidth_hz) : racer3::pid_bandwidth_hz<S>(), ticks_per_sample));
      !s.ok()) {
    return fail("servo configuration: " + detail::status_text(s));
  }
  auto joint_reference = std::make_unique<JointReference<S, dof, capacity>>();
  if (const Status s = joint_reference->reset(ticks_per_sample, S(1) / S(tick_rate_hz)); !s.ok()) {
    return fail("joint reference: " + detail::status_text(s));
  }
  for (std::int32_t k = 0; k < n; ++k) {
    if (const Status s = joint_reference->push_back(q_d[static_cast<std::size_t>(k)]); !s.ok()) {
      return fail("joint reference: " + detail::status_text(s));
    }
  }
  auto joint_ilc = std::make_unique<JointIlc<S, capacity>>();
  auto task_ilc = std::make_unique<TaskIlc<S, capacity>>(
      opt.controller == Controller::ccilc ? TaskErrorEstimate::line : TaskErrorEstimate::newton);
  const Span<const Sample> q_d_span(q_d.data(), n);
  if (const Status s = joint_ilc->reset(q_d_span); !s.ok()) return fail("learning: " + detail::status_text(s));
  if (const Status s = task_ilc->reset(q_d_span); !s.ok()) return fail("learning: " + detail::status_text(s));
  const LearningOptions<S> learning{};

  std::vector<Sample> work(static_cast<std::size_t>(n));
  std::vector<TraceRow> trace, first_trace;
  // The start of every pass: at rest, the motors (what the encoders see) at q_d[0] and
  // the links sagging under gravity by the transmission deflection G/K, as the servo
  // would hold them.
  typename LumpedPlant<P, dof>::State start;
  {
    start.theta_m = q_d[0].template cast<P>();
    start.q = start.theta_m;
    DynamicsData<P, dof> dyn;
    for (int it = 0; it < 3; ++it) {
      JointVector<P, dof> g;
      if (const Status s = gravity_torque(plant_parameters.arm, dyn, start.q, g); !s.ok()) {
        return fail("gravity at the start: " + detail::status_text(s));
      }
      start.q = start.theta_m - g.cwiseQuotient(plant_parameters.drive.stiffness);
    }
  }

  // The 5 kHz evaluation: the case at every tick, in double.
  std::unique_ptr<SampledReference<double, capacity>> tick_ref;
  std::vector<LearningSample<double>> tick_q;
  const SerialChain<double, dof> model_double = contour::racer3::model<double>();
  ChainData<double, dof> data_double;
  if (opt.evaluate_ticks) {
    tick_ref = std::make_unique<SampledReference<double, capacity>>();
    if (opt.case_name != "ellipse" && opt.case_name != "astroid") {
      return fail("evaluation at every tick needs a paper case (ellipse or astroid)");
    }
    if (const std::string e = detail::load_case(opt.case_name, tick_rate_hz, *tick_ref); !e.empty()) return fail(e);
    tick_q.reserve(static_cast<std::size_t>(tick_ref->size()));
  }

  for (int pass = 0; pass <= opt.iterations; ++pass) {
    // 4. One pass from rest.
    if (const Status s = plant.reset(start); !s.ok()) return fail("plant reset: " + detail::status_text(s));
    if (const Status s = servo->start_pass(*joint_reference, drives); !s.ok()) {
      return fail("pass " + std::to_string(pass) + ": start: " + detail::status_text(s));
    }
    const std::int32_t ticks = joint_reference->pass_ticks();
    Status fault;
    tick_q.clear();
    const auto record = [&](const typename ServoType::TickData& d) {
      if (opt.evaluate_ticks && d.in_pass) tick_q.push_back(d.q.template cast<double>());
    };
    for (std::int32_t t = 0; t < ticks; ++t) {
      fault = servo->tick(plant.encoders(), drives, record);
      if (!fault.ok()) break;
      if (const Status s = plant.advance(); !s.ok()) return fail("plant: " + detail::status_text(s));
    }
    servo->stop(drives);
    if (!fault.ok() || servo->log_size() != n) {
      const auto& rep = servo->report();
      std::string err;
      for (int i = 0; i < dof; ++i) err += " " + std::to_string(double(rep.max_following_error[i]));
      return fail("pass " + std::to_string(pass) + ": servo fault at tick " + std::to_string(rep.ticks_run) + " of " +
                  std::to_string(ticks) + ": " + detail::status_text(fault) + "; largest following errors (rad):" +
                  err);
    }
    // The logged joints: copied into the work buffer (dense), or decoded from the
    // compact log's codes against the reference the pass tracked.
    CompactPassLog<S, dof> codes;
    if constexpr (compact) {
      codes = servo->compact_log();
    } else {
      const Span<const typename ServoType::LogSample> log = servo->log();
      for (std::int32_t k = 0; k < n; ++k) work[static_cast<std::size_t>(k)] = log[k];
    }
    const auto logged = [&](std::int32_t k) -> Vector {
      if constexpr (compact) {
        return joint_reference->sample(k) + decode16<S, dof>(codes.codes[k], codes.lsb);
      } else {
        return work[static_cast<std::size_t>(k)];
      }
    };

    // 5. Score (every controller the same way) and learn.
    const bool last = pass == opt.iterations;
    const bool keep_trace = last || pass == 0;
    std::vector<TraceRow>* rows = pass == 0 && !last ? &first_trace : &trace;
    if (keep_trace) rows->clear();
    const auto visit = [&](std::int32_t k, const Pose<S>& tcp, const ContourError<S>& e) {
      if (!keep_trace || k < ref->metric_begin() || k >= ref->metric_end()) return;
      TraceRow r;
      r.t = double(ref->time(k));
      const Vec3<S> rp = ref->sample_position(k);
      const Quat<S> rq = ref->sample_orientation(k);
      const Quat<S> aq = quaternion_from_rotation(tcp.rotation);
      const double ref_values[7] = {double(rp.x()), double(rp.y()), double(rp.z()), double(rq.w()),
                                    double(rq.x()), double(rq.y()), double(rq.z())};
      const double actual_values[7] = {double(tcp.position.x()), double(tcp.position.y()), double(tcp.position.z()),
                                       double(aq.w()), double(aq.x()), double(aq.y()), double(aq.z())};
      for (int i = 0; i < 7; ++i) {
        r.ref[i] = ref_values[i];
        r.actual[i] = actual_values[i];
      }
      const Vector q = logged(k);  // called before the update overwrites sample k
      for (int i = 0; i < dof; ++i) r.q[i] = double(q[i]);
      for (int i = 0; i < 3; ++i) {
        r.eps[i] = double(e.position[i]);
        r.eps[3 + i] = double(e.angles[i]);
      }
      rows->push_back(r);
    };
    IterationFigures figures;
    figures.iteration = pass;
    PerformanceIndexes<S> indexes;
    const Span<Sample> work_span(work.data(), n);
    if (last || opt.controller == Controller::pid) {
      Result<PerformanceIndexes<S>> scored = Status(StatusCode::invalid_argument);
      if constexpr (compact) {
        scored = score_pass(model, data, *ref, codes, joint_reference->samples(), learning.cee, visit);
      } else {
        scored = score_pass(model, data, *ref, Span<const Sample>(work.data(), n), learning.cee, visit);
      }
      if (!scored.ok()) return fail("pass " + std::to_string(pass) + ": score: " + detail::status_text(scored.status()));
      indexes = scored.value();
    } else {
      LearningReport<S> r;
      if constexpr (compact) {
        r = opt.controller == Controller::joint_ilc ? joint_ilc->update(model, *ref, q_d_span, codes, learning, visit)
                                                    : task_ilc->update(model, *ref, codes, learning, visit);
      } else {
        r = opt.controller == Controller::joint_ilc ? joint_ilc->update(model, *ref, q_d_span, work_span, learning, visit)
                                                    : task_ilc->update(model, *ref, work_span, learning, visit);
      }
      indexes = r.indexes;
      figures.accepted = r.committed;
      if (!r.committed) figures.note = std::string("update refused: ") + detail::status_text(r.status);
      if (r.committed) {
        const Span<const Sample> next =
            opt.controller == Controller::joint_ilc ? joint_ilc->joint_reference() : task_ilc->joint_reference();
        for (std::int32_t k = 0; k < n; ++k) {
          if (const Status s = joint_reference->set(k, next[k]); !s.ok()) {
            return fail("joint reference update: " + detail::status_text(s));
          }
        }
      }
    }
    if (opt.evaluate_ticks) {
      // The grid's last sample may lie up to one grid interval past the 5 kHz sampling's
      // (both cover the case's duration): those ticks are at rest after the end, unscored.
      if (static_cast<std::int32_t>(tick_q.size()) < tick_ref->size() ||
          static_cast<std::int32_t>(tick_q.size()) > tick_ref->size() + ticks_per_sample) {
        return fail("pass " + std::to_string(pass) + ": " + std::to_string(tick_q.size()) + " ticks recorded, " +
                    std::to_string(tick_ref->size()) + " expected");
      }
      const Result<PerformanceIndexes<double>> at_ticks = score_pass(
          model_double, data_double, *tick_ref,
          Span<const LearningSample<double>>(tick_q.data(), tick_ref->size()));
      if (!at_ticks.ok()) return fail("pass " + std::to_string(pass) + ": tick score: " + detail::status_text(at_ticks.status()));
      figures.has_tick_figures = true;
      figures.tick_eps_p_rms_mm = 1e3 * at_ticks.value().eps_p_rms;
      figures.tick_eps_p_max_mm = 1e3 * at_ticks.value().eps_p_max;
      figures.tick_dphi_rms_mrad = 1e3 * at_ticks.value().dphi_rms;
      figures.tick_dtheta_rms_mrad = 1e3 * at_ticks.value().dtheta_rms;
      figures.tick_dpsi_rms_mrad = 1e3 * at_ticks.value().dpsi_rms;
    }
    figures.eps_p_rms_mm = 1e3 * double(indexes.eps_p_rms);
    figures.eps_p_max_mm = 1e3 * double(indexes.eps_p_max);
    figures.dphi_rms_mrad = 1e3 * double(indexes.dphi_rms);
    figures.dtheta_rms_mrad = 1e3 * double(indexes.dtheta_rms);
    figures.dpsi_rms_mrad = 1e3 * double(indexes.dpsi_rms);
    const typename ServoType::Report& report = servo->report();
    int saturated = 0;
    for (int i = 0; i < dof; ++i) saturated += report.saturated_ticks[static_cast<std::size_t>(i)];
    if (saturated > 0) {
      figures.note += (figures.note.empty() ? "" : "; ") + std::to_string(saturated) + " saturated axis-ticks";
    }
    result.passes.push_back(figures);
    if (opt.progress) {
      std::fprintf(stderr,
                   "%s %s %s%s pass %2d/%d: eps_p rms %.4f mm max %.4f mm | dphi %.4f dtheta %.4f dpsi %.4f mrad%s%s\n",
                   opt.case_name.c_str(), controller_label(opt.controller), opt.use_float ? "float" : "double",
                   opt.plant_float ? " (float plant)" : "", pass,
                   opt.iterations, figures.eps_p_rms_mm, figures.eps_p_max_mm, figures.dphi_rms_mrad,
                   figures.dtheta_rms_mrad, figures.dpsi_rms_mrad, figures.note.empty() ? "" : " | ",
                   figures.note.c_str());
    }
  }

  // 6. The files.
  if (!opt.out_dir.empty()) {
    std::error_code made;
    std::filesystem::create_directories(opt.out_dir, made);
    SummaryHeader h;
    h.case_name = opt.case_name;
    h.controller = controller_name(opt.controller);
    h.precision = opt.use_float ? "float" : "double";
    h.seed = opt.seed;
    h.grid_rate_hz = 1.0 / double(ref->dt());
    h.tick_rate_hz = tick_rate_hz;
    if (!write_summary_json(opt.out_dir + "/summary.json", h, result.passes) ||
        !write_trace_csv(opt.out_dir + "/trace.csv", trace)) {
      return fail("cannot write into " + opt.out_dir);
    }
    std::string first;
    if (!first_trace.empty()) {
      first = opt.out_dir + "/trace_iteration0.csv";
      if (!write_trace_csv(first, first_trace)) return fail("cannot write " + first);
    }
    if (opt.plots && !trace.empty()) {
      // The extreme point: the ellipse's end at u = pi (least y), the astroid's cusp at
      // u = pi/2 (largest y), else the sample of the largest error.
      std::size_t at = 0;
      for (std::size_t i = 1; i < trace.size(); ++i) {
        const TraceRow& a = trace[i];
        const TraceRow& b = trace[at];
        const bool better = opt.case_name == "ellipse"   ? a.ref[1] < b.ref[1]
                            : opt.case_name == "astroid" ? a.ref[1] > b.ref[1]
                                                         : std::hypot(a.eps[0], a.eps[1], a.eps[2]) >
                                                               std::hypot(b.eps[0], b.eps[1], b.eps[2]);
        if (better) at = i;
      }
      const std::string title = opt.case_name + ", " + controller_label(opt.controller) + " (" +
                                controller_name(opt.controller) + "), " + h.precision;
      if (!write_plots(opt.out_dir, title, result.passes, trace[at].t, first)) {
        std::fprintf(stderr, "contour_sim: gnuplot failed; see %s/plots.log (data files are written)\n",
                     opt.out_dir.c_str());
      }
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

inline ExperimentResult run_experiment(const ExperimentOptions& opt) {
  if (opt.compact_log) {
    if (!opt.use_float) {
      ExperimentResult r;
      r.exit_code = 1;
      r.error = "the compact log is the firmware's float storage: it needs --precision float";
      return r;
    }
    return opt.plant_float ? run_experiment<float, float, LogFormat::compact>(opt)
                           : run_experiment<float, double, LogFormat::compact>(opt);
  }
  if (opt.plant_float) return opt.use_float ? run_experiment<float, float>(opt) : run_experiment<double, float>(opt);
  return opt.use_float ? run_experiment<float>(opt) : run_experiment<double>(opt);
}

}  // namespace contour::sim
