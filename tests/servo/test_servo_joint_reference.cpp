// The joint reference grid (lib/include/contour/joint_reference.hpp): validation
// (non-finite samples, capacity, set), and the Catmull-Rom cubic Hermite interpolation
// at the tick against polynomials in time, with hand-derived expectations:
//  * motions of degree <= 2 are reproduced exactly at every tick (value, velocity and
//    acceleration), ends included: every tangent formula is exact for a quadratic;
//  * a cubic q = a3 t^3 + ... is met exactly at the samples, and between them the
//    interpolant deviates by Delta m0 H10(tau) + Delta m1 H11(tau), H10 = tau - 2tau^2 +
//    tau^3, H11 = tau^3 - tau^2, with the tangent errors (in rad per interval)
//    Delta m = +a3 dt^3 for a central difference and -2 a3 dt^3 for the one-sided end
//    formulas (Taylor expansion of the formulas in the header);
//  * random samples give a C1 curve: value and velocity continuous at every sample.
// Tolerances: values are O(1) rad; each evaluation is a few roundings of O(1) terms,
// so float is held to 64 eps and double to 64 eps (on the largest magnitude involved).
#include "contour/joint_reference.hpp"

#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

using contour::JointReference;
using contour::JointSetpoint;
using contour::JointVector;
using contour::Status;
using contour::StatusCode;

namespace {

constexpr int kDof = 6;
template <typename S> using Q = JointVector<S, kDof>;
template <typename S> constexpr S eps = std::numeric_limits<S>::epsilon();

// q(t) = c0 + c1 t + c2 t^2 + c3 t^3 per axis, evaluated in long double.
struct Poly {
  long double c0[kDof], c1[kDof], c2[kDof], c3[kDof];
  long double q(int i, long double t) const { return c0[i] + t * (c1[i] + t * (c2[i] + t * c3[i])); }
  long double qd(int i, long double t) const { return c1[i] + t * (2 * c2[i] + 3 * t * c3[i]); }
  long double qdd(int i, long double t) const { return 2 * c2[i] + 6 * t * c3[i]; }
};

Poly make_poly(bool cubic) {
  Poly p{};
  for (int i = 0; i < kDof; ++i) {
    p.c0[i] = -0.6L + 0.21L * i;
    p.c1[i] = 0.8L - 0.3L * i;
    p.c2[i] = -1.5L + 0.7L * i;
    p.c3[i] = cubic ? (2.0L - 0.9L * i) : 0.0L;
  }
  return p;
}

template <typename S, std::int32_t N>
void fill(JointReference<S, kDof, N>& ref, const Poly& p, int samples, std::int32_t tps, S tick) {
  REQUIRE(ref.reset(tps, tick).ok());
  const long double dt = static_cast<long double>(tps) * static_cast<long double>(tick);
  for (int k = 0; k < samples; ++k) {
    Q<S> q;
    for (int i = 0; i < kDof; ++i) q[i] = static_cast<S>(p.q(i, k * dt));
    REQUIRE(ref.push_back(q).ok());
  }
}

long double h10(long double t) { return t - 2 * t * t + t * t * t; }
long double h11(long double t) { return t * t * t - t * t; }

}  // namespace

TEST_CASE_TEMPLATE("joint reference: grid and validation", S, float, double) {
  JointReference<S, kDof, 8> ref;
  CHECK(ref.capacity() == 8);
  CHECK(ref.size() == 0);
  CHECK_FALSE(ref.ready());
  CHECK(ref.pass_ticks() == 0);

  CHECK(ref.reset(0, S(2e-4)) == Status(StatusCode::invalid_argument));
  CHECK(ref.reset(5, S(0)) == Status(StatusCode::invalid_argument));
  CHECK(ref.reset(5, S(-2e-4)) == Status(StatusCode::invalid_argument));
  CHECK(ref.reset(5, std::numeric_limits<S>::quiet_NaN()) == Status(StatusCode::invalid_argument));
  CHECK(ref.reset(5, std::numeric_limits<S>::infinity()) == Status(StatusCode::invalid_argument));
  REQUIRE(ref.reset(5, S(2e-4)).ok());
  CHECK(ref.ticks_per_sample() == 5);
  CHECK(static_cast<double>(ref.dt()) == doctest::Approx(1e-3).epsilon(1e-6));

  Q<S> q = Q<S>::Constant(S(0.25));
  REQUIRE(ref.push_back(q).ok());
  CHECK_FALSE(ref.ready());
  REQUIRE(ref.push_back(q).ok());
  REQUIRE(ref.push_back(q).ok());
  CHECK(ref.ready());
  CHECK(ref.pass_ticks() == 2 * 5 + 1);

  // A non-finite sample names the sample (not the axis); nothing is appended.
  Q<S> bad = q;
  bad[4] = std::numeric_limits<S>::quiet_NaN();
  CHECK(ref.push_back(bad) == Status(StatusCode::non_finite_input, 3));
  bad[4] = -std::numeric_limits<S>::infinity();
  CHECK(ref.push_back(bad) == Status(StatusCode::non_finite_input, 3));
  CHECK(ref.size() == 3);

  // A failed reset leaves the grid and the samples as they were.
  CHECK(ref.reset(-1, S(1)) == Status(StatusCode::invalid_argument));
  CHECK(ref.size() == 3);
  CHECK(ref.ticks_per_sample() == 5);

  // Capacity exceeded is an error with index = capacity, not a truncation.
  for (int k = 3; k < 8; ++k) REQUIRE(ref.push_back(q).ok());
  CHECK(ref.push_back(q) == Status(StatusCode::capacity_exceeded, 8));
  CHECK(ref.size() == 8);

  // set(k, q) overwrites one sample; out of range and non-finite are refused.
  Q<S> other = Q<S>::Constant(S(-0.5));
  CHECK(ref.set(-1, other) == Status(StatusCode::out_of_range, -1));
  CHECK(ref.set(8, other) == Status(StatusCode::out_of_range, 8));
  bad = other;
  bad[0] = std::numeric_limits<S>::quiet_NaN();
  CHECK(ref.set(6, bad) == Status(StatusCode::non_finite_input, 6));
  CHECK(ref.sample(6) == q);
  REQUIRE(ref.set(6, other).ok());
  CHECK(ref.sample(6) == other);
  CHECK(ref.sample(5) == q);
  CHECK(ref.samples().size() == 8);
  CHECK(ref.samples()[6] == other);

  // reset empties.
  REQUIRE(ref.reset(1, S(1e-3)).ok());
  CHECK(ref.size() == 0);
}

TEST_CASE_TEMPLATE("joint reference: a quadratic in time is reproduced at every tick", S, float, double) {
  // 1 kHz grid at 5 kHz ticks; 12 samples (11 segments): interior and both ends.
  constexpr std::int32_t tps = 5;
  const S tick = S(2e-4);
  JointReference<S, kDof, 16> ref;
  const Poly p = make_poly(false);
  fill(ref, p, 12, tps, tick);
  const long double T = static_cast<long double>(tick);
  // Rounding: q is O(1) (tol 64 eps); qd = dq/dtau / dt with dq/dtau = O(dt):
  // the cancellation in the tangent formulas leaves 64 eps / dt; qdd another / dt.
  const long double dt = tps * T;
  const long double tol_q = 64 * static_cast<long double>(eps<S>);
  const long double tol_qd = tol_q / dt;
  const long double tol_qdd = tol_q / (dt * dt);
  long double worst_q = 0, worst_qd = 0, worst_qdd = 0;
  for (std::int32_t n = 0; n < ref.pass_ticks(); ++n) {
    const JointSetpoint<S, kDof> sp = ref.at_tick(n);
    for (int i = 0; i < kDof; ++i) {
      worst_q = std::max(worst_q, std::abs(static_cast<long double>(sp.q[i]) - p.q(i, n * T)));
      worst_qd = std::max(worst_qd, std::abs(static_cast<long double>(sp.qd[i]) - p.qd(i, n * T)));
      worst_qdd = std::max(worst_qdd, std::abs(static_cast<long double>(sp.qdd[i]) - p.qdd(i, n * T)));
    }
  }
  MESSAGE("quadratic: worst |q| ", static_cast<double>(worst_q), " |qd| ", static_cast<double>(worst_qd),
          " |qdd| ", static_cast<double>(worst_qdd));
  CHECK(worst_q <= tol_q);
  CHECK(worst_qd <= tol_qd);
  CHECK(worst_qdd <= tol_qdd);
}

TEST_CASE_TEMPLATE("joint reference: a linear motion is exact in between, two samples a line", S, float, double) {
  const S tick = S(2e-4);
  const long double T = static_cast<long double>(tick);
  for (int samples : {2, 3, 7}) {
    JointReference<S, kDof, 8> ref;
    Poly p{};
    for (int i = 0; i < kDof; ++i) {
      p.c0[i] = 0.1L * i - 0.2L;
      p.c1[i] = 0.5L - 0.25L * i;  // rad/s
    }
    fill(ref, p, samples, 4, tick);
    CAPTURE(samples);
    for (std::int32_t n = 0; n < ref.pass_ticks(); ++n) {
      const JointSetpoint<S, kDof> sp = ref.at_tick(n);
      for (int i = 0; i < kDof; ++i) {
        CHECK(std::abs(static_cast<long double>(sp.q[i]) - p.q(i, n * T)) <= 16 * static_cast<long double>(eps<S>));
        CHECK(std::abs(static_cast<long double>(sp.qd[i]) - p.c1[i]) <=
              16 * static_cast<long double>(eps<S>) / (4 * T));
        CHECK(std::abs(static_cast<long double>(sp.qdd[i])) <= 64 * static_cast<long double>(eps<S>) / (16 * T * T));
      }
    }
  }
}

TEST_CASE_TEMPLATE("joint reference: a cubic is met at the samples, off by the derived O(dt^3) between",
                   S, float, double) {
  constexpr std::int32_t tps = 8;
  const S tick = S(2e-4);  // dt = 1.6 ms
  constexpr int samples = 9;
  JointReference<S, kDof, samples> ref;
  const Poly p = make_poly(true);
  fill(ref, p, samples, tps, tick);
  const long double T = static_cast<long double>(tick);
  const long double dt = tps * T;
  // At the sample ticks (tau = 0) q_d is the stored sample bit for bit; the last
  // sample is reached at tau = 1 of the last segment, to rounding.
  for (int k = 0; k < samples; ++k) {
    const JointSetpoint<S, kDof> sp = ref.at_tick(k * tps);
    if (k < samples - 1) {
      CHECK(sp.q == ref.sample(k));
    } else {
      CHECK((sp.q - ref.sample(k)).cwiseAbs().maxCoeff() <= S(16) * eps<S>);
    }
  }
  // Between samples: the hand-derived deviation. Its size is a3 dt^3 / 10 ~ 1e-9 rad,
  // below float resolution; double checks it to 1e-3 of itself (plus rounding).
  long double worst = 0, worst_expected = 0;
  for (std::int32_t n = 0; n < ref.pass_ticks(); ++n) {
    const std::int32_t k = std::min<std::int32_t>(n / tps, samples - 2);
    const long double tau = static_cast<long double>(n - k * tps) / tps;
    const JointSetpoint<S, kDof> sp = ref.at_tick(n);
    for (int i = 0; i < kDof; ++i) {
      const long double central = p.c3[i] * dt * dt * dt;      // Delta m of a central difference
      const long double one_sided = -2 * p.c3[i] * dt * dt * dt;  // Delta m at the ends
      const long double dm0 = k == 0 ? one_sided : central;
      const long double dm1 = k + 1 == samples - 1 ? one_sided : central;
      const long double expected = dm0 * h10(tau) + dm1 * h11(tau);
      const long double got = static_cast<long double>(sp.q[i]) - p.q(i, n * T);
      worst = std::max(worst, std::abs(got - expected));
      worst_expected = std::max(worst_expected, std::abs(expected));
    }
  }
  MESSAGE("cubic: largest interpolation deviation ", static_cast<double>(worst_expected),
          " rad, largest miss of the derived deviation ", static_cast<double>(worst), " rad");
  CHECK(worst_expected > 1e-10L);  // the check below is not vacuous
  CHECK(worst <= 32 * static_cast<long double>(eps<S>) + 1e-3L * worst_expected);
}

TEST_CASE_TEMPLATE("joint reference: Catmull-Rom tangents and C1 continuity on random samples", S, float, double) {
  constexpr std::int32_t tps = 5;
  const S tick = S(2e-4);
  constexpr int samples = 40;
  JointReference<S, kDof, samples> ref;
  REQUIRE(ref.reset(tps, tick).ok());
  contour::test::Rng rng(402);
  CONTOUR_RANDOM_INFO(rng, samples);
  for (int k = 0; k < samples; ++k) {
    Q<S> q;
    for (int i = 0; i < kDof; ++i) q[i] = rng.uniform<S>(-2.0, 2.0);
    REQUIRE(ref.push_back(q).ok());
  }
  const S dt = ref.dt();
  // Velocities at the samples, by hand: central differences inside, the one-sided
  // second-order formulas at the ends (rad/s).
  const auto& s = ref;
  for (int k = 0; k < samples; ++k) {
    Q<S> expected;
    if (k == 0) {
      expected = (S(4) * s.sample(1) - S(3) * s.sample(0) - s.sample(2)) / (S(2) * dt);
    } else if (k == samples - 1) {
      expected = (S(3) * s.sample(k) - S(4) * s.sample(k - 1) + s.sample(k - 2)) / (S(2) * dt);
    } else {
      expected = (s.sample(k + 1) - s.sample(k - 1)) / (S(2) * dt);
    }
    const JointSetpoint<S, kDof> sp = ref.at_tick(k * tps);
    CAPTURE(k);
    CHECK((sp.qd - expected).cwiseAbs().maxCoeff() <= S(64) * eps<S> / dt);
  }
  // C1: the end of segment k equals the start of segment k+1, in q and qd.
  for (int k = 0; k + 2 < samples; ++k) {
    JointSetpoint<S, kDof> end_k, start_next;
    ref.segment(k).evaluate(S(1), S(1) / dt, end_k);
    ref.segment(k + 1).evaluate(S(0), S(1) / dt, start_next);
    CAPTURE(k);
    CHECK((end_k.q - start_next.q).cwiseAbs().maxCoeff() <= S(64) * eps<S>);
    CHECK((end_k.qd - start_next.qd).cwiseAbs().maxCoeff() <= S(64) * eps<S> / dt);
  }
}

TEST_CASE_TEMPLATE("joint reference: one tick per sample", S, float, double) {
  // tps = 1: the grid is the tick; every tick is a sample.
  JointReference<S, 3, 4> ref;
  REQUIRE(ref.reset(1, S(1e-3)).ok());
  const JointVector<S, 3> a(S(0), S(1), S(2)), b(S(1), S(1), S(0)), c(S(3), S(1), S(-2));
  REQUIRE(ref.push_back(a).ok());
  REQUIRE(ref.push_back(b).ok());
  REQUIRE(ref.push_back(c).ok());
  CHECK(ref.pass_ticks() == 3);
  CHECK(ref.at_tick(0).q == a);
  CHECK(ref.at_tick(1).q == b);
  CHECK((ref.at_tick(2).q - c).cwiseAbs().maxCoeff() <= S(16) * eps<S>);
}

TEST_CASE_TEMPLATE("joint reference view: attach validates a foreign buffer and reads it in place", S, float, double) {
  using View = contour::JointReferenceView<S, kDof>;
  constexpr std::int32_t tps = 5;
  const S tick = S(2e-4);
  // Six samples of the quadratic of make_poly(false) on a 1 kHz grid.
  const Poly p = make_poly(false);
  Q<S> buffer[6];
  for (int k = 0; k < 6; ++k) {
    for (int i = 0; i < kDof; ++i) buffer[k][i] = static_cast<S>(p.q(i, k * 1e-3L));
  }
  const contour::Span<const Q<S>> samples(buffer);
  View view;
  CHECK(view.size() == 0);
  CHECK(view.capacity() == 0);
  CHECK_FALSE(view.ready());

  REQUIRE(view.attach(samples, tps, tick).ok());
  CHECK(view.ready());
  CHECK(view.size() == 6);
  CHECK(view.capacity() == 6);
  CHECK(view.ticks_per_sample() == tps);
  CHECK(view.tick_period() == tick);
  CHECK(view.pass_ticks() == 5 * tps + 1);
  CHECK(view.samples().data() == buffer);
  // The same setpoints as a JointReference holding the same samples, bit for bit, and
  // the quadratic itself (the interpolation reproduces degree 2 exactly) to roundoff.
  JointReference<S, kDof, 6> owned;
  REQUIRE(owned.reset(tps, tick).ok());
  for (const Q<S>& q : buffer) REQUIRE(owned.push_back(q).ok());
  S worst = S(0);
  for (std::int32_t n = 0; n < view.pass_ticks(); ++n) {
    const JointSetpoint<S, kDof> a = view.at_tick(n), b = owned.at_tick(n);
    CHECK(a.q == b.q);
    CHECK(a.qd == b.qd);
    CHECK(a.qdd == b.qdd);
    for (int i = 0; i < kDof; ++i) {
      worst = std::max(worst, std::abs(a.q[i] - static_cast<S>(p.q(i, n * 2e-4L))));
    }
  }
  CHECK(worst <= S(64) * eps<S>);
  // The buffer rewritten between passes: the view shows the new samples.
  buffer[2][3] = S(0.125);
  CHECK(view.sample(2)[3] == S(0.125));

  // Every refusal leaves the view empty (not ready), whatever it showed before.
  const auto refused = [&](contour::Span<const Q<S>> s, std::int32_t t, S period, const Status& expected) {
    REQUIRE(view.attach(samples, tps, tick).ok());
    CHECK(view.attach(s, t, period) == expected);
    CHECK_FALSE(view.ready());
    CHECK(view.size() == 0);
    CHECK(view.pass_ticks() == 0);
  };
  refused(samples, 0, tick, Status(StatusCode::invalid_argument));
  refused(samples, -3, tick, Status(StatusCode::invalid_argument));
  for (const S period : {S(0), S(-2e-4), std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity()}) {
    CAPTURE(period);
    refused(samples, tps, period, Status(StatusCode::invalid_argument));
  }
  refused(samples.first(1), tps, tick, Status(StatusCode::empty_input, 1));
  refused(contour::Span<const Q<S>>(), tps, tick, Status(StatusCode::empty_input, 0));
  Q<S> bad[6];
  for (int k = 0; k < 6; ++k) bad[k] = buffer[k];
  bad[4][5] = std::numeric_limits<S>::quiet_NaN();
  refused(contour::Span<const Q<S>>(bad), tps, tick, Status(StatusCode::non_finite_input, 4));
  bad[4][5] = S(0);
  bad[0][0] = -std::numeric_limits<S>::infinity();
  refused(contour::Span<const Q<S>>(bad), tps, tick, Status(StatusCode::non_finite_input, 0));
  // The first four of `bad` after sample 0 are fine: a shorter view of them is accepted.
  REQUIRE(view.attach(contour::Span<const Q<S>>(bad + 1, 4), tps, tick).ok());
  CHECK(view.size() == 4);

  // A JointReference reads its own buffer only.
  View& base = owned;
  CHECK(base.attach(samples, tps, tick) == Status(StatusCode::invalid_argument));
  CHECK(owned.size() == 6);
  CHECK(owned.samples().data() != buffer);
}

TEST_CASE("joint reference: a grid whose pass would overflow the tick count is refused") {
  // max_ticks_per_sample = 2^20 ticks a sample: 2^20 + 1 is refused. At 2^20 ticks a
  // sample a pass of k segments lasts k 2^20 + 1 ticks, an int32 while k <= 2047:
  // sample 2048 (segment 2048) is refused, by push_back and by attach alike.
  using S = double;
  constexpr std::int32_t big = contour::max_ticks_per_sample;
  CHECK(big == (1 << 20));
  auto ref = std::make_unique<JointReference<S, kDof, 2100>>();
  CHECK(ref->reset(big + 1, S(2e-4)) == Status(StatusCode::invalid_argument));
  REQUIRE(ref->reset(big, S(2e-4)).ok());
  for (std::int32_t k = 0; k <= 2047; ++k) REQUIRE(ref->push_back(Q<S>::Constant(S(0.1) * S(k % 7))).ok());
  CHECK(ref->pass_ticks() == 2047 * big + 1);
  CHECK(ref->push_back(Q<S>::Zero()) == Status(StatusCode::out_of_range, 2048));
  CHECK(ref->size() == 2048);
  std::vector<Q<S>> samples(2049, Q<S>::Zero());
  contour::JointReferenceView<S, kDof> view;
  CHECK(view.attach(contour::Span<const Q<S>>(samples.data(), 2049), big, S(2e-4)) ==
        Status(StatusCode::out_of_range, 2048));
  CHECK(view.size() == 0);
  CHECK(view.attach(contour::Span<const Q<S>>(samples.data(), 2048), big, S(2e-4)).ok());
  CHECK(view.pass_ticks() == 2047 * big + 1);
}

TEST_CASE("grid_ticks: a spacing is a whole number of ticks, 1 .. max_ticks_per_sample") {
  using contour::GridTicks;
  std::int32_t ticks = -7;
  CHECK(contour::grid_ticks(0.002 * 5000.0, ticks) == GridTicks::whole);
  CHECK(ticks == 10);
  CHECK(contour::grid_ticks(10.0009, ticks) == GridTicks::whole);  // within 1e-3 of a tick
  CHECK(ticks == 10);
  ticks = -7;
  CHECK(contour::grid_ticks(10.0011, ticks) == GridTicks::not_whole);
  CHECK(contour::grid_ticks(7.5, ticks) == GridTicks::not_whole);
  CHECK(contour::grid_ticks(0.4, ticks) == GridTicks::not_whole);  // rounds to 0 ticks
  CHECK(contour::grid_ticks(std::numeric_limits<double>::quiet_NaN(), ticks) == GridTicks::not_whole);
  CHECK(ticks == -7);  // untouched unless whole
  CHECK(contour::grid_ticks(double(contour::max_ticks_per_sample), ticks) == GridTicks::whole);
  CHECK(ticks == contour::max_ticks_per_sample);
  CHECK(contour::grid_ticks(double(contour::max_ticks_per_sample) + 1.0, ticks) == GridTicks::too_many);
  CHECK(contour::grid_ticks(std::numeric_limits<double>::infinity(), ticks) == GridTicks::too_many);
}
