// Runs the contour_load firmware image in QEMU on contours written here as a user would
// write them (CSV), and checks that the target and the host (sim_host's
// load_csv_reference, then the same inverse kinematics and feasibility check as
// `./run sim --precision float`) give the same verdict: for a bad file the same problem
// at the same line and column; for a contour the arm cannot follow the same sample and
// joint; for a good one the same samples and joint reference. Each file's expected
// verdict is also derived from how it was written (the `expect` of each case).
//
//   contour_load_matches_host <capacity> <contour_load.elf> <emulator> [emulator args...]
//
// Tolerance of q_d: both sides solve the same float IK from the same seed; the FPUs
// round differently (fused multiply-add on the Cortex-M4F, another order of Eigen's
// sums on x86), so the joint angles differ by a few float ulps of ~3 rad (measured
// 1.2e-7 rad), compared within 1e-5.
#include "emulator.hpp"

#include <contour/contour_csv.hpp>
#include <contour/dynamics.hpp>
#include <contour/feasibility.hpp>
#include <contour/learning.hpp>
#include <contour/racer3.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/sim/csv_reference.hpp>
#include <contour/sim/racer3_setup.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

using contour::CsvProblem;
using contour::StatusCode;
using S = float;
using Sample = contour::LearningSample<S>;
constexpr std::int32_t capacity = 1024;  // checked against argv[1]
constexpr double pi = 3.14159265358979323846;

// What a side says about one file.
struct Verdict {
  bool seen = false;
  int read_status = -1, problem = -1, line = -1, column = -2, count = -1, samples = -1;
  int ik_status = -1, ik_sample = -2;
  int feasibility_status = -1, feasibility_sample = -2, joint = -2, check = -1;
  std::vector<std::pair<int, Sample>> q;  // first, middle, last
  bool accepted = false;
};

// A row "t,x,y,z,qw,qx,qy,qz" with the helix's tool orientation (tool z down).
// Times with `digits` decimals.
std::string row(double t, double x, double y, double z, int digits = 6) {
  char line[160];
  std::snprintf(line, sizeof line, "%.*f,%.9f,%.9f,%.9f,0,0,1,0\n", digits, t, x, y, z);
  return line;
}

const std::string header = "t,x,y,z,qw,qx,qy,qz\n";

// n rows of a slow line along x at dt, from x0 (2 mm/s: far inside every limit).
std::string line_rows(int n, double dt, int first = 0) {
  std::string text;
  for (int k = first; k < first + n; ++k) text += row(k * dt, 0.45 + 0.002 * k * dt, 0.0, 0.2);
  return text;
}

// The contour of this test: a circle of 40 mm radius around (0.45, 0, 0.2) in 4 s at a
// 500 Hz grid (63 mm/s), with a second of its circle: 501 samples.
std::string circle() {
  std::string text = header;
  const double dt = 0.002;
  for (int k = 0; k <= 500; ++k) {
    const double phase = 2 * pi * k * dt / 4.0;
    text += row(k * dt, 0.45 + 0.04 * std::cos(phase), 0.04 * std::sin(phase), 0.2);
  }
  return text;
}

// The slow line at 1 kHz with x jumping by 20 mm at sample 300.
std::string jump() {
  std::string text = header;
  for (int k = 0; k < 400; ++k) text += row(k * 1e-3, 0.45 + 2e-6 * k + (k >= 300 ? 0.02 : 0.0), 0.0, 0.2);
  return text;
}

// The slow line with sample 200 out of the arm's reach (x = 1.5 m).
std::string unreachable() {
  std::string text = header;
  for (int k = 0; k < 300; ++k) text += row(k * 1e-3, k == 200 ? 1.5 : 0.45 + 2e-6 * k, 0.0, 0.2);
  return text;
}

struct Case {
  const char* name;
  std::function<std::string()> text;
  // Expected: the reader's problem, line and column (-1: none); then whether the arm
  // side refuses: ik_sample (-1: IK succeeds), feasibility_sample (-1: accepted).
  CsvProblem problem;
  int line;
  int column;
  int ik_sample;
  int feasibility_sample;
};

std::vector<Case> cases() {
  const double dt = 1e-3;
  return {
      {"circle", circle, CsvProblem::none, 0, -1, -1, -1},
      // The jump: refused at the sample before it, as the speed it needs is there.
      {"jump_20mm", jump, CsvProblem::none, 0, -1, -1, 299},
      {"unreachable", unreachable, CsvProblem::none, 0, -1, 200, -1},
      {"empty", [] { return std::string(); }, CsvProblem::empty_file, 1, -1, -1, -1},
      {"missing_header", [=] { return line_rows(5, dt); }, CsvProblem::missing_header, 1, -1, -1, -1},
      {"wrong_header", [=] { return "t,x,y,z,qx,qy,qz,qw\n" + line_rows(5, dt); }, CsvProblem::wrong_header, 1, 4,
       -1, -1},
      {"columns", [=] { return header + line_rows(3, dt) + "0.003,0.45,0,0.2,0,0,1\n"; }, CsvProblem::column_count,
       5, -1, -1, -1},
      {"not_a_number", [=] { return header + line_rows(6, dt) + "0.006,0.45,0,0.2,0,abc,1,0\n"; },
       CsvProblem::not_a_number, 8, 5, -1, -1},
      {"empty_field", [=] { return header + line_rows(2, dt) + "0.002,0.45,,0.2,0,0,1,0\n"; },
       CsvProblem::empty_field, 4, 2, -1, -1},
      {"not_finite", [=] { return header + line_rows(2, dt) + "0.002,0.45,0,nan,0,0,1,0\n"; },
       CsvProblem::not_finite, 4, 3, -1, -1},
      {"float_range", [=] { return header + line_rows(2, dt) + "0.002,1e39,0,0.2,0,0,1,0\n"; },
       CsvProblem::beyond_scalar_range, 4, 1, -1, -1},
      {"quaternion", [=] { return header + line_rows(9, dt) + "0.009,0.45,0,0.2,0,0.1,1,0\n"; },
       CsvProblem::quaternion_not_unit, 11, 4, -1, -1},
      {"time_back", [=] { return header + line_rows(4, dt) + "0.002,0.45,0,0.2,0,0,1,0\n"; },
       CsvProblem::time_not_increasing, 6, 0, -1, -1},
      {"gap", [=] { return header + line_rows(5, dt) + line_rows(5, dt, 6); }, CsvProblem::step_not_uniform, 7, 0,
       -1, -1},
      {"drift",
       [=] {
         // Steps dt (1 + 2.4e-5 j), times written to 1e-12 s: each step within 1e-3 dt of
         // the first, but the times bend off the grid through the ends by up to
         // 2.4e-5 n^2 / 8 = 4.8e-3 dt (n = 40 steps); drift_line() finds the first row
         // beyond 1e-3 dt.
         std::string text = header;
         double t = 0;
         for (int j = 0; j < 41; ++j) {
           text += row(t, 0.45, 0.0, 0.2, 12);
           t += dt * (1 + 2.4e-5 * j);
         }
         return text;
       },
       CsvProblem::off_grid, -2, 0, -1, -1},
      {"one_row", [=] { return header + line_rows(1, dt); }, CsvProblem::too_few_rows, 3, -1, -1, -1},
      {"blank_inside", [=] { return header + line_rows(2, dt) + "\n" + line_rows(2, dt, 2); },
       CsvProblem::blank_line_inside, 4, -1, -1, -1},
      {"long_line", [=] { return header + line_rows(2, dt) + "0.002,0.45" + std::string(300, '0') + ",0,0.2,0,0,1,0\n"; },
       CsvProblem::line_too_long, 4, -1, -1, -1},
      {"capacity", [=] { return header + line_rows(capacity + 1, dt); }, CsvProblem::too_many_rows, capacity + 2, -1,
       -1, -1},
  };
}

// The drift case's expected line, from its times: the first row more than 1e-3 dt off
// the grid through the first and the last time.
int drift_line() {
  const int n = 41;
  std::vector<double> t(n, 0.0);
  for (int j = 1; j < n; ++j) t[j] = t[j - 1] + 1e-3 * (1 + 2.4e-5 * (j - 1));
  std::vector<double> printed(n);
  for (int j = 0; j < n; ++j) printed[j] = std::round(t[j] * 1e12) / 1e12;  // as %.12f writes them
  const double grid = (printed[n - 1] - printed[0]) / (n - 1);
  for (int j = 0; j < n; ++j) {
    if (std::abs(printed[j] - (printed[0] + j * grid)) > 1e-3 * grid) return j + 2;
  }
  return 0;
}

Verdict host_verdict(const std::string& path) {
  auto reference = std::make_unique<contour::SampledReference<S, capacity>>();
  const contour::sim::CsvReferenceReport r = contour::sim::load_csv_reference(path, *reference);
  Verdict v;
  v.seen = true;
  v.read_status = static_cast<int>(r.detail.status.code());
  v.problem = static_cast<int>(r.detail.problem);
  v.line = r.detail.line;
  v.column = r.detail.column;
  v.count = r.detail.count;
  v.samples = r.detail.samples;
  if (!r.ok()) return v;
  const std::int32_t n = reference->size();
  const contour::SerialChain<S, 6> chain = contour::racer3::model<S>();
  contour::ChainData<S, 6> chain_data;
  std::vector<Sample> q_d(static_cast<std::size_t>(n));
  const contour::Status ik = contour::joint_reference_by_ik(chain, chain_data, *reference, contour::racer3::contour_seed<S>(),
                                                            contour::IkOptions<S>{}, contour::Span<Sample>(q_d.data(), n));
  v.ik_status = static_cast<int>(ik.code());
  v.ik_sample = ik.ok() ? -1 : ik.index();
  if (!ik.ok()) return v;
  contour::DynamicsData<S, 6> dynamics;
  const contour::FeasibilityReport<S> f = contour::check_feasibility(
      chain, chain_data, contour::racer3::rigid_body_model<S>(contour::sim::racer3::payload_kg<S>()), dynamics,
      contour::racer3::motion_limits<S>(), contour::Span<const Sample>(q_d.data(), n), reference->dt());
  v.feasibility_status = static_cast<int>(f.status.code());
  v.feasibility_sample = f.sample;
  v.joint = f.joint;
  v.check = static_cast<int>(f.check);
  for (const std::int32_t k : {0, n / 2, n - 1}) v.q.emplace_back(k, q_d[static_cast<std::size_t>(k)]);
  v.accepted = f.status.ok();
  return v;
}

float float_of_bits(const std::string& token) {
  const auto bits = static_cast<std::uint32_t>(std::strtoul(token.c_str(), nullptr, 16));
  float value = 0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

// The image's lines (see port/firmware/contour_load/main.cpp) into a verdict.
Verdict parse_target(const std::string& text, bool& ended) {
  Verdict v;
  std::istringstream lines(text);
  std::string line, key, k[8];
  while (std::getline(lines, line)) {
    std::istringstream in(line);
    in >> key;
    if (key == "read") {
      v.seen = static_cast<bool>(in >> k[0] >> v.read_status >> k[1] >> v.problem >> k[2] >> v.line >> k[3] >>
                                 v.column >> k[4] >> v.count >> k[5] >> v.samples);
    } else if (key == "ik") {
      in >> k[0] >> v.ik_status >> k[1] >> v.ik_sample;
    } else if (key == "feasibility") {
      in >> k[0] >> v.feasibility_status >> k[1] >> v.feasibility_sample >> k[2] >> v.joint >> k[3] >> v.check;
    } else if (key == "q") {
      int index = -1;
      Sample q;
      in >> index;
      for (int j = 0; j < 6; ++j) {
        std::string token;
        in >> token;
        q[j] = float_of_bits(token);
      }
      v.q.emplace_back(index, q);
    } else if (line == "contour_load end accepted" || line == "contour_load end refused") {
      ended = true;
      v.accepted = line == "contour_load end accepted";
    }
  }
  return v;
}

bool same(const Verdict& t, const Verdict& h, double& worst_q) {
  bool ok = t.seen && h.seen && t.read_status == h.read_status && t.problem == h.problem && t.line == h.line &&
            t.column == h.column && t.count == h.count && t.samples == h.samples && t.ik_status == h.ik_status &&
            t.ik_sample == h.ik_sample && t.feasibility_status == h.feasibility_status &&
            t.feasibility_sample == h.feasibility_sample && t.joint == h.joint && t.check == h.check &&
            t.accepted == h.accepted && t.q.size() == h.q.size();
  for (std::size_t i = 0; ok && i < t.q.size(); ++i) {
    ok = t.q[i].first == h.q[i].first;
    worst_q = std::max(worst_q, double((t.q[i].second - h.q[i].second).cwiseAbs().maxCoeff()));
  }
  return ok && worst_q <= 1e-5;
}

bool as_written(const Case& c, const Verdict& h) {
  const int line = c.line == -2 ? drift_line() : c.line;
  if (h.problem != static_cast<int>(c.problem) || h.line != line || h.column != c.column) return false;
  if (c.problem != CsvProblem::none) return !h.accepted;
  if (c.ik_sample >= 0) return h.ik_sample == c.ik_sample && !h.accepted;
  if (c.feasibility_sample >= 0) {
    return h.feasibility_sample == c.feasibility_sample &&
           h.check == static_cast<int>(contour::FeasibilityCheck::joint_speed) && !h.accepted;
  }
  return h.accepted && h.samples == 501;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || std::atoi(argv[1]) != capacity) {
    std::cerr << "usage: contour_load_matches_host " << capacity
              << " <contour_load.elf> <emulator> [emulator args...] (the image's capacity must be " << capacity
              << ")\n";
    return 2;
  }
  char dir_template[] = "/tmp/contour_load_XXXXXX";
  const char* dir = mkdtemp(dir_template);
  if (dir == nullptr) {
    std::cerr << "FAIL: cannot create a temporary directory\n";
    return 1;
  }
  int failures = 0;
  const std::vector<Case> all = cases();
  for (const Case& c : all) {
    const std::string path = std::string(dir) + "/" + c.name + ".csv";
    std::ofstream(path, std::ios::binary) << c.text();
    std::string text;
    int exit_status = -1;
    const std::string command = contour::firmware_test::emulator_command(argv[2], argc, argv, 3) + " -append " +
                                contour::firmware_test::shell_quote(path);
    bool ended = false;
    const bool ran = contour::firmware_test::run_emulator(command, text, exit_status);
    const Verdict t = parse_target(text, ended);
    const Verdict h = host_verdict(path);
    double worst_q = 0;
    const bool agree = same(t, h, worst_q);
    const bool ok = ran && ended && exit_status == (t.accepted ? 0 : 1) && agree && as_written(c, h);
    std::printf("%s %-14s host: problem %d line %d column %d samples %d ik %d@%d feasibility %d@%d joint %d "
                "check %d %s; target the same%s (q_d within %.2g rad)\n",
                ok ? "ok  " : "FAIL", c.name, h.problem, h.line, h.column, h.samples, h.ik_status, h.ik_sample,
                h.feasibility_status, h.feasibility_sample, h.joint, h.check, h.accepted ? "accepted" : "refused",
                agree ? "" : " NOT", worst_q);
    if (!ok) {
      ++failures;
      std::printf("  target (exit %d):\n%s", exit_status, text.c_str());
    }
    std::remove(path.c_str());
  }
  rmdir(dir);
  std::printf("%d of %zu contours differ between target and host or from how they were written\n", failures,
              all.size());
  return failures == 0 ? 0 : 1;
}
