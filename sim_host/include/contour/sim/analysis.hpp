// Theorem 1 as a tool: the lifted iteration operator of a learning law on an identified
// closed loop, its spectral radius and largest singular value, and the frequency view
// |Q (1 - L T)| that control engineers read. Host only (dynamic Eigen, the heap).
//
// Signals are dof x N matrices, column k the sample k of the learning grid.
//
// The closed loop (servo + plant) is identified around the contour as a causal
// convolution of its Markov parameters, eqs. (15)-(17):
//     dq_k = sum_{i=0}^{M-1} h_i dS_{k-i}             (T, the lifted map dS -> dq)
// from the change of the measured joints under small pulses of the joint reference S.
//
// The learning laws, lifted (lead p, gain L, zero-phase Q, G the map from a correction
// to the learning error's change; joint space G = T, task space G = Pi J T J^{-1}):
//     increment (the paper's eq. 23):  e^{j+1} = (I - G Q L Z_p) e^j    A = I - G Q L Z_p
//     accumulated:                     u^{j+1} = Q (I - L Z_p G) u^j + Q L Z_p e^0
//                                                                        A = Q (I - L Z_p G)
// Z_p is the phase lead, (Z_p e)_k = e_{min(k + p, N - 1)}. For the increment form A
// acts on the error (eq. 24, A = I - Z Q L with the paper's Z = G); for the accumulated
// form on the correction u, whose fixed point the error follows (e = e^0 - G u).
// rho(A) < 1 is Theorem 1's asymptotic convergence; sigma_max(A) < 1 makes the 2-norm
// of the iterate (error or correction) fall at every pass.
//
// In task space (C3, C4) a correction u_k = [du_p; du_o] (m, rad) moves the joint
// reference by J_k^{-1} u_k (IK linearized at q_d[k]) and the pose by J_k dq_k; the
// learning error sees that change through Pi_k, the linearization of its estimate:
//     C4, eq. (5) at the closest point: the time shift dt = r'.dx_p / |r'|^2 removed from
//         position and orientation, Pi = I - [r'; omega] [r'; 0]^T / |r'|^2;
//     C3, the line approximation: Pi = diag(I - t t^T, I) (orientation at the same time).
#pragma once

#include "contour/q_filter.hpp"
#include "contour/span.hpp"

#include <Eigen/Dense>
#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <random>
#include <vector>

namespace contour::sim::analysis {

using Signal = Eigen::MatrixXd;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

// The Markov parameters h_0 .. h_{M-1} (dof x dof) of a causal linear map.
struct MarkovModel {
  std::vector<Eigen::MatrixXd> h;

  [[nodiscard]] int length() const { return static_cast<int>(h.size()); }
  [[nodiscard]] int dof() const { return h.empty() ? 0 : static_cast<int>(h[0].rows()); }

  // y = T u (zero initial state).
  [[nodiscard]] Signal apply(const Signal& u) const {
    const Eigen::Index n = u.cols();
    Signal y = Signal::Zero(u.rows(), n);
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(h.size()) && i < n; ++i) {
      y.rightCols(n - i).noalias() += h[static_cast<std::size_t>(i)] * u.leftCols(n - i);
    }
    return y;
  }
  // u = T^T y.
  [[nodiscard]] Signal apply_transpose(const Signal& y) const {
    const Eigen::Index n = y.cols();
    Signal u = Signal::Zero(y.rows(), n);
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(h.size()) && i < n; ++i) {
      u.leftCols(n - i).noalias() += h[static_cast<std::size_t>(i)].transpose() * y.rightCols(n - i);
    }
    return u;
  }
  // T(e^{jw}) = sum_i h_i e^{-j w i}, w in rad per sample.
  [[nodiscard]] Eigen::MatrixXcd response(double w) const {
    Eigen::MatrixXcd t = Eigen::MatrixXcd::Zero(dof(), dof());
    for (int i = 0; i < length(); ++i) {
      t += h[static_cast<std::size_t>(i)].cast<std::complex<double>>() * std::polar(1.0, -w * i);
    }
    return t;
  }
};

// Identifies the Markov parameters of `response` (a callable Signal(const Signal& dS)
// returning the change of the output, the caller's linearization) with unit pulses of
// height `amplitude` on one input at a time, one every `length` samples from sample
// `first` on; h_i is the average over the pulses of a pass (the closed loop varies
// slowly along a contour; the average is its LTI approximation). `length` must exceed
// the settling time, or the tail of one pulse leaks into the next window.
template <typename Response>
MarkovModel identify_markov(Response&& response, int dof, int n, int length, double amplitude, int first) {
  MarkovModel m;
  m.h.assign(static_cast<std::size_t>(length), Eigen::MatrixXd::Zero(dof, dof));
  for (int j = 0; j < dof; ++j) {
    Signal du = Signal::Zero(dof, n);
    int pulses = 0;
    for (int k0 = first; k0 + length <= n; k0 += length, ++pulses) du(j, k0) = amplitude;
    if (pulses == 0) return MarkovModel{};
    const Signal dy = response(du);
    for (int k0 = first, p = 0; p < pulses; k0 += length, ++p) {
      for (int i = 0; i < length; ++i) m.h[static_cast<std::size_t>(i)].col(j) += dy.col(k0 + i) / (amplitude * pulses);
    }
  }
  return m;
}

// The closed loop as a time-varying causal map: the response to a pulse at sample l is
// that of the identified pulse nearest to l (a pulse every `spacing` samples along the
// contour), so the lifted T has column blocks that vary along the pass:
//     dq_k = sum_{l <= k} h^{(p(l))}_{k - l} dS_l,    p(l) the pulse nearest to l.
// The friction of the drives makes the local dynamics change with each joint's speed
// (at rest its tanh slope damps the motor 1000 times more than the viscous term), which
// one time-invariant model averages away. average() is that time-invariant model.
struct VaryingModel {
  std::vector<MarkovModel> local;  // one per pulse position
  std::vector<int> nearest;        // per sample: the index into local

  [[nodiscard]] int dof() const { return local.empty() ? 0 : local[0].dof(); }
  [[nodiscard]] int length() const { return local.empty() ? 0 : local[0].length(); }

  [[nodiscard]] Signal apply(const Signal& u) const {
    const Eigen::Index n = u.cols();
    Signal y = Signal::Zero(u.rows(), n);
    for (Eigen::Index l = 0; l < n; ++l) {
      if (u.col(l).isZero(0)) continue;
      const MarkovModel& m = local[static_cast<std::size_t>(nearest[static_cast<std::size_t>(l)])];
      for (Eigen::Index i = 0; i < m.length() && l + i < n; ++i) y.col(l + i).noalias() += m.h[static_cast<std::size_t>(i)] * u.col(l);
    }
    return y;
  }
  [[nodiscard]] Signal apply_transpose(const Signal& y) const {
    const Eigen::Index n = y.cols();
    Signal u = Signal::Zero(y.rows(), n);
    for (Eigen::Index l = 0; l < n; ++l) {
      const MarkovModel& m = local[static_cast<std::size_t>(nearest[static_cast<std::size_t>(l)])];
      for (Eigen::Index i = 0; i < m.length() && l + i < n; ++i) {
        u.col(l).noalias() += m.h[static_cast<std::size_t>(i)].transpose() * y.col(l + i);
      }
    }
    return u;
  }
  [[nodiscard]] MarkovModel average() const {
    MarkovModel a;
    if (local.empty()) return a;
    a.h.assign(local[0].h.size(), Eigen::MatrixXd::Zero(dof(), dof()));
    for (const MarkovModel& m : local) {
      for (std::size_t i = 0; i < a.h.size(); ++i) a.h[i] += m.h[i] / static_cast<double>(local.size());
    }
    return a;
  }
};

// Identifies a VaryingModel of `response` (as identify_markov): pulses on one input at a
// time, `length` samples apart within a pass, the passes offset by `spacing` samples so
// that together they place a pulse every `spacing` samples from `first` on. Each pulse
// position gets the Markov parameters measured there (its own window of `length`
// samples, which must hold the response). 2 x dof x length / spacing calls of response.
template <typename Response>
VaryingModel identify_varying(Response&& response, int dof, int n, int length, int spacing, double amplitude,
                              int first) {
  VaryingModel v;
  std::vector<int> at;
  for (int k0 = first; k0 + length <= n; k0 += spacing) at.push_back(k0);
  if (at.empty() || spacing < 1) return v;
  v.local.assign(at.size(), MarkovModel{});
  for (MarkovModel& m : v.local) m.h.assign(static_cast<std::size_t>(length), Eigen::MatrixXd::Zero(dof, dof));
  const int offsets = std::max(1, length / spacing);
  for (int o = 0; o < offsets; ++o) {
    for (int j = 0; j < dof; ++j) {
      Signal du = Signal::Zero(dof, n);
      std::vector<std::size_t> here;
      for (std::size_t p = static_cast<std::size_t>(o); p < at.size(); p += static_cast<std::size_t>(offsets)) {
        du(j, at[p]) = amplitude;
        here.push_back(p);
      }
      if (here.empty()) continue;
      const Signal dy = response(du);
      for (const std::size_t p : here) {
        for (int i = 0; i < length; ++i) v.local[p].h[static_cast<std::size_t>(i)].col(j) = dy.col(at[p] + i) / amplitude;
      }
    }
  }
  v.nearest.assign(static_cast<std::size_t>(n), 0);
  for (int k = 0; k < n; ++k) {
    std::size_t best = 0;
    for (std::size_t p = 1; p < at.size(); ++p) {
      if (std::abs(at[p] - k) < std::abs(at[best] - k)) best = p;
    }
    v.nearest[static_cast<std::size_t>(k)] = static_cast<int>(best);
  }
  return v;
}

// A seeded, smooth excitation: white normal samples through `q` (zero phase, reflected
// edges, a pad of up to 200 samples), scaled to `rms` per channel. Empty for n < 2.
inline Signal smooth_excitation(int dof, int n, double rms, std::uint64_t seed, const Biquad<double>& q) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Signal u(dof, n);
  std::vector<Eigen::Matrix<double, 1, 1>> channel(static_cast<std::size_t>(n));
  if (n < 2) return Signal();
  std::vector<Eigen::Matrix<double, 1, 1>> scratch(static_cast<std::size_t>(std::min(n - 1, 200)));
  for (int i = 0; i < dof; ++i) {
    for (int k = 0; k < n; ++k) channel[static_cast<std::size_t>(k)](0) = normal(rng);
    const Status s = zero_phase_filter<double, 1>(q, Span<Eigen::Matrix<double, 1, 1>>(channel.data(), n),
                                                  Span<Eigen::Matrix<double, 1, 1>>(scratch.data(), static_cast<std::int32_t>(scratch.size())));
    if (!s.ok()) return Signal();
    for (int k = 0; k < n; ++k) u(i, k) = channel[static_cast<std::size_t>(k)](0);
    const double r = std::sqrt(u.row(i).squaredNorm() / n);
    if (r > 0) u.row(i) *= rms / r;
  }
  return u;
}

// 100 ||y - T u|| / ||y||: how well the model predicts a response it was not fitted on.
template <typename Model>
double fit_error_pct(const Model& m, const Signal& u, const Signal& y) {
  const double ny = y.norm();
  return ny > 0 ? 100.0 * (y - m.apply(u)).norm() / ny : 0.0;
}

// The library's zero-phase Q on N samples as a matrix: column l is the filter's
// response to the unit sample l (zero_phase_filter, pad included), entries below 1e-15
// dropped. Empty when the filter refuses (pad 0, N < 2).
inline Eigen::SparseMatrix<double> lifted_q(const Biquad<double>& q, int n, int pad, QEdge edge) {
  using One = Eigen::Matrix<double, 1, 1>;
  std::vector<One> col(static_cast<std::size_t>(n));
  std::vector<One> scratch(static_cast<std::size_t>(std::max(pad, 1)));
  std::vector<Eigen::Triplet<double>> entries;
  for (int l = 0; l < n; ++l) {
    for (One& c : col) c(0) = 0;
    col[static_cast<std::size_t>(l)](0) = 1;
    if (!zero_phase_filter<double, 1>(q, Span<One>(col.data(), n), Span<One>(scratch.data(), pad), edge).ok()) return {};
    for (int k = 0; k < n; ++k) {
      const double v = col[static_cast<std::size_t>(k)](0);
      if (std::abs(v) > 1e-15) entries.emplace_back(k, l, v);
    }
  }
  Eigen::SparseMatrix<double> m(n, n);
  m.setFromTriplets(entries.begin(), entries.end());
  return m;
}

// Q(e^{jw}) of the zero-phase filter in the middle of the pass: the transform of the
// middle column of the lifted Q (real: the filter is zero phase).
inline double q_response(const Eigen::SparseMatrix<double>& q, double w) {
  const int mid = static_cast<int>(q.cols() / 2);
  double re = 0;
  for (Eigen::SparseMatrix<double>::InnerIterator it(q, mid); it; ++it) {
    re += it.value() * std::cos(w * static_cast<double>(it.row() - mid));
  }
  return re;
}

// Per sample, the task-space maps of C3/C4 (the header's comment): inverse = J_k^{-1},
// forward = Pi_k J_k.
// `removal` (empty: none) is I - beta (I - Pi_k), LearningOptions::time_shift_removal's
// linearization: the fraction beta of the correction's unobserved time shift removed
// after Q.
struct TaskMaps {
  std::vector<Matrix6> forward;
  std::vector<Matrix6> inverse;
  std::vector<Matrix6> removal;
};

// Pi of the header's comment at one sample: velocity r' (m/s), angular velocity omega
// (rad/s), `time_shift` true for C4's eq. (5), false for C3's line approximation. Where
// the path stands still nothing is removed (C4) or the tangent is undefined (C3).
inline Matrix6 learning_projection(const Eigen::Vector3d& velocity, const Eigen::Vector3d& omega, bool time_shift) {
  Matrix6 p = Matrix6::Identity();
  const double v2 = velocity.squaredNorm();
  if (!(v2 > 1e-18)) return p;
  Eigen::Matrix<double, 6, 1> shift;
  shift << velocity, (time_shift ? omega : Eigen::Vector3d::Zero());
  Eigen::Matrix<double, 6, 1> probe;
  probe << velocity, Eigen::Vector3d::Zero();
  p -= shift * probe.transpose() / v2;
  return p;
}

// The lifted iteration operator A of a learning law (the header's comment) on a plant
// model (MarkovModel or VaryingModel).
template <typename Plant = MarkovModel>
struct IterationOperator {
  const Plant* plant = nullptr;
  const Eigen::SparseMatrix<double>* q = nullptr;  // nullptr: no Q (Q = I)
  const TaskMaps* task = nullptr;                   // nullptr: joint space (G = T)
  double gain = 1;
  int lead = 0;
  bool accumulated = false;

  [[nodiscard]] Signal g(const Signal& u) const {
    if (task == nullptr) return plant->apply(u);
    Signal x(u.rows(), u.cols());
    for (Eigen::Index k = 0; k < u.cols(); ++k) x.col(k) = task->inverse[static_cast<std::size_t>(k)] * u.col(k);
    Signal y = plant->apply(x);
    for (Eigen::Index k = 0; k < u.cols(); ++k) x.col(k) = task->forward[static_cast<std::size_t>(k)] * y.col(k);
    return x;
  }
  [[nodiscard]] Signal g_transpose(const Signal& v) const {
    if (task == nullptr) return plant->apply_transpose(v);
    Signal x(v.rows(), v.cols());
    for (Eigen::Index k = 0; k < v.cols(); ++k) {
      x.col(k) = task->forward[static_cast<std::size_t>(k)].transpose() * v.col(k);
    }
    Signal y = plant->apply_transpose(x);
    for (Eigen::Index k = 0; k < v.cols(); ++k) {
      x.col(k) = task->inverse[static_cast<std::size_t>(k)].transpose() * y.col(k);
    }
    return x;
  }
  [[nodiscard]] Signal filter(const Signal& x) const {
    Signal y = q == nullptr ? x : Signal(x * q->transpose());
    if (task == nullptr || task->removal.empty()) return y;
    for (Eigen::Index k = 0; k < y.cols(); ++k) y.col(k) = task->removal[static_cast<std::size_t>(k)] * y.col(k);
    return y;
  }
  [[nodiscard]] Signal filter_transpose(const Signal& x) const {
    Signal y = x;
    if (task != nullptr && !task->removal.empty()) {
      for (Eigen::Index k = 0; k < y.cols(); ++k) {
        y.col(k) = task->removal[static_cast<std::size_t>(k)].transpose() * x.col(k);
      }
    }
    return q == nullptr ? y : Signal(y * *q);
  }
  [[nodiscard]] Signal shift(const Signal& e) const {
    const Eigen::Index n = e.cols();
    Signal z(e.rows(), n);
    for (Eigen::Index k = 0; k < n; ++k) z.col(k) = e.col(std::min<Eigen::Index>(k + lead, n - 1));
    return z;
  }
  [[nodiscard]] Signal shift_transpose(const Signal& y) const {
    const Eigen::Index n = y.cols();
    Signal z = Signal::Zero(y.rows(), n);
    for (Eigen::Index k = 0; k < n; ++k) z.col(std::min<Eigen::Index>(k + lead, n - 1)) += y.col(k);
    return z;
  }

  [[nodiscard]] Signal apply(const Signal& x) const {
    if (accumulated) return filter(x - gain * shift(g(x)));
    return x - g(filter(gain * shift(x)));
  }
  [[nodiscard]] Signal apply_transpose(const Signal& x) const {
    if (accumulated) {
      const Signal w = filter_transpose(x);
      return w - gain * g_transpose(shift_transpose(w));
    }
    return x - gain * shift_transpose(filter_transpose(g_transpose(x)));
  }
};

// A seeded random unit vector of `size` entries: the Krylov methods' start.
inline Eigen::VectorXd random_start(Eigen::Index size, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd v(size);
  for (Eigen::Index i = 0; i < size; ++i) v(i) = normal(rng);
  return v.normalized();
}

// `op` in a weighted norm: W A W^{-1}, W = diag(weight) on every sample's rows (the
// spectrum is A's; the singular values are those of the norm |W x|). In task space a
// weight l on the orientation rows measures a rotation as l metres per radian.
template <typename Operator>
struct WeightedOperator {
  const Operator* op = nullptr;
  Eigen::VectorXd weight;  // one per row (dof)

  [[nodiscard]] Signal scaled(const Signal& x, bool inverse) const {
    Signal y = x;
    for (Eigen::Index r = 0; r < y.rows(); ++r) y.row(r) *= inverse ? 1.0 / weight(r) : weight(r);
    return y;
  }
  [[nodiscard]] Signal apply(const Signal& x) const { return scaled(op->apply(scaled(x, true)), false); }
  [[nodiscard]] Signal apply_transpose(const Signal& x) const {
    return scaled(op->apply_transpose(scaled(x, false)), true);
  }
};

// The largest singular value of `op` (apply, apply_transpose on dof x n signals):
// Lanczos on A^T A with full reorthogonalization, `steps` steps from a seeded start.
// With `vector` the Ritz vector of that value (unit norm), the right singular vector
// it approximates.
template <typename Operator>
double max_singular_value(const Operator& op, int dof, int n, int steps, std::uint64_t seed,
                          Eigen::VectorXd* vector = nullptr) {
  const Eigen::Index size = static_cast<Eigen::Index>(dof) * n;
  steps = static_cast<int>(std::min<Eigen::Index>(steps, size));
  Eigen::MatrixXd basis(size, steps);
  Eigen::VectorXd v = random_start(size, seed);
  Eigen::VectorXd alpha = Eigen::VectorXd::Zero(steps), beta = Eigen::VectorXd::Zero(steps);
  int m = 0;
  for (; m < steps; ++m) {
    basis.col(m) = v;
    const Signal x = Eigen::Map<const Signal>(v.data(), dof, n);
    const Signal y = op.apply_transpose(op.apply(x));
    Eigen::VectorXd w = Eigen::Map<const Eigen::VectorXd>(y.data(), size);
    alpha(m) = v.dot(w);
    for (int pass = 0; pass < 2; ++pass) w -= basis.leftCols(m + 1) * (basis.leftCols(m + 1).transpose() * w);
    beta(m) = w.norm();
    if (!(beta(m) > 1e-14 * std::max(1.0, std::abs(alpha(m))))) {
      ++m;
      break;
    }
    v = w / beta(m);
  }
  Eigen::MatrixXd t = Eigen::MatrixXd::Zero(m, m);
  for (int i = 0; i < m; ++i) {
    t(i, i) = alpha(i);
    if (i + 1 < m) t(i, i + 1) = t(i + 1, i) = beta(i);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(t, vector != nullptr ? Eigen::ComputeEigenvectors
                                                                                : Eigen::EigenvaluesOnly);
  Eigen::Index top = 0;
  const double largest = es.eigenvalues().maxCoeff(&top);
  if (vector != nullptr) *vector = (basis.leftCols(m) * es.eigenvectors().col(top)).normalized();
  return std::sqrt(std::max(0.0, largest));
}

// Where a largest singular value comes from: its right singular vector v (unit input)
// and the image A v, from max_singular_value's Ritz vector.
struct SingularPair {
  double value = 0;  // |A v|
  Signal input;      // v
  Signal output;     // A v
};

template <typename Operator>
SingularPair top_singular_pair(const Operator& op, int dof, int n, int steps, std::uint64_t seed) {
  Eigen::VectorXd v;
  max_singular_value(op, dof, n, steps, seed, &v);
  SingularPair out;
  out.input = Eigen::Map<const Signal>(v.data(), dof, n);
  out.output = op.apply(out.input);
  out.value = out.output.norm();
  return out;
}

struct SpectralEstimate {
  double radius = 0;    // the largest |Ritz value|
  double residual = 0;  // its Ritz residual |h_{m+1,m} y_m| (0 when the space is invariant)
  int steps = 0;
};

// The spectral radius of `op`: Arnoldi with full reorthogonalization, `steps` steps
// from a seeded start; the Ritz value of largest modulus and its residual.
template <typename Operator>
SpectralEstimate spectral_radius(const Operator& op, int dof, int n, int steps, std::uint64_t seed) {
  const Eigen::Index size = static_cast<Eigen::Index>(dof) * n;
  steps = static_cast<int>(std::min<Eigen::Index>(steps, size));
  Eigen::MatrixXd basis(size, steps + 1);
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(steps + 1, steps);
  basis.col(0) = random_start(size, seed);
  int m = 0;
  bool invariant = false;
  for (; m < steps; ++m) {
    const Signal x = Eigen::Map<const Signal>(basis.col(m).data(), dof, n);
    const Signal y = op.apply(x);
    Eigen::VectorXd w = Eigen::Map<const Eigen::VectorXd>(y.data(), size);
    for (int pass = 0; pass < 2; ++pass) {
      const Eigen::VectorXd c = basis.leftCols(m + 1).transpose() * w;
      h.col(m).head(m + 1) += c;
      w -= basis.leftCols(m + 1) * c;
    }
    h(m + 1, m) = w.norm();
    if (!(h(m + 1, m) > 1e-13 * h.col(m).head(m + 1).norm())) {
      ++m;
      invariant = true;
      break;
    }
    basis.col(m + 1) = w / h(m + 1, m);
  }
  const Eigen::MatrixXd hm = h.topLeftCorner(m, m);
  const Eigen::EigenSolver<Eigen::MatrixXd> es(hm);
  SpectralEstimate out;
  out.steps = m;
  Eigen::Index best = 0;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
    if (std::abs(es.eigenvalues()(i)) > std::abs(es.eigenvalues()(best))) best = i;
  }
  out.radius = std::abs(es.eigenvalues()(best));
  if (!invariant) {
    const Eigen::VectorXcd y = es.eigenvectors().col(best);
    out.residual = h(m, m - 1) * std::abs(y(m - 1)) / y.norm();
  }
  return out;
}

// The per-channel frequency view of a learning law on a SISO channel with response t
// (T_ii(e^{jw}) or a task direction's d^T G(e^{jw}) d) and zero-phase Q response qw:
//     accumulated |Q (1 - L e^{jwp} t)|,   increment |1 - L Q e^{jwp} t|.
inline double learning_gain(std::complex<double> t, double qw, double gain, int lead, double w, bool accumulated) {
  const std::complex<double> lt = gain * std::polar(1.0, w * lead) * t;
  return accumulated ? std::abs(qw * (1.0 - lt)) : std::abs(1.0 - qw * lt);
}

}  // namespace contour::sim::analysis
