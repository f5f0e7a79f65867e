// contour_demo: the project's main job. The paper's experiment in simulation: both
// paper cases (eqs. 29 and 30) under all four controllers, C1 PID, C2 joint-space ILC,
// C3 cross-coupled ILC with the line approximation, C4 the task-space Newton-ILC, on
// the Racer3-class lumped-model plant with one parameter set and seeded noise. Prints
// Table I and Table II of the simulation beside the paper's, checks the paper's
// claims, and writes summary.json, trace.csv and the plots of every run.
//   contour_demo [--out DIR] [--iterations N] [--seed S] [--precision float|double]
//                [--learning default|paper|both] [--jobs J]
// Defaults: out/demo, 30 iterations, seed 1, double, both learning designs (the
// project's and the paper's Section IV-B law), as many jobs as cores (at most 8).
#include <contour/sim/experiment.hpp>
#include <contour/sim/paper_figures.hpp>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

namespace {

using contour::sim::Controller;
using contour::sim::ExperimentOptions;
using contour::sim::ExperimentResult;
using contour::sim::IterationFigures;
using contour::sim::PaperRow;

struct Run {
  std::string case_name;
  Controller controller;
  std::string design;  // "default" or "paper"; C1 (no learning) runs once, design ""
  ExperimentResult result;
};

const IterationFigures& last(const Run& r) { return r.result.passes.back(); }

double best_rms(const Run& r) {
  double best = 1e300;
  for (const IterationFigures& p : r.result.passes) best = std::min(best, p.eps_p_rms_mm);
  return best;
}

// The paper's orientation triples are compared in reverse order: its (dphi, dtheta,
// dpsi) are the angles about (z, y, x), a Z-Y-X triple, where this library's are about
// (x, y, z) (rotation.hpp): README, "The orientation columns".
void print_table(const char* title, const std::vector<const Run*>& runs, const std::array<PaperRow, 4>& paper) {
  std::printf("\n%s (last pass; the paper's values in brackets, its orientation triple reversed)\n", title);
  std::printf("%-4s %-11s %19s %19s %19s %19s %19s\n", "", "controller", "eps_p rms mm", "eps_p max mm",
              "dphi rms mrad", "dtheta rms mrad", "dpsi rms mrad");
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const IterationFigures& f = last(*runs[i]);
    const PaperRow& p = paper[i];
    std::printf("%-4s %-11s %9.4f [%7.4f] %9.4f [%7.4f] %9.4f [%7.4f] %9.4f [%7.4f] %9.4f [%7.4f]\n", p.controller,
                contour::sim::controller_name(runs[i]->controller), f.eps_p_rms_mm, p.eps_p_rms_mm, f.eps_p_max_mm,
                p.eps_p_max_mm, f.dphi_rms_mrad, p.dpsi_rms_mrad, f.dtheta_rms_mrad, p.dtheta_rms_mrad,
                f.dpsi_rms_mrad, p.dphi_rms_mrad);
  }
}

// The claims of the paper the simulation is to show; each printed as
// met or not met, with the numbers.
int check_claims(const char* case_name, const std::vector<const Run*>& runs, double paper_reduction) {
  const IterationFigures& c1 = last(*runs[0]);
  const IterationFigures& c2 = last(*runs[1]);
  const IterationFigures& c3 = last(*runs[2]);
  const IterationFigures& c4 = last(*runs[3]);
  int unmet = 0;
  const auto claim = [&](bool ok, const std::string& what) {
    std::printf("  [%s] %s\n", ok ? "met" : "NOT met", what.c_str());
    if (!ok) ++unmet;
  };
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: C4 lowest ||eps_p|| rms (C4 %.4f, C2 %.4f, C3 %.4f mm)", case_name,
                c4.eps_p_rms_mm, c2.eps_p_rms_mm, c3.eps_p_rms_mm);
  claim(c4.eps_p_rms_mm < c2.eps_p_rms_mm && c4.eps_p_rms_mm < c3.eps_p_rms_mm, buf);
  std::snprintf(buf, sizeof buf, "%s: C4 lowest ||eps_p|| max (C4 %.4f, C2 %.4f, C3 %.4f mm)", case_name,
                c4.eps_p_max_mm, c2.eps_p_max_mm, c3.eps_p_max_mm);
  claim(c4.eps_p_max_mm < c2.eps_p_max_mm && c4.eps_p_max_mm < c3.eps_p_max_mm, buf);
  const double c4o[3] = {c4.dphi_rms_mrad, c4.dtheta_rms_mrad, c4.dpsi_rms_mrad};
  const char* names[3] = {"dphi", "dtheta", "dpsi"};
  for (int k = 0; k < 3; ++k) {
    double lowest_other = 1e300;
    for (int i = 0; i < 3; ++i) {
      const IterationFigures& f = last(*runs[static_cast<std::size_t>(i)]);
      const double o[3] = {f.dphi_rms_mrad, f.dtheta_rms_mrad, f.dpsi_rms_mrad};
      lowest_other = std::min(lowest_other, o[k]);
    }
    std::snprintf(buf, sizeof buf, "%s: C4 lowest |%s| rms (C4 %.4f, best of C1-C3 %.4f mrad)", case_name, names[k],
                  c4o[k], lowest_other);
    claim(c4o[k] < lowest_other, buf);
  }
  const double reduction = c1.eps_p_rms_mm / c4.eps_p_rms_mm;
  std::snprintf(buf, sizeof buf, "%s: C4 rms reduction against C1 %.2fx (paper %.1fx)", case_name, reduction,
                paper_reduction);
  claim(reduction >= paper_reduction, buf);
  for (const Run* r : runs) {
    const double growth = last(*r).eps_p_rms_mm / best_rms(*r);
    std::snprintf(buf, sizeof buf, "%s: %s last pass within 10%% of its best pass (%.4f vs best %.4f mm, %+.1f%%)",
                  case_name, contour::sim::controller_label(r->controller), last(*r).eps_p_rms_mm, best_rms(*r),
                  100.0 * (growth - 1.0));
    claim(growth <= 1.10, buf);
  }
  return unmet;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "out/demo";
  int iterations = 30;
  unsigned long long seed = 1;
  bool use_float = false;
  std::string learning = "both";
  unsigned jobs = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--out" && has_value) {
      out = argv[++i];
    } else if (a == "--iterations" && has_value) {
      iterations = std::atoi(argv[++i]);
    } else if (a == "--seed" && has_value) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--precision" && has_value) {
      use_float = std::string(argv[++i]) == "float";
    } else if (a == "--learning" && has_value) {
      learning = argv[++i];
      if (learning != "default" && learning != "paper" && learning != "both") {
        std::fprintf(stderr, "contour_demo: --learning is default, paper or both\n");
        return 2;
      }
    } else if (a == "--jobs" && has_value) {
      jobs = static_cast<unsigned>(std::max(1, std::atoi(argv[++i])));
    } else {
      std::fprintf(stderr,
                   "usage: contour_demo [--out DIR] [--iterations N] [--seed S] [--precision float|double] "
                   "[--learning default|paper|both] [--jobs J]\n");
      return 2;
    }
  }
  if (iterations < 0 || iterations > 1000) {
    std::fprintf(stderr, "contour_demo: --iterations must be 0..1000\n");
    return 2;
  }

  std::vector<std::pair<std::string, contour::sim::LearningDesign>> designs;
  if (learning != "paper") designs.emplace_back("default", contour::sim::default_learning());
  if (learning != "default") designs.emplace_back("paper", contour::sim::paper_learning());
  std::vector<Run> runs;
  for (const char* c : {"ellipse", "astroid"}) {
    runs.push_back(Run{c, Controller::pid, "", {}});
    for (const auto& d : designs) {
      for (const Controller k : {Controller::joint_ilc, Controller::ccilc, Controller::newton_ilc}) {
        runs.push_back(Run{c, k, d.first, {}});
      }
    }
  }
  std::printf("contour demo: %zu experiments (2 cases, C1 and C2-C4 under %zu learning design%s), %d learning "
              "iterations each, seed %llu, %s, %u jobs; one plant and servo parameter set "
              "(sim_host/include/contour/sim/racer3_setup.hpp)\n",
              runs.size(), designs.size(), designs.size() > 1 ? "s" : "", iterations, seed,
              use_float ? "float" : "double", jobs);
  for (const auto& d : designs) std::printf("  %-7s %s\n", d.first.c_str(), contour::sim::describe(d.second).c_str());
  std::fflush(stdout);
  const auto started = std::chrono::steady_clock::now();
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> workers;
  for (unsigned j = 0; j < jobs; ++j) {
    workers.emplace_back([&]() {
      for (std::size_t i = next++; i < runs.size(); i = next++) {
        ExperimentOptions o;
        o.case_name = runs[i].case_name;
        o.controller = runs[i].controller;
        o.iterations = iterations;
        o.seed = seed;
        o.use_float = use_float;
        for (const auto& d : designs) {
          if (d.first == runs[i].design) o.learning = d.second;
        }
        o.out_dir = out + "/" + (runs[i].design.empty() ? std::string() : runs[i].design + "/") + runs[i].case_name +
                    "/" + contour::sim::controller_name(runs[i].controller);
        o.progress = false;
        runs[i].result = contour::sim::run_experiment(o);
        const ExperimentResult& r = runs[i].result;
        if (r.exit_code == 0) {
          std::printf("  %-8s %s %-10s %-7s done in %5.1f s: last pass eps_p rms %.4f mm\n", runs[i].case_name.c_str(),
                      contour::sim::controller_label(runs[i].controller),
                      contour::sim::controller_name(runs[i].controller), runs[i].design.c_str(), r.seconds,
                      r.passes.back().eps_p_rms_mm);
        } else {
          std::printf("  %-8s %s failed: %s\n", runs[i].case_name.c_str(),
                      contour::sim::controller_label(runs[i].controller), r.error.c_str());
        }
        std::fflush(stdout);
      }
    });
  }
  for (std::thread& w : workers) w.join();
  for (const Run& r : runs) {
    if (r.result.exit_code != 0) {
      std::fprintf(stderr, "contour_demo: %s %s: %s\n", r.case_name.c_str(), contour::sim::controller_name(r.controller),
                   r.result.error.c_str());
      return 1;
    }
  }
  int unmet_default = 0;
  for (const auto& d : designs) {
    std::vector<const Run*> by_case[2];
    for (int c = 0; c < 2; ++c) {
      const char* name = c == 0 ? "ellipse" : "astroid";
      for (const Run& r : runs) {
        if (r.case_name == name && r.controller == Controller::pid) by_case[c].push_back(&r);
      }
      for (const Controller k : {Controller::joint_ilc, Controller::ccilc, Controller::newton_ilc}) {
        for (const Run& r : runs) {
          if (r.case_name == name && r.controller == k && r.design == d.first) by_case[c].push_back(&r);
        }
      }
    }
    std::printf("\n=== Learning design '%s': %s ===\n", d.first.c_str(), contour::sim::describe(d.second).c_str());
    print_table("Table I, Case 1: spatial ellipse (eq. 29), 0.15 m/s", by_case[0], contour::sim::paper_table_case1);
    print_table("Table II, Case 2: spatial astroid (eq. 30), period 2 s", by_case[1], contour::sim::paper_table_case2);
    std::printf("\nThe paper's claims, in this simulation, design '%s':\n", d.first.c_str());
    const int unmet = check_claims("Case 1", by_case[0], 4.1) + check_claims("Case 2", by_case[1], 14.5);
    std::printf("  %d of the claims not met under design '%s'.\n", unmet, d.first.c_str());
    if (d.first == "default") unmet_default = unmet;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::printf("\nREADME, section 'What the simulation shows', says why the claims not met are not (default design: "
              "%d).\n", unmet_default);
  std::printf("Wrote %s/{ellipse,astroid}/pid and %s/{default,paper}/{ellipse,astroid}/{joint-ilc,ccilc,newton-ilc}/: "
              "summary.json, trace.csv, error_over_iterations.png, error_along_path.png, extreme_point.png. %.1f s.\n",
              out.c_str(), out.c_str(), seconds);
  return 0;
}
