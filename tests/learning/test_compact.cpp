// The compact work buffer (lib/include/contour/compact_log.hpp, learning.hpp): 16-bit
// codes for the pass log, the learning error and the correction, in float and double.
//
// What is checked, and against what:
//  * encode16 / decode16: round trip within half an lsb over seeded random values, exact
//    at multiples of a power-of-two lsb, refusal beyond code_limit and of NaN/inf with
//    the output untouched.
//  * One update from a compact log against the dense update of the same (decoded) log:
//    the two differ only by the roundings of the work buffer. For C2, which is linear,
//    the bound per joint is (l1 + l1 + 1) h/2 + c/2: the error's rounding passes the
//    zero-phase Q (l1 = the sum of |impulse response|, measured here with the library's
//    filter and checked <= 1.2), the forward pass's stored output the backward pass
//    (bounded by the same l1), the final store adds h/2, and the correction's own
//    rounding c/2 (h, c the lsb of CompactScales). For C4 and C3 the same error bound,
//    per component, moves the IK target, and the correction's rounding (c/2 on each of
//    six joints) moves the TCP by at most 6 x 0.75 m (the Racer3's longest lever, tool
//    included) x c/2 and its orientation by 6 x c/2; each IK meets its target to its
//    tolerance (2 um / 4 urad in float, 1e-11 in double), counted twice.
//  * (Whole experiments with the compact log against the dense one: tests/sim.)
//  * Codes out of range refuse the update with out_of_range naming the sample, S kept
//    bit for bit; malformed compact logs and scales are refused before anything runs.
#include <contour/compact_log.hpp>
#include <contour/learning.hpp>
#include <contour/q_filter.hpp>

#include "learning_cases.hpp"
#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

namespace {


// The servo's log lsb for the Racer3 set: 0.1 rad following-error limit / code_limit.
template <typename S>
V6<S> racer3_log_lsb() {
  return V6<S>::Constant(S(0.1) / S(code_limit));
}

// Codes of log - base, as the compact servo writes them; `decoded` gets base + code lsb.
template <typename S>
Codes encode_log(const std::vector<V6<S>>& log, Span<const V6<S>> base, const V6<S>& lsb, std::vector<V6<S>>& decoded) {
  Codes codes(log.size());
  decoded.resize(log.size());
  const V6<S> inv = lsb.cwiseInverse();
  for (std::size_t k = 0; k < log.size(); ++k) {
    const std::int32_t i = static_cast<std::int32_t>(k);
    const bool stored = encode16<S, 6>(V6<S>(log[k] - base[i]), inv, codes[k]);
    REQUIRE_MESSAGE(stored, "log sample ", k, " out of code range");
    decoded[k] = base[i] + decode16<S, 6>(codes[k], lsb);
  }
  return codes;
}

// l1 norm of the zero-phase Q's response to an impulse in the middle of n samples.
template <typename S>
double zero_phase_l1(double rate, std::int32_t n) {
  const Result<Biquad<S>> q = make_paper_q_filter<S>(static_cast<S>(rate));
  REQUIRE(q.ok());
  std::vector<Eigen::Matrix<S, 1, 1>> x(static_cast<std::size_t>(n), Eigen::Matrix<S, 1, 1>::Zero());
  x[static_cast<std::size_t>(n / 2)](0) = S(1);
  ZeroPhaseScratch<S, 1, 256> scratch;
  const Status filtered = zero_phase_filter<S, 1>(q.value(), Span<Eigen::Matrix<S, 1, 1>>(x.data(), n),
                                                  scratch.span(suggested_pad(q.value(), S(3), 256)));
  REQUIRE(filtered.ok());
  double l1 = 0;
  for (const auto& v : x) l1 += std::abs(double(v(0)));
  return l1;
}

// A smooth TCP displacement of a few tenths of a millimetre and a milliradian.
template <typename S>
void tcp_offset(double t, Vec3<S>& dp, Vec3<S>& dw) {
  dp = Vec3<S>(static_cast<S>(2e-4 * std::sin(2 * pi * 0.7 * t) + 1e-4), static_cast<S>(3e-4 * std::cos(2 * pi * 0.5 * t)),
               static_cast<S>(-1.5e-4 + 1e-4 * std::sin(2 * pi * 1.3 * t)));
  dw = Vec3<S>(static_cast<S>(8e-4 * std::cos(2 * pi * 0.4 * t)), static_cast<S>(-5e-4),
               static_cast<S>(6e-4 * std::sin(2 * pi * 0.9 * t)));
}

}  // namespace

TEST_CASE_TEMPLATE("encode16 / decode16: half an lsb, exact multiples, refusals", S, float, double) {
  test::Rng rng(0xC0DE16);
  const int n = test::cases(20000);
  MESSAGE("seed ", rng.seed_value(), ", ", n, " cases");
  for (int c = 0; c < n; ++c) {
    V6<S> lsb, value;
    for (int i = 0; i < 6; ++i) {
      lsb[i] = rng.log_uniform<S>(1e-9, 1e-3);
      value[i] = static_cast<S>(rng.uniform(-1.0, 1.0) * double(code_limit) * double(lsb[i]));
    }
    Code16<6> code{};
    const bool stored = encode16<S, 6>(value, lsb.cwiseInverse(), code);
    REQUIRE(stored);
    const V6<S> back = decode16<S, 6>(code, lsb);
    for (int i = 0; i < 6; ++i) {
      // Half an lsb, plus the roundings of value / lsb and code * lsb in S.
      const double tol = double(lsb[i]) * (0.5 + 4 * double(std::numeric_limits<S>::epsilon()) * code_limit);
      if (!(std::abs(double(back[i]) - double(value[i])) <= tol)) {
        FAIL_CHECK("case ", c, " element ", i, ": value ", double(value[i]), " lsb ", double(lsb[i]), " decoded ",
                   double(back[i]));
      }
    }
  }
  // Multiples of a power-of-two lsb are exact both ways.
  const V6<S> lsb = V6<S>::Constant(S(1) / S(1 << 20));
  V6<S> exact;
  exact << S(-32000), S(-1), S(0), S(1), S(12345), S(32000);
  Code16<6> code{};
  const bool stored = encode16<S, 6>(V6<S>(exact.cwiseProduct(lsb)), lsb.cwiseInverse(), code);
  REQUIRE(stored);
  for (int i = 0; i < 6; ++i) CHECK(code[static_cast<std::size_t>(i)] == static_cast<std::int16_t>(exact[i]));
  const V6<S> back = decode16<S, 6>(code, lsb);
  CHECK(back == V6<S>(exact.cwiseProduct(lsb)));
  // Refusals leave the output as it was.
  const Code16<6> before = code;
  for (const S bad : {S(32000.75), S(-32001), std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity()}) {
    V6<S> v = V6<S>::Zero();
    v[4] = bad * lsb[4];
    const bool refused = !encode16<S, 6>(v, lsb.cwiseInverse(), code);
    CHECK(refused);
    CHECK(code == before);
  }
}

TEST_CASE_TEMPLATE("C2 from a compact log: within the work buffer's rounding of the dense update", S, float, double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  auto dense = std::make_unique<JointIlc<S, capacity>>();
  auto compact = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(dense->reset(cspan(c->q_d)).ok());
  REQUIRE(compact->reset(cspan(c->q_d)).ok());
  // The joint-offset plant, q = S - delta(t): a few mrad, slow and fast components.
  std::vector<V6<S>> log(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) {
    const double t = double(c->ref.time(k));
    for (int i = 0; i < 6; ++i) {
      log[static_cast<std::size_t>(k)][i] =
          c->q_d[static_cast<std::size_t>(k)][i] -
          static_cast<S>(2e-3 * std::sin(2 * pi * (0.5 + 0.3 * i) * t + i) + 3e-4 * std::sin(2 * pi * 9 * t));
    }
  }
  std::vector<V6<S>> decoded;
  const V6<S> lsb = racer3_log_lsb<S>();
  Codes codes = encode_log(log, cspan(c->q_d), lsb, decoded);
  const LearningOptions<S> options{};
  const LearningReport<S> rd = dense->update(c->model, c->ref, cspan(c->q_d), mspan(decoded), options);
  const LearningReport<S> rc = compact->update(c->model, c->ref, cspan(c->q_d), pass_log(codes, lsb), options);
  REQUIRE_MESSAGE(rd.committed, std::string(rd.status.message()));
  REQUIRE_MESSAGE(rc.committed, std::string(rc.status.message()), " at ", rc.status.index());
  // The score is of the same logged joints.
  CHECK(std::abs(double(rc.position_rms) - double(rd.position_rms)) <= 1e-5 * double(rd.position_rms));

  const double l1 = zero_phase_l1<S>(500, n);
  MESSAGE("zero-phase Q at 500 Hz: l1 of the impulse response ", l1);
  CHECK(l1 >= 1.0);
  CHECK(l1 <= 1.2);
  const double h = double(options.compact.joint_error), cl = double(options.compact.correction);
  // Float: S + e rounds once to half an ulp of |S| <= 3.2 rad (1.2e-7) in each run.
  const double bound = (2 * 1.2 + 1) * h / 2 + cl / 2 + (is_double<S> ? 1e-12 : 5e-7);
  double worst = 0, moved = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    for (int i = 0; i < 6; ++i) {
      const double d = std::abs(double(compact->joint_reference(k)[i]) - double(dense->joint_reference(k)[i]));
      worst = std::max(worst, d);
      moved = std::max(moved, std::abs(double(dense->joint_reference(k)[i]) - double(c->q_d[static_cast<std::size_t>(k)][i])));
      if (d > bound) FAIL_CHECK("sample ", k, " joint ", i, ": compact - dense = ", d, " rad > ", bound);
    }
  }
  MESSAGE(precision<S>(), " C2: largest |S_compact - S_dense| ", worst * 1e6, " urad (bound ", bound * 1e6,
          " urad); the update moved S by up to ", moved * 1e3, " mrad");
  CHECK(moved > 1e-3);  // a real update
}

TEST_CASE_TEMPLATE("C4 and C3 from a compact log: TCP within the work buffer's rounding of the dense update", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  const LearningOptions<S> options{};
  const double tol_p = double(options.ik.position_tolerance), tol_o = double(options.ik.orientation_tolerance);
  const double k_filter = 2 * 1.2 + 1, c_half = double(options.compact.correction) / 2;
  // Six joints each moved by at most c/2: the TCP by at most 6 x 0.75 m x c/2 and its
  // orientation by 6 x c/2 (unit joint axes).
  const double bound_p = k_filter * std::sqrt(3.0) * double(options.compact.position) / 2 + 6 * 0.75 * c_half +
                         2 * tol_p + (is_double<S> ? 1e-12 : 1e-6);
  const double bound_o = k_filter * std::sqrt(3.0) * double(options.compact.orientation) / 2 + 6 * c_half +
                         2 * tol_o + (is_double<S> ? 1e-12 : 2e-6);
  for (const TaskErrorEstimate estimate : {TaskErrorEstimate::newton, TaskErrorEstimate::line}) {
    CAPTURE(int(estimate));
    auto dense = std::make_unique<TaskIlc<S, capacity>>(estimate);
    auto compact = std::make_unique<TaskIlc<S, capacity>>(estimate);
    REQUIRE(dense->reset(cspan(c->q_d)).ok());
    REQUIRE(compact->reset(cspan(c->q_d)).ok());
    std::vector<V6<S>> log, decoded;
    pose_offset_plant(*c, cspan(c->q_d), [](double t, Vec3<S>& dp, Vec3<S>& dw) { tcp_offset<S>(t, dp, dw); }, log);
    const V6<S> lsb = racer3_log_lsb<S>();
    Codes codes = encode_log(log, cspan(c->q_d), lsb, decoded);
    const LearningReport<S> rd = dense->update(c->model, c->ref, mspan(decoded), options);
    const LearningReport<S> rc = compact->update(c->model, c->ref, pass_log(codes, lsb), options);
    REQUIRE_MESSAGE(rd.committed, std::string(rd.status.message()));
    REQUIRE_MESSAGE(rc.committed, std::string(rc.status.message()), " at ", rc.status.index());
    double worst_p = 0, worst_o = 0;
    for (std::int32_t k = 0; k < n; ++k) {
      Pose<S> pd, pc;
      REQUIRE(dense->compensated_pose(c->model, k, pd).ok());
      REQUIRE(compact->compensated_pose(c->model, k, pc).ok());
      const double dp = double((pc.position - pd.position).norm());
      const double dw = double(so3_log(Mat3<S>(pc.rotation * pd.rotation.transpose())).norm());
      worst_p = std::max(worst_p, dp);
      worst_o = std::max(worst_o, dw);
      if (dp > bound_p || dw > bound_o) {
        FAIL_CHECK("sample ", k, ": |dp| ", dp, " m (bound ", bound_p, "), |dw| ", dw, " rad (bound ", bound_o, ")");
      }
    }
    MESSAGE(precision<S>(), (estimate == TaskErrorEstimate::newton ? " C4" : " C3"),
            ": largest TCP difference compact - dense ", worst_p * 1e6, " um (bound ", bound_p * 1e6, "), ",
            worst_o * 1e6, " urad (bound ", bound_o * 1e6, ")");
  }
}

TEST_CASE_TEMPLATE("Compact codes out of range refuse the update at their sample; S kept bit for bit", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  const V6<S> lsb = racer3_log_lsb<S>();
  std::vector<V6<S>> log, decoded;
  pose_offset_plant(*c, cspan(c->q_d), [](double t, Vec3<S>& dp, Vec3<S>& dw) { tcp_offset<S>(t, dp, dw); }, log);

  SUBCASE("the learning error beyond the position codes") {
    // 1e-9 m an lsb: +-32 um. The first sample whose Newton error has a component beyond
    // that, as the dense score sees it, is the one named.
    LearningOptions<S> options{};
    options.compact.position = S(1e-9);
    std::int32_t expected = -1;
    const auto find_first = [&](std::int32_t k, const Pose<S>&, const ContourError<S>& e) {
      if (expected < 0 && e.position.cwiseAbs().maxCoeff() * S(1e9) > S(code_limit)) expected = k;
    };
    auto dense = std::make_unique<TaskIlc<S, capacity>>();
    REQUIRE(dense->reset(cspan(c->q_d)).ok());
    Codes codes = encode_log(log, cspan(c->q_d), lsb, decoded);
    const LearningReport<S> rd = dense->update(c->model, c->ref, mspan(decoded), LearningOptions<S>{}, find_first);
    REQUIRE(rd.committed);
    REQUIRE(expected >= 0);
    auto compact = std::make_unique<TaskIlc<S, capacity>>();
    REQUIRE(compact->reset(cspan(c->q_d)).ok());
    const LearningReport<S> r = compact->update(c->model, c->ref, pass_log(codes, lsb), options);
    CHECK_FALSE(r.committed);
    CHECK(r.status.code() == StatusCode::out_of_range);
    CHECK(r.status.index() == expected);
    CHECK(bit_identical(c->q_d, compact->joint_reference()));
    // The pass was still scored whole (the same logged joints as the dense update).
    CHECK(std::abs(double(r.position_rms) - double(rd.position_rms)) <= 1e-5 * double(rd.position_rms));
    CHECK(compact->passes() == 1);
  }
  SUBCASE("a correction beyond the correction codes") {
    // 1e-9 rad an lsb: +-32 urad, below the corrections of a 0.3 mm offset.
    LearningOptions<S> options{};
    options.compact.correction = S(1e-9);
    auto compact = std::make_unique<TaskIlc<S, capacity>>();
    REQUIRE(compact->reset(cspan(c->q_d)).ok());
    Codes codes = encode_log(log, cspan(c->q_d), lsb, decoded);
    const LearningReport<S> r = compact->update(c->model, c->ref, pass_log(codes, lsb), options);
    CHECK_FALSE(r.committed);
    CHECK(r.status.code() == StatusCode::out_of_range);
    CHECK(r.status.index() >= 0);
    CHECK(r.status.index() < n);
    CHECK(bit_identical(c->q_d, compact->joint_reference()));
  }
  SUBCASE("C2's joint error beyond its codes") {
    LearningOptions<S> options{};
    options.compact.joint_error = S(1e-9);
    auto compact = std::make_unique<JointIlc<S, capacity>>();
    REQUIRE(compact->reset(cspan(c->q_d)).ok());
    Codes codes = encode_log(log, cspan(c->q_d), lsb, decoded);
    const LearningReport<S> r = compact->update(c->model, c->ref, cspan(c->q_d), pass_log(codes, lsb), options);
    CHECK_FALSE(r.committed);
    CHECK(r.status.code() == StatusCode::out_of_range);
    CHECK(bit_identical(c->q_d, compact->joint_reference()));
  }
}

TEST_CASE_TEMPLATE("Compact logs and scales that make no sense are refused before anything runs", S, float, double) {
  auto c = make_case<S>(2, 500);
  const V6<S> lsb = racer3_log_lsb<S>();
  std::vector<V6<S>> log, decoded;
  pose_offset_plant(*c, cspan(c->q_d), [](double t, Vec3<S>& dp, Vec3<S>& dw) { tcp_offset<S>(t, dp, dw); }, log);
  Codes codes = encode_log(log, cspan(c->q_d), lsb, decoded);
  auto ilc = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  const Codes original = codes;

  CompactPassLog<S, 6> no_codes = pass_log(codes, lsb);
  no_codes.codes = nullptr;
  LearningReport<S> r = ilc->update(c->model, c->ref, no_codes);
  CHECK(r.status.code() == StatusCode::invalid_argument);

  CompactPassLog<S, 6> zero_lsb = pass_log(codes, lsb);
  zero_lsb.lsb[4] = S(0);
  r = ilc->update(c->model, c->ref, zero_lsb);
  CHECK(r.status.code() == StatusCode::invalid_argument);
  CHECK(r.status.index() == 4);

  CompactPassLog<S, 6> short_log = pass_log(codes, lsb);
  short_log.size -= 1;
  r = ilc->update(c->model, c->ref, short_log);
  CHECK(r.status.code() == StatusCode::invalid_argument);

  LearningOptions<S> bad{};
  bad.compact.orientation = std::numeric_limits<S>::quiet_NaN();
  r = ilc->update(c->model, c->ref, pass_log(codes, lsb), bad);
  CHECK(r.status.code() == StatusCode::invalid_argument);

  // score_pass on a compact log: the tracked reference must match in size.
  const Result<PerformanceIndexes<S>> scored =
      score_pass(c->model, *std::make_unique<ChainData<S, 6>>(), c->ref, pass_log(codes, lsb),
                 Span<const V6<S>>(c->q_d.data(), c->ref.size() - 1));
  CHECK(scored.status().code() == StatusCode::invalid_argument);

  CHECK(ilc->passes() == 0);
  CHECK(bit_identical(c->q_d, ilc->joint_reference()));
  CHECK(codes == original);  // nothing was consumed
}
