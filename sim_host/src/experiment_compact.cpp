// run_experiment() with the firmware's storage (the servo's compact log): the library in
// float with the plant in double or float (the Cortex-M4F's pil in float), or all in
// double (the Cortex-M7's); the entry point that picks the combination; and the writer
// of a case as a contour file.
#include "experiment_impl.hpp"

#include <fstream>
#include <memory>

namespace contour::sim {

namespace detail {

ExperimentResult run_experiment_compact(const ExperimentOptions& opt) {
  if (!opt.use_float) return run_experiment<double, double, LogFormat::compact>(opt);
  return opt.plant_float ? run_experiment<float, float, LogFormat::compact>(opt)
                         : run_experiment<float, double, LogFormat::compact>(opt);
}

}  // namespace detail

ExperimentResult run_experiment(const ExperimentOptions& opt) {
  if (opt.compact_reference && (!opt.compact_log || !opt.use_float)) {
    ExperimentResult r;
    r.exit_code = 1;
    r.error = "the compact reference is the pil_load image's storage: --reference compact needs --log compact and "
              "--precision float";
    return r;
  }
  if (opt.compact_log) {
    if (!opt.use_float && opt.plant_float) {
      ExperimentResult r;
      r.exit_code = 1;
      r.error = "the compact log runs in float (any plant) or all in double: --precision double needs "
                "--plant-precision double";
      return r;
    }
    return detail::run_experiment_compact(opt);
  }
  return opt.use_float ? detail::run_experiment_float(opt) : detail::run_experiment_double(opt);
}

std::string write_case_csv(const std::string& name, double rate_hz, const std::string& path) {
  auto ref = std::make_unique<SampledReference<double, host_grid_capacity>>();
  if (std::string e = load_case(name, rate_hz, *ref); !e.empty()) return e;
  std::ofstream out(path, std::ios::binary);
  if (!out.is_open() || !write_csv_reference<double>(*ref, out)) return "cannot write " + path;
  out.close();  // a failed flush of the last rows is an error too
  if (out.fail()) return "cannot write " + path;
  return "";
}

}  // namespace contour::sim
