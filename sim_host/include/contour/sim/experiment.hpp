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

#include "contour/sim/report.hpp"

#include <cstdint>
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

// Runs one experiment: the library in float or double (use_float), the plant in double
// or float (plant_float), the dense or the compact log (compact_log, float only). Writes
// DIR/summary.json, DIR/trace.csv (the last pass), DIR/trace_iteration0.csv and the
// plots when opt.out_dir is set. The six combinations are compiled once, in
// sim_host/src/experiment_*.cpp.
ExperimentResult run_experiment(const ExperimentOptions& opt);

}  // namespace contour::sim
