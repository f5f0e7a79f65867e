// contour_demo: the project's main job. For now it demonstrates the kinematics of the
// default robot: forward kinematics and singularity measures at named configurations,
// then inverse kinematics warm-started along a 50 mm circle sampled at 5 kHz for 1 s,
// the way the learning update regenerates a joint reference, with the round-trip error.
#include <contour/racer3.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

int main() {
  using namespace contour;
  const SerialChain<double, 6> model = racer3::model<double>();
  ChainData<double, 6> data;

  struct Named {
    const char* name;
    double q[6];
  };
  const Named configurations[] = {
      {"zero (candle)", {0, 0, 0, 0, 0, 0}},
      {"work pose", {0.0, 0.6, -0.6, 0.0, -1.2, 0.0}},
      {"wrist singular", {0.3, 0.4, -0.5, 0.7, 0.0, -0.4}},
      {"reach forward", {0.0, 1.2, -0.2, 0.0, -1.0, 0.0}},
  };
  std::printf("Forward kinematics of the COMAU Racer3 with the 100 mm tool\n");
  std::printf("%-16s %9s %9s %9s   %9s %9s\n", "configuration", "x m", "y m", "z m", "w(J)", "sigma_min");
  for (const Named& c : configurations) {
    const JointVector<double, 6> q(c.q);
    if (!forward_kinematics_jacobian(model, data, q).ok()) return 1;
    std::printf("%-16s %9.5f %9.5f %9.5f   %9.5f %9.5f\n", c.name, data.tcp.position.x(), data.tcp.position.y(),
                data.tcp.position.z(), manipulability(data.jacobian), min_singular_value(data.jacobian));
  }

  // A horizontal 50 mm circle around the work pose's TCP, tool orientation held.
  JointVector<double, 6> q(configurations[1].q);
  if (!forward_kinematics(model, data, q).ok()) return 1;
  const Pose<double> centre = data.tcp;
  const int samples = 5000;
  const IkOptions<double> options;
  double worst_residual = 0.0;
  int worst_iterations = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k <= samples; ++k) {
    const double u = 2.0 * pi_v<double> * k / samples;
    Pose<double> target = centre;
    target.position += Vec3<double>(0.05 * (std::cos(u) - 1.0), 0.05 * std::sin(u), 0.0);
    IkReport<double> report;
    const Status st = inverse_kinematics(model, data, target, q, options, q, &report);
    if (!st.ok()) {
      std::fprintf(stderr, "IK failed at sample %d: %s\n", k, st.message());
      return 1;
    }
    if (!forward_kinematics(model, data, q).ok()) return 1;
    worst_residual = std::max(worst_residual, (data.tcp.position - target.position).norm());
    worst_iterations = std::max(worst_iterations, report.iterations);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("\nInverse kinematics along a 50 mm circle, %d samples warm-started from the previous one\n",
              samples + 1);
  std::printf("  worst position round-trip error %.3g m, at most %d iterations, %.2f us a sample\n",
              worst_residual, worst_iterations, 1e6 * seconds / (samples + 1));
  return 0;
}
