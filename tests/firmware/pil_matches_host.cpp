// Processor-in-the-loop against the host: three passes of Newton-ILC on the astroid
// (Case 2), and two on the ellipse (Case 1), run by the `pil` image in QEMU
// (port/pil/run_pil.sh) and by the host contour_sim in float with the plant in float
// too and the image's compact log (--precision float --plant-precision float --log
// compact, at the image's grid rate, and the paper's learning law, --learning paper, which
// the image runs). Every index of every pass must agree within 1 %
// (relative).
//
//   pil_matches_host <run_pil.sh> <pil.elf> <contour_sim> <work dir>
//   pil_matches_host --file <run_pil.sh> <pil_load.elf> <contour_sim> <work dir> <capacity> <turning>
//   pil_matches_host --target cortex-m7 --case astroid|ellipse <run_pil.sh> <pil.elf> <contour_sim> <work dir>
//
// --target cortex-m7: the Cortex-M7's pil, in double with the plant in double, against
// the host all in double (--precision double --plant-precision double --log compact):
// three passes of Newton-ILC on the case, every index within 0.1 %. The same program on
// two double FPUs and libms differs by an ulp here and there (fk_matches_host: 1e-16 at
// the TCP), which the encoders' quantization turns into another count only rarely;
// measured: the nine digits summary.json prints agree on every index of both cases.
//
// Each run's summary.json names how its task reference was stored ("reference"): full
// for the pil image's flash tables, compact (16-bit codes, CompactReference) for what the
// pil_load image reads at run time, and the host stores it the same way (--reference).
//
// --file: the same comparison for contours the `pil_load` image reads at run time from a
// CSV file (three passes each): Case 2 at 500 Hz as a cell controller would send it
// (`contour_sim --write-csv`), under Newton-ILC and under joint-space ILC (whose q_d the
// image solves again where it reads it), Case 1 at 500 Hz with its lead-in and lead-out
// (2,641 samples of one orientation; two passes) under Newton-ILC, and a contour of this
// test's own (a circle from
// rest to rest, the tool tilting). Then contours the image must refuse before anything moves,
// each derived from how it was written and refused by the host too (except the one
// longer than the image's capacity, which the host's larger capacity takes): a 20 mm
// jump (joint speed, sample 299, joint 2), a pose out of reach (sample 200), a spacing
// of 1.5 ms (not a whole number of servo ticks), one of 300 s (more ticks than a grid
// interval may hold), capacity + 92 rows (its length and the capacity named), and
// capacity rows whose orientation turns throughout, whose codes the image's reference
// does not hold (it keeps those of capacity samples of a constant orientation, <turning>
// of them turning: the bytes needed and held, and the first row of the first block
// beyond, named; the host's reference holds them).
//
// Why the float plant on the host: the image runs LumpedPlant<float, 6>, whose noise
// and disturbance come from other words of the same random stream than the double
// plant's (plant.hpp: 24-bit uniforms in float, 53-bit from two draws in double) and
// whose motor angle is resolved to ~2e-7 rad. Against the host's double plant the
// figures then differ by 1-2 % in pass 0 and up to ~20 % (eps_p max) by pass 2: another
// noise realisation, not rounding. Against the float plant the same computation runs on
// two FPUs and two libms (newlib's sinf/expf/tanhf against glibc's, fused multiply-add
// on the Cortex-M4F); measured: 1e-4 relative or less on every index. 1 % leaves room
// for that to grow over passes without hiding a real difference.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace {

constexpr const char* keys[] = {"eps_p_rms_mm", "eps_p_max_mm", "dphi_rms_mrad", "dtheta_rms_mrad", "dpsi_rms_mrad"};
constexpr int key_count = 5;
// The comparison of one target: its run_pil.sh --target, the host's precision flags and
// the tolerance (relative, every index of every pass).
struct Target {
  const char* name;
  const char* host_precision;
  double tolerance;
  const char* precision;  // what the image's summary.json must say it computed in
  double grid_rate_hz;    // the image's learning grid (0: the contour's, pil_load's files)
};
constexpr Target cortex_m4f{"cortex-m4f", " --precision float --plant-precision float", 0.01, "float", 0};
constexpr Target cortex_m7{"cortex-m7", " --precision double --plant-precision double", 0.001, "double", 1000};
Target target_of_run = cortex_m4f;  // NOLINT(cppcoreguidelines-avoid-non-const-global-variables): set once by main
// Case 2 three passes (the check), Case 1 two (it fits the image too).
struct Case {
  std::string name;  // the work directory's
  std::string argument;  // --case
  int iterations;
  std::string controller = "newton-ilc";
};

struct Pass {
  int iteration = -1;
  double value[key_count] = {};
};

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// The whole text of a file ("" when it cannot be read).
std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// The image's own account of its run (summary.json): the target it ran on and the
// precision of its library and plant must be the run's.
bool image_summary_is_the_targets(const std::string& path) {
  const std::string text = read_text(path);
  const std::string p = target_of_run.precision;
  if (text.find("\"precision\": \"" + p + "\"") == std::string::npos ||
      text.find("\"plant_precision\": \"" + p + "\"") == std::string::npos) {
    std::cerr << "FAIL: " << path << ": the image did not compute in " << p << " (library and plant)\n";
    return false;
  }
  if (text.find(std::string("\"target\": \"") + target_of_run.name + " ") == std::string::npos) {
    std::cerr << "FAIL: " << path << ": not a run on " << target_of_run.name << "\n";
    return false;
  }
  return true;
}

// A run's summary.json says its task reference was stored as `storage` (full | compact).
bool says_reference(const std::string& path, const std::string& storage) {
  if (read_text(path).find("\"reference\": \"" + storage + "\"") != std::string::npos) return true;
  std::cerr << "FAIL: " << path << ": the task reference was not stored " << storage << "\n";
  return false;
}

bool read_summary(const std::string& path, std::vector<Pass>& passes, double& grid_rate) {
  std::ifstream in(path);
  if (!in) {
    std::cerr << "cannot read " << path << "\n";
    return false;
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  const std::regex rate_re("\"grid_rate_hz\": ([-+.eE0-9]+)");
  std::smatch m;
  if (!std::regex_search(text, m, rate_re)) {
    std::cerr << path << ": no grid_rate_hz\n";
    return false;
  }
  grid_rate = std::stod(m[1]);
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::smatch it;
    if (!std::regex_search(line, it, std::regex("\"iteration\": ([0-9]+)"))) continue;
    Pass p;
    p.iteration = std::stoi(it[1]);
    for (int k = 0; k < key_count; ++k) {
      std::smatch v;
      if (!std::regex_search(line, v, std::regex(std::string("\"") + keys[k] + "\": ([-+.eE0-9]+)"))) {
        std::cerr << path << ": iteration " << p.iteration << " has no " << keys[k] << "\n";
        return false;
      }
      p.value[k] = std::stod(v[1]);
    }
    passes.push_back(p);
  }
  return true;
}

// The feasibility check's figures of q_d (summary.json "feasibility"), which the image
// computes on its own q_d before pass 0 and the host on its own: the same float
// computation on two FPUs, compared within 1e-3 relative; the count of samples over the
// torque bound within 1 (a sample at the bound may fall either side). From flash the
// image's q_d is the host tool's table. From a file (--file) each side builds q_d by its
// own float IK, and the figures made of second differences of q_d move with their
// difference dq: the acceleration use by up to 4 dq / dt^2 against the smallest
// acceleration limit (171 rad/s^2, joint 1), with dq = 2.4e-7 rad, a float ulp of a joint
// angle between 2 and 4 rad (the two IKs agree to about that: 1.2e-7 rad measured,
// contour_load_matches_host): 1.4e-3 at 500 Hz, allowed beside the 1e-3. The torque use
// moves with the same dq through the whole mass matrix, for which this test has no
// bound: from a file it is printed, not compared.
constexpr const char* feasibility_keys[] = {"worst_speed", "worst_acceleration", "worst_torque",
                                            "least_position_margin_rad", "least_singular_value",
                                            "torque_overload_samples"};
constexpr int feasibility_count = 6;

bool read_feasibility(const std::string& path, double (&out)[feasibility_count]) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  for (int k = 0; k < feasibility_count; ++k) {
    std::smatch v;
    if (!std::regex_search(text, v, std::regex(std::string("\"") + feasibility_keys[k] + "\": ([-+.eE0-9]+)"))) {
      std::cerr << path << ": no feasibility figure " << feasibility_keys[k] << "\n";
      return false;
    }
    out[k] = std::stod(v[1]);
  }
  return true;
}

int compare_feasibility(const std::string& dir, const char* name, double grid_rate_hz, bool own_ik) {
  double target[feasibility_count] = {}, host[feasibility_count] = {};
  if (!read_feasibility(dir + "/pil/summary.json", target) || !read_feasibility(dir + "/host/summary.json", host)) {
    return 1;
  }
  const double dq = 2.4e-7, least_acceleration_limit = 171;
  const double acceleration_use = 4 * dq * grid_rate_hz * grid_rate_hz / least_acceleration_limit;
  int outside = 0;
  for (int k = 0; k < feasibility_count; ++k) {
    const bool count = k == feasibility_count - 1;
    const double diff = std::abs(target[k] - host[k]);
    const bool unbounded = own_ik && k == 2;  // the torque use (see above)
    const double from_q_d = own_ik && k == 1 ? acceleration_use : 0.0;
    const bool ok = unbounded || (count ? diff <= 1.0 : (host[k] > 0 && diff <= 1e-3 * host[k] + from_q_d));
    std::printf("%s %s feasibility %-24s %.9g %.9g%s\n", unbounded ? "    " : ok ? "ok  " : "FAIL", name,
                feasibility_keys[k], target[k], host[k], unbounded ? " (not compared)" : "");
    if (!ok) ++outside;
  }
  return outside;
}

int run(const std::string& command) {
  std::cout << "$ " << command << "\n" << std::flush;
  const int rc = std::system(command.c_str());
  return rc;
}

// One case: the PIL run, the host run, every index compared; false when a run failed.
// own_ik: the image read the contour at run time (pil_load: its own IK, its task
// reference in 16-bit codes, which the host then stores the same way).
bool compare(const std::string& script, const std::string& elf, const std::string& sim, const std::string& work,
             const Case& c, bool own_ik, int& failures) {
  const std::string it = std::to_string(c.iterations);
  const std::string dir = work + "/" + c.name;
  if (run("bash " + quoted(script) + " --case " + quoted(c.argument) + " --controller " + c.controller + " --iterations " + it +
          " --seed 1 --target " + target_of_run.name + " --elf " + quoted(elf) + " --out " + quoted(dir + "/pil")) != 0) {
    std::cerr << "FAIL: the PIL run failed\n";
    return false;
  }
  std::vector<Pass> target, host;
  double target_rate = 0, host_rate = 0;
  if (!read_summary(dir + "/pil/summary.json", target, target_rate)) return false;
  if (!image_summary_is_the_targets(dir + "/pil/summary.json")) return false;
  const std::string storage = own_ik ? "compact" : "full";
  if (!says_reference(dir + "/pil/summary.json", storage)) return false;
  if (target_of_run.grid_rate_hz > 0 && std::abs(target_rate - target_of_run.grid_rate_hz) > 1e-6) {
    std::cerr << "FAIL: the image's grid is " << target_rate << " Hz, not the " << target_of_run.name << "'s "
              << target_of_run.grid_rate_hz << " Hz\n";
    return false;
  }
  const long rate = std::lround(target_rate);
  if (run(quoted(sim) + " --case " + quoted(c.argument) + " --controller " + c.controller + " --iterations " + it +
          " --seed 1" + target_of_run.host_precision + " --log compact --reference " + storage + " --learning paper --grid-rate " +
          std::to_string(rate) + " --no-plots --quiet --out " + quoted(dir + "/host")) != 0) {
    std::cerr << "FAIL: the host run failed\n";
    return false;
  }
  if (!read_summary(dir + "/host/summary.json", host, host_rate)) return false;
  if (!says_reference(dir + "/host/summary.json", storage)) return false;
  if (target.size() != static_cast<std::size_t>(c.iterations + 1) || host.size() != target.size()) {
    std::cerr << "FAIL: passes: target " << target.size() << ", host " << host.size() << ", expected "
              << c.iterations + 1 << "\n";
    return false;
  }
  if (std::abs(target_rate - host_rate) > 1e-6 * host_rate) {
    std::cerr << "FAIL: grid rates differ: target " << target_rate << " Hz, host " << host_rate << " Hz\n";
    return false;
  }
  double worst = 0;
  int outside = 0;
  const double tolerance = target_of_run.tolerance;
  std::printf("%s on %s, grid %.6g Hz; pass index: target host relative difference (tolerance %.1f %%)\n",
              c.name.c_str(), target_of_run.name, host_rate, 100 * tolerance);
  for (std::size_t p = 0; p < host.size(); ++p) {
    if (target[p].iteration != host[p].iteration) {
      std::cerr << "FAIL: iteration numbers differ at row " << p << "\n";
      return false;
    }
    for (int k = 0; k < key_count; ++k) {
      const double t = target[p].value[k], h = host[p].value[k];
      const double rel = std::abs(t - h) / std::abs(h);
      const bool ok = std::isfinite(t) && std::isfinite(h) && h != 0 && rel <= tolerance;
      worst = std::max(worst, rel);
      std::printf("%s %s pass %d %-16s %.9g %.9g %.3e\n", ok ? "ok  " : "FAIL", c.name.c_str(), host[p].iteration, keys[k], t,
                  h, rel);
      if (!ok) ++outside;
    }
  }
  std::printf("%s: largest relative difference %.3e; %d of %d indexes outside %.1f %%\n", c.name.c_str(), worst, outside,
              key_count * static_cast<int>(host.size()), 100 * tolerance);
  failures += outside + compare_feasibility(dir, c.name.c_str(), host_rate, own_ik);
  return true;
}

// --- contours read at run time (--file) ------------------------------------------------

constexpr double pi = 3.14159265358979323846;

std::string csv_row(double t, double x, double y, double z, double qw, double qx, double qy, double qz) {
  char line[200];
  std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f,%.9f,%.12f,%.12f,%.12f,%.12f\n", t, x, y, z, qw, qx, qy, qz);
  return line;
}

const std::string csv_header = "t,x,y,z,qw,qx,qy,qz\n";

bool write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return bool(out);
}

// This test's own contour: a circle of 30 mm radius about (0.45, 0, 0.25) m, once round
// in 1.6 s with a minimum-jerk phase (from rest to rest, 0.1 s held at each end), the
// tool pointing down and tilting by 0.05 sin(phase) rad about the base x axis: 901
// samples at 500 Hz.
std::string rest_circle() {
  std::string text = csv_header;
  const double dt = 0.002;
  for (int k = 0; k <= 900; ++k) {
    const double tau = std::min(std::max((k * dt - 0.1) / 1.6, 0.0), 1.0);
    const double phase = 2 * pi * tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
    // Tool down (qy = 1: 180 deg about y), then tilted about the base x axis.
    const double half = 0.5 * 0.05 * std::sin(phase);
    const double c = std::cos(half), sn = std::sin(half);
    // q = (c, sn, 0, 0) * (0, 0, 1, 0) = (0, 0, c, sn)
    text += csv_row(k * dt, 0.45 + 0.03 * std::cos(phase), 0.03 * std::sin(phase), 0.25, 0, 0, c, sn);
  }
  return text;
}

// The slow line (2 mm/s along x, far inside every limit) at `dt`, n rows; `edit` may
// move row k's x.
template <typename Edit>
std::string slow_line(int n, double dt, Edit edit) {
  std::string text = csv_header;
  for (int k = 0; k < n; ++k) text += csv_row(k * dt, edit(k, 0.45 + 0.002 * k * dt), 0, 0.2, 0, 0, 1, 0);
  return text;
}

struct Refusal {
  std::string name;
  std::string text;
  std::string target_says;  // what the image's refusal must contain
  std::string host_says;    // the host's, or "" when the host accepts the contour
};

// One contour the image must refuse: it exits non-zero with its message before any pass,
// and the host refuses it with the same sample (or accepts it, host_says empty).
int check_refusal(const std::string& script, const std::string& elf, const std::string& sim, const std::string& work,
                  const Refusal& r) {
  const std::string dir = work + "/" + r.name;
  const std::string file = work + "/" + r.name + ".csv";
  if (!write_text(file, r.text)) {
    std::printf("FAIL %s: cannot write %s\n", r.name.c_str(), file.c_str());
    return 1;
  }
  const int target_rc = run("bash " + quoted(script) + " --case " + quoted(file) +
                            " --controller newton-ilc --iterations 1 --elf " + quoted(elf) + " --out " +
                            quoted(dir + "/pil") + " > " + quoted(dir + ".target.txt") + " 2>&1");
  const std::string target = read_text(dir + ".target.txt");
  // The image's whole console (run_pil.sh passes on only its error lines): no pass ran.
  const std::string console = read_text(dir + "/pil/pil_console.log");
  const bool target_ok = target_rc != 0 && target.find(r.target_says) != std::string::npos &&
                         console.find(r.target_says) != std::string::npos &&
                         console.find("pil pass") == std::string::npos;
  const int host_rc = run(quoted(sim) + " --case " + quoted(file) +
                          " --controller newton-ilc --iterations 0 --precision float --plant-precision float --log "
                          "compact --reference compact --learning paper --no-plots --quiet --out " + quoted(dir + "/host") + " > " +
                          quoted(dir + ".host.txt") + " 2>&1");
  const std::string host = read_text(dir + ".host.txt");
  const bool host_ok = r.host_says.empty() ? host_rc == 0 : host_rc != 0 && host.find(r.host_says) != std::string::npos;
  std::printf("%s %s: target refuses with '%s': %s; host %s '%s': %s\n", target_ok && host_ok ? "ok  " : "FAIL",
              r.name.c_str(), r.target_says.c_str(), target_ok ? "yes" : "no", r.host_says.empty() ? "accepts" : "refuses with",
              r.host_says.c_str(), host_ok ? "yes" : "no");
  if (!target_ok) std::printf("  target said:\n%s", target.c_str());
  if (!host_ok) std::printf("  host said:\n%s", host.c_str());
  return target_ok && host_ok ? 0 : 1;
}

// The slow line of `n` rows at 2 ms, the tool tilting about the base x axis by 0.2 rad
// over the whole line: every block of 16 samples turns.
std::string tilting_line(int n) {
  std::string text = csv_header;
  const double dt = 2e-3;
  for (int k = 0; k < n; ++k) {
    const double half = 0.5 * 0.2 * k / n;
    text += csv_row(k * dt, 0.45 + 0.002 * k * dt, 0, 0.2, 0, 0, std::cos(half), std::sin(half));
  }
  return text;
}

int run_files(const std::string& script, const std::string& elf, const std::string& sim, const std::string& work,
              int capacity, int turning) {
  if (run("mkdir -p " + quoted(work)) != 0) return 1;
  const std::string astroid = work + "/astroid_500hz.csv", circle = work + "/rest_circle.csv";
  const std::string ellipse = work + "/ellipse_500hz.csv";
  if (run(quoted(sim) + " --case astroid --grid-rate 500 --write-csv " + quoted(astroid)) != 0 ||
      run(quoted(sim) + " --case ellipse --grid-rate 500 --write-csv " + quoted(ellipse)) != 0 ||
      !write_text(circle, rest_circle())) {
    std::cerr << "FAIL: cannot write the contours\n";
    return 1;
  }
  int failures = 0;
  // C2 on the file too: its q_d is solved again by IK where the update reads it
  // (DesiredJoints), against the host's stored q_d.
  for (const Case& c : {Case{"file_astroid", astroid, 2}, Case{"file_ellipse", ellipse, 1},
                        Case{"file_rest_circle", circle, 2}, Case{"file_astroid_joint_ilc", astroid, 2, "joint-ilc"}}) {
    if (!compare(script, elf, sim, work, c, true, failures)) return 1;
  }
  const auto same = [](int, double x) { return x; };
  // The image's code pool (compact_reference_code_bytes): 9 bytes a sample, 6 more a
  // turning one; 15 x 16 bytes a block that turns.
  const int code_bytes = 9 * capacity + 6 * turning;
  const std::vector<Refusal> refusals = {
      {"jump", slow_line(400, 1e-3, [](int k, double x) { return k >= 300 ? x + 0.02 : x; }),
       "infeasible contour: sample 299, joint 2: joint speed", "infeasible contour: sample 299 "},
      {"out_of_reach", slow_line(300, 2e-3, [](int k, double x) { return k == 200 ? 1.5 : x; }),
       "unreachable contour: sample 200:", "unreachable contour: sample 200 "},
      {"spacing", slow_line(400, 1.5e-3, same), "sample spacing 1.50000001e-03 s is not a whole number",
       "sample spacing 0.001500 s is not a whole number"},
      {"huge_spacing", slow_line(5, 300.0, same), "sample spacing 3.00000000e+02 s is more than 1048576 servo ticks",
       "sample spacing 300.000000 s is more than 1048576 servo ticks"},
      {"too_long", slow_line(capacity + 92, 2e-3, same),
       "line " + std::to_string(capacity + 2) + ": more samples than the capacity (" + std::to_string(capacity + 92) +
           " samples, capacity " + std::to_string(capacity) + ")",
       ""},
      {"too_many_codes", tilting_line(capacity),
       "line " + std::to_string(16 * (code_bytes / (15 * 16)) + 2) + ": more codes than the reference holds (" +
           std::to_string(15 * capacity) + " bytes of codes, " + std::to_string(capacity) + " of " +
           std::to_string(capacity) + " samples turning; capacity " + std::to_string(code_bytes) + " bytes)",
       ""},
  };
  for (const Refusal& r : refusals) failures += check_refusal(script, elf, sim, work, r);
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const bool files = argc > 1 && std::string(argv[1]) == "--file";
  const bool m7 = argc == 9 && std::string(argv[1]) == "--target" && std::string(argv[2]) == "cortex-m7" &&
                  std::string(argv[3]) == "--case" &&
                  (std::string(argv[4]) == "astroid" || std::string(argv[4]) == "ellipse");
  if ((!files && !m7 && argc != 5) || (files && argc != 8)) {
    std::cerr << "usage: pil_matches_host <run_pil.sh> <pil.elf> <contour_sim> <work dir>\n"
                 "       pil_matches_host --file <run_pil.sh> <pil_load.elf> <contour_sim> <work dir> <capacity> "
                 "<turning>\n"
                 "       pil_matches_host --target cortex-m7 --case astroid|ellipse <run_pil.sh> <pil.elf> "
                 "<contour_sim> <work dir>\n";
    return 2;
  }
  const int first = files ? 2 : m7 ? 5 : 1;
  const std::string script = argv[first], elf = argv[first + 1], sim = argv[first + 2], work = argv[first + 3];
  {
    std::ifstream probe(elf);
    if (!probe) {
      std::cerr << "no firmware image " << elf
                << "; build it with: cmake --preset " << (m7 ? "cortex-m7" : "cortex-m4f") << " && cmake --build --preset "
                << (m7 ? "cortex-m7 --target pil\n" : "cortex-m4f --target pil pil_load\n");
      return 1;
    }
  }
  if (files) {
    char* end = nullptr;
    const long capacity = std::strtol(argv[6], &end, 10);
    if (end == argv[6] || *end != '\0' || capacity < 2 || capacity > 1000000) {
      std::cerr << "pil_matches_host: the capacity must be a whole number 2 .. 1000000\n";
      return 2;
    }
    const long turning = std::strtol(argv[7], &end, 10);
    if (end == argv[7] || *end != '\0' || turning < 0 || turning > capacity) {
      std::cerr << "pil_matches_host: the turning samples must be a whole number 0 .. capacity\n";
      return 2;
    }
    return run_files(script, elf, sim, work, static_cast<int>(capacity), static_cast<int>(turning));
  }
  int failures = 0;
  if (m7) {
    target_of_run = cortex_m7;
    const std::string name = argv[4];
    if (!compare(script, elf, sim, work, Case{name, name, 2}, false, failures)) return 1;
    return failures == 0 ? 0 : 1;
  }
  for (const Case& c : {Case{"astroid", "astroid", 2}, Case{"ellipse", "ellipse", 1}}) {
    if (!compare(script, elf, sim, work, c, false, failures)) return 1;
  }
  return failures == 0 ? 0 : 1;
}
