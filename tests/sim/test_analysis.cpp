// The analysis tool (sim_host/include/contour/sim/analysis.hpp) on plants whose answers
// are known in closed form:
// - a first-order two-joint plant x_{k+1} = a x_k + B u_k, y = x: the identified Markov
//   parameters are h_0 = 0, h_i = a^{i-1} B to rounding, and the model predicts an
//   excitation it was not fitted on exactly;
// - its frequency response and the learning gains |Q (1 - L e^{jwp} T)| against the
//   closed-form symbols, Q's from the biquad's own coefficients;
// - the lifted operator: apply_transpose is the adjoint of apply (<A x, y> = <x, A^T y>),
//   and the matrix-free spectral radius (Arnoldi) and largest singular value (Lanczos)
//   equal the dense eigenvalues and SVD of the operator built column by column;
// - a lower-triangular case (no Q, lead 1, increment form) whose eigenvalues are its
//   diagonal, 1 - L b (and 1 at the last sample, which no lead can reach);
// - Q with zero or mirrored edges is a contraction (2-norm max |Q|^2), the reflected
//   edges are not;
// - on a long pass the largest singular value approaches the symbol's maximum (the
//   Avram-Parter theorem for Toeplitz sections);
// - a time-varying first-order plant, identified with a pulse at every sample, is
//   predicted exactly by the VaryingModel, and its transpose is its adjoint.
// Tolerances: double throughout; 1e-12 relative for exact identities, 1e-8 for the
// Krylov estimates against dense factorizations of the same small matrix.
#include <contour/sim/analysis.hpp>

#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <vector>

namespace {

using IterationOperator = contour::sim::analysis::IterationOperator<>;
using contour::sim::analysis::MarkovModel;
using contour::sim::analysis::Signal;
namespace an = contour::sim::analysis;

struct FirstOrder {
  Eigen::Vector2d a{0.9, 0.7};
  Eigen::Matrix2d b = (Eigen::Matrix2d() << 0.1, 0.02, -0.03, 0.3).finished();
  Signal run(const Signal& u) const {
    Signal y = Signal::Zero(2, u.cols());
    for (Eigen::Index k = 0; k + 1 < u.cols(); ++k) {
      for (int r = 0; r < 2; ++r) y(r, k + 1) = a(r) * y(r, k) + b(r, 0) * u(0, k) + b(r, 1) * u(1, k);
    }
    return y;
  }
  Eigen::Matrix2d h(int i) const {
    if (i == 0) return Eigen::Matrix2d::Zero();
    return a.array().pow(i - 1).matrix().asDiagonal() * b;
  }
};

contour::Biquad<double> q20() { return contour::make_q_filter(20.0, 0.7, 1000.0).value(); }

Eigen::MatrixXd dense(const IterationOperator& op, int dof, int n) {
  Eigen::MatrixXd m(dof * n, dof * n);
  for (int c = 0; c < dof * n; ++c) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(dof * n);
    e(c) = 1;
    const Signal y = op.apply(Eigen::Map<const Signal>(e.data(), dof, n));
    m.col(c) = Eigen::Map<const Eigen::VectorXd>(y.data(), dof * n);
  }
  return m;
}

// A joint-space law on `m`: gain L, lead in samples, Q `q` (lifted).
IterationOperator law(const MarkovModel& m, const Eigen::SparseMatrix<double>& q, bool accumulated, double gain = 0.8,
                      int lead = 2) {
  IterationOperator op;
  op.plant = &m;
  op.q = &q;
  op.gain = gain;
  op.lead = lead;
  op.accumulated = accumulated;
  return op;
}

}  // namespace

TEST_CASE("identify_markov recovers a first-order plant's Markov parameters") {
  const FirstOrder p;
  const int n = 1000, length = 300;
  const MarkovModel m = an::identify_markov([&](const Signal& du) { return p.run(du); }, 2, n, length, 1e-3, 10);
  REQUIRE(m.length() == length);
  REQUIRE(m.dof() == 2);
  double worst = 0;
  for (int i = 0; i < length; ++i) worst = std::max(worst, (m.h[static_cast<std::size_t>(i)] - p.h(i)).norm());
  CHECK(worst < 1e-12);  // 0.9^300 = 2e-14: the window holds the response
  const Signal u = an::smooth_excitation(2, n, 1e-4, 7, q20());
  REQUIRE(u.cols() == n);
  CHECK(an::fit_error_pct(m, u, p.run(u)) < 1e-3);
  CHECK(an::fit_error_pct(m, u, p.run(u)) >= 0);
}

TEST_CASE("frequency response and learning gains match the closed-form symbols") {
  const FirstOrder p;
  MarkovModel m;
  for (int i = 0; i < 400; ++i) m.h.push_back(p.h(i));
  const contour::Biquad<double> q = q20();
  const int n = 1001;
  const Eigen::SparseMatrix<double> qz = an::lifted_q(q, n, contour::suggested_pad(q, 3.0, 256), contour::QEdge::zero);
  REQUIRE(qz.rows() == n);
  for (const double hz : {0.5, 3.0, 11.0, 20.0, 47.0, 150.0, 400.0}) {
    const double w = 2 * contour::pi_v<double> * hz / 1000;
    const std::complex<double> z1 = std::polar(1.0, -w);
    // T(e^{jw}) = diag(1 / (1 - a z^-1)) B z^-1
    Eigen::Matrix2cd t;
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 2; ++c) t(r, c) = p.b(r, c) * z1 / (1.0 - p.a(r) * z1);
    }
    CHECK((m.response(w) - t).norm() < 1e-12 * t.norm() + 1e-15);
    // Q: |b0 (1 + z^-1)^2 / (1 + a1 z^-1 + a2 z^-2)|^2
    const std::complex<double> hq = q.b0() * (1.0 + z1) * (1.0 + z1) / (1.0 + q.a1() * z1 + q.a2 * z1 * z1);
    const double qw = std::norm(hq);
    CHECK(an::q_response(qz, w) == doctest::Approx(qw).epsilon(1e-9));
    const double l = 0.5;
    const int lead = 3;
    const std::complex<double> zl = std::polar(1.0, w * lead);
    CHECK(an::learning_gain(t(0, 0), qw, l, lead, w, true) == doctest::Approx(std::abs(qw * (1.0 - l * zl * t(0, 0)))));
    CHECK(an::learning_gain(t(1, 1), qw, l, lead, w, false) == doctest::Approx(std::abs(1.0 - qw * l * zl * t(1, 1))));
  }
}

TEST_CASE("matrix-free spectral radius and largest singular value equal the dense ones") {
  const FirstOrder p;
  MarkovModel m;
  for (int i = 0; i < 40; ++i) m.h.push_back(p.h(i));
  const int n = 60, dof = 2;
  const contour::Biquad<double> q = q20();
  for (const contour::QEdge edge : {contour::QEdge::reflect, contour::QEdge::zero, contour::QEdge::mirror}) {
    const Eigen::SparseMatrix<double> ql = an::lifted_q(q, n, 20, edge);
    for (const bool accumulated : {false, true}) {
      CAPTURE(accumulated);
      CAPTURE(static_cast<int>(edge));
      const IterationOperator op = law(m, ql, accumulated);
      // Adjoint: <A x, y> = <x, A^T y>.
      const Signal x = an::smooth_excitation(dof, n, 1, 3, q), y = an::smooth_excitation(dof, n, 1, 4, q);
      REQUIRE(x.cols() == n);
      REQUIRE(y.cols() == n);
      const double lhs = (op.apply(x).array() * y.array()).sum(), rhs = (x.array() * op.apply_transpose(y).array()).sum();
      CHECK(lhs == doctest::Approx(rhs).epsilon(1e-12));
      const Eigen::MatrixXd a = dense(op, dof, n);
      const double sigma = Eigen::JacobiSVD<Eigen::MatrixXd>(a).singularValues()(0);
      const double rho = Eigen::EigenSolver<Eigen::MatrixXd>(a).eigenvalues().cwiseAbs().maxCoeff();
      CHECK(an::max_singular_value(op, dof, n, dof * n, 5) == doctest::Approx(sigma).epsilon(1e-8));
      const an::SpectralEstimate e = an::spectral_radius(op, dof, n, dof * n, 5);
      CHECK(e.radius == doctest::Approx(rho).epsilon(1e-8));
    }
  }
}

TEST_CASE("a lower-triangular operator's spectrum is its diagonal") {
  // SISO y_{k+1} = a y_k + b u_k, no Q, lead 1, increment form: A = I - L T Z_1 is lower
  // triangular with diagonal 1 - L b, except at sample 0 (1: no input reaches y_0), so
  // its eigenvalues are {1, 1 - L b} and rho = |1 - L b| = 2. (A dense eigensolver is no
  // check here: a 39-fold defective eigenvalue moves by eps^(1/39) ~ 0.4 in rounding.)
  const double a = 0.8, b = 0.25, l = 12;  // 1 - L b = -2
  MarkovModel m;
  m.h.push_back(Eigen::MatrixXd::Zero(1, 1));
  for (int i = 1; i < 50; ++i) m.h.push_back(Eigen::MatrixXd::Constant(1, 1, b * std::pow(a, i - 1)));
  IterationOperator op;
  op.plant = &m;
  op.gain = l;
  op.lead = 1;
  const int n = 40;
  const Eigen::MatrixXd d = dense(op, 1, n);
  CHECK(d.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().norm() == 0.0);
  CHECK(d(0, 0) == doctest::Approx(1.0));
  for (int k = 1; k < n; ++k) CHECK(d(k, k) == doctest::Approx(1 - l * b));
  // Below the diagonal: -L h_{i+1} at distance i (the lead shifts T by one sample).
  CHECK(d(10, 7) == doctest::Approx(-l * b * std::pow(a, 3)));
}

TEST_CASE("Q with zero or mirrored edges is a contraction; with reflected edges it is not") {
  struct QOp {
    const Eigen::SparseMatrix<double>* q;
    Signal apply(const Signal& x) const { return x * q->transpose(); }
    Signal apply_transpose(const Signal& x) const { return x * *q; }
  };
  const contour::Biquad<double> q = q20();
  const int n = 1500, pad = contour::suggested_pad(q, 3.0, 256);
  const Eigen::SparseMatrix<double> qz = an::lifted_q(q, n, pad, contour::QEdge::zero);
  const Eigen::SparseMatrix<double> qr = an::lifted_q(q, n, pad, contour::QEdge::reflect);
  // max |Q_d|^2 for zeta = 0.7 < 1/sqrt 2: 1 / (4 zeta^2 (1 - zeta^2)) of the prototype
  const double peak = 1 / (4 * 0.49 * 0.51);
  const double sz = an::max_singular_value(QOp{&qz}, 1, n, 80, 2);
  CHECK(sz <= peak * (1 + 1e-6));
  CHECK(sz > 0.999);
  // The mirror: symmetric, its eigenvalues the symbol on the DCT-II grid (test_q_filter.cpp),
  // up to the pad's truncation of each pass's start (three time constants here: measured
  // 1.00048, 8e-5 above the peak).
  const Eigen::SparseMatrix<double> qm = an::lifted_q(q, n, pad, contour::QEdge::mirror);
  const double sm = an::max_singular_value(QOp{&qm}, 1, n, 80, 2);
  CHECK(sm <= peak * (1 + 2e-4));
  CHECK(sm > 0.999);
  const Eigen::MatrixXd dm(qm);
  CHECK((dm - dm.transpose()).norm() <= 0.02 * dm.norm());
  // The reflection carries the chord through a unit end sample into the whole pass.
  CHECK(an::max_singular_value(QOp{&qr}, 1, n, 80, 2) > 2.0);
}

TEST_CASE("on a long pass the largest singular value approaches the symbol's maximum") {
  const double a = 0.9, b = 0.1;  // DC gain 1
  MarkovModel m;
  m.h.push_back(Eigen::MatrixXd::Zero(1, 1));
  for (int i = 1; i < 300; ++i) m.h.push_back(Eigen::MatrixXd::Constant(1, 1, b * std::pow(a, i - 1)));
  const contour::Biquad<double> q = q20();
  const int n = 3000;
  const Eigen::SparseMatrix<double> qz = an::lifted_q(q, n, contour::suggested_pad(q, 3.0, 256), contour::QEdge::zero);
  const IterationOperator op = law(m, qz, true, 0.7, 1);
  double symbol = 0;
  for (int i = 0; i <= 20000; ++i) {
    const double w = contour::pi_v<double> * i / 20000;
    const std::complex<double> t = b * std::polar(1.0, -w) / (1.0 - a * std::polar(1.0, -w));
    symbol = std::max(symbol, an::learning_gain(t, an::q_response(qz, w), op.gain, op.lead, w, true));
  }
  const double sigma = an::max_singular_value(op, 1, n, 120, 9);
  CHECK(sigma == doctest::Approx(symbol).epsilon(0.02));
  CHECK(symbol < 1);
}

TEST_CASE("a time-varying plant identified with a pulse at every sample is predicted exactly") {
  // x_{k+1} = a_k x_k + b_k u_k, y = x, one channel: the response at k to a pulse at l is
  // b_l a_{l+1} ... a_{k-1}, which depends on l, so one time-invariant model cannot hold it.
  const int n = 300, length = 80;
  std::vector<double> a(n), b(n);
  for (int k = 0; k < n; ++k) {
    a[static_cast<std::size_t>(k)] = 0.5 + 0.3 * std::sin(0.05 * k);
    b[static_cast<std::size_t>(k)] = 0.2 + 0.1 * std::cos(0.03 * k);
  }
  int calls = 0;
  const auto plant = [&](const Signal& u) {
    ++calls;
    Signal y = Signal::Zero(1, u.cols());
    for (Eigen::Index k = 0; k + 1 < u.cols(); ++k) {
      y(0, k + 1) = a[static_cast<std::size_t>(k)] * y(0, k) + b[static_cast<std::size_t>(k)] * u(0, k);
    }
    return y;
  };
  const an::VaryingModel v = an::identify_varying(plant, 1, n, length, 1, 1e-3, 0);
  CHECK(calls == length);  // one pass per offset, every pulse `length` apart
  REQUIRE(static_cast<int>(v.local.size()) == n - length + 1);
  const Signal u = an::smooth_excitation(1, n, 1.0, 11, q20());
  Signal u_inner = u;
  u_inner.rightCols(length).setZero();  // the last pulses have no full window: not identified
  // 0.8^80 = 2e-8 of the response is cut by the window.
  CHECK(an::fit_error_pct(v, u_inner, plant(u_inner)) < 1e-5);
  // Every column of the time-invariant average is wrong somewhere.
  CHECK(an::fit_error_pct(v.average(), u_inner, plant(u_inner)) > 1.0);
  const Signal y = an::smooth_excitation(1, n, 1.0, 12, q20());
  const double lhs = (v.apply(u).array() * y.array()).sum(), rhs = (u.array() * v.apply_transpose(y).array()).sum();
  CHECK(lhs == doctest::Approx(rhs).epsilon(1e-12));
}

TEST_CASE("task space: the time-shift removal gives the unobserved direction the eigenvalue 1 - beta") {
  // T = I (h_0 = I), J = I, no Q, L = 0.5, Pi of C4 constant along the pass: A = R (I - L Pi)
  // with R = I - beta (I - Pi). Pi is a projection along w = [r'; omega] (Pi w = 0) onto
  // the vectors with r' . x_p = 0, where R = I: so A = (1 - beta) on w, (1 - L) on the
  // rest, rho = max(1 - beta, 1 - L).
  const int dof = 6, n = 12;
  MarkovModel m;
  m.h.push_back(Eigen::MatrixXd::Identity(dof, dof));
  const Eigen::Vector3d velocity(0.12, -0.05, 0.03), omega(0.2, 0.1, -0.4);
  const an::Matrix6 pi = an::learning_projection(velocity, omega, true);
  for (const double beta : {0.0, 0.1, 0.7}) {
    CAPTURE(beta);
    an::TaskMaps maps;
    for (int k = 0; k < n; ++k) {
      maps.forward.push_back(pi);
      maps.inverse.push_back(an::Matrix6::Identity());
      if (beta > 0) maps.removal.push_back(an::Matrix6::Identity() - beta * (an::Matrix6::Identity() - pi));
    }
    IterationOperator op;
    op.plant = &m;
    op.task = &maps;
    op.gain = 0.5;
    op.accumulated = true;
    const Eigen::MatrixXd a = dense(op, dof, n);
    // Adjoint of the matrix-free transpose.
    for (int c = 0; c < dof * n; c += 7) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(dof * n);
      e(c) = 1;
      const Signal y = op.apply_transpose(Eigen::Map<const Signal>(e.data(), dof, n));
      CHECK((Eigen::Map<const Eigen::VectorXd>(y.data(), dof * n) - a.row(c).transpose()).norm() <= 1e-14);
    }
    const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(a).eigenvalues();
    int unobserved = 0, observed = 0;
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      if (std::abs(ev(i) - std::complex<double>(1 - beta, 0)) <= 1e-10) ++unobserved;
      if (std::abs(ev(i) - std::complex<double>(0.5, 0)) <= 1e-10) ++observed;
    }
    CHECK(unobserved == n);
    CHECK(observed == 5 * n);
    const an::SpectralEstimate e = an::spectral_radius(op, dof, n, dof * n, 3);
    CHECK(e.radius == doctest::Approx(std::max(1 - beta, 0.5)).epsilon(1e-9));
  }
}

TEST_CASE("a weighted norm's largest singular value and its singular vector equal the dense SVD's") {
  const FirstOrder p;
  MarkovModel m;
  for (int i = 0; i < 30; ++i) m.h.push_back(p.h(i));
  const int n = 40, dof = 2;
  const Eigen::SparseMatrix<double> ql = an::lifted_q(q20(), n, 20, contour::QEdge::zero);
  const IterationOperator op = law(m, ql, true);
  an::WeightedOperator<IterationOperator> w{&op, Eigen::Vector2d(1.0, 0.05)};
  // W A W^-1 densely: W = diag(weight) on every sample's rows (column-major dof x n).
  Eigen::VectorXd diag(dof * n);
  for (int k = 0; k < n; ++k) diag.segment(dof * k, dof) = w.weight;
  const Eigen::MatrixXd a = diag.asDiagonal() * dense(op, dof, n) * diag.cwiseInverse().asDiagonal();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const an::SingularPair top = an::top_singular_pair(w, dof, n, dof * n, 4);
  CHECK(top.value == doctest::Approx(svd.singularValues()(0)).epsilon(1e-8));
  const Eigen::Map<const Eigen::VectorXd> v(top.input.data(), dof * n);
  CHECK(std::abs(v.dot(svd.matrixV().col(0))) == doctest::Approx(1.0).epsilon(1e-6));
  // The weighting changes the singular values, not the spectrum.
  CHECK(std::abs(top.value - Eigen::JacobiSVD<Eigen::MatrixXd>(dense(op, dof, n)).singularValues()(0)) > 1e-3);
  CHECK(an::spectral_radius(w, dof, n, dof * n, 5).radius ==
        doctest::Approx(an::spectral_radius(op, dof, n, dof * n, 5).radius).epsilon(1e-8));
}
