// The learning filter Q (lib/include/contour/q_filter.hpp) in float and double.
//
// Independent references:
//  * the coefficients of the textbook bilinear transform s = K (z - 1)/(z + 1),
//    K = wn / tan(wn T / 2), collected by hand from Q(s) and evaluated in long double;
//  * the continuous |Q(j w)|^2 = wn^4 / ((wn^2 - w^2)^2 + 4 zeta^2 wn^2 w^2), and the
//    exact discrete response |Q(j w')|^2 at the bilinear-warped w' = wn tan(wT/2) /
//    tan(wn T/2);
//  * the discretization error bound derived from tan x = x + x^3/3 + O(x^5):
//        w'/w - 1 = (T^2/12)(w^2 - wn^2) + O(T^4),
//    so | |Q_d|^2 - |Q(jw)|^2 | <= |d|Q|^2/dw| w (T^2/12)|w^2 - wn^2| to first order
//    (checked with a factor 1.25 for the O(T^4) rest, at wT/2 <= 0.4);
//  * the impulse response of forward-backward filtering, which is the autocorrelation
//    sum_i h[i] h[i + |k|] of the one-way impulse response h, computed here by the
//    direct-form recursion in long double;
//  * a one-way (causal) run of the same biquad written out in the test, which lags by
//    the DC delay 2 zeta / wn: the cross-correlation test must see its lag and not the
//    zero-phase filter's.
#include <contour/q_filter.hpp>

#include "support/random.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

namespace {

using namespace contour;
using W = long double;
constexpr double pi = 3.14159265358979323846;

template <typename S> constexpr bool is_double = std::is_same<S, double>::value;
template <typename S> using V1 = Eigen::Matrix<S, 1, 1>;
template <typename S> using V6 = Eigen::Matrix<S, 6, 1>;

template <typename S>
Biquad<S> paper_q(double rate) {
  const Result<Biquad<S>> q = make_q_filter<S>(S(15), S(0.7), static_cast<S>(rate));
  REQUIRE(q.ok());
  return q.value();
}

// |Q(j w)|^2 of the continuous prototype.
double q2_continuous(double w, double wn, double zeta) {
  const double a = wn * wn - w * w, b = 2 * zeta * wn * w;
  return wn * wn * wn * wn / (a * a + b * b);
}
double dq2_dw(double w, double wn, double zeta) {
  const double a = wn * wn - w * w, b = 2 * zeta * wn * w;
  const double den = a * a + b * b;
  const double dden = -4 * w * a + 8 * zeta * zeta * wn * wn * w;
  return -wn * wn * wn * wn * dden / (den * den);
}

template <typename S>
std::vector<V1<S>> sinusoid(int n, double rate, double f, double phase) {
  std::vector<V1<S>> x(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) x[static_cast<std::size_t>(k)](0) = static_cast<S>(std::sin(2 * pi * f * k / rate + phase));
  return x;
}

// Least-squares amplitude and phase of y ~ A sin(wt + phase0) + B cos(wt + phase0) over
// [lo, hi): returns gain sqrt(A^2 + B^2) and phase atan2(B, A) relative to the input.
struct Fit {
  double gain, phase;
};
template <typename S>
Fit fit_sinusoid(const std::vector<V1<S>>& y, int lo, int hi, double rate, double f, double phase0) {
  double ss = 0, sc = 0, cc = 0, ys = 0, yc = 0;
  for (int k = lo; k < hi; ++k) {
    const double a = 2 * pi * f * k / rate + phase0;
    const double s = std::sin(a), c = std::cos(a), v = static_cast<double>(y[static_cast<std::size_t>(k)](0));
    ss += s * s;
    sc += s * c;
    cc += c * c;
    ys += v * s;
    yc += v * c;
  }
  const double det = ss * cc - sc * sc;
  const double A = (ys * cc - yc * sc) / det, B = (yc * ss - ys * sc) / det;
  return Fit{std::sqrt(A * A + B * B), std::atan2(B, A)};
}

template <typename S, int C>
Status run(const Biquad<S>& q, std::vector<Eigen::Matrix<S, C, 1>>& x, int pad, QEdge edge = QEdge::reflect) {
  std::vector<Eigen::Matrix<S, C, 1>> scratch(static_cast<std::size_t>(pad));
  return zero_phase_filter<S, C>(q, Span<Eigen::Matrix<S, C, 1>>(x.data(), static_cast<std::int32_t>(x.size())),
                                 Span<Eigen::Matrix<S, C, 1>>(scratch.data(), pad), edge);
}

// The sample of N that index k of the even extension between samples repeats
// (x[-1-i] = x[i], x[N+i] = x[N-1-i]), for -N <= k < 2N.
int mirrored(int k, int n) { return k < 0 ? -1 - k : (k >= n ? 2 * n - 1 - k : k); }

// |Q_d(e^{jw})|^2 of the biquad b0 (1 + z^-1)^2 / (1 + a1 z^-1 + a2 z^-2) from its
// coefficients, in long double: what the zero-phase filter's symbol must be.
template <typename S>
double q2_discrete(const Biquad<S>& q, double w) {
  const W b0 = static_cast<W>(q.b0()), a2 = static_cast<W>(q.a2), a1 = static_cast<W>(q.d) - 1 - a2;
  const W c = std::cos(static_cast<W>(w)), s = std::sin(static_cast<W>(w));
  const W c2 = std::cos(2 * static_cast<W>(w)), s2 = std::sin(2 * static_cast<W>(w));
  // |1 + z^-1|^2 = 2 + 2 cos w;  |1 + a1 z^-1 + a2 z^-2|^2 from its real and imaginary parts.
  const W num = b0 * (2 + 2 * c);
  const W re = 1 + a1 * c + a2 * c2, im = -(a1 * s + a2 * s2);
  return static_cast<double>(num * num / (re * re + im * im));
}

}  // namespace

TEST_CASE_TEMPLATE("make_q_filter: the bilinear-with-prewarp coefficients of Q(s), and its errors", S, float, double) {
  // Relative tolerance of each coefficient: a few roundings of tan and of n (float 1.2e-7,
  // double 2.2e-16), times the conditioning of a1 = 2(W^2 - 1)/n near -2 (none) and of
  // the small b0 (none: it is a product and a quotient).
  const W tol = is_double<S> ? 1e-14L : 2e-6L;
  for (const double rate : {500.0, 1000.0, 5000.0, 100.0}) {
    CAPTURE(rate);
    const Biquad<S> q = paper_q<S>(rate);
    const W wn = 2 * 3.141592653589793238462643383279502884L * 15, T = 1 / static_cast<W>(rate), zeta = 0.7L;
    const W K = wn / std::tan(wn * T / 2);
    const W a0 = K * K + 2 * zeta * wn * K + wn * wn;
    const W b0 = wn * wn / a0, a1 = (2 * wn * wn - 2 * K * K) / a0, a2 = (K * K - 2 * zeta * wn * K + wn * wn) / a0;
    CHECK(std::abs(static_cast<W>(q.b0()) - b0) <= tol * b0);
    CHECK(std::abs(static_cast<W>(q.a2) - a2) <= tol * std::abs(a2) + (is_double<S> ? 1e-15L : 2e-7L));
    // a1() = d - 1 - a2 is formed from the stored pair: its error is that of a2 (absolute).
    CHECK(std::abs(static_cast<W>(q.a1()) - a1) <= (is_double<S> ? 2e-15L : 4e-7L));
    CHECK(std::abs(static_cast<W>(q.d) - (1 + a1 + a2)) <= tol * (1 + a1 + a2) + (is_double<S> ? 1e-18L : 1e-12L));
    // DC delay of one pass: zeta / tan(wn T / 2) samples, -> 2 zeta / wn seconds.
    const W tau = zeta / std::tan(wn * T / 2);
    CHECK(std::abs(static_cast<W>(q.dc_delay_samples()) - tau) <= tol * 100 * tau);
    MESSAGE(rate, " Hz: b0 ", static_cast<double>(b0), " a1 ", static_cast<double>(a1), " a2 ", static_cast<double>(a2),
            "; one-way DC delay ", static_cast<double>(tau), " samples (continuous 2 zeta/wn = ",
            static_cast<double>(2 * zeta / wn * static_cast<W>(rate)), "), time constant ", static_cast<double>(q.time_constant_samples()),
            " samples");
  }
  // Errors: invalid_argument with the index of the argument at fault.
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  CHECK(make_q_filter<S>(S(500), S(0.7), S(1000)).status() == Status(StatusCode::invalid_argument, 0));  // at Nyquist
  CHECK(make_q_filter<S>(S(600), S(0.7), S(1000)).status() == Status(StatusCode::invalid_argument, 0));  // above
  CHECK(make_q_filter<S>(S(0), S(0.7), S(1000)).status() == Status(StatusCode::invalid_argument, 0));
  CHECK(make_q_filter<S>(S(-1), S(0.7), S(1000)).status() == Status(StatusCode::invalid_argument, 0));
  CHECK(make_q_filter<S>(nan, S(0.7), S(1000)).status() == Status(StatusCode::invalid_argument, 0));
  CHECK(make_q_filter<S>(inf, S(0.7), S(1000)).status() == Status(StatusCode::invalid_argument, 0));
  CHECK(make_q_filter<S>(S(15), S(0), S(1000)).status() == Status(StatusCode::invalid_argument, 1));
  CHECK(make_q_filter<S>(S(15), nan, S(1000)).status() == Status(StatusCode::invalid_argument, 1));
  CHECK(make_q_filter<S>(S(15), S(0.7), S(0)).status() == Status(StatusCode::invalid_argument, 2));
  CHECK(make_q_filter<S>(S(15), S(0.7), inf).status() == Status(StatusCode::invalid_argument, 2));
  CHECK(make_q_filter<S>(S(15), S(0.7), S(-5)).status() == Status(StatusCode::invalid_argument, 2));
  CHECK(make_q_filter<S>(S(499), S(0.7), S(1000)).ok());  // just below Nyquist
}

TEST_CASE_TEMPLATE("Zero-phase Q: frequency response = |Q(jw)|^2 within the bilinear error, no phase", S, float, double) {
  // Measurement tolerance against the exact discrete |Q(jw')|^2: double 1e-10 (roundoff
  // of 10^4-10^5 recursion steps); float 1e-4 (the recursion's roundoff amplified by the
  // near-unity poles: ~eps x the noise gain of 1/A(z), a few hundred at 5 kHz).
  const double meas_tol = is_double<S> ? 1e-10 : 1e-4;
  // Phase: double 1e-9 rad; float 1e-3 rad (the same roundoff over the small gain of the
  // highest frequencies, ~0.01 at 150 Hz).
  const double phase_tol = is_double<S> ? 1e-9 : 1e-3;
  const double wn = 2 * pi * 15, zeta = 0.7;
  for (const double rate : {500.0, 1000.0, 5000.0}) {
    const Biquad<S> q = paper_q<S>(rate);
    const int pad = suggested_pad(q, S(3), 100000);
    const double T = 1 / rate;
    double worst_cont = 0, worst_bound_use = 0, worst_exact = 0, worst_phase = 0;
    for (const double f : {0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 100.0, 150.0}) {
      const double w = 2 * pi * f;
      if (w * T / 2 > 0.4) continue;  // the first-order bound needs tan x ~ x + x^3/3
      CAPTURE(rate);
      CAPTURE(f);
      // Four periods (at least 2 s) in the middle half, plus the pads.
      const int n = static_cast<int>(std::max(8.0 * rate / f, 4.0 * rate)) + 2 * pad;
      const double phase0 = 0.3;
      auto x = sinusoid<S>(n, rate, f, phase0);
      REQUIRE(run<S, 1>(q, x, pad).ok());
      const Fit fit = fit_sinusoid(x, n / 4, 3 * n / 4, rate, f, phase0);
      const double w_warped = wn * std::tan(w * T / 2) / std::tan(wn * T / 2);
      const double exact = q2_continuous(w_warped, wn, zeta);
      const double cont = q2_continuous(w, wn, zeta);
      const double bound = 1.25 * std::abs(dq2_dw(w, wn, zeta)) * w * (T * T / 12) * std::abs(w * w - wn * wn);
      CHECK(std::abs(fit.gain - exact) <= meas_tol);
      CHECK(std::abs(fit.gain - cont) <= bound + meas_tol);
      CHECK(std::abs(fit.phase) <= phase_tol);
      worst_exact = std::max(worst_exact, std::abs(fit.gain - exact));
      worst_cont = std::max(worst_cont, std::abs(fit.gain - cont));
      worst_bound_use = std::max(worst_bound_use, std::abs(fit.gain - cont) / (bound + meas_tol));
      worst_phase = std::max(worst_phase, std::abs(fit.phase));
    }
    MESSAGE(std::string(is_double<S> ? "double " : "float "), rate, " Hz: max | |H|^2 - |Q(jw')|^2 | = ", worst_exact,
            ", max | |H|^2 - |Q(jw)|^2 | = ", worst_cont, " (at most ", worst_bound_use,
            " of the derived bound), max |phase| = ", worst_phase, " rad");
  }
}

TEST_CASE_TEMPLATE("Zero-phase Q: no lag (cross-correlation peak at 0), where one pass lags by 2 zeta/wn", S, float, double) {
  const double rate = 1000;
  const Biquad<S> q = paper_q<S>(rate);
  const int pad = suggested_pad(q, S(3), 1000);
  test::Rng rng(501);
  const int n = 6000;
  // Broadband input: white noise. The cross-correlation of input and output is then the
  // filter's impulse response: symmetric about 0 for zero phase, peaked at the DC delay
  // (15 samples here) for one causal pass.
  std::vector<V1<S>> x(n), y;
  for (auto& v : x) v(0) = rng.uniform<S>(-1, 1);
  y = x;
  REQUIRE(run<S, 1>(q, y, pad).ok());
  // One causal pass, written out (direct form I with the same coefficients).
  std::vector<double> causal(n);
  {
    const double b0 = static_cast<double>(q.b0()), a1 = static_cast<double>(q.a1()), a2 = static_cast<double>(q.a2);
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (int k = 0; k < n; ++k) {
      const double xk = static_cast<double>(x[static_cast<std::size_t>(k)](0));
      const double yk = b0 * (xk + 2 * x1 + x2) - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = xk;
      y2 = y1;
      y1 = yk;
      causal[static_cast<std::size_t>(k)] = yk;
    }
  }
  const int max_lag = 60;
  auto xcorr = [&](auto&& out, int lag) {
    double sum = 0;
    for (int k = 1000; k < n - 1000; ++k) sum += static_cast<double>(x[static_cast<std::size_t>(k)](0)) * out(k + lag);
    return sum;
  };
  int peak_zp = 0, peak_causal = 0;
  double best_zp = -1e300, best_causal = -1e300;
  for (int lag = -max_lag; lag <= max_lag; ++lag) {
    const double zp = xcorr([&](int k) { return static_cast<double>(y[static_cast<std::size_t>(k)](0)); }, lag);
    const double ca = xcorr([&](int k) { return causal[static_cast<std::size_t>(k)]; }, lag);
    if (zp > best_zp) best_zp = zp, peak_zp = lag;
    if (ca > best_causal) best_causal = ca, peak_causal = lag;
  }
  MESSAGE("cross-correlation peak: zero-phase at lag ", peak_zp, ", one causal pass at lag ", peak_causal,
          " (DC delay ", static_cast<double>(q.dc_delay_samples()), " samples)");
  CHECK(peak_zp == 0);
  CHECK(peak_causal >= 10);  // the causal pass lags: the test can see a lag

  // A 10 Hz sinusoid: the lag maximising the correlation with the input is 0.
  auto s = sinusoid<S>(n, rate, 10, 0);
  auto sy = s;
  REQUIRE(run<S, 1>(q, sy, pad).ok());
  int peak = 99;
  double best = -1e300;
  for (int lag = -40; lag <= 40; ++lag) {  // less than half the 100-sample period
    double sum = 0;
    for (int k = 1000; k < n - 1000; ++k) {
      sum += static_cast<double>(s[static_cast<std::size_t>(k)](0)) * static_cast<double>(sy[static_cast<std::size_t>(k + lag)](0));
    }
    if (sum > best) best = sum, peak = lag;
  }
  CHECK(peak == 0);
}

TEST_CASE_TEMPLATE("Zero-phase Q: impulse response is the autocorrelation of h, symmetric, unit sum", S, float, double) {
  for (const double rate : {500.0, 1000.0, 5000.0}) {
    CAPTURE(rate);
    const Biquad<S> q = paper_q<S>(rate);
    const int pad = suggested_pad(q, S(3), 100000);
    const int n = static_cast<int>(2 * rate) + 1, m = n / 2;  // 2 s: the response has died out at the ends
    std::vector<V1<S>> x(static_cast<std::size_t>(n), V1<S>::Zero());
    x[static_cast<std::size_t>(m)](0) = S(1);
    REQUIRE(run<S, 1>(q, x, pad).ok());
    // h of one pass in long double from the same (rounded) coefficients.
    std::vector<W> h(static_cast<std::size_t>(n), 0);
    {
      const W b0 = static_cast<W>(q.b0()), a1 = static_cast<W>(q.d) - 1 - static_cast<W>(q.a2), a2 = static_cast<W>(q.a2);
      W y1 = 0, y2 = 0;
      for (int k = 0; k < n; ++k) {
        const W xk = k == 0 ? 1 : 0, x1 = k == 1 ? 1 : 0, x2 = k == 2 ? 1 : 0;
        const W yk = b0 * (xk + 2 * x1 + x2) - a1 * y1 - a2 * y2;
        y2 = y1;
        y1 = yk;
        h[static_cast<std::size_t>(k)] = yk;
      }
    }
    const double peak = static_cast<double>(x[static_cast<std::size_t>(m)](0));
    double worst_sym = 0, worst_auto = 0, sum = 0;
    for (int k = 0; k < n; ++k) sum += static_cast<double>(x[static_cast<std::size_t>(k)](0));
    for (int k = 0; k <= m; ++k) {
      const double right = static_cast<double>(x[static_cast<std::size_t>(m + k)](0));
      const double left = static_cast<double>(x[static_cast<std::size_t>(m - k)](0));
      worst_sym = std::max(worst_sym, std::abs(right - left));
      W ac = 0;
      for (int i = 0; i + k < n; ++i) ac += h[static_cast<std::size_t>(i)] * h[static_cast<std::size_t>(i + k)];
      worst_auto = std::max(worst_auto, std::abs(right - static_cast<double>(ac)));
    }
    MESSAGE(std::string(is_double<S> ? "double " : "float "), rate, " Hz: impulse peak ", peak, ", max asymmetry ", worst_sym,
            ", max |y - autocorrelation of h| ", worst_auto, ", sum - 1 = ", sum - 1);
    // Relative to the peak: double 1e-12, float 1e-5 (roundoff of the recursion).
    const double tol = (is_double<S> ? 1e-12 : 1e-5) * peak;
    CHECK(worst_sym <= tol);
    CHECK(worst_auto <= tol);
    CHECK(std::abs(sum - 1) <= (is_double<S> ? 1e-12 : 1e-5));
  }
}

TEST_CASE_TEMPLATE("Zero-phase Q: a constant stays constant (bit-exact) and a ramp stays a ramp at both ends", S, float,
                   double) {
  for (const double rate : {500.0, 1000.0, 5000.0}) {
    CAPTURE(rate);
    const Biquad<S> q = paper_q<S>(rate);
    for (const int pad : {1, 7, suggested_pad(q, S(3), 100000)}) {
      CAPTURE(pad);
      const int n = 3 * pad + 50;
      // Constants, one per channel (the DC-gain form passes them exactly).
      std::vector<V6<S>> c(static_cast<std::size_t>(n));
      V6<S> value;
      value << S(0.123456789), S(-2.5), S(0), S(1e-7), S(3.14159), S(-0.55);
      for (auto& v : c) v = value;
      REQUIRE(run<S, 6>(q, c, pad).ok());
      bool exact = true;
      for (const auto& v : c) exact = exact && (v.array() == value.array()).all();
      CHECK(exact);
      // Ramps x = a + b k, one per channel, spanning about 1.
      std::vector<V6<S>> r(static_cast<std::size_t>(n)), r0;
      V6<S> a, b;
      a << S(0.3), S(-0.7), S(0.55), S(0), S(1), S(-0.1);
      b << S(1), S(-1), S(0.5), S(2), S(-0.25), S(0.001);
      b /= static_cast<S>(n);
      for (int k = 0; k < n; ++k) r[static_cast<std::size_t>(k)] = a + static_cast<S>(k) * b;
      r0 = r;
      REQUIRE(run<S, 6>(q, r, pad).ok());
      double worst = 0, scale = 0;
      for (int k = 0; k < n; ++k) {
        worst = std::max(worst, static_cast<double>((r[static_cast<std::size_t>(k)] - r0[static_cast<std::size_t>(k)]).cwiseAbs().maxCoeff()));
        scale = std::max(scale, static_cast<double>(r0[static_cast<std::size_t>(k)].cwiseAbs().maxCoeff()));
      }
      // Relative to the ramp's magnitude: double 1e-12; float 2e-5 (the input ramp itself is
      // rounded to float, and the poles amplify roundoff, most at 5 kHz).
      CHECK(worst <= (is_double<S> ? 1e-12 : 2e-5) * scale);
      if (pad > 7) MESSAGE(std::string(is_double<S> ? "double " : "float "), rate, " Hz, pad ", pad, ": ramp max deviation ", worst / scale, " relative");
    }
  }
}

TEST_CASE_TEMPLATE("Zero-phase Q: linear, channels independent, end transient decays with the pad", S, float, double) {
  const double rate = 1000;
  const Biquad<S> q = paper_q<S>(rate);
  const int pad = suggested_pad(q, S(3), 1000);
  test::Rng rng(502);
  const int n = 3000;
  std::vector<V6<S>> x(n), y(n), z(n);
  for (int k = 0; k < n; ++k) {
    for (int c = 0; c < 6; ++c) {
      // smooth-ish signals plus noise, different per channel
      x[static_cast<std::size_t>(k)](c) = static_cast<S>(std::sin(0.01 * k * (c + 1)) + 0.1 * rng.uniform(-1, 1));
      y[static_cast<std::size_t>(k)](c) = static_cast<S>(0.5 * std::cos(0.003 * k * (c + 2)) + 0.2 * rng.uniform(-1, 1));
    }
  }
  const S alpha = S(0.75), beta = S(-1.5);
  for (int k = 0; k < n; ++k) z[static_cast<std::size_t>(k)] = alpha * x[static_cast<std::size_t>(k)] + beta * y[static_cast<std::size_t>(k)];
  auto fx = x, fy = y, fz = z;
  REQUIRE(run<S, 6>(q, fx, pad).ok());
  REQUIRE(run<S, 6>(q, fy, pad).ok());
  REQUIRE(run<S, 6>(q, fz, pad).ok());
  double worst = 0;
  for (int k = 0; k < n; ++k) {
    worst = std::max(worst, static_cast<double>((fz[static_cast<std::size_t>(k)] - (alpha * fx[static_cast<std::size_t>(k)] + beta * fy[static_cast<std::size_t>(k)])).cwiseAbs().maxCoeff()));
  }
  CHECK(worst <= (is_double<S> ? 1e-13 : 1e-5));  // inputs of magnitude ~2
  // Channel c of the 6-channel run is bit-identical to a 1-channel run of that channel.
  bool same = true;
  for (int c = 0; c < 6; ++c) {
    std::vector<V1<S>> one(n);
    for (int k = 0; k < n; ++k) one[static_cast<std::size_t>(k)](0) = x[static_cast<std::size_t>(k)](c);
    REQUIRE(run<S, 1>(q, one, pad).ok());
    for (int k = 0; k < n; ++k) same = same && one[static_cast<std::size_t>(k)](0) == fx[static_cast<std::size_t>(k)](c);
  }
  CHECK(same);

  // A smooth non-ramp signal (1 Hz sinusoid): near the ends the reflected pad differs
  // from the unknown continuation by at most (iT)^2 max|x''|, so every output sample is
  // within B = max|x''| sum_{m>=1} |h2[m]| (mT)^2 of the ideal |Q|^2 sin (h2 the
  // zero-phase impulse response, checked against the autocorrelation of h above), once
  // the start transient (e^-P/16 of the ramp start's mismatch here) has decayed.
  const double f = 1, w = 2 * pi * f, T = 1 / rate, wn = 2 * pi * 15;
  const double g = q2_continuous(wn * std::tan(w * T / 2) / std::tan(wn * T / 2), wn, 0.7);
  double moment = 0;
  {
    const int ni = 2001, mi = 1000;
    std::vector<V1<S>> imp(ni, V1<S>::Zero());
    imp[mi](0) = S(1);
    REQUIRE(run<S, 1>(q, imp, pad).ok());
    for (int m = 1; m <= mi; ++m) moment += std::abs(static_cast<double>(imp[static_cast<std::size_t>(mi + m)](0))) * (m * T) * (m * T);
  }
  const double bound = w * w * moment;  // max|x''| = w^2 for a unit sinusoid
  double at_160 = 0;
  for (const int p : {1, 16, 48, 160, 320}) {
    auto s = sinusoid<S>(n, rate, f, 0.4);
    REQUIRE(run<S, 1>(q, s, p).ok());
    double end_error = 0;
    for (int k = 0; k < n; ++k) {
      end_error = std::max(end_error, std::abs(static_cast<double>(s[static_cast<std::size_t>(k)](0)) - g * std::sin(w * k * T + 0.4)));
    }
    MESSAGE(std::string(is_double<S> ? "double" : "float"), " 1 Hz sinusoid at 1 kHz, pad ", p,
            ": max |y - |Q|^2 x| = ", end_error, " (reflection bound ", bound, ")");
    if (p >= 48) CHECK(end_error <= bound + (is_double<S> ? 1e-12 : 2e-6));
    if (p == 160) at_160 = end_error;
    if (p == 320) CHECK(std::abs(end_error - at_160) <= 1e-3 * at_160);  // no transient left after 10 time constants
  }
}

// The mirror edges against two independent constructions:
//  * the explicit even extension: the signal mirrored between samples by M > 30 time
//    constants on each side, filtered with any edge and cut back to the data, is the
//    infinitely long extension's response to far below the tolerances; the mirror
//    edges with a pad of P samples must equal it up to the start's truncation, which
//    decays as r^P = e^(-P / time constant);
//  * the DCT-II: the 2N-periodic even extension's filter is diagonal in the cosines
//    c_k[n] = cos(w_k (n + 1/2)), w_k = pi k / N, with the eigenvalues |Q_d(e^{j w_k})|^2
//    computed above from the coefficients (so the lifted filter is symmetric, with the
//    2-norm of the symbol's maximum, tests/sim/test_analysis.cpp).
// And the property the learning wants from it: a constant passes bit-exactly.
TEST_CASE_TEMPLATE("Zero-phase Q, mirror edges: the even extension's response, DCT-II eigenvectors, constants exact", S,
                   float, double) {
  for (const double rate : {1000.0, 5000.0}) {
    CAPTURE(rate);
    const Biquad<S> q = make_q_filter<S>(S(20), S(0.7), static_cast<S>(rate)).value();
    const double tc = static_cast<double>(q.time_constant_samples());
    const int n = static_cast<int>(0.4 * rate);  // 0.4 s: shorter than the reference's mirror
    test::Rng rng(907);
    std::vector<V1<S>> x(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      x[static_cast<std::size_t>(k)](0) = static_cast<S>(0.7 + std::sin(9.0 * k / rate) + 0.3 * rng.uniform(-1, 1));
    }
    // The reference: mirror by m = n - 1 samples each side (one reflection reaches), filter, cut.
    const int m = n - 1;
    REQUIRE(m > 30 * tc);
    std::vector<V1<S>> ext(static_cast<std::size_t>(n + 2 * m));
    for (int i = 0; i < n + 2 * m; ++i) {
      const int k = i - m;
      ext[static_cast<std::size_t>(i)] = x[static_cast<std::size_t>(mirrored(k, n))];
    }
    REQUIRE(run<S, 1>(q, ext, static_cast<int>(3 * tc) + 1, QEdge::zero).ok());
    for (const double time_constants : {3.0, 6.0, 12.0}) {
      const int pad = static_cast<int>(std::ceil(time_constants * tc));
      CAPTURE(pad);
      auto y = x;
      REQUIRE(run<S, 1>(q, y, pad, QEdge::mirror).ok());
      double worst = 0;
      for (int k = 0; k < n; ++k) {
        worst = std::max(worst, std::abs(static_cast<double>(y[static_cast<std::size_t>(k)](0) -
                                                             ext[static_cast<std::size_t>(k + m)](0))));
      }
      // The start's mismatch (at most the signal's range, 2.6) decays by e^(-pad / tc);
      // float adds the recursion's roundoff, which the poles amplify (1e-5 at 1 kHz, 1e-4 at 5 kHz).
      const double bound = 2.6 * std::exp(-pad / tc) + (is_double<S> ? 1e-12 : (rate > 2000 ? 1e-4 : 1e-5));
      MESSAGE(std::string(is_double<S> ? "double " : "float "), rate, " Hz, pad ", pad, ": max |mirror - explicit extension| ",
              worst, " (bound ", bound, ")");
      CHECK(worst <= bound);
    }
    // DCT-II cosines are eigenvectors, with the symbol as eigenvalue (pad of 12 time constants).
    const int pad = static_cast<int>(std::ceil(12 * tc));
    double worst = 0;
    for (const int k : {0, 1, 3, 10, 25, 60, n / 4, n / 2, n - 1}) {
      std::vector<V1<S>> c(static_cast<std::size_t>(n));
      const double w = pi * k / n;
      for (int i = 0; i < n; ++i) c[static_cast<std::size_t>(i)](0) = static_cast<S>(std::cos(w * (i + 0.5)));
      const auto c0 = c;
      REQUIRE(run<S, 1>(q, c, pad, QEdge::mirror).ok());
      const double lambda = q2_discrete(q, w);
      double r2 = 0, n2 = 0;
      for (int i = 0; i < n; ++i) {
        const double c0i = static_cast<double>(c0[static_cast<std::size_t>(i)](0));
        const double d = static_cast<double>(c[static_cast<std::size_t>(i)](0)) - lambda * c0i;
        r2 += d * d;
        n2 += c0i * c0i;
      }
      worst = std::max(worst, std::sqrt(r2 / n2));
    }
    MESSAGE(std::string(is_double<S> ? "double " : "float "), rate, " Hz: max |Q c_k - |Q_d(w_k)|^2 c_k| / |c_k| = ", worst);
    CHECK(worst <= (is_double<S> ? 1e-5 : (rate > 2000 ? 2e-4 : 2e-5)));
    // The finite pad exactly: the mirrored signal of N + 2P samples run through the
    // biquad's direct form in long double, forward from the steady state of its first
    // sample, then backward from the steady state of the last forward output, cut back
    // to the data. Short pads and the shortest data (N = P + 1) make each start matter.
    for (const int p : {1, 2, 7, static_cast<int>(std::ceil(3 * tc))}) {
      for (const int len : {p + 1, 2 * p + 1, 100 + p}) {
        CAPTURE(p);
        CAPTURE(len);
        std::vector<V1<S>> z(static_cast<std::size_t>(len));
        for (int k = 0; k < len; ++k) z[static_cast<std::size_t>(k)](0) = static_cast<S>(1.5 + std::sin(0.37 * k) + 0.2 * k / len);
        std::vector<W> e(static_cast<std::size_t>(len + 2 * p));
        for (int i = 0; i < len + 2 * p; ++i) {
          const int k = i - p;
          e[static_cast<std::size_t>(i)] = static_cast<W>(z[static_cast<std::size_t>(mirrored(k, len))](0));
        }
        const W b0 = static_cast<W>(q.b0()), a2 = static_cast<W>(q.a2), a1 = static_cast<W>(q.d) - 1 - a2;
        const auto one_pass = [&](std::vector<W>& v) {
          W x1 = v[0], x2 = v[0], y1 = v[0], y2 = v[0];
          for (W& xi : v) {
            const W yi = b0 * (xi + 2 * x1 + x2) - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = xi;
            y2 = y1;
            y1 = yi;
            xi = yi;
          }
        };
        one_pass(e);
        std::reverse(e.begin(), e.end());
        one_pass(e);
        std::reverse(e.begin(), e.end());
        auto y = z;
        REQUIRE(run<S, 1>(q, y, p, QEdge::mirror).ok());
        double gap = 0;
        for (int k = 0; k < len; ++k) {
          gap = std::max(gap, std::abs(static_cast<double>(static_cast<W>(y[static_cast<std::size_t>(k)](0)) -
                                                           e[static_cast<std::size_t>(k + p)])));
        }
        // Signals of magnitude ~2.7: double's roundoff; float's, which the poles amplify.
        CHECK(gap <= (is_double<S> ? 1e-12 : (rate > 2000 ? 2e-4 : 2e-5)));
      }
    }
    // An offset costs no roundoff: 1 + 1e-3 sin, against the same without the 1.
    {
      const int p = static_cast<int>(std::ceil(3 * tc));
      std::vector<V1<S>> u(static_cast<std::size_t>(n)), v(static_cast<std::size_t>(n));
      for (int k = 0; k < n; ++k) {
        u[static_cast<std::size_t>(k)](0) = static_cast<S>(1e-3 * std::sin(40.0 * k / rate));
        v[static_cast<std::size_t>(k)](0) = S(1) + u[static_cast<std::size_t>(k)](0);
      }
      REQUIRE(run<S, 1>(q, u, p, QEdge::mirror).ok());
      REQUIRE(run<S, 1>(q, v, p, QEdge::mirror).ok());
      double offset_gap = 0;
      for (int k = 0; k < n; ++k) {
        offset_gap = std::max(offset_gap, std::abs(static_cast<double>(v[static_cast<std::size_t>(k)](0)) - 1.0 -
                                                   static_cast<double>(u[static_cast<std::size_t>(k)](0))));
      }
      MESSAGE(std::string(is_double<S> ? "double " : "float "), rate, " Hz: 1 + 1e-3 sin against 1e-3 sin, max difference ", offset_gap);
      // Without the deviation from the first sample float loses 1.4e-4 here (5 kHz); with
      // it what is left is the rounding of 1 + u (6e-8) and the deviations' own roundoff.
      CHECK(offset_gap <= (is_double<S> ? 1e-15 : 2e-6));
    }
    // Constants, one per channel, bit-exact for any pad (each pass starts in its steady state).
    for (const int p : {1, 7, static_cast<int>(std::ceil(3 * tc))}) {
      std::vector<V6<S>> cst(static_cast<std::size_t>(3 * p + 50));
      V6<S> value;
      value << S(0.123456789), S(-2.5), S(0), S(1e-7), S(3.14159), S(-0.55);
      for (auto& v : cst) v = value;
      REQUIRE(run<S, 6>(q, cst, p, QEdge::mirror).ok());
      bool exact = true;
      for (const auto& v : cst) exact = exact && (v.array() == value.array()).all();
      CHECK(exact);
    }
  }
}

TEST_CASE_TEMPLATE("Zero-phase Q: errors name the sample and write nothing", S, float, double) {
  // Every edge: the checks come before the edge's own work.
  for (const QEdge edge : {QEdge::reflect, QEdge::zero, QEdge::mirror}) {
    CAPTURE(static_cast<int>(edge));
    const Biquad<S> q = paper_q<S>(1000);
    const int pad = 16;
    std::vector<V6<S>> x(100);
    for (int k = 0; k < 100; ++k) x[static_cast<std::size_t>(k)] = V6<S>::Constant(static_cast<S>(std::sin(0.1 * k)));
    auto check_untouched = [&](std::vector<V6<S>>& y) { return std::memcmp(y.data(), x.data(), x.size() * sizeof(V6<S>)) == 0; };

    // Shorter than the pad + 1 samples: empty_input naming the length needed.
    auto y = x;
    std::vector<V6<S>> scratch(static_cast<std::size_t>(pad));
    Span<V6<S>> pad_span(scratch.data(), pad);
    CHECK(zero_phase_filter<S, 6>(q, Span<V6<S>>(y.data(), pad), pad_span, edge) == Status(StatusCode::empty_input, pad + 1));
    CHECK(zero_phase_filter<S, 6>(q, Span<V6<S>>(y.data(), pad + 1), pad_span, edge).ok());  // exactly enough
    y = x;
    CHECK(zero_phase_filter<S, 6>(q, Span<V6<S>>(y.data(), 100), Span<V6<S>>(), edge) == Status(StatusCode::invalid_argument));
    CHECK(check_untouched(y));
    // Non-finite at sample 57 (channel 3), then at the last sample: named, nothing written.
    for (const int bad : {57, 99, 0}) {
      CAPTURE(bad);
      for (const S v : {std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity()}) {
        auto z = x;
        z[static_cast<std::size_t>(bad)](3) = v;
        const auto before = z;
        CHECK(zero_phase_filter<S, 6>(q, Span<V6<S>>(z.data(), 100), pad_span, edge) == Status(StatusCode::non_finite_input, bad));
        CHECK(std::memcmp(z.data(), before.data(), z.size() * sizeof(V6<S>)) == 0);
      }
      auto z = x;
      z[static_cast<std::size_t>(bad)](5) = std::numeric_limits<S>::max() / S(4);
      const auto before = z;
      CHECK(zero_phase_filter<S, 6>(q, Span<V6<S>>(z.data(), 100), pad_span, edge) == Status(StatusCode::out_of_range, bad));
      CHECK(std::memcmp(z.data(), before.data(), z.size() * sizeof(V6<S>)) == 0);
    }
  }
  // ZeroPhaseScratch clamps its span to its capacity.
  ZeroPhaseScratch<S, 6, 8> ws;
  CHECK(ws.span(20).size() == 8);
  CHECK(ws.span(-1).size() == 0);
  CHECK(ws.span(5).size() == 5);
}

// The decay time behind suggested_pad(), against the free response of the recursion
// itself: y[n] = -a1 y[n-1] - a2 y[n-2] from y[-1] = y[-2] = 1, run in long double on
// the filter's own coefficients. With real poles (zeta >= 1) the slower one dominates, so
// y[n+1] / y[n] -> r_slow; the time constant -1 / ln r_slow is read off the ratio after
// 2,000 samples (the faster pole's share is then below (r_fast / r_slow)^2000). The old
// -2 / ln a2, the geometric mean of the two poles, gave 16 samples where 3 time constants
// of Q(15 Hz, zeta 2, 1 kHz) need 119. With complex poles (zeta < 1, the paper's Q)
// both have the radius sqrt(a2), the product of the roots.
TEST_CASE_TEMPLATE("Q filter: the time constant is the slower pole's, for real and complex poles", S, float, double) {
  const W tol = is_double<S> ? 1e-9L : 2e-4L;
  for (const double zeta : {1.5, 2.0, 5.0}) {
    CAPTURE(zeta);
    const auto made = make_q_filter<S>(S(15), static_cast<S>(zeta), S(1000));
    REQUIRE(made.ok());
    const Biquad<S> q = made.value();
    const W a1 = static_cast<W>(q.a1()), a2 = static_cast<W>(q.a2);
    W y1 = 1, y2 = 1, ratio = 0;
    for (int n = 0; n < 2001; ++n) {
      const W y = -a1 * y1 - a2 * y2;
      ratio = y / y1;
      y2 = y1;
      y1 = y;
    }
    const W tau = -1 / std::log(ratio);
    CHECK(std::abs(static_cast<W>(q.time_constant_samples()) - tau) <= tol * tau);
    // suggested_pad covers three of them (rounded up), within the capacity.
    const std::int32_t pad = suggested_pad(q, S(3), 100000);
    CHECK(static_cast<W>(pad) >= 3 * tau * (1 - tol));
    CHECK(static_cast<W>(pad) <= 3 * tau * (1 + tol) + 1);
    MESSAGE("zeta ", zeta, ": slow pole ", static_cast<double>(ratio), ", time constant ", static_cast<double>(tau),
            " samples, suggested pad (3 of them) ", pad);
  }
  // Complex poles: |z|^2 = z z* = a2.
  const Biquad<S> q = paper_q<S>(1000.0);
  const W a1 = static_cast<W>(q.a1()), a2 = static_cast<W>(q.a2);
  REQUIRE(a1 * a1 - 4 * a2 < 0);
  const W r = std::sqrt(a2);
  CHECK(std::abs(static_cast<W>(q.pole_radius()) - r) <= 1e-6L * r);
  CHECK(std::abs(static_cast<W>(q.time_constant_samples()) + 1 / std::log(r)) <= tol * 10 / -std::log(r));
}
