// The pieces of a simulated experiment that the runner (experiment.hpp) and the
// analysis (analysis.hpp) share: the cases by name, the learning design as the
// library's options, and the closed loop of plant and servo that runs one pass. Host
// only (std::string, the heap).
#pragma once

#include "contour/dynamics.hpp"
#include "contour/joint_reference.hpp"
#include "contour/learning.hpp"
#include "contour/paper_cases.hpp"
#include "contour/racer3.hpp"
#include "contour/racer3_dynamics.hpp"
#include "contour/servo.hpp"
#include "contour/sim/csv_reference.hpp"
#include "contour/sim/drive_adapter.hpp"
#include "contour/sim/experiment.hpp"
#include "contour/sim/plant.hpp"
#include "contour/sim/racer3_plant.hpp"
#include "contour/sim/racer3_setup.hpp"

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

namespace contour::sim {


inline std::string status_text(const Status& s) {
  std::string out = s.message();
  if (s.index() != Status::no_index) out += " (index " + std::to_string(s.index()) + ")";
  return out;
}

// The task reference of a case at the grid rate, into a SampledReference or a
// CompactReference; an error message on failure.
template <typename Reference>
std::string load_case(const std::string& name, double rate, Reference& ref) {
  using S = typename Reference::scalar;
  Status s;
  if (name == "ellipse") {
    s = paper::sample_reference(paper::Case1Ellipse<double>{}, S(rate), ref);
  } else if (name == "astroid") {
    s = paper::sample_reference(paper::Case2Astroid<double>{}, S(rate), ref);
  } else {
    const CsvReferenceReport r = load_csv_reference(name, ref);
    if (!r.ok()) return name + ": " + r.message;
    std::int32_t ticks = 0;
    switch (grid_ticks(double(ref.dt()) * tick_rate_hz, ticks)) {
      case GridTicks::whole: return "";
      case GridTicks::not_whole:
        return name + ": sample spacing " + std::to_string(double(ref.dt())) +
               " s is not a whole number of 0.2 ms servo ticks";
      case GridTicks::too_many:
        return name + ": sample spacing " + std::to_string(double(ref.dt())) + " s is more than " +
               std::to_string(max_ticks_per_sample) + " servo ticks";
    }
    return "";
  }
  if (!s.ok()) return "case " + name + ": " + status_text(s);
  return "";
}


// The design as the library's options on a grid of `rate_hz` (the lead in samples).
template <typename S>
LearningOptions<S> learning_options(const LearningDesign& d, double rate_hz) {
  LearningOptions<S> o;
  o.gain = S(d.gain);
  o.q_cutoff_hz = S(d.q_cutoff_hz);
  o.q_zeta = S(d.q_zeta);
  o.form = d.accumulated ? LearningForm::accumulated : LearningForm::increment;
  o.q_edge = d.q_edge;
  o.growth_bound = S(d.growth_bound);
  o.lead = static_cast<std::int32_t>(std::lround(d.lead_s * rate_hz));
  o.time_shift_removal = S(d.time_shift_removal);
  o.learning_window = S(d.learning_window_s);
  return o;
}

// The closed loop of one experiment: the plant (scalar P) behind the HAL, the servo
// (scalar S, C1: PID + gravity compensation) and the joint reference it tracks. One
// parameter set for everything (racer3_setup.hpp); only the noise and disturbance
// scales of the options change the plant.
template <typename S, typename P, LogFormat Format>
class ClosedLoop {
 public:
  using Sample = LearningSample<S>;
  using ServoType = Servo<S, racer3::dof, host_grid_capacity, RigidBodyGravity<S, racer3::dof>, Format>;
  using Reference = JointReference<S, racer3::dof, host_grid_capacity>;

  explicit ClosedLoop(const ExperimentOptions& opt)
      : parameters_(plant_parameters(opt)),
        plant_(parameters_, opt.seed),
        drives_(plant_.drives()),
        gravity_(contour::racer3::rigid_body_model<S>(racer3::payload_kg<S>())),
        servo_(std::make_unique<ServoType>(gravity_)),
        reference_(std::make_unique<Reference>()) {}

  // The servo configured for the grid, the joint reference q_d, and the start state of
  // every pass: at rest, the motors (what the encoders see) at q_d[0] and the links
  // sagging under gravity by the transmission deflection G/K, as the servo would hold
  // them.
  std::string setup(const ExperimentOptions& opt, Span<const Sample> q_d, std::int32_t ticks_per_sample) {
    const S bandwidth = opt.pid_bandwidth_hz > 0 ? S(opt.pid_bandwidth_hz) : racer3::pid_bandwidth_hz<S>();
    if (const Status s = servo_->configure(racer3::servo_config<S>(bandwidth, ticks_per_sample)); !s.ok()) {
      return "servo configuration: " + status_text(s);
    }
    if (const Status s = reference_->reset(ticks_per_sample, S(1) / S(tick_rate_hz)); !s.ok()) {
      return "joint reference: " + status_text(s);
    }
    for (std::int32_t k = 0; k < q_d.size(); ++k) {
      if (const Status s = reference_->push_back(q_d[k]); !s.ok()) return "joint reference: " + status_text(s);
    }
    start_.theta_m = q_d[0].template cast<P>();
    start_.q = start_.theta_m;
    DynamicsData<P, racer3::dof> dyn;
    for (int it = 0; it < 3; ++it) {
      JointVector<P, racer3::dof> g;
      if (const Status s = gravity_torque(parameters_.arm, dyn, start_.q, g); !s.ok()) {
        return "gravity at the start: " + status_text(s);
      }
      start_.q = start_.theta_m - g.cwiseQuotient(parameters_.drive.stiffness);
    }
    return "";
  }

  // The joint reference of the next pass, S^{j+1} (as it is, or decoded from a learning
  // controller's 16-bit codes).
  std::string set_reference(const JointSamples<S, racer3::dof>& next) {
    for (std::int32_t k = 0; k < next.size(); ++k) {
      if (const Status s = reference_->set(k, next[k]); !s.ok()) return "joint reference update: " + status_text(s);
    }
    return "";
  }

  // One pass from rest through the joint reference; `record` sees every tick's data.
  // Afterwards servo().log() holds the measured joints at the grid samples.
  template <typename Record>
  std::string run_pass(int pass, Record&& record) {
    if (const Status s = plant_.reset(start_); !s.ok()) return "plant reset: " + status_text(s);
    if (const Status s = servo_->start_pass(*reference_, drives_); !s.ok()) {
      return "pass " + std::to_string(pass) + ": start: " + status_text(s);
    }
    const std::int32_t ticks = reference_->pass_ticks();
    Status fault;
    for (std::int32_t t = 0; t < ticks; ++t) {
      fault = servo_->tick(plant_.encoders(), drives_, record);
      if (!fault.ok()) break;
      if (const Status s = plant_.advance(); !s.ok()) return "plant: " + status_text(s);
    }
    servo_->stop(drives_);
    if (!fault.ok() || servo_->log_size() != reference_->size()) {
      const auto& rep = servo_->report();
      std::string err;
      for (int i = 0; i < racer3::dof; ++i) err += " " + std::to_string(double(rep.max_following_error[i]));
      return "pass " + std::to_string(pass) + ": servo fault at tick " + std::to_string(rep.ticks_run) + " of " +
             std::to_string(ticks) + ": " + status_text(fault) + "; largest following errors (rad):" + err;
    }
    return "";
  }

  [[nodiscard]] ServoType& servo() { return *servo_; }
  [[nodiscard]] const Reference& reference() const { return *reference_; }

 private:
  static PlantParameters<P, racer3::dof> plant_parameters(const ExperimentOptions& opt) {
    PlantParameters<P, racer3::dof> p = racer3::plant_parameters<P>(racer3::payload_kg<P>());
    p.disturbance_rms *= static_cast<P>(opt.disturbance_scale);
    p.encoder_noise_counts *= static_cast<P>(opt.noise_scale);
    return p;
  }

  PlantParameters<P, racer3::dof> parameters_;
  LumpedPlant<P, racer3::dof> plant_;
  DriveAdapter<S, P> drives_;
  RigidBodyGravity<S, racer3::dof> gravity_;
  std::unique_ptr<ServoType> servo_;
  std::unique_ptr<Reference> reference_;
  typename LumpedPlant<P, racer3::dof>::State start_;
};

}  // namespace contour::sim
