// Contouring error estimation against independent ground truth.
//
// Ground truth: the analytic curves of eqs. (29) and (30) in their own parameter u,
// searched globally by brute force (a dense table of 40,000 points over the loop,
// then golden-section refinement of the best bracket until the bracket is below
// 1e-13 rad, i.e. < 1e-14 m along the curve). The closest point of a curve does not
// depend on its time law, so the references under test are sampled uniformly in u
// (u = w t) and extended by a quarter loop before and after, as a lead-in and
// lead-out would: the seam of the loop is then inside the reference.
//
// Tolerances: double 1e-9 m (the bound; the cubic Hermite interpolation of
// these grids deviates from the curves by < 1e-12 m, so this measures the search);
// float 1e-6 m (positions near 0.5 m carry ulp 6e-8 m; the reference stores them
// relative to its first sample and r - p is taken once per segment, so the estimate
// keeps ~1e-7 m).
#include <contour/contour_error.hpp>
#include <contour/paper_cases.hpp>
#include <support/random.hpp>

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using namespace contour;
using V3 = Eigen::Vector3d;
constexpr double pi = 3.14159265358979323846;

// Eq. (29), the Case 1 ellipse, and eq. (30), the Case 2 astroid, in their parameter u.
V3 ellipse(double u) { return V3(-std::sqrt(3.0) / 400 * std::sin(u) + 0.55, 0.1 * std::cos(u), std::sin(u) / 400 + 0.65); }
V3 ellipse_u(double u) { return V3(-std::sqrt(3.0) / 400 * std::cos(u), -0.1 * std::sin(u), std::cos(u) / 400); }
V3 astroid(double u) {
  const double c = std::cos(u), s = std::sin(u), s2 = std::sin(2 * u);
  return V3(0.05 * c * c * c + 0.5, 0.05 * s * s * s, 0.005 * s2 * s2 + 0.2);
}
V3 astroid_u(double u) {
  const double c = std::cos(u), s = std::sin(u);
  return V3(-0.15 * c * c * s, 0.15 * s * s * c, 0.02 * std::sin(2 * u) * std::cos(2 * u));
}

struct Curve {
  const char* name;
  V3 (*r)(double);
  V3 (*r_u)(double);
  double period_s;  // time of one loop of the reference under test
};

const Curve curves[] = {{"ellipse (eq. 29)", ellipse, ellipse_u, 2.67}, {"astroid (eq. 30)", astroid, astroid_u, 2.0}};

constexpr int loop_samples = 10001;    // samples over u in [0, 2 pi]
constexpr int extension = loop_samples / 4;  // lead-in and lead-out, a quarter loop each
constexpr int total_samples = loop_samples + 2 * extension;

template <typename S>
SampledReference<S, total_samples>& build_reference(const Curve& c) {
  static SampledReference<S, total_samples> ref;
  const double dt = c.period_s / (loop_samples - 1);
  const double w = 2 * pi / c.period_s;
  REQUIRE(ref.reset(S(0), S(dt)).ok());
  for (int k = -extension; k < loop_samples + extension; ++k) {
    const double u = 2 * pi * k / (loop_samples - 1);
    REQUIRE(ref.push_back(c.r(u), (w * c.r_u(u)).template cast<S>(), Quat<S>::Identity()).ok());
  }
  REQUIRE(ref.set_metric_range(extension, extension + loop_samples).ok());
  REQUIRE(ref.finalize().ok());
  return ref;
}

// Brute-force global closest point of the analytic curve to p.
struct Truth {
  double u;
  V3 eps;             // r(u*) - p
  double runner_up;   // distance of the next-closest local minimum elsewhere on the curve
};

class BruteForce {
 public:
  explicit BruteForce(const Curve& c) : curve_(c), table_(table_size) {
    for (int m = 0; m < table_size; ++m) table_[m] = c.r(2 * pi * m / table_size);
    for (int b = 0; b < block_count; ++b) {
      V3 centre = V3::Zero();
      for (int m = b * block_size; m < (b + 1) * block_size; ++m) centre += table_[m];
      centre /= block_size;
      double radius = 0;
      for (int m = b * block_size; m < (b + 1) * block_size; ++m) radius = std::max(radius, (table_[m] - centre).norm());
      blocks_[b] = Block{centre, radius};
    }
  }
  // Every local minimum of the table is refined; the closest wins, and the next
  // closest is kept to tell an ambiguous point (two branches equally near) apart.
  // Only the blocks of the table whose bounding sphere comes within `margin` of the
  // nearest point's upper bound are scanned: a block beyond holds no table entry
  // closer than best + margin, so neither the closest point nor a runner-up that could
  // make it ambiguous (within 2 tolerances, far below the margin) lies there. The
  // curve between table entries sags from their chords by ~1e-10 m, also far below it.
  Truth closest(const V3& p) const {
    constexpr double margin = 1e-3;
    double upper = 1e300;
    std::array<double, block_count> lower{};
    for (int b = 0; b < block_count; ++b) {
      const double to_centre = (blocks_[b].centre - p).norm();
      lower[b] = to_centre - blocks_[b].radius;
      upper = std::min(upper, to_centre + blocks_[b].radius);
    }
    Truth best{0, V3::Zero(), 1e300};
    double best_d = 1e300;
    std::array<double, block_size + 2> d2{};  // the block's entries and one neighbour each side
    for (int b = 0; b < block_count; ++b) {
      if (lower[b] > upper + margin) continue;
      const int first = b * block_size - 1;
      for (int i = 0; i < block_size + 2; ++i) d2[i] = (table_[(first + i + table_size) % table_size] - p).squaredNorm();
      for (int i = 1; i <= block_size; ++i) {
        if (!(d2[i] <= d2[i - 1] && d2[i] < d2[i + 1])) continue;
        const double u = refine(p, first + i);
        const V3 eps = curve_.r(u) - p;
        const double d = eps.norm();
        if (d < best_d) {
          best.runner_up = best_d;
          best_d = d;
          best.u = u;
          best.eps = eps;
        } else {
          best.runner_up = std::min(best.runner_up, d);
        }
      }
    }
    return best;
  }

 private:
  // Golden-section search of |r(u) - p| over the table bracket around entry m.
  double refine(const V3& p, int m) const {
    const double du = 2 * pi / table_size;
    double a = (m - 1) * du, b = (m + 1) * du;
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = (curve_.r(x1) - p).squaredNorm(), f2 = (curve_.r(x2) - p).squaredNorm();
    while (b - a > 1e-13) {
      if (f1 < f2) {
        b = x2; x2 = x1; f2 = f1; x1 = b - g * (b - a); f1 = (curve_.r(x1) - p).squaredNorm();
      } else {
        a = x1; x1 = x2; f1 = f2; x2 = a + g * (b - a); f2 = (curve_.r(x2) - p).squaredNorm();
      }
    }
    return 0.5 * (a + b);
  }

  struct Block {
    V3 centre;
    double radius;
  };
  static constexpr int table_size = 40000;
  static constexpr int block_size = 100;
  static constexpr int block_count = table_size / block_size;
  const Curve& curve_;
  std::vector<V3> table_;
  std::array<Block, block_count> blocks_{};
};

// Within 3 mm of an extreme point: the ellipse ends (u = 0, pi) and the astroid cusps.
bool near_extreme(const Curve& c, double u) {
  const int count = c.r == ellipse ? 2 : 4;
  for (int i = 0; i <= count; ++i) {
    if ((c.r(u) - c.r(2 * pi * i / count)).norm() < 3e-3) return true;
  }
  return false;
}

template <typename S>
constexpr double position_tolerance() {
  return std::is_same<S, double>::value ? 1e-9 : 1e-6;
}

}  // namespace

TEST_CASE_TEMPLATE("Newton CEE equals the brute-force global closest point, offsets up to 2 mm", S, double, float) {
  test::Rng rng(31);  // stream id of this test
  CONTOUR_RANDOM_INFO(rng, loop_samples);
  for (const Curve& c : curves) {
    INFO("curve " << std::string(c.name));
    auto& ref = build_reference<S>(c);
    const BruteForce truth(c);
    NewtonCeeOptions<S> options;
    // In u-uniform time the ellipse ends are slow: the other branch's closest points
    // lie up to ~0.4 s away, so this test widens the window (default 0.05 s).
    options.window = S(0.5);
    double worst = 0, worst_line = 0, worst_line_extreme = 0, sum_line2 = 0;
    int outcomes[6] = {0, 0, 0, 0, 0, 0};
    int extreme_count = 0, ambiguous_count = 0;
    for (int j = 0; j < loop_samples; ++j) {
      const double u = 2 * pi * j / (loop_samples - 1);
      const V3 offset = rng.unit_vector() * rng.uniform(0.0, 2e-3);
      // The truth is that of the point the estimator is given: p rounded to S. Near a
      // cusp the closest point can amplify a change of p by far more than 1, so the
      // rounding of the input is not the estimator's error.
      const V3 p = (c.r(u) + offset).template cast<S>().template cast<double>();
      const Truth t = truth.closest(p);
      ContourError<S> e, line;
      const int sample = j + extension;
      REQUIRE(newton_contour_error<S>(ref, sample, p.template cast<S>(), Mat3<S>::Identity(), options, e).ok());
      REQUIRE(line_contour_error<S>(ref, sample, p.template cast<S>(), Mat3<S>::Identity(), line).ok());
      // Where two local minima are equally near within the tolerance the closest
      // point is ill-posed and either is right: compare distances there, vectors elsewhere.
      const bool ambiguous = t.runner_up - t.eps.norm() < 2 * position_tolerance<S>();
      const double err = ambiguous ? std::abs(double(e.position.norm()) - t.eps.norm())
                                   : (e.position.template cast<double>() - t.eps).norm();
      const double err_line = (line.position.template cast<double>() - t.eps).norm();
      ++outcomes[static_cast<int>(e.outcome)];
      ambiguous_count += ambiguous ? 1 : 0;
      if (err > position_tolerance<S>()) {
        INFO("sample " << j << " u " << u << " p " << test::str(p) << " outcome " << name(e.outcome) << " |eps| "
                       << e.position.norm() << " truth |eps| " << t.eps.norm() << " truth u " << t.u << " err "
                       << err);
        CHECK(err <= position_tolerance<S>());
      }
      worst = std::max(worst, err);
      worst_line = std::max(worst_line, err_line);
      sum_line2 += err_line * err_line;
      if (near_extreme(c, u)) {
        ++extreme_count;
        worst_line_extreme = std::max(worst_line_extreme, err_line);
      }
    }
    MESSAGE(std::string(c.name) << " (" << std::string(sizeof(S) == 8 ? "double" : "float") << "): Newton CEE worst error " << worst
                   << " m over " << loop_samples << " samples; outcomes newton " << outcomes[0] << ", safeguarded "
                   << outcomes[1] << ", window edge " << outcomes[3] << "; " << ambiguous_count
                   << " samples equidistant from two branches. Line approximation: worst " << worst_line
                   << " m, rms " << std::sqrt(sum_line2 / loop_samples) << " m, worst within 3 mm of an extreme point "
                   << worst_line_extreme << " m (" << extreme_count << " samples)");
    CHECK(outcomes[static_cast<int>(CeeOutcome::window_edge)] == 0);
    CHECK(outcomes[static_cast<int>(CeeOutcome::reference_end)] == 0);
    // The paper's claim: the line approximation is much worse at the extreme points.
    CHECK(worst_line_extreme > 100 * worst);
  }
}

namespace {

// A straight reference along x at 0.1 m/s whose orientation turns about z at 0.5 rad/s,
// sampled at 1 kHz for 1 s: at time t, r_p = (0.4 + 0.1 t, 0, 0.3), R_o = Rz(0.5 t).
template <typename S>
SampledReference<S, 1001>& line_reference() {
  static SampledReference<S, 1001> ref;
  REQUIRE(ref.reset(S(0), S(1e-3)).ok());
  for (int k = 0; k <= 1000; ++k) {
    const double t = 1e-3 * k;
    const Quat<S> q(Eigen::AngleAxis<S>(S(0.5 * t), Vec3<S>::UnitZ()));
    REQUIRE(ref.push_back(V3(0.4 + 0.1 * t, 0.0, 0.3), Vec3<S>(S(0.1), S(0), S(0)), q).ok());
  }
  REQUIRE(ref.finalize().ok());
  return ref;
}

}  // namespace

TEST_CASE_TEMPLATE("synchronized orientation error uses the reference orientation at t*", S, double, float) {
  // Hand-built: the TCP lags the reference by 12.5 ms along the line and sits 0.4 mm off
  // it, so t* = t_j - 0.0125 exactly; its orientation is R_o(t*) turned by a known
  // 2 mrad about x. Then eps_p = (0, 0, -0.4 mm), the synchronized error rotation is
  // R_o(t*) Theta^T = Rx(-2 mrad) and its XYZ angles (-2 mrad, 0, 0). The tracking
  // error instead compares with R_o(t_j), 6.25 mrad further about z.
  auto& ref = line_reference<S>();
  const int j = 500;  // t_j = 0.5 s
  const double t_star = 0.5 - 0.0125;
  const Vec3<S> p(S(0.4 + 0.1 * t_star), S(0), S(0.3 + 4e-4));
  const Mat3<S> r_star = rotation_z(S(0.5 * t_star));
  const Mat3<S> theta = rotation_x(S(2e-3)) * r_star;
  ContourError<S> e, tracking;
  REQUIRE(newton_contour_error<S>(ref, j, p, theta, NewtonCeeOptions<S>{}, e).ok());
  REQUIRE(tracking_error<S>(ref, j, p, theta, tracking).ok());
  // double: roundoff of a 1 kHz line; float: positions of 0.45 m (ulp 3e-8) and
  // quaternions near 1 (ulp 6e-8), slerp through log/exp.
  const double tol_t = sizeof(S) == 8 ? 1e-12 : 2e-6;
  const double tol_p = sizeof(S) == 8 ? 1e-12 : 1e-7;
  const double tol_a = sizeof(S) == 8 ? 1e-12 : 2e-6;
  CHECK(std::abs(double(ref.time(e.t_star)) - t_star) <= tol_t);
  CHECK(std::abs(double(e.position.x())) <= tol_p);
  CHECK(std::abs(double(e.position.y())) <= tol_p);
  CHECK(std::abs(double(e.position.z()) + 4e-4) <= tol_p);
  CHECK(std::abs(double(e.angles.x()) + 2e-3) <= tol_a);
  CHECK(std::abs(double(e.angles.y())) <= tol_a);
  CHECK(std::abs(double(e.angles.z())) <= tol_a);
  CHECK((e.rotation - rotation_x(S(-2e-3))).cwiseAbs().maxCoeff() <= S(tol_a));
  // Tracking: eps = r_p(t_j) - p = (1.25 mm, 0, -0.4 mm); rotation Rz(6.25 mrad) Rx(-2 mrad).
  CHECK(std::abs(double(tracking.position.x()) - 1.25e-3) <= tol_p);
  CHECK((tracking.rotation - rotation_z(S(6.25e-3)) * rotation_x(S(-2e-3))).cwiseAbs().maxCoeff() <= S(tol_a));
}

TEST_CASE_TEMPLATE("line approximation: exact on a line, tangent from r_p'' at a cusp", S, double, float) {
  auto& ref = line_reference<S>();
  ContourError<S> e;
  // On a straight reference the normal part of the tracking error is the contouring error.
  const Vec3<S> p(S(0.45 + 3e-3), S(2e-4), S(0.3 - 1e-4));
  REQUIRE(line_contour_error<S>(ref, 500, p, Mat3<S>::Identity(), e).ok());
  const double tol = sizeof(S) == 8 ? 1e-12 : 1e-7;
  CHECK(std::abs(double(e.position.x())) <= tol);
  CHECK(std::abs(double(e.position.y()) + 2e-4) <= tol);
  CHECK(std::abs(double(e.position.z()) - 1e-4) <= tol);

  // A cusp: r_p(t) = (t^2, 0, 0) - its velocity vanishes at t = 0, where the limit
  // tangent is r_p'' = (2, 0, 0). A point at (0.001, 0.002, 0) then has line error
  // (0, -0.002, 0) at the cusp sample.
  static SampledReference<S, 21> cusp;
  REQUIRE(cusp.reset(S(-0.01), S(1e-3)).ok());
  for (int k = 0; k <= 20; ++k) {
    const double t = -0.01 + 1e-3 * k;
    REQUIRE(cusp.push_back(V3(t * t, 0.0, 0.0), Vec3<S>(S(2 * t), S(0), S(0)), Quat<S>::Identity()).ok());
  }
  REQUIRE(cusp.finalize().ok());
  REQUIRE(line_contour_error<S>(cusp, 10, Vec3<S>(S(1e-3), S(2e-3), S(0)), Mat3<S>::Identity(), e).ok());
  CHECK(std::abs(double(e.position.x())) <= tol);
  CHECK(std::abs(double(e.position.y()) + 2e-3) <= tol);
}

TEST_CASE_TEMPLATE("contouring error estimators reject bad input without writing", S, double, float) {
  auto& ref = line_reference<S>();
  ContourError<S> e;
  e.position = Vec3<S>(S(7), S(7), S(7));  // sentinel
  const Vec3<S> good(S(0.45), S(0), S(0.3));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const NewtonCeeOptions<S> options;
  CHECK(newton_contour_error<S>(ref, 5, Vec3<S>(nan, S(0), S(0)), Mat3<S>::Identity(), options, e) ==
        Status(StatusCode::non_finite_input, 5));
  CHECK(newton_contour_error<S>(ref, 6, Vec3<S>(S(0), inf, S(0)), Mat3<S>::Identity(), options, e) ==
        Status(StatusCode::non_finite_input, 6));
  Mat3<S> bad_rotation = Mat3<S>::Identity();
  bad_rotation(1, 2) = nan;
  CHECK(line_contour_error<S>(ref, 7, good, bad_rotation, e) == Status(StatusCode::non_finite_input, 7));
  CHECK(tracking_error<S>(ref, 1001, good, Mat3<S>::Identity(), e) == Status(StatusCode::out_of_range, 1001));
  CHECK(tracking_error<S>(ref, -1, good, Mat3<S>::Identity(), e) == Status(StatusCode::out_of_range, -1));
  NewtonCeeOptions<S> bad = options;
  bad.window = S(-1);
  CHECK(newton_contour_error<S>(ref, 5, good, Mat3<S>::Identity(), bad, e).code() == StatusCode::invalid_argument);
  bad = options;
  bad.tolerance = nan;
  CHECK(newton_contour_error<S>(ref, 5, good, Mat3<S>::Identity(), bad, e).code() == StatusCode::invalid_argument);
  // A Newton start off the reference: segments [0, segments()), tau in [0, 1].
  const GridPoint<S> off_reference[] = {{-1, S(0)}, {ref.segments(), S(0)}, {3, nan}, {3, S(-1e-3)}, {3, S(1.5)}, {3, inf}};
  for (const GridPoint<S>& guess : off_reference) {
    INFO("guess segment " << guess.segment << " tau " << guess.tau);
    CHECK(newton_contour_error<S>(ref, 5, good, Mat3<S>::Identity(), options, e, &guess) ==
          Status(StatusCode::invalid_argument, 5));
  }
  // A reference that was changed after finalize() must be finalized again.
  static SampledReference<S, 4> unfinished;
  REQUIRE(unfinished.reset(S(0), S(1)).ok());
  REQUIRE(unfinished.push_back(V3(0, 0, 0), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  REQUIRE(unfinished.push_back(V3(1, 0, 0), Vec3<S>::Zero(), Quat<S>::Identity()).ok());
  CHECK(newton_contour_error<S>(unfinished, 0, good, Mat3<S>::Identity(), options, e).code() ==
        StatusCode::invalid_argument);
  CHECK(e.position == Vec3<S>(S(7), S(7), S(7)));
}

TEST_CASE_TEMPLATE("performance indexes of Section IV-A", S, double, float) {
  // Three samples by hand: |eps_p| = 3e-4, 5e-4 (a 3-4-5 triangle) and 0, so
  // rms = sqrt((9 + 25) e-8 / 3) and max = 5e-4; the angles likewise per axis.
  IndexAccumulator<S> acc;
  ContourError<S> e;
  e.position = Vec3<S>(S(3e-4), S(0), S(0));
  e.angles = Vec3<S>(S(1e-3), S(-2e-3), S(0));
  acc.add(e);
  e.position = Vec3<S>(S(3e-4), S(4e-4), S(0));  // |.| = 5e-4
  e.angles = Vec3<S>(S(-1e-3), S(0), S(3e-3));
  acc.add(e);
  e.position = Vec3<S>::Zero();
  e.angles = Vec3<S>::Zero();
  acc.add(e);
  const PerformanceIndexes<S> r = acc.result();
  const double tol = sizeof(S) == 8 ? 1e-15 : 1e-9;
  CHECK(r.count == 3);
  CHECK(std::abs(double(r.eps_p_rms) - std::sqrt((9e-8 + 25e-8) / 3)) <= tol);
  CHECK(std::abs(double(r.eps_p_max) - 5e-4) <= tol);
  CHECK(std::abs(double(r.dphi_rms) - std::sqrt(2e-6 / 3)) <= tol);
  CHECK(std::abs(double(r.dtheta_rms) - std::sqrt(4e-6 / 3)) <= tol);
  CHECK(std::abs(double(r.dpsi_rms) - std::sqrt(9e-6 / 3)) <= tol);
  CHECK(IndexAccumulator<S>{}.result().count == 0);
}

TEST_CASE("CeeOutcome names, and a corrupted outcome byte") {
  CHECK(std::string(name(CeeOutcome::newton)) == "newton");
  CHECK(std::string(name(CeeOutcome::safeguarded)) == "safeguarded");
  CHECK(std::string(name(CeeOutcome::reference_end)) == "reference end");
  CHECK(std::string(name(CeeOutcome::window_edge)) == "window edge");
  CHECK(std::string(name(CeeOutcome::line)) == "line");
  CHECK(std::string(name(CeeOutcome::tracking)) == "tracking");
  // A value no enumerator has (defined for a uint8_t-based enum) is named, not UB.
  CHECK(std::string(name(static_cast<CeeOutcome>(0x5a))) == "unknown");
}

// The refusals the test above leaves out, each with its documented status and index,
// and `out` untouched (the sentinel) after every one of them.
TEST_CASE_TEMPLATE("contouring error estimators: every option and every estimator refuses alike", S, double, float) {
  auto& ref = line_reference<S>();
  ContourError<S> e;
  e.position = Vec3<S>(S(7), S(7), S(7));  // sentinel
  const Vec3<S> good(S(0.45), S(0), S(0.3));
  const Mat3<S> eye = Mat3<S>::Identity();
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  const NewtonCeeOptions<S> options;
  for (int which = 0; which < 13; ++which) {
    NewtonCeeOptions<S> bad = options;
    if (which == 7) bad.arc_min = S(-1e-3);
    if (which == 8) bad.arc_min = nan;
    if (which == 9) bad.arc_min = inf;
    if (which == 10) bad.arc_factor = S(-1);
    if (which == 11) bad.arc_factor = nan;
    if (which == 12) bad.arc_factor = inf;
    if (which == 0) bad.step_size = S(0);
    if (which == 1) bad.step_size = nan;
    if (which == 2) bad.tolerance = S(-1e-9);
    if (which == 3) bad.max_iterations = -1;
    if (which == 4) bad.window = inf;
    if (which == 5) bad.window = nan;
    if (which == 6) bad.window = S(0);
    CAPTURE(which);
    CHECK(newton_contour_error<S>(ref, 5, good, eye, bad, e) == Status(StatusCode::invalid_argument));
  }
  // max_iterations = 0 is allowed: the safeguard alone finds the closest point. On the
  // line x = 0.4 + 0.1 t the point 0.45 + 0.1 * 0.0125 lies at t* = 0.5125 s.
  {
    NewtonCeeOptions<S> no_newton = options;
    no_newton.max_iterations = 0;
    ContourError<S> z;
    const Vec3<S> p(S(0.45 + 0.1 * 0.0125), S(0), S(0.3 + 4e-4));
    REQUIRE(newton_contour_error<S>(ref, 500, p, eye, no_newton, z).ok());
    CHECK(z.iterations == 0);
    CHECK(z.outcome == CeeOutcome::safeguarded);
    const double t_star = (z.t_star.segment + static_cast<double>(z.t_star.tau)) * 1e-3;
    CHECK(t_star == doctest::Approx(0.5125).epsilon(std::is_same<S, float>::value ? 1e-5 : 1e-9));
    CHECK(static_cast<double>(z.position.z()) == doctest::Approx(-4e-4).epsilon(1e-3));
  }
  // Out of range samples, for each estimator (index = the sample).
  for (const std::int32_t k : {-1, 1001, std::numeric_limits<std::int32_t>::min()}) {
    CAPTURE(k);
    CHECK(newton_contour_error<S>(ref, k, good, eye, options, e) == Status(StatusCode::out_of_range, k));
    CHECK(line_contour_error<S>(ref, k, good, eye, e) == Status(StatusCode::out_of_range, k));
  }
  // Non-finite rotation for the Newton and tracking estimators.
  Mat3<S> bad_rotation = eye;
  bad_rotation(2, 0) = inf;
  CHECK(newton_contour_error<S>(ref, 9, good, bad_rotation, options, e) == Status(StatusCode::non_finite_input, 9));
  CHECK(tracking_error<S>(ref, 9, good, bad_rotation, e) == Status(StatusCode::non_finite_input, 9));
  CHECK(tracking_error<S>(ref, 9, Vec3<S>(S(0), S(0), nan), eye, e) == Status(StatusCode::non_finite_input, 9));
  // A finite point whose squared distance from the contour overflows: out_of_range,
  // for all three (|p| = 1e20 in float: 1e40 > FLT_MAX; 1e160 in double).
  const S huge = std::numeric_limits<S>::digits > 30 ? S(1e160) : S(1e20);
  const Vec3<S> far(huge, S(0), S(0));
  REQUIRE_FALSE(std::isfinite((far - ref.origin()).squaredNorm()));
  CHECK(newton_contour_error<S>(ref, 11, far, eye, options, e) == Status(StatusCode::out_of_range, 11));
  CHECK(line_contour_error<S>(ref, 11, far, eye, e) == Status(StatusCode::out_of_range, 11));
  CHECK(tracking_error<S>(ref, 11, far, eye, e) == Status(StatusCode::out_of_range, 11));
  // Finite rotations whose products overflow give a non-finite result: commit_result
  // refuses it (the check behind every estimator).
  const Mat3<S> giant = Mat3<S>::Constant(std::numeric_limits<S>::max());
  CHECK(tracking_error<S>(ref, 12, good, giant, e) == Status(StatusCode::out_of_range, 12));
  CHECK(line_contour_error<S>(ref, 12, good, giant, e) == Status(StatusCode::out_of_range, 12));
  for (int part = 0; part < 3; ++part) {
    ContourError<S> r;
    if (part == 0) r.position.y() = nan;
    if (part == 1) r.rotation(1, 1) = inf;
    if (part == 2) r.angles.z() = nan;
    CAPTURE(part);
    CHECK(commit_result<S>(r, 13, e) == Status(StatusCode::out_of_range, 13));
  }
  CHECK(e.position == Vec3<S>(S(7), S(7), S(7)));
  ContourError<S> fine;
  fine.position = Vec3<S>(S(1), S(2), S(3));
  REQUIRE(commit_result<S>(fine, 14, e).ok());
  CHECK(e.position == fine.position);
}

TEST_CASE_TEMPLATE("performance indexes of no samples are zero", S, double, float) {
  const IndexAccumulator<S> acc;
  const PerformanceIndexes<S> p = acc.result();
  CHECK(p.count == 0);
  CHECK(p.eps_p_rms == S(0));
  CHECK(p.eps_p_max == S(0));
  CHECK(p.dphi_rms == S(0));
  CHECK(p.dtheta_rms == S(0));
  CHECK(p.dpsi_rms == S(0));
}

TEST_CASE("a closest point exactly on a cusp knot is found") {
  // Case 2 at 1 kHz has its cusps on the knots k = 0, 500, 1000, 1500, 2000, where
  // r_p' = 0, so J_c' is 0 at the knot from both segments: rounded, it can be -0 at the
  // end of one segment and +0 at the start of the next, and neither segment then sees a
  // sign change inside it. The point below, 3.9 um from the cusp of k = 1000, is one
  // where that happens (found by a seeded search of 3e5 points within 1e-4 m of the
  // cusps: the scan without the knot check returned the window's start, 0.1 m away).
  // Ground truth: the analytic curve searched densely around u = pi.
  static SampledReference<double, 4001> ref;
  REQUIRE(paper::sample_reference(paper::Case2Astroid<double>{}, 1000.0, ref).ok());
  const V3 p = astroid(pi) + V3(-9.9414959087162913e-07, 6.3669975085626288e-07, 3.7289818232699723e-06);
  double truth = 1e9;
  for (int i = -100000; i <= 100000; ++i) truth = std::min(truth, (astroid(pi + 1e-7 * i) - p).norm());
  CHECK(truth == doctest::Approx(3.9114e-6).epsilon(1e-4));
  for (int k = 995; k <= 1005; ++k) {
    CAPTURE(k);
    ContourError<double> e;
    REQUIRE(newton_contour_error<double>(ref, k, p, Mat3<double>::Identity(), NewtonCeeOptions<double>{}, e).ok());
    CHECK(std::abs(e.position.norm() - truth) <= position_tolerance<double>());
    CHECK(std::abs(ref.time(e.t_star) - 1.0) < 1e-4);
  }
}

namespace {

// The closest point of the analytic curve r over u in [lo, hi] by a dense scan and
// golden-section refinement of every local minimum of the scan (independent of the
// reference, its grid and its blocks).
double restricted_closest(V3 (*r)(double), const V3& p, double lo, double hi) {
  constexpr int count = 20000;
  const double du = (hi - lo) / count;
  double best = (r(lo) - p).norm();
  best = std::min(best, (r(hi) - p).norm());
  double d_prev = best, d = (r(lo + du) - p).norm();
  for (int i = 1; i < count; ++i) {
    const double d_next = (r(lo + (i + 1) * du) - p).norm();
    if (d <= d_prev && d <= d_next) {
      double a = lo + (i - 1) * du, b = lo + (i + 1) * du;
      const double g = 0.5 * (std::sqrt(5.0) - 1);
      double x1 = b - g * (b - a), x2 = a + g * (b - a);
      double f1 = (r(x1) - p).norm(), f2 = (r(x2) - p).norm();
      while (b - a > 1e-13) {
        if (f1 < f2) {
          b = x2; x2 = x1; f2 = f1; x1 = b - g * (b - a); f1 = (r(x1) - p).norm();
        } else {
          a = x1; x1 = x2; f1 = f2; x2 = a + g * (b - a); f2 = (r(x2) - p).norm();
        }
      }
      best = std::min(best, (r(0.5 * (a + b)) - p).norm());
    }
    d_prev = d;
    d = d_next;
  }
  return best;
}

// A figure eight (Gerono's lemniscate) lifted out of its plane: it crosses itself at
// u = 0 and u = pi, where its two branches meet at 90 degrees.
V3 figure_eight(double u) {
  const double s = std::sin(u);
  return V3(0.5 + 0.05 * s, 0.05 * s * std::cos(u), 0.3 + 0.01 * s * s);
}
V3 figure_eight_u(double u) {
  const double s = std::sin(u), c = std::cos(u);
  return V3(0.05 * c, 0.05 * (c * c - s * s), 0.02 * s * c);
}

// The figure eight with u = pi t, period 2 s, sampled at 5 kHz over a quarter loop
// before and after one loop (15,001 samples).
template <typename S>
void sample_figure_eight(SampledReference<S, 15001>& ref) {
  constexpr double rate = 5000;
  REQUIRE(ref.reset(S(-0.5), S(1 / rate)).ok());
  for (int k = 0; k <= 15000; ++k) {
    const double u = pi * (-0.5 + k / rate);
    REQUIRE(ref.push_back(figure_eight(u), (pi * figure_eight_u(u)).template cast<S>(), Quat<S>::Identity()).ok());
  }
  REQUIRE(ref.finalize().ok());
}

struct LagStats {
  double worst = 0;
  int samples = 0, ambiguous = 0, beyond = 0, window_only_wrong = 0;
  double window_only_worst = 0;
};

}  // namespace

// A pass-0 arm lags its reference and cuts the corners: p(t_j) = r(t_j - lag) + offset.
// Where the lag is near or beyond the time window and the path turns back (the
// ellipse ends, the cusps), the nearest contour point lies beyond the window on the
// other branch; the arc-length extension must find it. Ground truth: the analytic
// curves searched by brute force over the whole loop (BruteForce above); the lead-in
// and lead-out of Case 1 retrace the loop, so its nearest point is the same. The
// window-only search (arc extension off) is run beside it to show what the extension
// changes.
TEST_CASE_TEMPLATE("the closest point beyond the time window: lags of 10-60 ms, offsets up to 2 mm", S, double, float) {
  test::Rng rng(47);  // stream id of this test
  constexpr int stride = 2;  // every other sample within 0.1 s of each extreme point
  CONTOUR_RANDOM_INFO(rng, stride);
  NewtonCeeOptions<S> window_only;
  window_only.arc_min = S(0);
  window_only.arc_factor = S(0);
  const auto run = [&](const char* label, const ReferenceView<S>& ref, auto position_at, const double* extremes,
                       int extreme_count, auto truth_of) {
    LagStats st;
    for (int e = 0; e < extreme_count; ++e) {
      for (int j = 0; j < ref.size(); j += stride) {
        const double t = double(ref.time(ref.at_sample(j)));
        if (std::abs(t - extremes[e]) > 0.1) continue;
        const double lag = rng.uniform(0.01, 0.06);
        const V3 offset = rng.unit_vector() * rng.uniform(0.0, 2e-3);
        const V3 p = (position_at(t - lag) + offset).template cast<S>().template cast<double>();
        double runner_up = 1e300;
        const double truth = truth_of(p, t, runner_up);
        ContourError<S> est, local, started;
        REQUIRE(newton_contour_error<S>(ref, j, p.template cast<S>(), Mat3<S>::Identity(), NewtonCeeOptions<S>{}, est).ok());
        REQUIRE(newton_contour_error<S>(ref, j, p.template cast<S>(), Mat3<S>::Identity(), window_only, local).ok());
        // The same search from another Newton start, anywhere within 0.06 s (inside the
        // window or just beyond it, where it is ignored): the same closest point.
        const GridPoint<S> guess{std::clamp(j + rng.integer(-300, 300), 0, ref.segments() - 1),
                                 S(rng.uniform(0.0, 1.0))};
        REQUIRE(newton_contour_error<S>(ref, j, p.template cast<S>(), Mat3<S>::Identity(), NewtonCeeOptions<S>{},
                                        started, &guess)
                    .ok());
        const double err_started = std::abs(double(started.position.norm()) - truth);
        if (err_started > position_tolerance<S>()) {
          INFO(std::string(label) << " sample " << j << " guess " << guess.segment << " + " << guess.tau << " |eps| "
                     << started.position.norm() << " truth " << truth << " outcome " << std::string(name(started.outcome)));
          CHECK(err_started <= position_tolerance<S>());
        }
        const double err = std::abs(double(est.position.norm()) - truth);
        const double err_local = std::abs(double(local.position.norm()) - truth);
        ++st.samples;
        st.beyond += est.outcome == CeeOutcome::beyond_window ? 1 : 0;
        st.ambiguous += runner_up - truth < 2 * position_tolerance<S>() ? 1 : 0;
        if (err_local > position_tolerance<S>()) ++st.window_only_wrong;
        st.window_only_worst = std::max(st.window_only_worst, err_local);
        if (err > position_tolerance<S>()) {
          INFO(std::string(label) << " sample " << j << " t " << t << " lag " << lag << " p " << test::str(p) << " outcome "
                     << std::string(name(est.outcome)) << " |eps| " << est.position.norm() << " truth " << truth << " t* "
                     << ref.time(est.t_star) << " window-only |eps| " << local.position.norm());
          CHECK(err <= position_tolerance<S>());
        }
        st.worst = std::max(st.worst, err);
      }
    }
    MESSAGE(std::string(label) << " (" << std::string(sizeof(S) == 8 ? "double" : "float") << "): worst error " << st.worst
                  << " m over " << st.samples << " samples, " << st.beyond << " found beyond the window, "
                  << st.ambiguous << " equidistant from two branches; the window alone is wrong on "
                  << st.window_only_wrong << " samples, by up to " << st.window_only_worst << " m");
    return st;
  };

  SUBCASE("Case 1 ellipse ends and Case 2 cusps, 5 kHz") {
    static SampledReference<S, 27000> ref1;
    const paper::Case1Ellipse<double> case1;
    REQUIRE(paper::sample_reference(paper::Case1Ellipse<S>{}, S(5000), ref1).ok());
    const BruteForce truth1(curves[0]);
    const double half = case1.perimeter() / case1.feed / 2;
    const double ends[] = {case1.loop_begin(), case1.loop_begin() + half, case1.loop_end()};
    const auto at1 = [&](double t) {
      PathPoint<double> pp;
      REQUIRE(case1.evaluate(t, pp).ok());
      return V3(pp.position);
    };
    const auto whole1 = [&](const V3& p, double, double& runner_up) {
      const Truth tr = truth1.closest(p);
      runner_up = tr.runner_up;
      return tr.eps.norm();
    };
    const LagStats s1 = run("Case 1, ellipse ends", ref1, at1, ends, 3, whole1);

    static SampledReference<S, 10001> ref2;
    REQUIRE(paper::sample_reference(paper::Case2Astroid<S>{}, S(5000), ref2).ok());
    const BruteForce truth2(curves[1]);
    // All five: the pass starts and ends at rest on the cusp u = 0, the seam of a
    // closed reference, where the nearest point of a sample near t = 2 lies on the
    // branch the pass began with (and the other way round).
    REQUIRE(ref2.closed());
    REQUIRE_FALSE(ref1.closed());
    const double cusps[] = {0.0, 0.5, 1.0, 1.5, 2.0};
    const auto at2 = [&](double t) { return astroid(pi * t); };
    const auto whole2 = [&](const V3& p, double, double& runner_up) {
      const Truth tr = truth2.closest(p);
      runner_up = tr.runner_up;
      return tr.eps.norm();
    };
    const LagStats s2 = run("Case 2, cusps", ref2, at2, cusps, 5, whole2);
    // The test is of the extension: without it these pass-0 points get the wrong branch.
    CHECK(s1.window_only_wrong > 0);
    CHECK(s2.window_only_wrong > 0);
    CHECK(s1.beyond > 0);
    CHECK(s2.beyond > 0);
  }

  SUBCASE("a self-crossing figure eight: the other branch at the crossing stays excluded") {
    static SampledReference<S, 15001> ref;
    sample_figure_eight(ref);
    // The crossings at u = 0, pi, 2 pi (t = 0, 1, 2) and the turning points between.
    const double extremes[] = {0.0, 0.5, 1.0, 1.5, 2.0};
    const auto at = [&](double t) { return figure_eight(pi * t); };
    int other_branch_nearer = 0;
    // The truth: the nearest point within a quarter loop of the sample (the branch the
    // motion is on), and, to count where the exclusion acts, the whole loop's.
    const auto local_truth = [&](const V3& p, double t, double& runner_up) {
      const double near = restricted_closest(figure_eight, p, pi * t - pi / 2, pi * t + pi / 2);
      const double whole = restricted_closest(figure_eight, p, pi * t - pi, pi * t + pi);
      if (whole < near - 1e-6) ++other_branch_nearer;
      runner_up = 1e300;
      return near;
    };
    run("figure eight", ref, at, extremes, 5, local_truth);
    CHECK(other_branch_nearer > 0);
  }
}

namespace {

struct CertificateStats {
  int samples = 0, identical = 0;
  double worst = 0;
};

// One pass over `ref` at the positions `p` (the TCP's, as forward kinematics gives
// them), estimated sample by sample twice: with the pass's WindowCertificate and
// without it. Every sample must give the search's own result (the contract of
// WindowCertificate): the same outcome and closest point, to `tol`.
template <typename S>
CertificateStats compare_certified_pass(const char* label, const ReferenceView<S>& ref, const std::vector<V3>& p,
                                        WindowCertificate<S>& certificate, double tol) {
  CertificateStats st;
  GridPoint<S> guess = ref.at_sample(0), guess_plain = guess;
  for (int j = 0; j < ref.size(); ++j) {
    ContourError<S> with, without;
    const Vec3<S> pj = p[std::size_t(j)].template cast<S>();
    REQUIRE(newton_contour_error<S>(ref, j, pj, Mat3<S>::Identity(), NewtonCeeOptions<S>{}, with, &guess, &certificate)
                .ok());
    REQUIRE(newton_contour_error<S>(ref, j, pj, Mat3<S>::Identity(), NewtonCeeOptions<S>{}, without, &guess_plain).ok());
    const double d = (with.position - without.position).template cast<double>().norm();
    const double dt = std::abs(double(with.t_star.segment - without.t_star.segment) +
                               double(with.t_star.tau) - double(without.t_star.tau));
    ++st.samples;
    st.worst = std::max(st.worst, d);
    if (d == 0 && dt == 0 && with.outcome == without.outcome) ++st.identical;
    if (d > tol || with.outcome != without.outcome) {
      INFO(std::string(label) << " sample " << j << " certified " << std::string(name(with.outcome)) << " t* "
                              << with.t_star.segment << " + " << with.t_star.tau << " |eps| " << with.position.norm()
                              << ", searched " << std::string(name(without.outcome)) << " t* "
                              << without.t_star.segment << " + " << without.t_star.tau << " |eps| "
                              << without.position.norm());
      CHECK(d <= tol);
      CHECK(with.outcome == without.outcome);
    }
    guess = next_guess(ref, with.t_star);
    guess_plain = next_guess(ref, without.t_star);
  }
  return st;
}

}  // namespace

// The window certificate a pass carries from sample to sample (WindowCertificate)
// replaces the window's search only where it proves the Newton point the window's
// closest point, so a pass gives, sample for sample, what the search gives without it.
// Passes of a pass-0-like arm: lags of 10-60 ms, smooth offsets of 0.1-2 mm, a seeded
// jitter of up to 50 um a sample (the certificate's proof must survive positions
// that do not move smoothly), and every 397th sample thrown 5 mm off (a certificate
// in force must then give way to the search). On the ellipse, the astroid (cusps, the
// seam of a closed reference) and the figure eight (a self-crossing).
TEST_CASE_TEMPLATE("a pass with a window certificate gives the search's own closest points", S, double, float) {
  test::Rng rng(53);  // stream id of this test
  CONTOUR_RANDOM_INFO(rng, 0);
  const double tol = std::is_same_v<S, double> ? 1e-12 : 1e-6;
  const auto run = [&](const char* label, const ReferenceView<S>& ref, auto position_at) {
    for (const double lag : {0.01, 0.03, 0.06}) {
      for (const double amplitude : {1e-4, 2e-3}) {
        const double jitter = rng.uniform(1e-6, 5e-5);
        std::vector<V3> p(std::size_t(ref.size()));
        for (int j = 0; j < ref.size(); ++j) {
          const double t = double(ref.time(ref.at_sample(j)));
          const V3 offset = amplitude * V3(std::sin(2.3 * t), std::cos(1.7 * t), 0.5 * std::sin(3.1 * t));
          p[std::size_t(j)] = position_at(t - lag) + offset + rng.unit_vector() * rng.uniform(0.0, jitter);
          if (j % 397 == 396) p[std::size_t(j)] += V3(5e-3, 0, 0);
        }
        WindowCertificate<S> certificate;
        const CertificateStats st = compare_certified_pass<S>(label, ref, p, certificate, tol);
        MESSAGE(std::string(label) << " (" << std::string(sizeof(S) == 8 ? "double" : "float") << "), lag " << lag
                                   << " s, offsets " << amplitude << " m: the certificate replaced the window's search on "
                                   << certificate.used << " of " << st.samples << " samples (" << certificate.built
                                   << " built); " << st.identical << " bit for bit the same, worst difference "
                                   << st.worst << " m");
        // The test is of the certificate: where the nearest point lies inside the window
        // (lags below its 50 ms) it must have been in force on most samples, and rebuilt
        // after giving way. At 60 ms the window's own closest point is mostly its edge,
        // where none is built, and the search runs.
        CHECK(st.identical == st.samples);
        CHECK(certificate.used < st.samples);
        if (lag < double(NewtonCeeOptions<S>{}.window)) {
          CHECK(certificate.used > st.samples / 2);
          CHECK(certificate.built > 1);
        }
      }
    }
  };
  // The references sampled from the curves in double, as the simulation and the
  // firmware's tables sample theirs (a curve evaluated in float puts a wiggle of its
  // rounding into the samples that defeats every convexity bound: the search and the
  // certificate alike).
  SUBCASE("Case 1 ellipse, Case 2 astroid at 5 kHz") {
    static SampledReference<S, 27000> ref1;
    const paper::Case1Ellipse<double> case1;
    REQUIRE(paper::sample_reference(case1, S(5000), ref1).ok());
    run("Case 1", ref1, [&](double t) {
      PathPoint<double> pp;
      REQUIRE(case1.evaluate(t, pp).ok());
      return V3(pp.position);
    });
    static SampledReference<S, 10001> ref2;
    REQUIRE(paper::sample_reference(paper::Case2Astroid<double>{}, S(5000), ref2).ok());
    REQUIRE(ref2.closed());
    run("Case 2", ref2, [&](double t) { return astroid(pi * t); });
  }
  SUBCASE("a self-crossing figure eight") {
    static SampledReference<S, 15001> ref;
    sample_figure_eight(ref);
    run("figure eight", ref, [&](double t) { return figure_eight(pi * t); });
  }
}

// The hard case for "the search's own result": a minimum on a knot of a block, where
// the search's ranges meet and J_c' is 0 to roundoff, so that the search may keep the
// copy of the minimum it brackets from across the knot (a last bit closer) rather than
// the Newton point. A circle of radius 0.1 m at 5 kHz; every sample's position on the
// normal through a knot that is a multiple of 16 (the blocks) or 256 (the
// super-blocks), 0.1 mm inside or outside or 1 mm outside, shifted along the tangent
// by a few ulp.
TEST_CASE_TEMPLATE("a window certificate on minima at the knots of its blocks", S, double, float) {
  constexpr int n = 20001;
  static SampledReference<S, n> ref;
  constexpr double radius = 0.1, speed = 0.1, rate = 5000;
  const V3 centre(0.5, 0.3, 0.2);
  const double w = speed / radius;
  REQUIRE(ref.reset(S(0), S(1 / rate)).ok());
  for (int k = 0; k < n; ++k) {
    const double t = k / rate;
    const V3 position = centre + radius * V3(std::cos(w * t), std::sin(w * t), 0);
    const V3 velocity = speed * V3(-std::sin(w * t), std::cos(w * t), 0);
    REQUIRE(ref.push_back(position, velocity.template cast<S>(), Quat<S>::Identity()).ok());
  }
  REQUIRE(ref.finalize().ok());
  const double shift = std::is_same_v<S, double> ? 1e-15 : 1e-9;
  for (const int knot_step : {16, 256}) {
    for (const double h : {1e-4, -1e-4, 1e-3}) {
      std::vector<V3> p(static_cast<std::size_t>(n));
      for (int j = 0; j < n; ++j) {
        const int knot = (j / knot_step) * knot_step;
        const V3 r = (ref.sample_position(knot)).template cast<double>();
        const V3 tangent = ref.sample_velocity(knot).template cast<double>().normalized();
        p[std::size_t(j)] = r + h * (r - centre).normalized() + shift * double((j * 7919) % 11 - 5) * tangent;
      }
      WindowCertificate<S> certificate;
      const CertificateStats st = compare_certified_pass<S>("circle", ref, p, certificate, 0.0);
      MESSAGE("circle (" << std::string(sizeof(S) == 8 ? "double" : "float") << "), minima on every " << knot_step
                         << "th knot, " << h << " m off: the certificate in force on " << certificate.used << " of "
                         << st.samples << " samples; " << st.identical << " bit for bit the same");
      CHECK(st.identical == st.samples);
      CHECK(certificate.used > st.samples / 2);
    }
  }
}

// A certificate proves a fact about the reference it was built on: on another
// reference, or once reset, it is not used, and the search runs.
TEST_CASE_TEMPLATE("a window certificate is not used on another reference", S, double, float) {
  static SampledReference<S, 27000> a;
  static SampledReference<S, 27000> b;
  REQUIRE(paper::sample_reference(paper::Case1Ellipse<double>{}, S(5000), a).ok());
  REQUIRE(paper::sample_reference(paper::Case1Ellipse<double>{}, S(5000), b).ok());
  // b: the same samples in another object. The certificate names a, so it is not used
  // on b, even where its proof would hold there too.
  const int j = a.size() / 3;
  const Vec3<S> p = a.sample_position(j) - a.origin() + Vec3<S>(S(0), S(2e-4), S(0));
  WindowCertificate<S> certificate;
  ContourError<S> e;
  GridPoint<S> guess = a.at_sample(j);
  REQUIRE(newton_contour_error<S>(a, j, p + a.origin(), Mat3<S>::Identity(), NewtonCeeOptions<S>{}, e, &guess, &certificate)
              .ok());
  REQUIRE(certificate.valid);
  REQUIRE(certificate.built == 1);
  // The next sample on a: the certificate holds.
  guess = next_guess(a, e.t_star);
  REQUIRE(newton_contour_error<S>(a, j + 1, p + a.origin(), Mat3<S>::Identity(), NewtonCeeOptions<S>{}, e, &guess,
                                  &certificate)
              .ok());
  CHECK(certificate.used == 1);
  // On b it is not used: the search runs (and builds b's own).
  ContourError<S> on_b, plain;
  GridPoint<S> guess_b = b.at_sample(j + 1), guess_plain = guess_b;
  REQUIRE(newton_contour_error<S>(b, j + 1, p + a.origin(), Mat3<S>::Identity(), NewtonCeeOptions<S>{}, on_b, &guess_b,
                                  &certificate)
              .ok());
  CHECK(certificate.used == 1);
  REQUIRE(newton_contour_error<S>(b, j + 1, p + a.origin(), Mat3<S>::Identity(), NewtonCeeOptions<S>{}, plain,
                                  &guess_plain)
              .ok());
  CHECK(on_b.position == plain.position);
  CHECK(certificate.reference == static_cast<const void*>(static_cast<const ReferenceView<S>*>(&b)));
  certificate.reset();
  CHECK_FALSE(certificate.valid);
  CHECK(certificate.used == 0);
}

TEST_CASE_TEMPLATE("a window certificate is not used on its reference rebuilt in place", S, double, float) {
  // A reference finalized again at the same address (a contour reloaded into the same
  // static buffer) is a new revision: a certificate of the old one is dropped there,
  // even where the pointer and the proof's own conditions would let it through.
  static SampledReference<S, 27000> ref;
  REQUIRE(paper::sample_reference(paper::Case1Ellipse<double>{}, S(5000), ref).ok());
  const std::uint32_t first_revision = ref.revision();
  CHECK(first_revision > 0u);
  const int j = ref.size() / 3;
  const Vec3<S> p = ref.sample_position(j) - ref.origin() + Vec3<S>(S(0), S(2e-4), S(0));
  const NewtonCeeOptions<S> options;
  WindowCertificate<S> certificate;
  ContourError<S> e;
  GridPoint<S> guess = ref.at_sample(j);
  REQUIRE(newton_contour_error<S>(ref, j, p + ref.origin(), Mat3<S>::Identity(), options, e, &guess, &certificate).ok());
  REQUIRE(certificate.valid);
  REQUIRE(certificate.built == 1);
  CHECK(certificate.revision == first_revision);
  const GridPoint<S> next = next_guess(ref, e.t_star);
  // The same sample on the same reference: used.
  WindowCertificate<S> kept = certificate;
  guess = next;
  REQUIRE(newton_contour_error<S>(ref, j + 1, p + ref.origin(), Mat3<S>::Identity(), options, e, &guess, &kept).ok());
  CHECK(kept.used == 1);
  // Rebuilt in place, here from the same contour, so that everything but the revision
  // would let the old certificate through: it is not used (it is rebuilt), and the
  // result is the search's own.
  REQUIRE(paper::sample_reference(paper::Case1Ellipse<double>{}, S(5000), ref).ok());
  CHECK(ref.revision() == first_revision + 1u);
  ContourError<S> certified, plain;
  GridPoint<S> guess_certified = next, guess_plain = next;
  REQUIRE(newton_contour_error<S>(ref, j + 1, p + ref.origin(), Mat3<S>::Identity(), options, certified,
                                  &guess_certified, &certificate)
              .ok());
  CHECK(certificate.used == 0);
  CHECK(certificate.built == 2);
  CHECK(certificate.revision == ref.revision());
  REQUIRE(newton_contour_error<S>(ref, j + 1, p + ref.origin(), Mat3<S>::Identity(), options, plain, &guess_plain).ok());
  CHECK(certified.position == plain.position);
  CHECK(certified.t_star.segment == plain.t_star.segment);
  CHECK(certified.t_star.tau == plain.t_star.tau);
}
