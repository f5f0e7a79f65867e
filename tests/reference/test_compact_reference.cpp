// CompactReference (lib/include/contour/reference.hpp): the 16-bit storage of a reference
// against SampledReference of the same samples, which is the expectation. Each sample's
// position, velocity and orientation must be within half an lsb of its block (plus the
// rounding of adding the anchor) of the full sample; the interpolated path within 1 um
// of the full one at the Case 1 ellipse's ends (the contour's sharpest part: a radius of
// 0.25 mm) and everywhere else; orientations up to half a turn from a block's middle
// sample unit and within the codes' bound; the windowed spline of fit_velocities()
// within its velocity lsb of an independent global Thomas solve (in double) on the same
// stored positions; and the errors of the build.
#include "contour/contour_csv.hpp"
#include "contour/contour_error.hpp"
#include "contour/paper_cases.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>

namespace {

using contour::CompactReference;
using contour::GridPoint;
using contour::Quat;
using contour::SampledReference;
using contour::Status;
using contour::StatusCode;
using contour::Vec3;
using contour::paper::Case1Ellipse;
using contour::paper::Case2Astroid;
using Vec3d = Eigen::Vector3d;

constexpr std::int32_t capacity = 27000;  // Case 1 with lead-in and lead-out at 5 kHz: 26,401
constexpr std::int32_t block = contour::reference_block_size;

std::string type_name(float) { return "float"; }
std::string type_name(double) { return "double"; }

// The largest differences of a compact reference from the full one of the same samples,
// each as a multiple of what it may be: per sample, the position's and velocity's
// largest coordinate difference over half their lsb (plus, for the position, 4 ulps of
// its magnitude: the anchor's addition in both; for the velocity 4 ulps of its
// magnitude: the prediction's product and the correction's sum), the orientation's angle over
// 2 sqrt(3) times the rotation lsb (the Rodrigues parameters' error is at most
// sqrt(3) lsb / 2, the angle at most 4 times that; plus 8 ulps); and the interpolated
// path at tau = j/8 (m).
struct Differences {
  double position_ratio = 0, velocity_ratio = 0, orientation_ratio = 0;
  double velocity = 0;      // the largest velocity difference, m/s
  double path = 0;          // max |compact(t) - full(t)| over the whole path, m
  double path_ends = 0;     // the same within 3 ms of the ellipse's ends (or the cusps)
  double position_lsb = 0;  // the largest position lsb of a block, m
  double rotation_lsb = 0;
};

template <typename S, std::int32_t N>
Differences compare(const CompactReference<S, N>& c, const SampledReference<S, N>& f, const std::int32_t* ends,
                    int end_count) {
  Differences d;
  REQUIRE(c.size() == f.size());
  REQUIRE(c.origin() == f.origin());
  const double eps = double(std::numeric_limits<S>::epsilon());
  for (std::int32_t k = 0; k < c.size(); ++k) {
    const contour::CompactReferenceBlock<S>& b = c.code_block(k / block);
    const Vec3<S> pc = c.relative_sample_position(k), pf = f.relative_sample_position(k);
    const double pos_tol = 0.5 * double(b.position_lsb) + 4 * eps * double(pf.cwiseAbs().maxCoeff());
    d.position_ratio = std::max(d.position_ratio, double((pc - pf).cwiseAbs().maxCoeff()) / pos_tol);
    const double vel_tol = 0.5 * double(b.velocity_lsb) + 4 * eps * double(f.sample_velocity(k).cwiseAbs().maxCoeff());
    const double dv = double((c.sample_velocity(k) - f.sample_velocity(k)).cwiseAbs().maxCoeff());
    d.velocity_ratio = std::max(d.velocity_ratio, dv / vel_tol);
    d.velocity = std::max(d.velocity, dv);
    const Quat<S> rel = c.sample_orientation(k).conjugate() * f.sample_orientation(k);
    const double angle = 2 * std::asin(std::min(1.0, double(rel.vec().norm())));
    const double rot_tol = 2 * std::sqrt(3.0) * double(b.rotation_lsb) + 8 * eps;
    d.orientation_ratio = std::max(d.orientation_ratio, angle / rot_tol);
    d.position_lsb = std::max(d.position_lsb, double(b.position_lsb));
    d.rotation_lsb = std::max(d.rotation_lsb, double(b.rotation_lsb));
  }
  const std::int32_t near = std::max<std::int32_t>(1, static_cast<std::int32_t>(std::lround(0.003 / double(c.dt()))));
  for (std::int32_t k = 0; k < c.segments(); ++k) {
    bool at_end = false;
    for (int e = 0; e < end_count; ++e) at_end = at_end || std::abs(k - ends[e]) <= near;
    for (int j = 1; j < 8; ++j) {
      const GridPoint<S> g{k, S(j) / S(8)};
      const double diff = (c.relative_position(g).template cast<double>() - f.relative_position(g).template cast<double>())
                              .norm();
      d.path = std::max(d.path, diff);
      if (at_end) d.path_ends = std::max(d.path_ends, diff);
    }
  }
  return d;
}

// The samples in blocks of 16 in which some orientation of `f` is more than 1e-5 rad
// from the block's middle sample's.
template <typename S, std::int32_t N>
std::int32_t turning_samples(const SampledReference<S, N>& f) {
  std::int32_t turning = 0;
  for (std::int32_t b0 = 0; b0 < f.size(); b0 += block) {
    const std::int32_t m = std::min(block, f.size() - b0);
    const Quat<S> mid = f.sample_orientation(b0 + m / 2);
    bool turns = false;
    for (std::int32_t i = 0; i < m; ++i) turns = turns || f.sample_orientation(b0 + i).angularDistance(mid) > S(1e-5);
    if (turns) turning += m;
  }
  return turning;
}

// A byte source (byte_source.hpp) over a string, for the CSV reader.
struct Text {
  const std::string& s;
  std::size_t at = 0;
  std::int32_t read(char* b, std::int32_t n) {
    const std::size_t got = std::min<std::size_t>(static_cast<std::size_t>(n), s.size() - at);
    std::memcpy(b, s.data() + at, got);
    at += got;
    return static_cast<std::int32_t>(got);
  }
  bool rewind() {
    at = 0;
    return true;
  }
};

// The samples nearest the times `t` (the ellipse's ends, the astroid's cusps).
template <typename S, std::int32_t N>
void nearest_samples(const CompactReference<S, N>& c, const double* t, int count, std::int32_t* out) {
  for (int i = 0; i < count; ++i) {
    out[i] = static_cast<std::int32_t>(std::lround((t[i] - double(c.t0())) / double(c.dt())));
  }
}

}  // namespace

TEST_CASE_TEMPLATE("CompactReference holds the paper cases to half an lsb a sample and 1 um along the path", S, float,
                   double) {
  auto full = std::make_unique<SampledReference<S, capacity>>();
  auto compact = std::make_unique<CompactReference<S, capacity>>();
  const Case1Ellipse<double> ellipse;
  const Case2Astroid<double> astroid;
  for (const double rate : {500.0, 1000.0, 5000.0}) {
    CAPTURE(rate);
    for (int which = 0; which < 2; ++which) {
      CAPTURE(which);
      Status sf, sc;
      double ends_t[4] = {};
      int end_count = 0;
      if (which == 0) {
        sf = contour::paper::sample_reference(ellipse, S(rate), *full);
        sc = contour::paper::sample_reference(ellipse, S(rate), *compact);
        // The ellipse's ends (u = 0 and pi of eq. 29) within the scored loop: its
        // sharpest points, where the Hermite interpolant errs most.
        const double begin = ellipse.metric_begin_time(), end = ellipse.metric_end_time();
        ends_t[0] = begin;
        ends_t[1] = 0.5 * (begin + end);
        ends_t[2] = end;
        end_count = 3;
      } else {
        sf = contour::paper::sample_reference(astroid, S(rate), *full);
        sc = contour::paper::sample_reference(astroid, S(rate), *compact);
        for (int i = 0; i < 4; ++i) ends_t[i] = 0.5 * i;  // the cusps, u = pi t = k pi / 2
        end_count = 4;
      }
      REQUIRE(sf.ok());
      REQUIRE(sc.ok());
      REQUIRE(compact->finalized());
      CHECK(compact->compact());
      CHECK_FALSE(full->compact());
      CHECK(compact->metric_begin() == full->metric_begin());
      CHECK(compact->metric_end() == full->metric_end());
      CHECK(compact->closed() == full->closed());
      std::int32_t ends[4] = {};
      nearest_samples(*compact, ends_t, end_count, ends);
      const Differences d = compare(*compact, *full, ends, end_count);
      MESSAGE(type_name(S{}), which == 0 ? " Case 1" : " Case 2", " at ", rate, " Hz: path within ", d.path,
              " m of the full reference (", d.path_ends, " m at the ends), largest position lsb ", d.position_lsb,
              " m, rotation lsb ", d.rotation_lsb, "; worst sample / bound: position ", d.position_ratio, ", velocity ",
              d.velocity_ratio, ", orientation ", d.orientation_ratio);
      CHECK(d.position_ratio <= 1.0);
      CHECK(d.velocity_ratio <= 1.0);
      CHECK(d.orientation_ratio <= 1.0);
      // The codes: 9 bytes a sample, 6 more in each block whose orientation varies,
      // which is read off the full reference (a turn of more than 1e-5 rad from the
      // block's middle sample; the paper cases turn by far more or not at all).
      const std::int32_t turning = turning_samples(*full);
      CHECK(compact->code_bytes() == contour::compact_reference_code_bytes(full->size(), turning));
      MESSAGE("  codes ", compact->code_bytes(), " B for ", full->size(), " samples, ", turning, " turning");
      if (which == 0) CHECK(turning == 0);  // Case 1 keeps one orientation
      // What the compact log's rounding is held to at the TCP: 1 um, at the ellipse's ends
      // (path_ends, the part of the path where the Hermite interpolant errs most) too.
      CHECK(d.path <= 1e-6);
      // The velocities against a bound of their own, not their lsb: a tangent error dv
      // moves the Hermite path by at most (4 / 27) dt dv, held here to a tenth of the
      // 1 um (dv <= 0.675e-6 / dt: 3.4e-4 m/s at 500 Hz).
      MESSAGE("  largest velocity difference ", d.velocity, " m/s, bound ", 0.675e-6 / (1.0 / rate));
      CHECK(d.velocity <= 0.675e-6 * rate);
    }
  }
}

TEST_CASE_TEMPLATE("CompactReference: orientations up to half a turn from a block's middle sample", S, float, double) {
  // A block turning by 340 degrees about a tilted axis in 16 samples: its first and last
  // samples lie 170 degrees from the middle one, where the quaternion's vector part alone
  // would lose the scalar part. Every decoded sample must be unit and within the codes'
  // bound of the full reference's.
  auto full = std::make_unique<SampledReference<S, 40>>();
  auto compact = std::make_unique<CompactReference<S, 40>>();
  REQUIRE(full->reset(S(0), S(0.01)).ok());
  REQUIRE(compact->reset(S(0), S(0.01)).ok());
  const Vec3d axis = Vec3d(0.3, -0.5, 0.8).normalized();
  const double step = 340.0 / 15.0 * 3.141592653589793 / 180.0;
  for (std::int32_t k = 0; k < 32; ++k) {
    const double angle = step * (k % 16) + 0.1 * (k / 16);
    const Quat<S> q(Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis)).template cast<S>());
    const Vec3d p(0.5 + 0.001 * k, 0.1, 0.3);
    REQUIRE(full->push_back(p, Vec3<S>::Zero(), q).ok());
    REQUIRE(compact->push_back(p, Vec3<S>::Zero(), q).ok());
  }
  REQUIRE(full->finalize().ok());
  REQUIRE(compact->finalize().ok());
  const double eps = double(std::numeric_limits<S>::epsilon());
  double worst = 0;
  for (std::int32_t k = 0; k < 32; ++k) {
    CAPTURE(k);
    const Quat<S> c = compact->sample_orientation(k);
    CHECK(std::abs(double(c.norm()) - 1.0) <= 8 * eps);
    const Quat<S> rel = c.conjugate() * full->sample_orientation(k);
    const double angle = 2 * std::asin(std::min(1.0, double(rel.vec().norm())));
    const double bound = 2 * std::sqrt(3.0) * double(compact->code_block(k / block).rotation_lsb) + 16 * eps;
    worst = std::max(worst, angle / bound);
  }
  MESSAGE(type_name(S{}), ": 170 degrees from the anchor, worst angle / bound ", worst);
  CHECK(worst <= 1.0);
}

namespace {

// The C2 spline velocities of SampledReference::fit_velocities (clamped ends by
// one-sided third-order differences, [1 4 1] v = 3 (r_{k+1} - r_{k-1}) / h inside),
// solved in double over the whole contour from the compact reference's own
// displacements: the expectation of its windowed solve.
template <typename S, std::int32_t N>
Eigen::Matrix3Xd global_spline(const CompactReference<S, N>& c) {
  const std::int32_t n = c.size();
  const double h = double(c.dt());
  const auto disp = [&](std::int32_t i, std::int32_t j) { return Vec3d(c.displacement(i, j).template cast<double>()); };
  Eigen::Matrix3Xd v = Eigen::Matrix3Xd::Zero(3, n);
  Eigen::VectorXd cp = Eigen::VectorXd::Zero(n);
  v.col(0) = (18 * disp(0, 1) - 9 * disp(0, 2) + 2 * disp(0, 3)) / (6 * h);
  v.col(n - 1) = (18 * disp(n - 2, n - 1) - 9 * disp(n - 3, n - 1) + 2 * disp(n - 4, n - 1)) / (6 * h);
  double cprev = 0;
  for (std::int32_t k = 1; k <= n - 2; ++k) {
    Vec3d rhs = 3 * disp(k - 1, k + 1) / h;
    if (k == 1) rhs -= v.col(0);
    if (k == n - 2) rhs -= v.col(n - 1);
    const double denom = 4 - cprev;
    const Vec3d prev = k > 1 ? Vec3d(v.col(k - 1)) : Vec3d::Zero();
    v.col(k) = (rhs - prev) / denom;
    cprev = 1 / denom;
    cp[k] = cprev;
  }
  for (std::int32_t k = n - 3; k >= 1; --k) v.col(k) -= cp[k] * v.col(k + 1);
  return v;
}

}  // namespace

TEST_CASE_TEMPLATE("CompactReference::fit_velocities: the windowed spline agrees with the global solve", S, float,
                   double) {
  // Positions only, as from a file: the compact reference fits its velocities block by
  // block over a window; the expectation is the Thomas algorithm over the whole contour
  // in double, on the same stored positions. They agree to the velocity codes' half lsb
  // plus the solve's rounding in S (64 ulps of the largest speed; the window's
  // truncation, 0.268^fit_window of it, is below that).
  auto compact = std::make_unique<CompactReference<S, capacity>>();
  const Case2Astroid<double> astroid;
  for (const double rate : {500.0, 5000.0}) {
    CAPTURE(rate);
    const S dt = S(1) / S(rate);
    const std::int32_t n = static_cast<std::int32_t>(std::lround(2.0 * rate)) + 1;
    REQUIRE(compact->reset(S(0), dt).ok());
    for (std::int32_t k = 0; k < n; ++k) {
      contour::PathPoint<double> p;
      REQUIRE(astroid.evaluate(double(k) / rate, p).ok());
      REQUIRE(compact->push_back(p.position, Vec3<S>::Zero(), Quat<S>(astroid.orientation(double(k) / rate).template cast<S>()))
                  .ok());
    }
    REQUIRE(compact->fit_velocities().ok());
    REQUIRE(compact->finalize().ok());
    const Eigen::Matrix3Xd expected = global_spline(*compact);
    const double speed = expected.cwiseAbs().maxCoeff();
    const double solve = 64 * double(std::numeric_limits<S>::epsilon()) * speed;
    double worst = 0;
    for (std::int32_t k = 0; k < n; ++k) {
      const double lsb = double(compact->code_block(k / block).velocity_lsb);
      const double diff =
          (compact->sample_velocity(k).template cast<double>() - expected.col(k)).cwiseAbs().maxCoeff();
      worst = std::max(worst, diff / (0.5 * lsb + solve));
    }
    MESSAGE(type_name(S{}), " Case 2 positions at ", rate, " Hz: fitted velocities within ", worst,
            " of (half the velocity lsb + the solve's rounding) of the global solve");
    CHECK(worst <= 1.0);
  }
  // Too short for a spline (n < 4): chord slopes of the stored positions, as SampledReference.
  REQUIRE(compact->reset(S(0), S(0.5)).ok());
  const Vec3d points[3] = {Vec3d(0, 0, 0), Vec3d(0.001, 0, 0), Vec3d(0.003, 0.001, 0)};
  for (const Vec3d& p : points) REQUIRE(compact->push_back(p, Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(compact->fit_velocities().ok());
  for (std::int32_t k = 0; k < 3; ++k) {
    CAPTURE(k);
    const std::int32_t a = k > 0 ? k - 1 : 0, b = k < 2 ? k + 1 : 2;
    const Vec3d chord = compact->displacement(a, b).template cast<double>() / (double(b - a) * 0.5);
    CHECK((compact->sample_velocity(k).template cast<double>() - chord).cwiseAbs().maxCoeff() <=
          0.5 * double(compact->code_block(0).velocity_lsb) + 1e-6 * chord.norm());
  }
}

TEST_CASE_TEMPLATE("CompactReference refuses what SampledReference refuses, and a sample after a short block is encoded",
                   S, float, double) {
  auto ref = std::make_unique<CompactReference<S, 40>>();
  REQUIRE(ref->reset(S(0), S(0.01)).ok());
  CHECK(ref->reset(S(0), S(0)) == Status(StatusCode::invalid_argument));
  CHECK(ref->finalize() == Status(StatusCode::empty_input, 0));
  CHECK(ref->revision() == 0u);  // a refused finalize is no revision
  CHECK(ref->fit_velocities() == Status(StatusCode::empty_input, 0));
  const auto x = [](double v) { return Vec3d(v, 0.2, 0.3); };
  CHECK(ref->push_back(Vec3d(std::numeric_limits<double>::quiet_NaN(), 0, 0), Vec3<S>::Zero(), Quat<S>::Identity()) ==
        Status(StatusCode::non_finite_input, 0));
  CHECK(ref->push_back(x(0), Vec3<S>::Zero(), Quat<S>(S(2), S(0), S(0), S(0))) ==
        Status(StatusCode::not_unit_quaternion, 0));
  CHECK(ref->size() == 0);
  for (std::int32_t k = 0; k < 40; ++k) REQUIRE(ref->push_back(x(0.001 * k), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  CHECK(ref->push_back(x(1), Vec3<S>::Zero(), Quat<S>::Identity()) == Status(StatusCode::capacity_exceeded, 40));
  CHECK(ref->set_metric_range(5, 41) == Status(StatusCode::out_of_range, 41));
  REQUIRE(ref->fit_velocities().ok());
  REQUIRE(ref->finalize().ok());
  CHECK(ref->revision() == 1u);
  // A line at 0.1 m/s: the spline is exact for it, to the codes: half a velocity lsb, and
  // what the positions' codes (half a position lsb each) move it by, at most
  // (29 / 6) 2 dp / h at the ends' formula, and 3 (2 dp / h) / 2 inside ([1 4 1]'s
  // inverse has row sums <= 1 / 2): 10 dp / h.
  for (std::int32_t k = 0; k < 40; ++k) {
    CAPTURE(k);
    const contour::CompactReferenceBlock<S>& b = ref->code_block(k / block);
    const double position_lsb =
        double(std::max({ref->code_block(0).position_lsb, ref->code_block(1).position_lsb, ref->code_block(2).position_lsb}));
    CHECK(std::abs(double(ref->sample_velocity(k).x()) - 0.1) <= 0.5 * double(b.velocity_lsb) + 10 * 0.5 * position_lsb / 0.01);
  }
  // The view of a compact reference has no sample table: no other view attaches to it.
  contour::ReferenceView<S> view;
  CHECK(ref->storage().samples == nullptr);
  CHECK(view.attach(ref->storage()) == Status(StatusCode::invalid_argument));

  // 20 samples, finalized: block 1 is encoded with 4; a 21st would join it. The same
  // after fit_velocities(), which encodes the short block too.
  for (const bool fit : {false, true}) {
    CAPTURE(fit);
    REQUIRE(ref->reset(S(0), S(0.01)).ok());
    for (std::int32_t k = 0; k < 20; ++k) REQUIRE(ref->push_back(x(0.001 * k), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
    REQUIRE((fit ? ref->fit_velocities() : ref->finalize()).ok());
    CHECK(ref->push_back(x(0.02), Vec3<S>::Zero(), Quat<S>::Identity()) == Status(StatusCode::invalid_argument, 20));
    CHECK(ref->size() == 20);
    CHECK(ref->finalized() == !fit);
  }

  // A refit that overflows leaves the reference not finalized (its bounds were built
  // from the velocities before): samples 100 m apart on a grid of 300 / max(S) seconds,
  // where the velocity the positions predict, (r_{k+1} - r_{k-1}) / (2 dt), is max / 3,
  // and the spline's right-hand side 3 (r_{k+1} - r_{k-1}) / dt overflows.
  REQUIRE(ref->reset(S(0), S(300) / std::numeric_limits<S>::max()).ok());
  for (std::int32_t k = 0; k < 20; ++k) REQUIRE(ref->push_back(x(100.0 * k), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(ref->finalize().ok());
  const Status refit = ref->fit_velocities();
  CHECK(refit.code() == StatusCode::non_finite_input);
  CHECK_FALSE(ref->finalized());
}

TEST_CASE("CompactReference<float>: a block whose anchor overflows is refused at its 16th sample, nothing appended") {
  // Block 1 starts 3e38 m from the origin (a float anchor) and its last sample is 6e38 m
  // away (a float offset of 3e38 from that anchor): finite samples, but the centre of
  // their box, the block's anchor, is beyond float.
  auto ref = std::make_unique<CompactReference<float, 40>>();
  REQUIRE(ref->reset(0.0f, 0.01f).ok());
  for (std::int32_t k = 0; k < 16; ++k) REQUIRE(ref->push_back(Vec3d(0.001 * k, 0, 0), Vec3<float>::Zero(), Quat<float>::Identity()).ok());
  for (std::int32_t k = 16; k < 31; ++k) {
    REQUIRE(ref->push_back(Vec3d(3e38 + 1e30 * (k - 16), 0, 0), Vec3<float>::Zero(), Quat<float>::Identity()).ok());
  }
  CHECK(ref->push_back(Vec3d(6e38, 0, 0), Vec3<float>::Zero(), Quat<float>::Identity()) ==
        Status(StatusCode::non_finite_input, 31));
  CHECK(ref->size() == 31);
  // The block is still open: a sample that fits completes it (one whose position the
  // velocity codes can follow: a step of 1e30 m in 10 ms, 1e32 m/s).
  CHECK(ref->push_back(Vec3d(3e38 + 1.5e31, 0, 0), Vec3<float>::Zero(), Quat<float>::Identity()).ok());
  CHECK(ref->size() == 32);
}

TEST_CASE("A CSV contour read into a CompactReference is the one read into a SampledReference, to the codes") {
  // A quarter circle of radius 50 mm at 1 kHz with a turning orientation, through the
  // library's reader into both storages.
  std::string text = "t,x,y,z,qw,qx,qy,qz\n";
  char line[160];
  for (int k = 0; k <= 300; ++k) {
    const double t = 0.001 * k, u = 0.5 * 3.141592653589793 * t / 0.3;
    const double half = 0.1 * u;
    std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f,%.9f,%.12f,0,0,%.12f\n", t, 0.5 + 0.05 * std::cos(u),
                  0.05 * std::sin(u), 0.4, std::cos(half), std::sin(half));
    text += line;
  }
  auto full = std::make_unique<SampledReference<float, 400>>();
  auto compact = std::make_unique<CompactReference<float, 400>>();
  Text a{text}, b{text};
  REQUIRE(contour::read_csv_contour(a, *full).ok());
  const contour::CsvContourResult r = contour::read_csv_contour(b, *compact);
  REQUIRE(r.ok());
  CHECK(r.samples == 301);
  const Differences d = compare(*compact, *full, nullptr, 0);
  MESSAGE("CSV quarter circle at 1 kHz: path within ", d.path, " m; worst sample / bound: position ", d.position_ratio,
          ", orientation ", d.orientation_ratio, "; velocities (fitted on each side) differ by ", d.velocity_ratio,
          " half lsbs");
  CHECK(d.position_ratio <= 1.0);
  CHECK(d.orientation_ratio <= 1.0);
  CHECK(d.path <= 1e-6);
  // The velocities are fitted on each side from positions that differ by the codes: at
  // most half a velocity lsb and 10 dp / h apart (the bound of the line above), plus the
  // two float solves' rounding (64 ulps of the speed each).
  double position_lsb = 0, speed = 0;
  for (std::int32_t blk = 0; blk < contour::reference_anchor_count(compact->size()); ++blk) {
    position_lsb = std::max(position_lsb, double(compact->code_block(blk).position_lsb));
  }
  for (std::int32_t k = 0; k < full->size(); ++k) speed = std::max(speed, double(full->sample_velocity(k).cwiseAbs().maxCoeff()));
  const double solves = 2 * 64 * double(std::numeric_limits<float>::epsilon()) * speed;
  for (std::int32_t k = 0; k < compact->size(); ++k) {
    CAPTURE(k);
    const double diff = double((compact->sample_velocity(k) - full->sample_velocity(k)).cwiseAbs().maxCoeff());
    CHECK(diff <= 0.5 * double(compact->code_block(k / block).velocity_lsb) + 10 * 0.5 * position_lsb / 0.001 + solves);
  }
  // Too long for the capacity: the reader's own refusal, with the file's length.
  auto small = std::make_unique<CompactReference<float, 100>>();
  Text c{text};
  const contour::CsvContourResult too_long = contour::read_csv_contour(c, *small);
  CHECK(too_long.status == Status(StatusCode::capacity_exceeded, 100));
  CHECK(too_long.samples == 301);
}

TEST_CASE("compact_velocity_prediction: exact for a quadratic, the orders of its stencils") {
  // Position codes c_j = a + b j + q j^2 per axis: every stencil is exact for them, so
  // the prediction is 2 (b + 2 q i), twice the derivative in codes a sample; for a cubic
  // (c_j = j^3) the central difference errs by +2 (the h^2 r^(3) / 6 term, in these
  // units) and the one-sided ones by -4 (h^2 r^(3) / 3).
  for (const std::int32_t m : {3, 7, 16}) {
    CAPTURE(m);
    unsigned char codes[16 * 6] = {};
    for (std::int32_t j = 0; j < m; ++j) {
      const std::int16_t c[3] = {static_cast<std::int16_t>(5 + 3 * j + j * j), static_cast<std::int16_t>(-7 - 2 * j * j),
                                 static_cast<std::int16_t>(j * j * j)};
      std::memcpy(codes + 6 * j, c, sizeof c);
    }
    for (std::int32_t i = 0; i < m; ++i) {
      CAPTURE(i);
      CHECK(contour::compact_velocity_prediction(codes, m, i, 0) == 2 * (3 + 2 * i));
      CHECK(contour::compact_velocity_prediction(codes, m, i, 1) == 2 * (-4 * i));
      const bool end = i == 0 || i == m - 1;
      CHECK(contour::compact_velocity_prediction(codes, m, i, 2) == 2 * 3 * i * i + (end ? -4 : 2));
    }
  }
  // Two samples: the chord; one: nothing to predict from.
  unsigned char two[12] = {};
  const std::int16_t c2[6] = {10, 0, 0, 13, 0, 0};
  std::memcpy(two, c2, sizeof c2);
  CHECK(contour::compact_velocity_prediction(two, 2, 0, 0) == 6);
  CHECK(contour::compact_velocity_prediction(two, 2, 1, 0) == 6);
  CHECK(contour::compact_velocity_prediction(two, 1, 0, 0) == 0);
}

TEST_CASE_TEMPLATE("CompactReference: rotation codes only in blocks that turn, and a code pool that is too small",
                   S, float, double) {
  // 80 samples at 100 Hz along x; the orientation turns about z in samples [20, 44) and
  // is constant elsewhere: blocks 1 and 2 (samples 16..47) turn, blocks 0, 3 and 4 do not.
  const auto angle = [](std::int32_t k) { return 0.01 * std::min(std::max(k - 20, 0), 24); };
  const auto orientation = [&](std::int32_t k) {
    return Quat<S>(S(std::cos(0.5 * angle(k))), S(0), S(0), S(std::sin(0.5 * angle(k))));
  };
  const auto position = [](std::int32_t k) { return Vec3d(0.4 + 0.001 * k, 0.1, 0.3); };
  const std::int32_t n = 80, expected = contour::compact_reference_code_bytes(n, 32);
  CHECK(expected == 9 * 80 + 6 * 32);
  auto ref = std::make_unique<CompactReference<S, 80>>();
  REQUIRE(ref->reset(S(0), S(0.01)).ok());
  contour::CompactCodeCount<S> count;
  for (std::int32_t k = 0; k < n; ++k) {
    REQUIRE(ref->push_back(position(k), Vec3<S>(S(0.1), S(0), S(0)), orientation(k)).ok());
    count.add(orientation(k));
  }
  REQUIRE(ref->finalize().ok());
  CHECK(ref->code_bytes() == expected);
  CHECK(count.bytes() == expected);
  CHECK(count.rotating_samples() == 32);
  const double eps = double(std::numeric_limits<S>::epsilon());
  for (std::int32_t k = 0; k < n; ++k) {
    CAPTURE(k);
    const bool turns = k >= 16 && k < 48;
    CHECK((ref->code_block(k / block).rotation_lsb > S(0)) == turns);
    // Within the codes' bound where they turn (2 sqrt(3) lsb, as compare()), else the
    // constant orientation as it was given (to its normalization's rounding).
    const double err = double(ref->sample_orientation(k).angularDistance(orientation(k)));
    CHECK(err <= (turns ? 2 * std::sqrt(3.0) * double(ref->code_block(k / block).rotation_lsb) : 0.0) + 8 * eps);
    CHECK(std::abs(double(ref->sample_velocity(k).x()) - 0.1) <=
          0.5 * double(ref->code_block(k / block).velocity_lsb) + 4 * eps);
  }

  // A pool for the 80 samples with 16 turning (816 bytes): the contour's 32 turning
  // samples make 912; blocks 0 to 3 take 768, and block 4 (144) is refused at its 16th
  // sample (index = the pool's bytes), nothing appended.
  constexpr std::int32_t small_pool = contour::compact_reference_code_bytes(80, 16);
  auto small = std::make_unique<CompactReference<S, 80, small_pool>>();
  REQUIRE(small->reset(S(0), S(0.01)).ok());
  for (std::int32_t k = 0; k < 79; ++k) REQUIRE(small->push_back(position(k), Vec3<S>::Zero(), orientation(k)).ok());
  CHECK(small->code_bytes() == contour::compact_reference_code_bytes(64, 32));
  CHECK(small->push_back(position(79), Vec3<S>::Zero(), orientation(79)) ==
        Status(StatusCode::capacity_exceeded, small_pool));
  CHECK(small->size() == 79);
  CHECK(small->code_bytes() == contour::compact_reference_code_bytes(64, 32));
  // The short last block at finalize(): 56 samples turning throughout; blocks 0 to 2
  // take 720 of the 816 bytes, the short block 3 (8 samples) needs 120.
  const auto turning_all = [](std::int32_t k) {
    return Quat<S>(S(std::cos(0.002 * k)), S(0), S(0), S(std::sin(0.002 * k)));
  };
  REQUIRE(small->reset(S(0), S(0.01)).ok());
  for (std::int32_t k = 0; k < 56; ++k) REQUIRE(small->push_back(position(k), Vec3<S>::Zero(), turning_all(k)).ok());
  CHECK(small->code_bytes() == contour::compact_reference_code_bytes(48, 48));
  CHECK(small->code_bytes() + contour::compact_reference_code_bytes(8, 8) > small_pool);
  CHECK(small->finalize() == Status(StatusCode::capacity_exceeded, small_pool));
  CHECK_FALSE(small->finalized());
  // Constant orientation: all 80 fit.
  REQUIRE(small->reset(S(0), S(0.01)).ok());
  for (std::int32_t k = 0; k < 80; ++k) REQUIRE(small->push_back(position(k), Vec3<S>::Zero(), orientation(0)).ok());
  REQUIRE(small->finalize().ok());
  CHECK(small->code_bytes() == contour::compact_reference_code_bytes(80, 0));
}

TEST_CASE("read_csv_contour: a contour whose codes a CompactReference's pool cannot hold is refused before storing") {
  // 100 samples at 1 kHz, turning throughout: 1,500 bytes of codes against a pool of
  // 9 x 100 + 6 x 40 = 1,140; 240 bytes a block of 16 turning samples: the blocks up
  // to b = 3 fit (960), b = 4 does not (1,200), and its first row is data row 64, line 66.
  std::string text = "t,x,y,z,qw,qx,qy,qz\n";
  char line[160];
  for (int k = 0; k < 100; ++k) {
    const double half = 0.5 * 0.002 * k;
    std::snprintf(line, sizeof line, "%.6f,%.9f,0.1,0.3,%.12f,0,0,%.12f\n", 0.001 * k, 0.4 + 0.0001 * k,
                  std::cos(half), std::sin(half));
    text += line;
  }
  constexpr std::int32_t pool = contour::compact_reference_code_bytes(100, 40);
  auto ref = std::make_unique<CompactReference<float, 100, pool>>();
  // What it held before stays: a reference of 20 samples.
  REQUIRE(ref->reset(0.0f, 0.01f).ok());
  for (std::int32_t k = 0; k < 20; ++k) {
    REQUIRE(ref->push_back(Vec3d(0.4, 0.001 * k, 0.3), Vec3<float>::Zero(), Quat<float>::Identity()).ok());
  }
  REQUIRE(ref->finalize().ok());
  Text a{text};
  const contour::CsvContourResult r = contour::read_csv_contour(a, *ref);
  CHECK(r.status == Status(StatusCode::capacity_exceeded, pool));
  CHECK(r.problem == contour::CsvProblem::too_many_codes);
  CHECK(r.line == 66);
  CHECK(r.count == pool);
  CHECK(r.value[0] == 1500.0);
  CHECK(r.value[1] == 100.0);
  CHECK(r.samples == 100);
  CHECK(ref->size() == 20);
  CHECK(ref->finalized());
  // With the pool of every sample turning it is read, to the bytes counted.
  auto big = std::make_unique<CompactReference<float, 100>>();
  Text b{text};
  REQUIRE(contour::read_csv_contour(b, *big).ok());
  CHECK(big->code_bytes() == 1500);
}
