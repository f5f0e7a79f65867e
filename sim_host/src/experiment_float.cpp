// run_experiment() with the library in float and the dense log, the plant in double or float.
#include "experiment_impl.hpp"

namespace contour::sim::detail {

ExperimentResult run_experiment_float(const ExperimentOptions& opt) {
  return opt.plant_float ? run_experiment<float, float, LogFormat::dense>(opt)
                         : run_experiment<float, double, LogFormat::dense>(opt);
}

}  // namespace contour::sim::detail
