// What an experiment writes: summary.json (the indexes of every pass), trace.csv (the
// last pass, sample by sample) and the gnuplot plots of the paper's figures. Host only.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace contour::sim {

// The performance indexes of one pass (Section IV-A), in the units of the paper's tables.
struct IterationFigures {
  int iteration = 0;
  double eps_p_rms_mm = 0;
  double eps_p_max_mm = 0;
  double dphi_rms_mrad = 0;
  double dtheta_rms_mrad = 0;
  double dpsi_rms_mrad = 0;
  // Not in summary.json's required fields, reported beside them.
  bool accepted = true;          // the learning update after this pass was applied
  std::string note;              // why an update was refused, or a fault
  // The same pass scored at every 5 kHz tick in double (ExperimentOptions::evaluate_ticks).
  bool has_tick_figures = false;
  double tick_eps_p_rms_mm = 0;
  double tick_eps_p_max_mm = 0;
  double tick_dphi_rms_mrad = 0;
  double tick_dtheta_rms_mrad = 0;
  double tick_dpsi_rms_mrad = 0;
};

// The feasibility check of the joint reference before pass 0 (feasibility.hpp): the
// largest use of each joint limit along the reference (1 = at the limit) and the least
// distances to the position limits and to singularity.
struct FeasibilityFigures {
  double worst_speed = 0;
  double worst_acceleration = 0;
  double worst_torque = 0;
  double least_position_margin_rad = 0;
  double least_singular_value = 0;
  int torque_overload_samples = 0;  // samples above the torque bound (shorter than allowed)
  int worst_torque_sample = -1;
  int worst_torque_joint = 0;  // 1-based
};

struct SummaryHeader {
  std::string case_name;
  std::string controller;
  std::string precision;
  std::string reference = "full";  // the task reference's storage: full | compact
  unsigned long long seed = 0;
  double grid_rate_hz = 0;
  double tick_rate_hz = 0;
  std::string learning;  // the learning design (describe(LearningDesign))
  FeasibilityFigures feasibility;
};

inline std::string json_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

// A finite number as JSON; NaN and infinity (which JSON lacks) as null.
inline std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The 5 kHz figures of a pass as extra JSON members, or nothing.
inline std::string tick_figures(const IterationFigures& p) {
  if (!p.has_tick_figures) return "";
  return ", \"tick_eps_p_rms_mm\": " + json_number(p.tick_eps_p_rms_mm) +
         ", \"tick_eps_p_max_mm\": " + json_number(p.tick_eps_p_max_mm) +
         ", \"tick_dphi_rms_mrad\": " + json_number(p.tick_dphi_rms_mrad) +
         ", \"tick_dtheta_rms_mrad\": " + json_number(p.tick_dtheta_rms_mrad) +
         ", \"tick_dpsi_rms_mrad\": " + json_number(p.tick_dpsi_rms_mrad);
}

inline bool write_summary_json(const std::string& path, const SummaryHeader& h,
                               const std::vector<IterationFigures>& passes) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "{\n  \"case\": \"%s\",\n  \"controller\": \"%s\",\n  \"precision\": \"%s\",\n  \"seed\": %llu,\n",
               json_escape(h.case_name).c_str(), json_escape(h.controller).c_str(), json_escape(h.precision).c_str(),
               h.seed);
  int refused = 0;
  for (const IterationFigures& p : passes) refused += p.accepted ? 0 : 1;
  std::fprintf(f, "  \"reference\": \"%s\",\n", json_escape(h.reference).c_str());
  std::fprintf(f, "  \"learning\": \"%s\",\n  \"updates_refused\": %d,\n", json_escape(h.learning).c_str(), refused);
  const FeasibilityFigures& fe = h.feasibility;
  std::fprintf(f,
               "  \"feasibility\": {\"worst_speed\": %s, \"worst_acceleration\": %s, \"worst_torque\": %s, "
               "\"least_position_margin_rad\": %s, \"least_singular_value\": %s, \"torque_overload_samples\": %d, "
               "\"worst_torque_sample\": %d, \"worst_torque_joint\": %d},\n",
               json_number(fe.worst_speed).c_str(), json_number(fe.worst_acceleration).c_str(),
               json_number(fe.worst_torque).c_str(), json_number(fe.least_position_margin_rad).c_str(),
               json_number(fe.least_singular_value).c_str(), fe.torque_overload_samples, fe.worst_torque_sample,
               fe.worst_torque_joint);
  std::fprintf(f, "  \"grid_rate_hz\": %s,\n  \"tick_rate_hz\": %s,\n  \"iterations\": [\n",
               json_number(h.grid_rate_hz).c_str(), json_number(h.tick_rate_hz).c_str());
  for (std::size_t i = 0; i < passes.size(); ++i) {
    const IterationFigures& p = passes[i];
    std::fprintf(f,
                 "    {\"iteration\": %d, \"eps_p_rms_mm\": %s, \"eps_p_max_mm\": %s, \"dphi_rms_mrad\": %s, "
                 "\"dtheta_rms_mrad\": %s, \"dpsi_rms_mrad\": %s, \"update_accepted\": %s, \"note\": \"%s\"%s}%s\n",
                 p.iteration, json_number(p.eps_p_rms_mm).c_str(), json_number(p.eps_p_max_mm).c_str(),
                 json_number(p.dphi_rms_mrad).c_str(), json_number(p.dtheta_rms_mrad).c_str(),
                 json_number(p.dpsi_rms_mrad).c_str(), p.accepted ? "true" : "false", json_escape(p.note).c_str(),
                 tick_figures(p).c_str(), i + 1 < passes.size() ? "," : "");
  }
  std::fprintf(f, "  ]\n}\n");
  return std::fclose(f) == 0;
}

// One row of trace.csv: the original reference at t, the actual TCP pose, the measured
// joints and the 6-DOF contouring error (m, rad).
struct TraceRow {
  double t = 0;
  double ref[7] = {0, 0, 0, 1, 0, 0, 0};     // x y z qw qx qy qz
  double actual[7] = {0, 0, 0, 1, 0, 0, 0};  // x y z qw qx qy qz
  double q[6] = {0, 0, 0, 0, 0, 0};
  double eps[6] = {0, 0, 0, 0, 0, 0};        // eps_x eps_y eps_z eps_phi eps_theta eps_psi
};

inline constexpr const char* trace_header =
    "t,ref_x,ref_y,ref_z,ref_qw,ref_qx,ref_qy,ref_qz,x,y,z,qw,qx,qy,qz,q1,q2,q3,q4,q5,q6,"
    "eps_x,eps_y,eps_z,eps_phi,eps_theta,eps_psi";

inline bool write_trace_csv(const std::string& path, const std::vector<TraceRow>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "%s\n", trace_header);
  for (const TraceRow& r : rows) {
    std::fprintf(f, "%.6f", r.t);
    for (const double v : r.ref) std::fprintf(f, ",%.9g", v);
    for (const double v : r.actual) std::fprintf(f, ",%.9g", v);
    for (const double v : r.q) std::fprintf(f, ",%.9g", v);
    for (const double v : r.eps) std::fprintf(f, ",%.6e", v);
    std::fprintf(f, "\n");
  }
  return std::fclose(f) == 0;
}

// Plots drawn with gnuplot from the files above: the indexes over the iterations
// (the paper's Fig. 5 and 9), the error along the path in the last pass (Fig. 6 and
// 11), and the paths near the extreme point (Fig. 7 and 12). `extreme` is the index of
// the trace row at the extreme point; `first_trace` the iteration-0 trace if written.
// Returns false when gnuplot is missing or fails (the data files stay).
inline bool write_plots(const std::string& dir, const std::string& title, const std::vector<IterationFigures>& passes,
                        double extreme_t, const std::string& first_trace) {
  const std::string iters = dir + "/iterations.dat";
  if (std::FILE* f = std::fopen(iters.c_str(), "w")) {
    std::fprintf(f, "# iteration eps_p_rms_mm eps_p_max_mm dphi_rms_mrad dtheta_rms_mrad dpsi_rms_mrad\n");
    for (const IterationFigures& p : passes) {
      std::fprintf(f, "%d %.9g %.9g %.9g %.9g %.9g\n", p.iteration, p.eps_p_rms_mm, p.eps_p_max_mm, p.dphi_rms_mrad,
                   p.dtheta_rms_mrad, p.dpsi_rms_mrad);
    }
    std::fclose(f);
  } else {
    return false;
  }
  const std::string script = dir + "/plots.gp";
  std::FILE* g = std::fopen(script.c_str(), "w");
  if (g == nullptr) return false;
  std::fprintf(g, "set terminal pngcairo size 1000,700 font ',10'\nset datafile separator whitespace\nset grid\n");
  // Fig. 5 / 9: the indexes over the iterations.
  std::fprintf(g,
               "set output '%s/error_over_iterations.png'\nset multiplot layout 2,1 title '%s: indexes over the "
               "iterations'\nset xlabel 'iteration'\nset ylabel 'mm'\nset logscale y\n"
               "plot '%s' u 1:2 w lp t '||eps_p|| rms', '' u 1:3 w lp t '||eps_p|| max'\n"
               "set ylabel 'mrad'\nplot '%s' u 1:4 w lp t '|dphi| rms', '' u 1:5 w lp t '|dtheta| rms', '' u 1:6 w "
               "lp t '|dpsi| rms'\nunset multiplot\nunset logscale y\n",
               dir.c_str(), title.c_str(), iters.c_str(), iters.c_str());
  // Fig. 6 / 11: the contouring error along the path in the last pass.
  std::fprintf(g,
               "set datafile separator ','\nset output '%s/error_along_path.png'\nset multiplot layout 2,1 title "
               "'%s: contouring error along the path, last pass'\nset xlabel 't (s)'\nset ylabel 'mm'\n"
               "plot '%s/trace.csv' u 1:(1e3*$22) w l t 'eps_x', '' u 1:(1e3*$23) w l t 'eps_y', '' u 1:(1e3*$24) w l "
               "t 'eps_z', '' u 1:(1e3*sqrt($22**2+$23**2+$24**2)) w l lw 2 t '||eps_p||'\n"
               "set ylabel 'mrad'\nplot '%s/trace.csv' u 1:(1e3*$25) w l t 'dphi', '' u 1:(1e3*$26) w l t 'dtheta', "
               "'' u 1:(1e3*$27) w l t 'dpsi'\nunset multiplot\n",
               dir.c_str(), title.c_str(), dir.c_str(), dir.c_str());
  // Fig. 7 / 12: the reference and the actual path near the extreme point, in space
  // (y-z and x-y views of the samples within 40 ms of it).
  const double w = 0.04;
  std::fprintf(g,
               "set output '%s/extreme_point.png'\nset multiplot layout 2,1 title '%s: near the extreme point "
               "(t = %.4f s)'\nset size ratio -1\nset xlabel 'y (mm)'\nset ylabel 'z (mm)'\n"
               "inwin(t) = abs(t - %.9g) <= %.9g\n",
               dir.c_str(), title.c_str(), extreme_t, extreme_t, w);
  std::string first_plot_yz, first_plot_xy;
  if (!first_trace.empty()) {
    first_plot_yz = ", '" + first_trace + "' u (inwin($1) ? 1e3*$10 : NaN):(1e3*$11) w l t 'actual, iteration 0'";
    first_plot_xy = ", '" + first_trace + "' u (inwin($1) ? 1e3*$10 : NaN):(1e3*$9) w l t 'actual, iteration 0'";
  }
  std::fprintf(g,
               "plot '%s/trace.csv' u (inwin($1) ? 1e3*$3 : NaN):(1e3*$4) w l lw 2 t 'reference', '' u (inwin($1) ? "
               "1e3*$10 : NaN):(1e3*$11) w l t 'actual, last pass'%s\n"
               "set ylabel 'x (mm)'\nplot '%s/trace.csv' u (inwin($1) ? 1e3*$3 : NaN):(1e3*$2) w l lw 2 t "
               "'reference', '' u (inwin($1) ? 1e3*$10 : NaN):(1e3*$9) w l t 'actual, last pass'%s\nunset multiplot\n",
               dir.c_str(), first_plot_yz.c_str(), dir.c_str(), first_plot_xy.c_str());
  std::fclose(g);
  const std::string command = "gnuplot '" + script + "' > '" + dir + "/plots.log' 2>&1";
  return std::system(command.c_str()) == 0;
}

}  // namespace contour::sim
