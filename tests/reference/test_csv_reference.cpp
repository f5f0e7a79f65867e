// The CSV contour reader (sim_host/include/contour/sim/csv_reference.hpp): a round trip
// of an analytic paper case through a file, and every error kind with the line and
// column it must name. Files are small and written to the temporary directory.
#include "contour/paper_cases.hpp"
#include "contour/sim/csv_reference.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include <unistd.h>

namespace {

using contour::PathPoint;
using contour::Quat;
using contour::SampledReference;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::sim::CsvReferenceReport;
using contour::sim::load_csv_reference;

// A file in the temporary directory, removed when it goes out of scope.
class TempFile {
 public:
  explicit TempFile(const std::string& text) {
    static int counter = 0;
    path_ = (std::filesystem::temp_directory_path() /
             ("contour_csv_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".csv"))
                .string();
    std::ofstream out(path_, std::ios::binary);
    out << text;
    REQUIRE(out.good());
  }
  ~TempFile() { std::remove(path_.c_str()); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
};

const std::string header = "t,x,y,z,qw,qx,qy,qz\n";

// `count` valid rows at dt = 1 ms: a slow line with the identity orientation.
std::string rows(int count, int first = 0) {
  std::string text;
  char line[160];
  for (int k = first; k < first + count; ++k) {
    std::snprintf(line, sizeof line, "%.17g,%.17g,0.1,0.2,1,0,0,0\n", k * 1e-3, 0.5 + 1e-4 * k);
    text += line;
  }
  return text;
}

template <typename S, std::int32_t N>
CsvReferenceReport load(const std::string& text, SampledReference<S, N>& ref) {
  const TempFile file(text);
  return load_csv_reference(file.path(), ref);
}

// An error report with the expected status, line and column, leaving `ref` as it was
// (prefilled with two samples on a 0.5 s grid).
constexpr std::int32_t capacity = 64;

template <typename S>
void check_error(const std::string& text, StatusCode code, std::int32_t line, const std::string& column) {
  auto ref = std::make_unique<SampledReference<S, capacity>>();
  REQUIRE(ref->reset(S(0), S(0.5)).ok());
  REQUIRE(ref->push_back(Vec3<S>(Vec3<S>::Zero()), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(ref->push_back(Vec3<S>(Vec3<S>::Ones()), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  const CsvReferenceReport r = load(text, *ref);
  INFO("message: ", r.message);
  CHECK(r.status.code() == code);
  CHECK(r.line == line);
  CHECK(r.column == column);
  CHECK(r.status.index() == (code == StatusCode::capacity_exceeded ? capacity : line));
  CHECK(r.message.rfind("line " + std::to_string(line) + (column.empty() ? ":" : ", column " + column + ":"), 0) == 0);
  CHECK(ref->size() == 2);
  CHECK(ref->dt() == S(0.5));
  CHECK(ref->sample_position(1) == Vec3<S>::Ones());
}

}  // namespace

TEST_CASE_TEMPLATE("CSV round trip of Case 2 at 200 Hz", S, float, double) {
  // Written with 17 significant digits from the double analytic case.
  const double rate = 200;
  std::string text = header;
  char line[256];
  std::vector<PathPoint<double>> exact;
  std::vector<Eigen::Quaterniond> quats;
  for (int k = 0; k <= 400; ++k) {
    const double t = k / rate;
    PathPoint<double> p;
    REQUIRE(contour::paper::Case2Astroid<double>::evaluate(t, p).ok());
    const Eigen::Quaterniond q = contour::paper::Case2Astroid<double>::orientation(t);
    exact.push_back(p);
    quats.push_back(q);
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\r\n", t, p.position.x(),
                  p.position.y(), p.position.z(), q.w(), q.x(), q.y(), q.z());
    text += line;  // CRLF line ends are accepted
  }
  auto ref = std::make_unique<SampledReference<S, 1000>>();
  const CsvReferenceReport r = load("\xEF\xBB\xBF" + text, *ref);  // and a byte-order mark
  INFO(r.message);
  REQUIRE(r.ok());
  CHECK(r.samples == 401);
  CHECK(ref->size() == 401);
  CHECK(ref->finalized());
  CHECK(ref->metric_begin() == 0);
  CHECK(ref->metric_end() == 401);
  CHECK(ref->t0() == S(0));
  CHECK(ref->dt() == static_cast<S>(1 / rate));
  const double eps = static_cast<double>(std::numeric_limits<S>::epsilon());
  double worst_v = 0;
  for (std::int32_t k = 0; k < ref->size(); ++k) {
    // Positions and orientations as written, to the rounding of S.
    CHECK(((ref->origin().template cast<double>() + ref->relative_sample_position(k).template cast<double>()) - exact[k].position).norm() <= 0.6 * eps);
    const Eigen::Vector4d q = ref->sample_orientation(k).coeffs().template cast<double>();
    CHECK(std::min((q - quats[k].coeffs()).norm(), (q + quats[k].coeffs()).norm()) <= 4 * eps);
    if (k >= 20 && k <= 380) {
      worst_v = std::max(worst_v, (ref->sample_velocity(k).template cast<double>() - exact[k].velocity).norm());
    }
  }
  // Velocities from the spline fit: h^4 |r^(5)| / 180 with h = 5 ms and |r^(5)| = 1.2e3
  // m/s^5 (measured in test_sampled_reference): 4.2e-9 m/s; float adds the position
  // rounding, 3 * 6e-8 m / h = 4e-5 m/s at most.
  MESSAGE(std::string(std::is_same_v<S, double> ? "double" : "float"), ": fitted velocity error ", worst_v, " m/s");
  CHECK(worst_v <= (std::is_same_v<S, double> ? 2e-8 : 1e-4));
}

TEST_CASE_TEMPLATE("write_csv_reference: a reference written as a file reads back to its samples", S, float, double) {
  // Case 2 sampled at 500 Hz in S, written at 17 significant digits (more than S holds)
  // and read back: every sample's position and orientation is the written one to the
  // rounding of S (a position is rebuilt from the new reference's anchors: 2 ulps of its
  // ~0.6 m; a quaternion coefficient 2 ulps), and the grid is the same.
  auto ref = std::make_unique<SampledReference<S, 1100>>();
  REQUIRE(contour::paper::sample_reference(contour::paper::Case2Astroid<double>{}, S(500), *ref).ok());
  std::ostringstream out;
  REQUIRE(contour::sim::write_csv_reference<S>(*ref, out));
  auto back = std::make_unique<SampledReference<S, 1100>>();
  const CsvReferenceReport r = load(out.str(), *back);
  INFO(r.message);
  REQUIRE(r.ok());
  REQUIRE(back->size() == ref->size());
  CHECK(back->t0() == ref->t0());
  CHECK(back->dt() == ref->dt());
  const S eps = std::numeric_limits<S>::epsilon();
  S worst_p = 0, worst_q = 0;
  for (std::int32_t k = 0; k < ref->size(); ++k) {
    worst_p = std::max(worst_p, (back->sample_position(k) - ref->sample_position(k)).cwiseAbs().maxCoeff());
    worst_q = std::max(worst_q, (back->sample_orientation(k).coeffs() - ref->sample_orientation(k).coeffs()).cwiseAbs().maxCoeff());
  }
  MESSAGE(std::string(std::is_same_v<S, double> ? "double" : "float"), ": position ", double(worst_p), " m, quaternion ",
          double(worst_q));
  CHECK(worst_p <= 2 * eps * S(0.6));
  CHECK(worst_q <= 2 * eps);
}

TEST_CASE_TEMPLATE("CSV errors name the line and the column", S, float, double) {
  SUBCASE("empty file") { check_error<S>("", StatusCode::empty_input, 1, ""); }
  SUBCASE("missing header") { check_error<S>(rows(3), StatusCode::malformed_input, 1, ""); }
  SUBCASE("incorrect header") {
    check_error<S>("t,x,y,z,qx,qy,qz,qw\n" + rows(3), StatusCode::malformed_input, 1, "qw");
    check_error<S>("time,x,y,z,qw,qx,qy,qz\n" + rows(3), StatusCode::malformed_input, 1, "t");
    check_error<S>("t,x,y,z\n" + rows(3), StatusCode::malformed_input, 1, "qw");
    check_error<S>("t,x,y,z,qw,qx,qy,qz,v\n" + rows(3), StatusCode::malformed_input, 1, "");
    check_error<S>("t, x,y,z,qw,qx,qy,qz\n" + rows(3), StatusCode::malformed_input, 1, "x");
  }
  SUBCASE("too few rows") {
    check_error<S>(header, StatusCode::empty_input, 2, "");
    check_error<S>(header + rows(1), StatusCode::empty_input, 3, "");
  }
  SUBCASE("wrong column count") {
    check_error<S>(header + rows(2) + "0.002,0.5,0.1,0.2,1,0,0\n" + rows(2, 3), StatusCode::malformed_input, 4, "");
    check_error<S>(header + rows(2) + "0.002,0.5,0.1,0.2,1,0,0,0,0\n", StatusCode::malformed_input, 4, "");
  }
  SUBCASE("malformed numbers") {
    check_error<S>(header + rows(15) + "0.015,0.5,0.1,0.2,1,abc,0,0\n", StatusCode::malformed_input, 17, "qx");
    check_error<S>(header + rows(2) + "0.002,0.5,0.1,,1,0,0,0\n", StatusCode::malformed_input, 4, "z");
    check_error<S>(header + rows(2) + "0.002,0.5x,0.1,0.2,1,0,0,0\n", StatusCode::malformed_input, 4, "x");
    check_error<S>(header + rows(2) + "0.002,0.5,nan,0.2,1,0,0,0\n", StatusCode::non_finite_input, 4, "y");
    check_error<S>(header + rows(2) + "inf,0.5,0.1,0.2,1,0,0,0\n", StatusCode::non_finite_input, 4, "t");
    check_error<S>(header + rows(2) + "0.002,0.5,0.1,1e999,1,0,0,0\n", StatusCode::non_finite_input, 4, "z");
  }
  SUBCASE("the exact message") {
    auto ref = std::make_unique<SampledReference<S, 16>>();
    const CsvReferenceReport r = load(header + rows(15) + "0.015,0.5,0.1,0.2,1,abc,0,0\n", *ref);
    CHECK(r.message == "line 17, column qx: not a number ('abc')");
  }
  SUBCASE("a value beyond the scalar type's range") {
    if (std::is_same_v<S, float>) {
      check_error<S>(header + rows(2) + "0.002,1e39,0.1,0.2,1,0,0,0\n", StatusCode::non_finite_input, 4, "x");
    }
  }
  SUBCASE("quaternion not unit") {
    check_error<S>(header + rows(3) + "0.003,0.5,0.1,0.2,1,0.01,0,0\n", StatusCode::not_unit_quaternion, 5, "qw");
    check_error<S>(header + rows(3) + "0.003,0.5,0.1,0.2,0,0,0,0\n", StatusCode::not_unit_quaternion, 5, "qw");
  }
  SUBCASE("time not increasing") {
    check_error<S>(header + rows(4) + "0.003,0.5,0.1,0.2,1,0,0,0\n", StatusCode::time_not_increasing, 6, "t");
    check_error<S>(header + rows(4) + "0.001,0.5,0.1,0.2,1,0,0,0\n", StatusCode::time_not_increasing, 6, "t");
  }
  SUBCASE("non-uniform times") {
    // A missing sample (a gap) at the row after it.
    check_error<S>(header + rows(5) + rows(5, 6), StatusCode::out_of_range, 7, "t");
    // A jitter of 0.2 % dt on one row.
    check_error<S>(header + rows(3) + "0.003002,0.5,0.1,0.2,1,0,0,0\n" + rows(3, 4), StatusCode::out_of_range, 5, "t");
  }
  SUBCASE("a slow drift off the uniform grid") {
    // Steps dt (1 + 2.4e-5 j): each within 1e-3 dt of the first, but the times bend
    // away from the straight grid through the ends by up to 5e-3 dt.
    const int n = 41;
    std::vector<double> t(n, 0.0);
    for (int j = 1; j < n; ++j) t[j] = t[j - 1] + 1e-3 * (1 + 2.4e-5 * (j - 1));
    std::string text = header;
    char line[128];
    for (int j = 0; j < n; ++j) {
      std::snprintf(line, sizeof line, "%.17g,0.5,0.1,0.2,1,0,0,0\n", t[j]);
      text += line;
    }
    // Expected: the first row more than 1e-3 dt off the grid t0 + k (t_n - t0) / (n - 1).
    const double dt = (t[n - 1] - t[0]) / (n - 1);
    int expected_line = 0;
    for (int j = 0; j < n && expected_line == 0; ++j) {
      if (std::abs(t[j] - (t[0] + j * dt)) > 1e-3 * dt) expected_line = j + 2;
    }
    REQUIRE(expected_line > 2);
    check_error<S>(text, StatusCode::out_of_range, expected_line, "t");
  }
  SUBCASE("longer than the capacity: an error, never a truncation") {
    check_error<S>(header + rows(capacity + 1), StatusCode::capacity_exceeded, capacity + 2, "");
    auto ref = std::make_unique<SampledReference<S, capacity>>();
    CHECK(load(header + rows(capacity), *ref).ok());  // exactly full is fine
    CHECK(ref->size() == capacity);
  }
  SUBCASE("blank lines") {
    check_error<S>(header + rows(2) + "\n" + rows(2, 2), StatusCode::malformed_input, 4, "");
    auto ref = std::make_unique<SampledReference<S, 16>>();
    CHECK(load(header + rows(4) + "\n  \n", *ref).ok());  // trailing ones are ignored
    CHECK(ref->size() == 4);
  }
  SUBCASE("a file that cannot be opened") {
    auto ref = std::make_unique<SampledReference<S, 16>>();
    const CsvReferenceReport r = load_csv_reference("/nonexistent/contour.csv", *ref);
    CHECK(r.status == Status(StatusCode::invalid_argument, 0));
    CHECK(r.line == 0);
  }
}
