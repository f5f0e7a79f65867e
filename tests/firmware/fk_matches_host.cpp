// Runs the fk_check firmware image in QEMU (or reads a saved log of its output) and
// compares every value it printed with the same forward kinematics and Jacobian
// computed here on the host.
//
//   fk_matches_host [--precision P] <fk_check.elf> <emulator> [emulator args...]   run, then compare
//   fk_matches_host [--precision P] --log <file>                   compare a saved log
// --precision float|double: the image must have computed in P.
//
// Tolerances, firmware float against host float. Both run the same float code, but
// on two FPUs with two libms: newlib's sinf/cosf against glibc's (each within about
// 1 ulp, not always the same ulp), GCC contracts a*b+c into a fused multiply-add on the
// Cortex-M4F and not on baseline x86-64, and Eigen vectorises the host's sums in
// another order. Each costs a few ulps of ~1 (6e-8) per operation; the TCP position
// is ~30 operations on lengths up to 0.7 m, so a few 1e-7 m are expected, and the
// bounds are an order of magnitude above that:
//   position                  2e-6 m absolute
//   rotation and Jacobian     1e-5 absolute (entries are at most 1, or 1 m)
// Against the host in double the float error of the target is reported, and bounded
// loosely (position 1e-5 m, rotation and Jacobian 5e-5) only to catch a broken float
// path; the precision budget of the application is ~1e-4 m.
//
// An image in double (the Cortex-M7's; its values have 16 hex digits) is compared with
// the host in double, where the same reasons (newlib's sin/cos against glibc's, fused
// multiply-adds) cost a few ulps of ~1 (1.1e-16) per operation: ~1e-16 measured,
// bounds 1e-14 m (position) and 1e-14 (rotation, Jacobian). Its float error against the
// host in float is not a property of the image and is not checked.
//
// The image echoes the joint values it used; they must equal fk_check_configs.hpp bit
// for bit (converted to double exactly, in a double image), which also catches an image
// older than the header.
#include "emulator.hpp"
#include "fk_check_configs.hpp"

#include <contour/kinematics.hpp>
#include <contour/racer3.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>


namespace {

namespace fk_check = contour::fk_check;
constexpr int dof = fk_check::joint_count;
constexpr int count = fk_check::config_count;

struct Tolerance {
  double position;
  double rotation;
  double jacobian;
};
constexpr Tolerance against_float{2e-6, 1e-5, 1e-5};
constexpr Tolerance against_double{1e-5, 5e-5, 5e-5};
constexpr Tolerance double_against_double{1e-14, 1e-14, 1e-14};

// What the image printed for one configuration.
struct FirmwareRecord {
  bool has_q = false, has_status = false, has_position = false, has_rotation = false;
  std::array<bool, 6> has_jacobian_row{};
  std::string name;
  std::array<double, dof> q{};  // every value as printed (a float's exactly)
  int status = -1;
  std::array<double, 3> position{};
  std::array<double, 9> rotation{};   // row-major
  std::array<double, 36> jacobian{};  // row-major
};

struct FirmwareOutput {
  bool begun = false, ended = false;
  int floats = 0, doubles = 0;  // values of each width: one of them must be 0
  std::array<FirmwareRecord, count> records;
  std::vector<std::string> unparsed;  // shown on failure: QEMU or fault messages
};

// "0x3f800000(1.000000)" (a float: the bit pattern is the value, the decimal is for
// people) or "0x3ff0000000000000" (a double). `wide` says which it was.
double value_from_token(const std::string& token, bool& ok, bool& wide) {
  char* end = nullptr;
  const unsigned long long bits = std::strtoull(token.c_str(), &end, 16);
  const std::size_t digits = static_cast<std::size_t>(end - token.c_str()) - 2u;
  ok = token.rfind("0x", 0) == 0 && end != token.c_str() && (digits == 8 || digits == 16);
  wide = digits == 16;
  if (!ok) return 0.0;
  if (wide) {
    ok = *end == '\0';
    double value = 0.0;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  ok = *end == '\0' || *end == '(';
  const auto bits32 = static_cast<std::uint32_t>(bits);
  float value = 0.0f;
  std::memcpy(&value, &bits32, sizeof value);
  return static_cast<double>(value);
}

template <std::size_t N>
bool read_values(std::istringstream& in, double* out, FirmwareOutput& output) {
  for (std::size_t i = 0; i < N; ++i) {
    std::string token;
    bool ok = false, wide = false;
    if (!(in >> token)) return false;
    out[i] = value_from_token(token, ok, wide);
    if (!ok) return false;
    ++(wide ? output.doubles : output.floats);
  }
  std::string extra;
  return !(in >> extra);
}

bool parse_line(const std::string& line, FirmwareOutput& output) {
  std::istringstream in(line);
  std::string key;
  int index = -1;
  if (!(in >> key)) return true;  // blank line
  if (key == "fk_check") {
    std::string what;
    in >> what;
    if (what == "begin") {
      int configs = 0;
      in >> configs;
      output.begun = configs == count;
      return output.begun;
    }
    output.ended = what == "end";
    return output.ended;
  }
  if (!(in >> index) || index < 0 || index >= count) return false;
  FirmwareRecord& r = output.records[static_cast<std::size_t>(index)];
  if (key == "config") return static_cast<bool>(in >> r.name);
  if (key == "q") return r.has_q = read_values<dof>(in, r.q.data(), output);
  if (key == "status") return r.has_status = static_cast<bool>(in >> r.status);
  if (key == "position") return r.has_position = read_values<3>(in, r.position.data(), output);
  if (key == "rotation") return r.has_rotation = read_values<9>(in, r.rotation.data(), output);
  if (key == "jacobian") {
    int row = -1;
    if (!(in >> row) || row < 0 || row >= 6) return false;
    return r.has_jacobian_row[static_cast<std::size_t>(row)] =
               read_values<6>(in, r.jacobian.data() + 6 * row, output);
  }
  return false;
}

FirmwareOutput parse(std::istream& in) {
  FirmwareOutput output;
  std::string line;
  while (std::getline(in, line)) {
    if (!parse_line(line, output)) output.unparsed.push_back(line);
  }
  return output;
}

struct Worst {
  double value = 0.0;
  int config = -1;
  void update(double difference, int index) {
    if (!(difference <= value)) {  // NaN counts as worst
      value = difference;
      config = index;
    }
  }
};

struct Differences {
  double position = 0.0, rotation = 0.0, jacobian = 0.0;
};

template <typename S>
Differences compare(const FirmwareRecord& fw, const contour::ChainData<S, dof>& host) {
  Differences d;
  auto diff = [](double a, S b) { return std::abs(a - static_cast<double>(b)); };
  for (int i = 0; i < 3; ++i) d.position = std::max(d.position, diff(fw.position[i], host.tcp.position(i)));
  for (int i = 0; i < 9; ++i) d.rotation = std::max(d.rotation, diff(fw.rotation[i], host.tcp.rotation(i / 3, i % 3)));
  for (int i = 0; i < 36; ++i) d.jacobian = std::max(d.jacobian, diff(fw.jacobian[i], host.jacobian(i / 6, i % 6)));
  // std::max drops NaN; a NaN anywhere must fail.
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (double v : fw.position) if (!std::isfinite(v)) d.position = nan;
  for (double v : fw.rotation) if (!std::isfinite(v)) d.rotation = nan;
  for (double v : fw.jacobian) if (!std::isfinite(v)) d.jacobian = nan;
  return d;
}

bool within(const Differences& d, const Tolerance& t) {
  return d.position <= t.position && d.rotation <= t.rotation && d.jacobian <= t.jacobian;
}

int passed = 0;
int failed = 0;

void check(bool ok, const std::string& what) {
  (ok ? passed : failed) += 1;
  if (!ok) std::cout << "FAIL " << what << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  // --precision float|double: the precision the image must have computed in (its values'
  // width); without it, whichever the output shows.
  std::string expected_precision;
  if (argc > 2 && std::string(argv[1]) == "--precision") {
    expected_precision = argv[2];
    argv += 2;
    argc -= 2;
  }
  if (argc < 3 || (!expected_precision.empty() && expected_precision != "float" && expected_precision != "double")) {
    std::cerr << "usage: fk_matches_host [--precision float|double] <fk_check.elf> <emulator> [args...]\n"
                 "       fk_matches_host [--precision float|double] --log <file>\n";
    return 2;
  }
  std::string text;
  int exit_status = 0;
  const std::string first = argv[1];
  if (first == "--log") {
    std::ifstream log(argv[2]);
    if (!log) {
      std::cerr << "cannot read " << argv[2] << "\n";
      return 2;
    }
    for (std::string line; std::getline(log, line);) text += line + "\n";
  } else {
    if (!std::ifstream(first)) {
      std::cout << "FAIL " << first << " does not exist: build the firmware preset first "
                << "(cmake --preset cortex-m4f && cmake --build --preset cortex-m4f, or cortex-m7)\n";
      return 1;
    }
    const std::string command = contour::firmware_test::emulator_command(first, argc, argv, 2);
    std::cout << "running: " << command << "\n";
    if (!contour::firmware_test::run_emulator(command, text, exit_status)) {
      std::cout << "FAIL cannot start the emulator\n";
      return 1;
    }
  }
  std::istringstream in(text);
  const FirmwareOutput fw = parse(in);

  check(exit_status == 0, "image exit status is 0 (got " + std::to_string(exit_status) + ")");
  check(fw.begun && fw.ended, "output has 'fk_check begin " + std::to_string(count) + "' and 'fk_check end'");
  // The image's precision: every value 8 hex digits (float) or every value 16 (double).
  const bool in_double = fw.doubles > 0;
  check(fw.floats == 0 || fw.doubles == 0, "every value of one width (" + std::to_string(fw.floats) + " floats, " +
                                               std::to_string(fw.doubles) + " doubles)");
  std::printf("image precision: %s\n", in_double ? "double" : "float");
  if (!expected_precision.empty()) {
    check((expected_precision == "double") == in_double && fw.floats + fw.doubles > 0,
          "the image computed in " + expected_precision);
  }

  const auto model_f = contour::racer3::model<float>();
  const auto model_d = contour::racer3::model<double>();
  contour::ChainData<float, dof> data_f;
  contour::ChainData<double, dof> data_d;
  Worst pos_f, rot_f, jac_f, pos_d, rot_d, jac_d;

  std::printf("%-24s %12s %12s %12s   %12s %12s %12s\n", "config", "pos vs f", "rot vs f",
              "jac vs f", "pos vs d", "rot vs d", "jac vs d");
  for (int c = 0; c < count; ++c) {
    const FirmwareRecord& r = fw.records[static_cast<std::size_t>(c)];
    const fk_check::Config& config = fk_check::configs[c];
    const std::string label = "config " + std::to_string(c) + " " + config.name;
    const bool complete = r.has_q && r.has_status && r.has_position && r.has_rotation &&
                          std::all_of(r.has_jacobian_row.begin(), r.has_jacobian_row.end(),
                                      [](bool b) { return b; });
    check(complete && r.name == config.name, label + ": all records present");
    if (!complete) continue;

    const contour::JointVector<float, dof> q_f = Eigen::Map<const contour::JointVector<float, dof>>(config.q);
    const contour::JointVector<double, dof> q_d = q_f.cast<double>();
    bool echoed = true;  // bits of the exact conversion to double: -0.0 is not 0.0
    for (int i = 0; i < dof; ++i) {
      const double expected = static_cast<double>(config.q[i]);
      echoed = echoed && std::memcmp(&r.q[static_cast<std::size_t>(i)], &expected, sizeof expected) == 0;
    }
    check(echoed, label + ": joint values echoed by the image equal fk_check_configs.hpp bit for bit");

    const contour::Status st_f = contour::forward_kinematics_jacobian(model_f, data_f, q_f);
    const contour::Status st_d = contour::forward_kinematics_jacobian(model_d, data_d, q_d);
    check(r.status == static_cast<int>(st_f.code()) && st_f.ok() && st_d.ok(),
          label + ": status ok on target and host");
    // The limit configurations are meant to sit on the limits, not beyond them.
    check(contour::check_joint_limits(model_f, q_f).ok(), label + ": inside the joint limits");

    const Differences d_f = compare(r, data_f);
    const Differences d_d = compare(r, data_d);
    pos_f.update(d_f.position, c);
    rot_f.update(d_f.rotation, c);
    jac_f.update(d_f.jacobian, c);
    pos_d.update(d_d.position, c);
    rot_d.update(d_d.rotation, c);
    jac_d.update(d_d.jacobian, c);
    std::printf("%2d %-21s %12.3g %12.3g %12.3g   %12.3g %12.3g %12.3g\n", c, config.name,
                d_f.position, d_f.rotation, d_f.jacobian, d_d.position, d_d.rotation, d_d.jacobian);
    if (in_double) {
      check(within(d_d, double_against_double), label + ": firmware double within tolerance of host double");
    } else {
      check(within(d_f, against_float), label + ": firmware float within tolerance of host float");
      check(within(d_d, against_double), label + ": firmware float within tolerance of host double");
    }
  }

  auto report = [](const char* what, const Worst& w, double tolerance) {
    std::printf("worst %-34s %10.3g (config %d), tolerance %g\n", what, w.value, w.config, tolerance);
  };
  const Tolerance& against_d = in_double ? double_against_double : against_double;
  if (!in_double) {
    report("position |fw - host float| m", pos_f, against_float.position);
    report("rotation |fw - host float|", rot_f, against_float.rotation);
    report("jacobian |fw - host float|", jac_f, against_float.jacobian);
  }
  report("position |fw - host double| m", pos_d, against_d.position);
  report("rotation |fw - host double|", rot_d, against_d.rotation);
  report("jacobian |fw - host double|", jac_d, against_d.jacobian);

  if (failed > 0 || !fw.unparsed.empty()) {
    std::cout << "lines not understood (" << fw.unparsed.size() << "):\n";
    for (const auto& line : fw.unparsed) std::cout << "  " << line << "\n";
  }
  check(fw.unparsed.empty(), "every output line understood");
  std::cout << "firmware_fk_matches_host: " << passed << " passed, " << failed << " failed\n";
  return failed == 0 ? 0 : 1;
}
