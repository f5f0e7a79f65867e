// run_experiment() with the firmware's storage (the library in float, the servo's compact
// log), the plant in double or float; and the entry point that picks the combination.
#include "experiment_impl.hpp"

namespace contour::sim {

namespace detail {

ExperimentResult run_experiment_compact(const ExperimentOptions& opt) {
  return opt.plant_float ? run_experiment<float, float, LogFormat::compact>(opt)
                         : run_experiment<float, double, LogFormat::compact>(opt);
}

}  // namespace detail

ExperimentResult run_experiment(const ExperimentOptions& opt) {
  if (opt.compact_log) {
    if (!opt.use_float) {
      ExperimentResult r;
      r.exit_code = 1;
      r.error = "the compact log is the firmware's float storage: it needs --precision float";
      return r;
    }
    return detail::run_experiment_compact(opt);
  }
  return opt.use_float ? detail::run_experiment_float(opt) : detail::run_experiment_double(opt);
}

}  // namespace contour::sim
