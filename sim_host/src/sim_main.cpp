// contour_sim: one simulated experiment (sim_host/include/contour/sim/experiment.hpp).
//   contour_sim --case ellipse|astroid|FILE.csv --controller pid|joint-ilc|ccilc|newton-ilc
//               --iterations N --out DIR [--seed S] [--precision float|double]
//               [--grid-rate HZ] [--plant-precision float|double] [--log dense|compact]
//               [--reference full|compact] [--no-plots] [--quiet]
//   --plant-precision float runs the plant in float too, as the PIL image does on the
//   Cortex-M4F (port/firmware/pil); the default is a double plant.
//   --evaluate-ticks: also score every pass at each 5 kHz tick in double (tick_* in summary.json)
//   --log compact: the firmware's storage, the servo's 16-bit log and the learning update
//   from it (lib/include/contour/compact_log.hpp); --precision float (the Cortex-M4F's
//   pil), or double with --plant-precision double (the Cortex-M7's)
//   --reference compact (with --log compact --precision float): the task reference and
//   the learning's joint reference S in 16-bit codes (CompactReference,
//   JointStorage::compact), as the pil_load image keeps a contour it reads at run time;
//   default full (SampledReference, S as it is)
//   the learning law of C2-C4 (default: the project's design; --learning paper, Section IV-B):
//   [--learning paper|default] [--gain L] [--q-cutoff HZ] [--q-zeta Z] [--form increment|accumulated]
//   [--lead SECONDS] [--time-shift-removal F] [--normal-projection on|off] [--learning-window SECONDS] [--learning-passes N]
//   studies (not the parameter set): [--pid-bandwidth HZ] [--disturbance-scale F] [--noise-scale F]
//   contour_sim --case ellipse|astroid|FILE.csv [--grid-rate HZ] --write-csv OUT.csv
//   writes the case's task reference on the grid as a contour file (the format of
//   --case FILE.csv) and exits: the contour as a cell controller would send it to the
//   drive (`./run pil --case OUT.csv` learns it on the target from the file).
// Exit status: 0 done, 1 the experiment could not run (message on stderr), 2 usage.
#include <contour/sim/experiment.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

int usage(const char* why) {
  std::fprintf(stderr,
               "contour_sim: %s\nusage: contour_sim --case ellipse|astroid|FILE.csv --controller "
               "pid|joint-ilc|ccilc|newton-ilc --iterations N --out DIR [--seed S] [--precision float|double] "
               "[--grid-rate HZ] [--plant-precision float|double] [--log dense|compact] [--reference full|compact] "
               "[--no-plots] [--quiet]\n"
               "       contour_sim --case ellipse|astroid|FILE.csv [--grid-rate HZ] --write-csv OUT.csv\n",
               why);
  return 2;
}

bool parse_int(const std::string& s, long long lo, long long hi, long long& out) {
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || end == nullptr || *end != '\0' || v < lo || v > hi) return false;
  out = v;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  contour::sim::ExperimentOptions opt;
  bool have_case = false, have_controller = false, have_iterations = false, have_out = false;
  std::string write_csv;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&](std::string& out) {
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--case") {
      if (!value(opt.case_name)) return usage("--case needs a value");
      have_case = true;
    } else if (a == "--controller") {
      if (!value(v) || !contour::sim::parse_controller(v, opt.controller)) return usage("unknown --controller");
      have_controller = true;
    } else if (a == "--iterations") {
      long long n = 0;
      if (!value(v) || !parse_int(v, 0, 1000, n)) return usage("--iterations needs a whole number 0..1000");
      opt.iterations = static_cast<int>(n);
      have_iterations = true;
    } else if (a == "--out") {
      if (!value(opt.out_dir)) return usage("--out needs a directory");
      have_out = true;
    } else if (a == "--seed") {
      long long s = 0;
      if (!value(v) || !parse_int(v, 0, (1LL << 62), s)) return usage("--seed needs a whole number >= 0");
      opt.seed = static_cast<std::uint64_t>(s);
    } else if (a == "--precision") {
      if (!value(v) || (v != "float" && v != "double")) return usage("--precision is float or double");
      opt.use_float = v == "float";
    } else if (a == "--plant-precision") {
      if (!value(v) || (v != "float" && v != "double")) return usage("--plant-precision is float or double");
      opt.plant_float = v == "float";
    } else if (a == "--grid-rate") {
      long long r = 0;
      if (!value(v) || !parse_int(v, 1, 5000, r) || 5000 % r != 0) {
        return usage("--grid-rate must divide 5000 Hz (500, 1000, 2500, 5000, ...)");
      }
      opt.grid_rate_hz = static_cast<double>(r);
    } else if (a == "--pid-bandwidth") {
      long long r = 0;
      if (!value(v) || !parse_int(v, 1, 200, r)) return usage("--pid-bandwidth needs 1..200 Hz");
      opt.pid_bandwidth_hz = static_cast<double>(r);
    } else if (a == "--disturbance-scale" || a == "--noise-scale") {
      char* end = nullptr;
      if (!value(v)) return usage("a scale needs a value");
      const double x = std::strtod(v.c_str(), &end);
      if (end == nullptr || *end != '\0' || !(x >= 0) || x > 100) return usage("a scale is a number 0..100");
      (a == "--noise-scale" ? opt.noise_scale : opt.disturbance_scale) = x;
    } else if (a == "--learning-passes") {
      long long n = 0;
      if (!value(v) || !parse_int(v, 0, 1000, n)) return usage("--learning-passes needs a whole number 0..1000");
      opt.learning_passes = static_cast<int>(n);
    } else if (a == "--evaluate-ticks") {
      opt.evaluate_ticks = true;
    } else if (a == "--log") {
      if (!value(v) || (v != "dense" && v != "compact")) return usage("--log is dense or compact");
      opt.compact_log = v == "compact";
    } else if (a == "--reference") {
      if (!value(v) || (v != "full" && v != "compact")) return usage("--reference is full or compact");
      opt.compact_reference = v == "compact";
    } else if (a == "--write-csv") {
      if (!value(write_csv) || write_csv.empty()) return usage("--write-csv needs a file");
    } else if (a == "--no-plots") {
      opt.plots = false;
    } else if (a == "--quiet") {
      opt.progress = false;
    } else if (a == "--help" || a == "-h") {
      usage("help");
      return 0;
    } else if (std::string why; a.rfind("--", 0) == 0 && i + 1 < argc &&
               contour::sim::parse_learning_flag(a, argv[i + 1], opt.learning, why) != 0) {
      if (!why.empty()) return usage(why.c_str());
      ++i;
    } else {
      return usage(("unknown argument '" + a + "'").c_str());
    }
  }
  if (have_case && !write_csv.empty()) {
    if (const std::string e = contour::sim::write_case_csv(opt.case_name, opt.grid_rate_hz, write_csv); !e.empty()) {
      std::fprintf(stderr, "contour_sim: %s\n", e.c_str());
      return 1;
    }
    const bool paper_case = opt.case_name == "ellipse" || opt.case_name == "astroid";
    std::printf("%s%s: wrote %s\n", opt.case_name.c_str(),
                paper_case ? (" at " + std::to_string(std::lround(opt.grid_rate_hz)) + " Hz").c_str() : "",
                write_csv.c_str());
    return 0;
  }
  if (!have_case || !have_controller || !have_iterations || !have_out) {
    return usage("--case, --controller, --iterations and --out are required");
  }
  const contour::sim::ExperimentResult r = contour::sim::run_experiment(opt);
  if (r.exit_code != 0) {
    std::fprintf(stderr, "contour_sim: %s\n", r.error.c_str());
    return r.exit_code;
  }
  std::printf("%s %s: %zu passes of %d samples (%d scored) in %.1f s; wrote %s/summary.json\n", opt.case_name.c_str(),
              contour::sim::controller_name(opt.controller), r.passes.size(), r.samples, r.scored_samples, r.seconds,
              opt.out_dir.c_str());
  return 0;
}
