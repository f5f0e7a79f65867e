// run_experiment() with the library in double, the plant in double or float.
#include "experiment_impl.hpp"

namespace contour::sim::detail {

ExperimentResult run_experiment_double(const ExperimentOptions& opt) {
  return opt.plant_float ? run_experiment<double, float, LogFormat::dense>(opt)
                         : run_experiment<double, double, LogFormat::dense>(opt);
}

}  // namespace contour::sim::detail
