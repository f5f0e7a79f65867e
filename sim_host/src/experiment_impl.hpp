// The implementation of run_experiment() (contour/sim/experiment.hpp), a template over
// the library's scalar S, the plant's scalar P and the servo's log format. Included only
// by the experiment_*.cpp files, each of which compiles two of the six combinations, so
// the heavy instantiation happens once per build and in parallel.
//
// Experiment<S, P, Format>::run() goes through the steps of the header's comment:
//   load()       the original task reference on the grid and q_d by inverse kinematics
//   build()      the closed loop (ClosedLoop: plant, drives, gravity model, servo, joint
//                reference), the learning state and the 5 kHz evaluation reference
//   run_pass()   one pass from rest (ClosedLoop::run_pass), then score or learn
//   write_files() summary.json, the traces and the plots
// Every step returns an empty string or the message that ends the experiment.
#pragma once

#include "contour/contour_error.hpp"
#include "contour/dynamics.hpp"
#include "contour/feasibility.hpp"
#include "contour/joint_reference.hpp"
#include "contour/kinematics.hpp"
#include "contour/learning.hpp"
#include "contour/paper_cases.hpp"
#include "contour/racer3.hpp"
#include "contour/racer3_dynamics.hpp"
#include "contour/servo.hpp"
#include "contour/sim/closed_loop.hpp"
#include "contour/sim/csv_reference.hpp"
#include "contour/sim/drive_adapter.hpp"
#include "contour/sim/experiment.hpp"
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
#include <type_traits>
#include <vector>

namespace contour::sim::detail {

inline constexpr int dof = racer3::dof;
inline constexpr std::int32_t capacity = host_grid_capacity;

template <typename S>
[[nodiscard]] FeasibilityFigures feasibility_figures(const FeasibilityReport<S>& r) {
  FeasibilityFigures f;
  f.worst_speed = double(r.worst_speed);
  f.worst_acceleration = double(r.worst_acceleration);
  f.worst_torque = double(r.worst_torque);
  f.least_position_margin_rad = double(r.least_position_margin);
  f.least_singular_value = double(r.least_singular_value);
  f.torque_overload_samples = r.torque_overload_samples;
  f.worst_torque_sample = r.worst_torque_sample;
  f.worst_torque_joint = r.worst_torque_joint + 1;
  return f;
}

// One experiment (the header's comment), step by step.
template <typename S, typename P, LogFormat Format>
class Experiment {
  using Sample = LearningSample<S>;
  using Vector = JointVector<S, dof>;
  using Loop = ClosedLoop<S, P, Format>;
  using ServoType = typename Loop::ServoType;
  static constexpr bool compact = Format == LogFormat::compact;
  // S in 16-bit codes (--reference compact): pil_load's storage, in its float.
  static constexpr bool coded_joints = compact && std::is_same<S, float>::value;

 public:
  explicit Experiment(const ExperimentOptions& opt) : opt_(opt), loop_(opt) {}

  ExperimentResult run() {
    const auto started = std::chrono::steady_clock::now();
    std::string e = load();
    if (e.empty()) e = build();
    for (int pass = 0; e.empty() && pass <= opt_.iterations; ++pass) e = run_pass(pass);
    if (e.empty()) e = write_files();
    if (!e.empty()) {
      result_.exit_code = 1;
      result_.error = e;
      return result_;
    }
    result_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return result_;
  }

 private:
  // 1. The original task reference, on the learning grid (or the CSV's own grid), and
  // 2. the original joint reference q_d by inverse kinematics, warm-started along the path.
  std::string load() {
    if (opt_.compact_reference) {
      compact_ref_ = std::make_unique<CompactReference<S, capacity>>();
      ref_ = compact_ref_.get();
      if (std::string e = load_case(opt_.case_name, opt_.grid_rate_hz, *compact_ref_); !e.empty()) return e;
    } else {
      full_ref_ = std::make_unique<SampledReference<S, capacity>>();
      ref_ = full_ref_.get();
      if (std::string e = load_case(opt_.case_name, opt_.grid_rate_hz, *full_ref_); !e.empty()) return e;
    }
    if (grid_ticks(double(ref_->dt()) * tick_rate_hz, ticks_per_sample_) != GridTicks::whole) {
      return "grid rate " + std::to_string(opt_.grid_rate_hz) + " Hz does not divide the 5 kHz tick";
    }
    n_ = ref_->size();
    learning_ = learning_options<S>(opt_.learning, 1.0 / double(ref_->dt()));
    result_.samples = n_;
    result_.scored_samples = ref_->metric_end() - ref_->metric_begin();
    q_d_.resize(static_cast<std::size_t>(n_));
    const Status s = joint_reference_by_ik(model_, data_, *ref_, contour::racer3::contour_seed<S>(), IkOptions<S>{},
                                           Span<Sample>(q_d_.data(), n_));
    if (!s.ok()) return "unreachable contour: " + where(s.index()) + ": " + status_text(Status(s.code()));
    return check_feasible();
  }

  // The sample k of the reference, for a message: its index, time and position.
  std::string where(std::int32_t k) const {
    const Vec3<S> p = k >= 0 && k < n_ ? ref_->sample_position(k) : Vec3<S>::Zero();
    return "sample " + std::to_string(k) + " (t = " + std::to_string(double(ref_->time(k))) + " s, x y z = " +
           std::to_string(double(p.x())) + " " + std::to_string(double(p.y())) + " " + std::to_string(double(p.z())) +
           ")";
  }

  // 2b. Before anything moves: q_d within the arm's limits (feasibility.hpp); the
  // figures go into the result (and summary.json), the refusal into the error.
  std::string check_feasible() {
    const RigidBodyModel<S, dof> body = contour::racer3::rigid_body_model<S>(racer3::payload_kg<S>());
    DynamicsData<S, dof> dynamics;
    const FeasibilityReport<S> f =
        check_feasibility(model_, data_, body, dynamics, contour::racer3::motion_limits<S>(),
                          Span<const Sample>(q_d_.data(), n_), ref_->dt());
    result_.feasibility = feasibility_figures(f);
    if (f.status.ok()) return "";
    if (f.status.code() != StatusCode::infeasible_reference) return "feasibility check: " + status_text(f.status);
    const std::string joint = f.joint >= 0 ? ", joint " + std::to_string(f.joint + 1) : "";
    return "infeasible contour: " + where(f.sample) + joint + ": " + name(f.check) + ": " +
           std::to_string(double(f.value)) + " " + unit(f.check) + ", beyond +-" + std::to_string(double(f.bound)) +
           "; nothing moved";
  }

  // 3. The closed loop, the learning state and the 5 kHz evaluation reference.
  std::string build() {
    const Span<const Sample> q_d(q_d_.data(), n_);
    if (std::string e = loop_.setup(opt_, q_d, ticks_per_sample_); !e.empty()) return e;
    const TaskErrorEstimate estimate =
        opt_.controller == Controller::ccilc ? TaskErrorEstimate::line : TaskErrorEstimate::newton;
    if constexpr (coded_joints) {
      if (opt_.compact_reference) {
        // S in 16-bit codes, as pil_load keeps it: every pass, the first included, tracks
        // S decoded (pid too: pil_load holds its S^0 in a controller never updated).
        joint_coded_ = std::make_unique<JointIlc<S, capacity, 256, JointStorage::compact>>();
        task_coded_ = std::make_unique<TaskIlc<S, capacity, 256, JointStorage::compact>>(estimate);
        if (const Status s = joint_coded_->reset(q_d); !s.ok()) return "learning: " + status_text(s);
        if (const Status s = task_coded_->reset(q_d); !s.ok()) return "learning: " + status_text(s);
        if (std::string e = loop_.set_reference(task_coded_->joint_samples()); !e.empty()) return e;
      }
    }
    task_ilc_->set_estimate(estimate);
    if (const Status s = joint_ilc_->reset(q_d); !s.ok()) return "learning: " + status_text(s);
    if (const Status s = task_ilc_->reset(q_d); !s.ok()) return "learning: " + status_text(s);
    work_.resize(static_cast<std::size_t>(n_));
    if (!opt_.evaluate_ticks) return "";
    tick_ref_ = std::make_unique<SampledReference<double, capacity>>();
    if (opt_.case_name != "ellipse" && opt_.case_name != "astroid") {
      return "evaluation at every tick needs a paper case (ellipse or astroid)";
    }
    if (std::string e = load_case(opt_.case_name, tick_rate_hz, *tick_ref_); !e.empty()) return e;
    tick_q_.reserve(static_cast<std::size_t>(tick_ref_->size()));
    return "";
  }

  // 4. One pass from rest; 5. score it (every controller the same way) and learn.
  std::string run_pass(int pass) {
    tick_q_.clear();
    const auto record = [&](const typename ServoType::TickData& d) {
      if (opt_.evaluate_ticks && d.in_pass) tick_q_.push_back(d.q.template cast<double>());
    };
    if (std::string e = loop_.run_pass(pass, record); !e.empty()) return e;
    // The logged joints: copied into the work buffer (dense), or decoded from the
    // compact log's codes against the reference the pass tracked.
    if constexpr (compact) {
      codes_ = loop_.servo().compact_log();
    } else {
      const Span<const typename ServoType::LogSample> log = loop_.servo().log();
      for (std::int32_t k = 0; k < n_; ++k) work_[static_cast<std::size_t>(k)] = log[k];
    }
    IterationFigures figures;
    figures.iteration = pass;
    if (std::string e = score_or_learn(pass, figures); !e.empty()) return e;
    if (opt_.evaluate_ticks) {
      if (std::string e = score_ticks(pass, figures); !e.empty()) return e;
    }
    const typename ServoType::Report& report = loop_.servo().report();
    int saturated = 0;
    for (int i = 0; i < dof; ++i) saturated += report.saturated_ticks[static_cast<std::size_t>(i)];
    if (saturated > 0) {
      figures.note += (figures.note.empty() ? "" : "; ") + std::to_string(saturated) + " saturated axis-ticks";
    }
    result_.passes.push_back(figures);
    if (opt_.progress) print_progress(pass, figures);
    return "";
  }

  // The measured joints of sample k of the pass just run (before the update overwrites it).
  [[nodiscard]] Vector logged(std::int32_t k) const {
    if constexpr (compact) {
      return loop_.reference().sample(k) + decode16<S, dof>(codes_.codes[k], codes_.lsb);
    } else {
      return work_[static_cast<std::size_t>(k)];
    }
  }

  // One row of a trace (the first and the last pass keep them).
  void add_trace_row(std::vector<TraceRow>& rows, std::int32_t k, const Pose<S>& tcp, const ContourError<S>& e) const {
    TraceRow r;
    r.t = double(ref_->time(k));
    const Vec3<S> rp = ref_->sample_position(k);
    const Quat<S> rq = ref_->sample_orientation(k);
    const Quat<S> aq = quaternion_from_rotation(tcp.rotation);
    const double ref_values[7] = {double(rp.x()), double(rp.y()), double(rp.z()), double(rq.w()),
                                  double(rq.x()), double(rq.y()), double(rq.z())};
    const double actual_values[7] = {double(tcp.position.x()), double(tcp.position.y()), double(tcp.position.z()),
                                     double(aq.w()), double(aq.x()), double(aq.y()), double(aq.z())};
    for (int i = 0; i < 7; ++i) {
      r.ref[i] = ref_values[i];
      r.actual[i] = actual_values[i];
    }
    const Vector q = logged(k);
    for (int i = 0; i < dof; ++i) r.q[i] = double(q[i]);
    for (int i = 0; i < 3; ++i) {
      r.eps[i] = double(e.position[i]);
      r.eps[3 + i] = double(e.angles[i]);
    }
    rows.push_back(r);
  }

  // The indexes of the pass (the score of Section IV-A); the learning update after it
  // for C2-C4, except after the last pass. A committed update becomes the next pass's
  // joint reference.
  std::string score_or_learn(int pass, IterationFigures& figures) {
    const bool last = pass == opt_.iterations;
    const bool keep_trace = last || pass == 0;
    std::vector<TraceRow>* rows = pass == 0 && !last ? &first_trace_ : &trace_;
    if (keep_trace) rows->clear();
    const auto visit = [&](std::int32_t k, const Pose<S>& tcp, const ContourError<S>& e) {
      if (keep_trace && k >= ref_->metric_begin() && k < ref_->metric_end()) add_trace_row(*rows, k, tcp, e);
    };
    const Span<const Sample> q_d(q_d_.data(), n_);
    const Span<Sample> work(work_.data(), n_);
    PerformanceIndexes<S> indexes;
    const bool frozen = opt_.learning_passes >= 0 && pass >= opt_.learning_passes;
    if (last || frozen || opt_.controller == Controller::pid) {
      Result<PerformanceIndexes<S>> scored = Status(StatusCode::invalid_argument);
      if constexpr (compact) {
        scored = score_pass(model_, data_, *ref_, codes_, loop_.reference().samples(), learning_.cee, visit);
      } else {
        scored = score_pass(model_, data_, *ref_, Span<const Sample>(work_.data(), n_), learning_.cee, visit);
      }
      if (!scored.ok()) return "pass " + std::to_string(pass) + ": score: " + status_text(scored.status());
      indexes = scored.value();
    } else {
      const bool joint = opt_.controller == Controller::joint_ilc;
      LearningReport<S> r;
      JointSamples<S, dof> next;
      if constexpr (compact) {
        bool done = false;
        if constexpr (coded_joints) {
          if (opt_.compact_reference) {
            r = joint ? joint_coded_->update(model_, *ref_, q_d, codes_, learning_, visit)
                      : task_coded_->update(model_, *ref_, codes_, learning_, visit);
            next = joint ? joint_coded_->joint_samples() : task_coded_->joint_samples();
            done = true;
          }
        }
        if (!done) {
          r = joint ? joint_ilc_->update(model_, *ref_, q_d, codes_, learning_, visit)
                    : task_ilc_->update(model_, *ref_, codes_, learning_, visit);
          next = joint ? joint_ilc_->joint_samples() : task_ilc_->joint_samples();
        }
      } else {
        r = joint ? joint_ilc_->update(model_, *ref_, q_d, work, learning_, visit)
                  : task_ilc_->update(model_, *ref_, work, learning_, visit);
        next = joint ? joint_ilc_->joint_samples() : task_ilc_->joint_samples();
      }
      indexes = r.indexes;
      figures.accepted = r.committed;
      if (!r.committed) figures.note = std::string("update refused: ") + status_text(r.status);
      if (r.committed) {
        if (std::string e = loop_.set_reference(next); !e.empty()) return e;
      }
    }
    figures.eps_p_rms_mm = 1e3 * double(indexes.eps_p_rms);
    figures.eps_p_max_mm = 1e3 * double(indexes.eps_p_max);
    figures.dphi_rms_mrad = 1e3 * double(indexes.dphi_rms);
    figures.dtheta_rms_mrad = 1e3 * double(indexes.dtheta_rms);
    figures.dpsi_rms_mrad = 1e3 * double(indexes.dpsi_rms);
    return "";
  }

  // The same pass scored at every 5 kHz tick in double against the case sampled at 5 kHz.
  std::string score_ticks(int pass, IterationFigures& figures) {
    // The grid's last sample may lie up to one grid interval past the 5 kHz sampling's
    // (both cover the case's duration): those ticks are at rest after the end, unscored.
    if (static_cast<std::int32_t>(tick_q_.size()) < tick_ref_->size() ||
        static_cast<std::int32_t>(tick_q_.size()) > tick_ref_->size() + ticks_per_sample_) {
      return "pass " + std::to_string(pass) + ": " + std::to_string(tick_q_.size()) + " ticks recorded, " +
             std::to_string(tick_ref_->size()) + " expected";
    }
    const Result<PerformanceIndexes<double>> at_ticks =
        score_pass(model_double_, data_double_, *tick_ref_,
                   Span<const LearningSample<double>>(tick_q_.data(), tick_ref_->size()));
    if (!at_ticks.ok()) return "pass " + std::to_string(pass) + ": tick score: " + status_text(at_ticks.status());
    figures.has_tick_figures = true;
    figures.tick_eps_p_rms_mm = 1e3 * at_ticks.value().eps_p_rms;
    figures.tick_eps_p_max_mm = 1e3 * at_ticks.value().eps_p_max;
    figures.tick_dphi_rms_mrad = 1e3 * at_ticks.value().dphi_rms;
    figures.tick_dtheta_rms_mrad = 1e3 * at_ticks.value().dtheta_rms;
    figures.tick_dpsi_rms_mrad = 1e3 * at_ticks.value().dpsi_rms;
    return "";
  }

  void print_progress(int pass, const IterationFigures& f) const {
    std::fprintf(stderr, "%s %s %s%s pass %2d/%d: eps_p rms %.4f mm max %.4f mm | dphi %.4f dtheta %.4f dpsi %.4f mrad%s%s\n",
                 opt_.case_name.c_str(), controller_label(opt_.controller), opt_.use_float ? "float" : "double",
                 opt_.plant_float ? " (float plant)" : "", pass, opt_.iterations, f.eps_p_rms_mm, f.eps_p_max_mm,
                 f.dphi_rms_mrad, f.dtheta_rms_mrad, f.dpsi_rms_mrad, f.note.empty() ? "" : " | ", f.note.c_str());
  }

  // 6. The files.
  std::string write_files() const {
    if (opt_.out_dir.empty()) return "";
    std::error_code made;
    std::filesystem::create_directories(opt_.out_dir, made);
    SummaryHeader h;
    h.case_name = opt_.case_name;
    h.controller = controller_name(opt_.controller);
    h.precision = opt_.use_float ? "float" : "double";
    h.reference = opt_.compact_reference ? "compact" : "full";
    h.seed = opt_.seed;
    h.grid_rate_hz = 1.0 / double(ref_->dt());
    h.tick_rate_hz = tick_rate_hz;
    h.learning = opt_.controller == Controller::pid ? "none" : describe(opt_.learning);
    h.feasibility = result_.feasibility;
    if (!write_summary_json(opt_.out_dir + "/summary.json", h, result_.passes) ||
        !write_trace_csv(opt_.out_dir + "/trace.csv", trace_)) {
      return "cannot write into " + opt_.out_dir;
    }
    std::string first;
    if (!first_trace_.empty()) {
      first = opt_.out_dir + "/trace_iteration0.csv";
      if (!write_trace_csv(first, first_trace_)) return "cannot write " + first;
    }
    if (!opt_.plots || trace_.empty()) return "";
    const std::string title = opt_.case_name + ", " + controller_label(opt_.controller) + " (" +
                              controller_name(opt_.controller) + "), " + h.precision;
    if (!write_plots(opt_.out_dir, title, result_.passes, trace_[extreme_row()].t, first)) {
      std::fprintf(stderr, "contour_sim: gnuplot failed; see %s/plots.log (data files are written)\n",
                   opt_.out_dir.c_str());
    }
    return "";
  }

  // The extreme point of the plots: the ellipse's end at u = pi (least y), the astroid's
  // cusp at u = pi/2 (largest y), else the sample of the largest error.
  [[nodiscard]] std::size_t extreme_row() const {
    std::size_t at = 0;
    for (std::size_t i = 1; i < trace_.size(); ++i) {
      const TraceRow& a = trace_[i];
      const TraceRow& b = trace_[at];
      const bool better = opt_.case_name == "ellipse"   ? a.ref[1] < b.ref[1]
                          : opt_.case_name == "astroid" ? a.ref[1] > b.ref[1]
                                                        : std::hypot(a.eps[0], a.eps[1], a.eps[2]) >
                                                              std::hypot(b.eps[0], b.eps[1], b.eps[2]);
      if (better) at = i;
    }
    return at;
  }

  const ExperimentOptions opt_;
  ExperimentResult result_;
  // The task reference as the options store it (SampledReference, or CompactReference as
  // the pil_load image keeps a contour read at run time), and the view the rest reads.
  std::unique_ptr<SampledReference<S, capacity>> full_ref_;
  std::unique_ptr<CompactReference<S, capacity>> compact_ref_;
  const ReferenceView<S>* ref_ = nullptr;
  std::int32_t ticks_per_sample_ = 0;
  std::int32_t n_ = 0;
  const SerialChain<S, dof> model_ = contour::racer3::model<S>();
  ChainData<S, dof> data_;
  std::vector<Sample> q_d_;
  Loop loop_;
  std::unique_ptr<JointIlc<S, capacity>> joint_ilc_ = std::make_unique<JointIlc<S, capacity>>();
  std::unique_ptr<TaskIlc<S, capacity>> task_ilc_ = std::make_unique<TaskIlc<S, capacity>>();
  // With the compact reference (and log): the same controllers keeping S in 16-bit codes.
  std::unique_ptr<JointIlc<S, capacity, 256, JointStorage::compact>> joint_coded_;
  std::unique_ptr<TaskIlc<S, capacity, 256, JointStorage::compact>> task_coded_;
  LearningOptions<S> learning_;  // set by load(), on the reference's grid
  std::vector<Sample> work_;
  CompactPassLog<S, dof> codes_;
  std::vector<TraceRow> trace_, first_trace_;
  // The 5 kHz evaluation: the case at every tick, in double.
  std::unique_ptr<SampledReference<double, capacity>> tick_ref_;
  std::vector<LearningSample<double>> tick_q_;
  const SerialChain<double, dof> model_double_ = contour::racer3::model<double>();
  ChainData<double, dof> data_double_;
};

template <typename S, typename P, LogFormat Format>
ExperimentResult run_experiment(const ExperimentOptions& opt) {
  return Experiment<S, P, Format>(opt).run();
}

// One per experiment_*.cpp.
ExperimentResult run_experiment_double(const ExperimentOptions& opt);
ExperimentResult run_experiment_float(const ExperimentOptions& opt);
ExperimentResult run_experiment_compact(const ExperimentOptions& opt);

}  // namespace contour::sim::detail
