// contour_kin: forward kinematics of the default robot (COMAU Racer3) from the command
// line. Reads joint vectors from standard input, one a line, six numbers in radians in
// the robot's joint convention, and prints the pose "x y z qw qx qy qz" of the TCP
// (or of the flange with --tool none), metres and a unit quaternion with qw >= 0.
// Blank lines and lines starting with '#' are skipped. A malformed line, a wrong count
// or a non-finite number stops the tool with an error naming the line, exit code 1.
#include <contour/racer3.hpp>
#include <contour/sim/text.hpp>

#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

namespace {

int usage(std::FILE* stream) {
  std::fprintf(stream,
               "usage: contour_kin [--tool default|none]\n"
               "  reads 6 joint angles (rad, robot convention) per line from stdin,\n"
               "  prints 'x y z qw qx qy qz' of the TCP (default tool) or flange (--tool none)\n");
  return stream == stdout ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  bool flange = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) return usage(stdout);
    if (std::strcmp(argv[i], "--tool") == 0 && i + 1 < argc) {
      const char* value = argv[++i];
      if (std::strcmp(value, "none") == 0) {
        flange = true;
      } else if (std::strcmp(value, "default") != 0) {
        std::fprintf(stderr, "contour_kin: unknown tool '%s' (expected default or none)\n", value);
        return 2;
      }
      continue;
    }
    std::fprintf(stderr, "contour_kin: unknown argument '%s'\n", argv[i]);
    return usage(stderr);
  }

  using namespace contour;
  const SerialChain<double, 6> model = flange ? racer3::flange_model<double>() : racer3::model<double>();
  ChainData<double, 6> data;
  std::string line;
  long line_number = 0;
  while (std::getline(std::cin, line)) {
    ++line_number;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    double values[6];
    int count = 0;
    const Status parsed = sim::parse_numbers(line, ' ', values, 6, count);
    if (!parsed.ok()) {
      std::fprintf(stderr, "contour_kin: line %ld, field %d: %s\n", line_number, parsed.index() + 1,
                   parsed.code() == StatusCode::non_finite_input ? "not a finite number"
                   : parsed.index() == 6                         ? "more than 6 numbers"
                                                                 : "not a number");
      return 1;
    }
    if (count != 6) {
      std::fprintf(stderr, "contour_kin: line %ld: expected 6 joint angles, got %d\n", line_number, count);
      return 1;
    }
    const JointVector<double, 6> q(values);
    const Status fk = forward_kinematics(model, data, q);
    if (!fk.ok()) {
      std::fprintf(stderr, "contour_kin: line %ld: %s (joint %d)\n", line_number, fk.message(), fk.index() + 1);
      return 1;
    }
    const Quat<double> quat = quaternion_from_rotation(data.tcp.rotation);
    const Vec3<double>& p = data.tcp.position;
    // "+ 0.0" prints a negative zero as 0.
    std::printf("%.10f %.10f %.10f %.12f %.12f %.12f %.12f\n", p.x() + 0.0, p.y() + 0.0, p.z() + 0.0,
                quat.w() + 0.0, quat.x() + 0.0, quat.y() + 0.0, quat.z() + 0.0);
  }
  return 0;
}
