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

#include "contour/sim/controller.hpp"
#include "contour/sim/report.hpp"

#include "contour/q_filter.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace contour::sim {

inline bool parse_controller(const std::string& s, Controller& out) {
  for (const Controller c : all_controllers) {
    if (s == controller_name(c) || s == controller_label(c)) {
      out = c;
      return true;
    }
  }
  return false;
}

// The learning law of C2, C3 and C4: one set for all three (learning.hpp's
// LearningOptions, scalar-free). paper_learning() is Section IV-B's: P-type, L = 1, Q a
// zero-phase 15 Hz / zeta 0.7 low-pass on the increment.
struct LearningDesign {
  double gain = 1;          // L
  double q_cutoff_hz = 15;  // Q
  double q_zeta = 0.7;
  bool accumulated = false;        // LearningForm::accumulated (else increment, eq. 23)
  QEdge q_edge = QEdge::reflect;   // Q's edges (q_filter.hpp)
  double lead_s = 0;               // phase lead, s (rounded to grid samples)
  double time_shift_removal = 0;   // task space: the fraction of the time shift removed per update
  double learning_window_s = 0;    // C4: the learning error's closest-point window (0: the score's)
  // The guard: an update is refused after a pass whose error exceeds the best so far by
  // this factor (LearningOptions::growth_bound).
  double growth_bound = 1.5;
};

inline LearningDesign paper_learning() { return LearningDesign{}; }

// Q's edges: the --q-edge value of each, and its name in describe().
struct EdgeName {
  QEdge edge;
  const char* flag;
  const char* name;
};
inline constexpr EdgeName edge_names[] = {
    {QEdge::reflect, "reflect", "reflected"}, {QEdge::zero, "zero", "zero"}, {QEdge::mirror, "mirror", "mirrored"}};
inline const char* edge_name(QEdge e) {
  for (const EdgeName& n : edge_names) {
    if (n.edge == e) return n.name;
  }
  return "unknown";
}

// The project's design (README, "The learning design"): what the analysis of
// ./run analyze showed the paper's law needs on this plant. Q on the accumulated
// correction makes the iteration a contraction in the band the paper's increment form
// leaves at 1 (the along-path direction, what Q only partly passes); the lead of 8 ms,
// about the closed loop's delay at its bandwidth, keeps |1 - L e^{jwp} T| below 1 up to
// Q's band, which can then be 20 Hz; L = 0.5 halves what one pass's non-repeating error
// adds to the next reference. Q's edges are mirrored (an even reflection between
// samples): the lifted filter is then symmetric with the eigenvalues |Q|^2 on the
// DCT-II grid, a contraction like zero edges (the reflected edges have a 2-norm of 2.2
// at 20 Hz), and a constant passes it, so the correction an arm at rest at either end
// of the pass needs is learned in full (zeros halve it there). The guard's bound is 2:
// with the reference frozen, the pass-to-pass scatter of the seeded disturbance alone reaches
// 1.38 (max / min over 20 passes of Case 2), close enough to 1.5 that a pass of a
// sound update, its noise added to a learning transient, crosses it. C3 and
// C4 remove 0.2 % of their correction's time shift at every pass: no contouring error
// observes it, so the lifted iteration's eigenvalue there is Q's gain, 1.0004 at zeta
// 0.7, and (1 - 0.002) 1.0004 < 1 with the removal.
inline LearningDesign default_learning() {
  LearningDesign d;
  d.growth_bound = 2;
  d.gain = 0.5;
  d.q_cutoff_hz = 20;
  d.accumulated = true;
  d.q_edge = QEdge::mirror;
  d.lead_s = 0.008;
  d.time_shift_removal = 0.002;
  return d;
}

// "paper" or "default" (default_learning()).
inline bool parse_learning(const std::string& s, LearningDesign& out) {
  if (s == "paper") {
    out = paper_learning();
    return true;
  }
  if (s == "default") {
    out = default_learning();
    return true;
  }
  return false;
}

// One line naming the design, for logs and summary.json.
inline std::string describe(const LearningDesign& d) {
  char buf[320];
  std::snprintf(buf, sizeof buf, "L %.3g, Q %.3g Hz zeta %.3g on the %s (%s edges), lead %.3g ms, time-shift removal %.3g, guard %.3g",
                d.gain, d.q_cutoff_hz, d.q_zeta, d.accumulated ? "accumulated correction" : "increment",
                edge_name(d.q_edge), d.lead_s * 1e3,
                d.time_shift_removal, d.growth_bound);
  return buf;
}

// One learning flag of the tools (contour_sim, contour_analyze) and its value:
//   --learning paper|default   --gain L   --q-cutoff HZ   --q-zeta Z
//   --form increment|accumulated   --q-edge reflect|zero|mirror   --lead SECONDS
//   --time-shift-removal F   --normal-projection on|off (= --time-shift-removal 1|0)
//   --learning-window SECONDS   --growth-bound F
// Returns 1 when `flag` is one of them (applied to d), 0 when it is not, -1 when its
// value is bad (`error` says why).
inline int parse_learning_flag(const std::string& flag, const std::string& value, LearningDesign& d,
                               std::string& error) {
  const auto number = [&](double lo, double hi, double& out) {
    char* end = nullptr;
    const double x = std::strtod(value.c_str(), &end);
    if (value.empty() || end == nullptr || *end != '\0' || !(x >= lo) || !(x <= hi)) {
      error = flag + " needs a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
      return -1;
    }
    out = x;
    return 1;
  };
  if (flag == "--learning") {
    if (parse_learning(value, d)) return 1;
    error = "--learning is paper or default";
    return -1;
  }
  if (flag == "--gain") return number(1e-6, 1000, d.gain);
  if (flag == "--q-cutoff") return number(1e-3, 1e5, d.q_cutoff_hz);
  if (flag == "--q-zeta") return number(1e-3, 1000, d.q_zeta);
  if (flag == "--lead") return number(0, 1, d.lead_s);
  if (flag == "--learning-window") return number(0, 1000, d.learning_window_s);
  if (flag == "--growth-bound") return number(1, 1e6, d.growth_bound);
  if (flag == "--time-shift-removal") return number(0, 1, d.time_shift_removal);
  if (flag == "--form") {
    if (value != "increment" && value != "accumulated") {
      error = "--form is increment or accumulated";
      return -1;
    }
    d.accumulated = value == "accumulated";
    return 1;
  }
  if (flag == "--q-edge") {
    for (const EdgeName& n : edge_names) {
      if (value == n.flag) {
        d.q_edge = n.edge;
        return 1;
      }
    }
    error = "--q-edge is reflect, zero or mirror";
    return -1;
  }
  if (flag == "--normal-projection") {
    if (value != "on" && value != "off") {
      error = "--normal-projection is on or off";
      return -1;
    }
    d.time_shift_removal = value == "on" ? 1 : 0;
    return 1;
  }
  return 0;
}

struct ExperimentOptions {
  std::string case_name = "ellipse";  // ellipse | astroid | a CSV file
  Controller controller = Controller::newton_ilc;
  int iterations = 10;  // learning iterations: passes 0 .. iterations
  LearningDesign learning = default_learning();
  // Learning updates after passes 0 .. learning_passes - 1 only (-1: after every pass but
  // the last): the later passes repeat the last joint reference, so their spread is the
  // pass-to-pass scatter of the non-repeating error alone. For studies.
  int learning_passes = -1;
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
  // learning update from it (compact_log.hpp). In float (either plant), or all in double
  // (the Cortex-M7's pil).
  bool compact_log = false;
  // The task reference in codes (CompactReference, reference.hpp) and the learning
  // controllers' joint reference S too (JointStorage::compact, joint_samples.hpp), as the
  // pil_load image keeps a contour it reads at run time; else SampledReference and S as
  // it is. Needs compact_log and use_float (the image's log and scalar).
  bool compact_reference = false;
};

struct ExperimentResult {
  int exit_code = 0;  // 0 ok; 1 the experiment could not run (message in error)
  std::string error;
  std::vector<IterationFigures> passes;
  double seconds = 0;  // wall time
  std::int32_t samples = 0;
  std::int32_t scored_samples = 0;
  FeasibilityFigures feasibility;  // of the joint reference, before pass 0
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

// Writes the task reference of case `name` (ellipse, astroid or a CSV file) at the grid
// `rate_hz` to `path` as a contour file (csv_reference.hpp): what a cell controller would
// send the drive. An error message, or "" when written.
std::string write_case_csv(const std::string& name, double rate_hz, const std::string& path);

}  // namespace contour::sim
