// The experiment runner end to end: the plant, the servo, the learning step and the
// scoring together (sim_host/include/contour/sim/experiment.hpp).
//
// - Errors: a malformed CSV, an unreachable contour and a contour longer than the
//   capacity each end the experiment with exit code 1 and a message naming the place.
// - Calibration (issue 4): with the PID alone (C1, pass 0), the position contouring error
//   of each paper case is of the paper's order, 0.5x to 2x of 0.383 mm (Case 1) and
//   0.553 mm (Case 2), with the one parameter set.
// - The learning grid: C1's figures at 500 Hz, 1 kHz and 2.5 kHz grids agree (the grid
//   only changes where the joint reference is sampled and the pass is scored).
// - Learning does something: one C4 update lowers the error of the next pass.
// - Reproducible: the same seed gives the same figures bit for bit; another seed
//   differs (the noise and disturbance are seeded).
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>
#include <contour/sim/experiment.hpp>
#include <contour/sim/racer3_plant.hpp>
#include <contour/sim/racer3_setup.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

namespace {

using contour::sim::Controller;
using contour::sim::ExperimentOptions;
using contour::sim::ExperimentResult;

ExperimentOptions quiet(const std::string& case_name, Controller c, int iterations) {
  ExperimentOptions o;
  o.case_name = case_name;
  o.controller = c;
  o.iterations = iterations;
  o.progress = false;
  o.plots = false;
  return o;
}

std::string temp_path(const std::string& name) { return std::string("/tmp/contour_test_sim_") + name; }

// A CSV contour: a 20 mm straight line along y through a reachable point with the
// Case 2 start orientation, a minimum-jerk move from rest to rest over the samples at
// 1 kHz; from `far_index` on the samples are moved to x = 2 m (out of reach), and row
// `bad_row` gets a malformed y.
std::string write_line_csv(const std::string& name, int samples, int far_index = -1, int bad_row = -1,
                           double rate = 1000) {
  const std::string path = temp_path(name);
  std::ofstream f(path);
  f << "t,x,y,z,qw,qx,qy,qz\n";
  const Eigen::Quaterniond q(contour::paper::Case2Astroid<double>::orientation(0.0));
  for (int k = 0; k < samples; ++k) {
    const double t = k / rate;
    const double u = samples > 1 ? double(k) / double(samples - 1) : 0.0;
    double x = 0.5, y = -0.01 + 0.02 * (u * u * u * (10 - 15 * u + 6 * u * u)), z = 0.2;
    if (k >= far_index && far_index >= 0) x = 2.0;
    if (k == bad_row) {
      f << t << "," << x << ",abc," << z << "," << q.w() << "," << q.x() << "," << q.y() << "," << q.z() << "\n";
      continue;
    }
    char line[200];
    std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f,%.9f,%.12f,%.12f,%.12f,%.12f\n", t, x, y, z, q.w(), q.x(), q.y(),
                  q.z());
    f << line;
  }
  return path;
}

// A contour at rest at a reachable pose that jumps 20 mm along y between samples
// `jump` - 1 and `jump` (1 ms at 1 kHz), then stays.
std::string write_jump_csv(const std::string& name, int samples, int jump) {
  const std::string path = temp_path(name);
  std::ofstream f(path);
  f << "t,x,y,z,qw,qx,qy,qz\n";
  const Eigen::Quaterniond q(contour::paper::Case2Astroid<double>::orientation(0.0));
  for (int k = 0; k < samples; ++k) {
    char line[200];
    std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f,%.9f,%.12f,%.12f,%.12f,%.12f\n", k / 1000.0, 0.5,
                  k < jump ? -0.01 : 0.01, 0.2, q.w(), q.x(), q.y(), q.z());
    f << line;
  }
  return path;
}

}  // namespace

TEST_CASE("A contour the arm cannot follow is refused before pass 0, with the sample, the joint and the limit") {
  // The 20 mm jump in 1 ms: the joint steps of that sample are far beyond any speed
  // limit (a joint moving 20 mm at the TCP in 1 ms turns at ~30 rad/s), so the check
  // names the sample before the jump and the speed limit; no pass runs.
  const ExperimentResult r = contour::sim::run_experiment(quiet(write_jump_csv("jump.csv", 1200, 600), Controller::pid, 0));
  MESSAGE("jump: ", r.error);
  CHECK(r.exit_code == 1);
  CHECK(r.passes.empty());
  CHECK(r.error.find("infeasible contour: sample 599 ") != std::string::npos);
  CHECK(r.error.find("joint speed limit") != std::string::npos);
  CHECK(r.error.find("nothing moved") != std::string::npos);
  // Both paper cases pass, with the use of each limit in the result: Case 1's ellipse
  // ends ask joint 2 for more than its torque for a few ms (counted, not refused).
  for (const char* c : {"ellipse", "astroid"}) {
    const ExperimentResult ok = contour::sim::run_experiment(quiet(c, Controller::pid, 0));
    const std::string name = c;
    INFO(name, ": ", ok.error);
    REQUIRE(ok.exit_code == 0);
    MESSAGE(name, ": worst speed ", ok.feasibility.worst_speed, ", acceleration ", ok.feasibility.worst_acceleration,
            ", torque ", ok.feasibility.worst_torque, " of the limits; ", ok.feasibility.torque_overload_samples,
            " samples over the torque bound; least sigma(J) ", ok.feasibility.least_singular_value);
    CHECK(ok.feasibility.worst_speed > 0.0);
    // Case 1's ellipse ends turn at a radius of b^2 / a = 0.25 mm at 0.15 m/s: 90 m/s^2 at
    // the TCP, about 100 rad/s^2 at the base joints 0.6 m away, which with their
    // reflected motor inertia alone (0.70 kg m^2) is 70 N m, more than 0.95 of joint 1's
    // 120 N m once the arm's own inertia adds to it: over the bound for a few samples,
    // on joint 1 or 2. Case 2's cusps are stops: far below.
    if (name == "ellipse") {
      CHECK(ok.feasibility.worst_torque > 1.0);
      CHECK(ok.feasibility.torque_overload_samples > 0);
      CHECK(ok.feasibility.torque_overload_samples <= 4 * 7);  // 4 ends at most 7 ms each
      CHECK(ok.feasibility.worst_torque_joint <= 2);
    } else {
      CHECK(ok.feasibility.worst_torque < 0.95);
      CHECK(ok.feasibility.torque_overload_samples == 0);
    }
  }
}

TEST_CASE("The Racer3's motion limits are those of the plant's drive train") {
  // racer3_dynamics.hpp states them in numbers; here they are derived from the plant's
  // drives: 6000 rpm over each gear ratio, J_m N^2, and the torque limit over it rounded
  // down. (The plant reads its torque clamp and friction from them.)
  using P = double;
  const contour::MotionLimits<P, 6> m = contour::racer3::motion_limits<P>();
  const auto p = contour::sim::racer3::plant_parameters<P>(contour::sim::racer3::payload_kg<P>());
  for (int i = 0; i < 6; ++i) {
    INFO("joint index ", i);
    const P ratio = p.drive.gear_ratio[i];
    const P reflected = p.drive.rotor_inertia[i] * ratio * ratio;
    CHECK(std::abs(m.speed[i] - 6000.0 * 2.0 * 3.14159265358979323846 / 60.0 / ratio) <= 1e-12 * m.speed[i]);
    CHECK(std::abs(m.reflected_inertia[i] - reflected) <= 1e-12);
    CHECK(m.acceleration[i] == std::floor(p.drive.torque_limit[i] / reflected));
  }
}

TEST_CASE("Runner errors name the place and exit 1") {
  {
    const ExperimentResult r = contour::sim::run_experiment(quiet(write_line_csv("bad.csv", 50, -1, 7), Controller::pid, 0));
    MESSAGE("malformed: ", r.error);
    CHECK(r.exit_code == 1);
    CHECK(r.error.find("line 9") != std::string::npos);  // header is line 1, sample 7 is line 9
    CHECK(r.error.find("column y") != std::string::npos);
  }
  {
    const ExperimentResult r =
        contour::sim::run_experiment(quiet(write_line_csv("far.csv", 50, 23), Controller::newton_ilc, 1));
    MESSAGE("unreachable: ", r.error);
    CHECK(r.exit_code == 1);
    CHECK(r.error.find("unreachable contour: sample 23 ") != std::string::npos);
  }
  {
    const ExperimentResult r = contour::sim::run_experiment(
        quiet(write_line_csv("long.csv", contour::sim::host_grid_capacity + 1), Controller::pid, 0));
    MESSAGE("too long: ", r.error);
    CHECK(r.exit_code == 1);
    CHECK(r.error.find("capacity") != std::string::npos);
  }
  {
    ExperimentOptions o = quiet("no-such-file.csv", Controller::pid, 0);
    const ExperimentResult r = contour::sim::run_experiment(o);
    CHECK(r.exit_code == 1);
    CHECK(r.error.find("cannot open") != std::string::npos);
  }
  {
    ExperimentOptions o = quiet("ellipse", Controller::pid, 0);
    o.grid_rate_hz = 3000;  // 5 kHz / 3 kHz is not a whole number of ticks
    const ExperimentResult r = contour::sim::run_experiment(o);
    CHECK(r.exit_code == 1);
    CHECK(r.error.find("does not divide") != std::string::npos);
  }
}

TEST_CASE("A CSV contour runs like a paper case and writes summary.json and trace.csv") {
  ExperimentOptions o = quiet(write_line_csv("line.csv", 400), Controller::newton_ilc, 1);
  o.out_dir = temp_path("line_out");
  const ExperimentResult r = contour::sim::run_experiment(o);
  REQUIRE(r.exit_code == 0);
  REQUIRE(r.passes.size() == 2);
  CHECK(r.samples == 400);
  CHECK(r.scored_samples == 400);  // a CSV contour has no lead-in: every sample is scored
  MESSAGE("line: pass 0 eps_p rms ", r.passes[0].eps_p_rms_mm, " mm, pass 1 ", r.passes[1].eps_p_rms_mm, " mm");
  CHECK(std::isfinite(r.passes[1].eps_p_rms_mm));
  // trace.csv: the header of the issue, one row a scored sample, 27 columns, time on the grid.
  std::ifstream trace(o.out_dir + "/trace.csv");
  std::string line;
  REQUIRE(std::getline(trace, line));
  CHECK(line == contour::sim::trace_header);
  int rows = 0;
  while (std::getline(trace, line)) {
    int commas = 0;
    for (const char c : line) commas += c == ',';
    CHECK(commas == 26);
    const double t = std::stod(line.substr(0, line.find(',')));
    CHECK(std::abs(t - rows * 1e-3) <= 1e-6);
    ++rows;
  }
  CHECK(rows == 400);
  // summary.json: every field of the issue, one entry per pass 0..N.
  std::ifstream summary(o.out_dir + "/summary.json");
  std::string json;
  while (std::getline(summary, line)) json += line + "\n";
  for (const char* key : {"\"case\"", "\"controller\": \"newton-ilc\"", "\"precision\": \"double\"", "\"seed\": 1",
                          "\"iteration\": 0", "\"iteration\": 1", "\"eps_p_rms_mm\"", "\"eps_p_max_mm\"",
                          "\"dphi_rms_mrad\"", "\"dtheta_rms_mrad\"", "\"dpsi_rms_mrad\""}) {
    CAPTURE(key);
    CHECK(json.find(key) != std::string::npos);
  }
  CHECK(json.find("\"iteration\": 2") == std::string::npos);
}

TEST_CASE("A contour of 10 s at 5 kHz (50,001 samples) runs on the host") {
  ExperimentOptions o = quiet(write_line_csv("long5k.csv", 50001, -1, -1, 5000), Controller::newton_ilc, 1);
  const ExperimentResult r = contour::sim::run_experiment(o);
  REQUIRE(r.exit_code == 0);
  CHECK(r.samples == 50001);
  CHECK(r.scored_samples == 50001);
  REQUIRE(r.passes.size() == 2);
  MESSAGE("10 s line at 5 kHz: pass 0 eps_p rms ", r.passes[0].eps_p_rms_mm, " mm, pass 1 ", r.passes[1].eps_p_rms_mm,
          " mm, ", r.seconds, " s");
  CHECK(std::isfinite(r.passes[1].eps_p_rms_mm));
  CHECK(r.passes[1].accepted);
}

TEST_CASE("Calibration: PID alone leaves the paper's order of contouring error on both cases") {
  struct Case {
    const char* name;
    double paper_mm;
  };
  for (const Case c : {Case{"ellipse", 0.383}, Case{"astroid", 0.553}}) {
    CAPTURE(c.name);
    const ExperimentResult r = contour::sim::run_experiment(quiet(c.name, Controller::pid, 0));
    REQUIRE(r.exit_code == 0);
    const double rms = r.passes[0].eps_p_rms_mm;
    MESSAGE(c.name, ": C1 eps_p rms ", rms, " mm, max ", r.passes[0].eps_p_max_mm, " mm (paper ", c.paper_mm,
            " mm rms): ratio ", rms / c.paper_mm);
    CHECK(rms >= 0.5 * c.paper_mm);
    CHECK(rms <= 2.0 * c.paper_mm);
  }
}

TEST_CASE("C1's figures do not depend on the learning grid") {
  for (const char* name : {"ellipse", "astroid"}) {
    CAPTURE(name);
    double rms[3], max[3], dpsi[3];
    const double rates[3] = {500, 1000, 2500};
    for (int i = 0; i < 3; ++i) {
      ExperimentOptions o = quiet(name, Controller::pid, 0);
      o.grid_rate_hz = rates[i];
      const ExperimentResult r = contour::sim::run_experiment(o);
      REQUIRE(r.exit_code == 0);
      rms[i] = r.passes[0].eps_p_rms_mm;
      max[i] = r.passes[0].eps_p_max_mm;
      dpsi[i] = r.passes[0].dpsi_rms_mrad;
    }
    MESSAGE(name, ": eps_p rms ", rms[0], " / ", rms[1], " / ", rms[2], " mm, max ", max[0], " / ", max[1], " / ",
            max[2], " mm, dpsi rms ", dpsi[0], " / ", dpsi[1], " / ", dpsi[2], " mrad at 500 Hz / 1 kHz / 2.5 kHz");
    // The same plant, noise and disturbance (same seed, same ticks); what changes is the
    // joint reference's interpolation (Catmull-Rom, O(dt^3)) and the scored samples.
    for (int i = 0; i < 3; i += 2) {
      CHECK(std::abs(rms[i] / rms[1] - 1) <= 0.01);
      CHECK(std::abs(max[i] / max[1] - 1) <= 0.03);
    }
  }
}

TEST_CASE("One Newton-ILC update lowers the next pass's error; seeds reproduce") {
  const ExperimentResult a = contour::sim::run_experiment(quiet("astroid", Controller::newton_ilc, 1));
  REQUIRE(a.exit_code == 0);
  MESSAGE("astroid C4: pass 0 ", a.passes[0].eps_p_rms_mm, " mm, pass 1 ", a.passes[1].eps_p_rms_mm, " mm");
  CHECK(a.passes[1].eps_p_rms_mm < 0.6 * a.passes[0].eps_p_rms_mm);
  const ExperimentResult b = contour::sim::run_experiment(quiet("astroid", Controller::newton_ilc, 1));
  CHECK(b.passes[1].eps_p_rms_mm == a.passes[1].eps_p_rms_mm);
  ExperimentOptions o = quiet("astroid", Controller::newton_ilc, 1);
  o.seed = 2;
  const ExperimentResult c = contour::sim::run_experiment(o);
  CHECK(c.passes[1].eps_p_rms_mm != a.passes[1].eps_p_rms_mm);
}

TEST_CASE("The 500 Hz learning grid in float scores like every 5 kHz tick in double") {
  // Issue 6: the firmware learns on a 500 Hz grid in float from its compact log with
  // the plant in float (port/firmware/pil); the same passes scored at every tick in
  // double must agree within 1 % (rms) and 3 % (max).
  for (const char* name : {"astroid", "ellipse"}) {
    CAPTURE(name);
    ExperimentOptions o = quiet(name, Controller::newton_ilc, 2);
    o.grid_rate_hz = 500;
    o.use_float = true;
    o.plant_float = true;
    o.compact_log = true;
    o.evaluate_ticks = true;
    const ExperimentResult r = contour::sim::run_experiment(o);
    REQUIRE(r.exit_code == 0);
    for (const contour::sim::IterationFigures& p : r.passes) {
      CAPTURE(p.iteration);
      REQUIRE(p.has_tick_figures);
      MESSAGE(std::string(name), " pass ", p.iteration, ": grid/tick eps_p rms ", p.eps_p_rms_mm, "/", p.tick_eps_p_rms_mm,
              " max ", p.eps_p_max_mm, "/", p.tick_eps_p_max_mm, " dpsi ", p.dpsi_rms_mrad, "/", p.tick_dpsi_rms_mrad);
      CHECK(std::abs(p.eps_p_rms_mm / p.tick_eps_p_rms_mm - 1) <= 0.01);
      CHECK(std::abs(p.eps_p_max_mm / p.tick_eps_p_max_mm - 1) <= 0.03);
      CHECK(std::abs(p.dphi_rms_mrad / p.tick_dphi_rms_mrad - 1) <= 0.01);
      CHECK(std::abs(p.dtheta_rms_mrad / p.tick_dtheta_rms_mrad - 1) <= 0.01);
      CHECK(std::abs(p.dpsi_rms_mrad / p.tick_dpsi_rms_mrad - 1) <= 0.01);
    }
  }
}

TEST_CASE("The compact log (the firmware's storage) changes no index by more than 1 %") {
  // The servo's 16-bit log and the learning update from it (compact_log.hpp) against
  // the dense log, the same float experiment otherwise: the roundings of the work
  // buffer (< 1 um, 1 urad) against errors of 0.1 mm and 0.05 mrad. Every controller
  // that learns, both cases, three passes.
  for (const char* name : {"astroid", "ellipse"}) {
    for (const Controller c : {Controller::joint_ilc, Controller::ccilc, Controller::newton_ilc}) {
      CAPTURE(name);
      const std::string controller = contour::sim::controller_name(c);
      CAPTURE(controller);
      ExperimentOptions o = quiet(name, c, 2);
      o.grid_rate_hz = 500;
      o.use_float = true;
      const ExperimentResult dense = contour::sim::run_experiment(o);
      o.compact_log = true;
      const ExperimentResult compact = contour::sim::run_experiment(o);
      REQUIRE(dense.exit_code == 0);
      REQUIRE_MESSAGE(compact.exit_code == 0, compact.error);
      REQUIRE(dense.passes.size() == compact.passes.size());
      double worst = 0;
      for (std::size_t p = 0; p < dense.passes.size(); ++p) {
        const contour::sim::IterationFigures& d = dense.passes[p];
        const contour::sim::IterationFigures& k = compact.passes[p];
        CHECK(d.accepted == k.accepted);
        const double pairs[][2] = {{d.eps_p_rms_mm, k.eps_p_rms_mm},   {d.eps_p_max_mm, k.eps_p_max_mm},
                                   {d.dphi_rms_mrad, k.dphi_rms_mrad}, {d.dtheta_rms_mrad, k.dtheta_rms_mrad},
                                   {d.dpsi_rms_mrad, k.dpsi_rms_mrad}};
        for (const auto& v : pairs) {
          const double rel = std::abs(v[1] / v[0] - 1);
          worst = std::max(worst, rel);
          CHECK(rel <= 0.01);
        }
      }
      MESSAGE(std::string(name), " ", std::string(contour::sim::controller_name(c)),
              ": compact vs dense log, largest relative difference ",
              worst);
    }
  }
}

TEST_CASE("The compact log in double needs the plant in double") {
  // The compact log runs in float (either plant, the Cortex-M4F's pil) or all in double
  // (the Cortex-M7's); a double library over a float plant is no firmware's combination.
  ExperimentOptions o = quiet("astroid", Controller::newton_ilc, 0);
  o.compact_log = true;
  o.use_float = false;
  o.plant_float = true;
  const ExperimentResult r = contour::sim::run_experiment(o);
  CHECK(r.exit_code == 1);
  CHECK(r.error.find("--plant-precision double") != std::string::npos);
  CHECK(r.passes.empty());
}
