// The joint reference q_d of one pass: the joint vectors that inverse kinematics gives
// for the task-space reference (the input of the paper's Fig. 1 plant), on a uniform
// grid that may be coarser than the servo tick.
//
// Grid. Sample k is the joint vector at tick k * ticks_per_sample of the pass, that is
// at time t_k = k dt with dt = ticks_per_sample * tick_period (5 ticks at 5 kHz: a
// 1 kHz grid). A reference of N samples spans (N-1) * ticks_per_sample + 1 ticks,
// ticks 0 .. (N-1) * ticks_per_sample inclusive: the last sample is reached by the
// last tick.
//
// Interpolation at the tick: cubic Hermite through the samples with Catmull-Rom
// tangents, so q_d is C1 (q_d and qd_d continuous at the samples; qdd_d jumps there).
// On segment k (between samples k and k+1), tau = (t - t_k) / dt in [0, 1]:
//     q_d(tau) = q_k + tau (a + tau (b + tau c)),      Delta = q_{k+1} - q_k,
//     a = m_k,  b = 3 Delta - 2 m_k - m_{k+1},  c = m_k + m_{k+1} - 2 Delta,
//     qd_d = (a + 2 b tau + 3 c tau^2) / dt,   qdd_d = (2 b + 6 c tau) / dt^2,
// with the tangents m_k (in units of one grid interval, i.e. dt * dq/dt):
//     m_k = (q_{k+1} - q_{k-1}) / 2                    interior (central difference)
//     m_0 = (-3 q_0 + 4 q_1 - q_2) / 2                 first sample (one-sided, 2nd order)
//     m_{N-1} = (3 q_{N-1} - 4 q_{N-2} + q_{N-3}) / 2  last sample (mirrored)
// and with two samples only m_0 = m_1 = q_1 - q_0 (a straight line). So every sample is
// met exactly, and a motion of degree <= 2 in time (in particular a linear one) is
// reproduced exactly everywhere, ends included; a cubic's tangents (as velocities)
// are off by +q'''dt^2/6 inside and by -q'''dt^2/3 at the ends, which leaves an O(dt^3)
// deviation between samples: q_d - q = dt^3 q''' tau (1-tau)(1-2tau) / 6 on a segment
// between two interior samples.
//
// Storage is the joint vectors only (Dof scalars a sample: 24 bytes in float for six
// joints), or, for a view, the 16-bit codes of a learning controller's compact store
// (joint_samples.hpp), decoded where a sample is read; tangents and polynomial
// coefficients are formed when a segment is entered.
// The size-erased JointReferenceView is what the servo and the learning step take, so
// they are compiled once per scalar type whatever the capacity. A view of its own reads
// a buffer that someone else owns (the learning controller's S^j, q_d in flash) in
// place, through attach().
#pragma once

#include "contour/hermite.hpp"
#include "contour/joint_samples.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace contour {

// The most servo ticks a grid interval may hold (2^20: 210 s at 5 kHz), so that a
// spacing read from outside converts to ticks without overflow.
inline constexpr std::int32_t max_ticks_per_sample = 1 << 20;

// A joint reference's grid: 1 <= ticks_per_sample <= max_ticks_per_sample ticks of a
// finite tick_period > 0 (JointReference::reset, JointReferenceView::attach).
template <typename S>
[[nodiscard]] inline bool valid_joint_grid(std::int32_t ticks_per_sample, S tick_period) {
  return ticks_per_sample >= 1 && ticks_per_sample <= max_ticks_per_sample && std::isfinite(tick_period) &&
         tick_period > S(0);
}

// How a grid spacing dt meets the servo's ticks: ticks_real = dt x tick rate must be a
// whole number of ticks to 1e-3 of one, 1 .. max_ticks_per_sample of them (a NaN is not
// whole; an infinity is too many). The rule of every joint reference built from a
// spacing read from outside (a contour file, on the host and on the target).
enum class GridTicks : std::uint8_t { whole, not_whole, too_many };

// `ticks` is set only when the spacing is whole.
[[nodiscard]] inline GridTicks grid_ticks(double ticks_real, std::int32_t& ticks) {
  const double whole = std::round(ticks_real);
  if (whole > static_cast<double>(max_ticks_per_sample)) return GridTicks::too_many;
  if (!(whole >= 1.0) || !(std::abs(ticks_real - whole) <= 1e-3)) return GridTicks::not_whole;
  ticks = static_cast<std::int32_t>(whole);
  return GridTicks::whole;
}

// True when `segments` grid intervals of ticks_per_sample ticks (>= 1) and the last tick
// count in an int32: a pass's ticks, pass_ticks(), are counted in one.
[[nodiscard]] inline bool pass_ticks_fit(std::int32_t segments, std::int32_t ticks_per_sample) {
  return segments <= (std::numeric_limits<std::int32_t>::max() - 1) / ticks_per_sample;
}

// q_d and its first two time derivatives at one tick.
template <typename S, int Dof>
struct JointSetpoint {
  JointVector<S, Dof> q = JointVector<S, Dof>::Zero();    // rad
  JointVector<S, Dof> qd = JointVector<S, Dof>::Zero();   // rad/s
  JointVector<S, Dof> qdd = JointVector<S, Dof>::Zero();  // rad/s^2
};

// The polynomial form of one segment (see the file comment), tau in [0, 1].
template <typename S, int Dof>
struct JointSegment {
  JointVector<S, Dof> start = JointVector<S, Dof>::Zero();  // q_k
  JointVector<S, Dof> a = JointVector<S, Dof>::Zero();
  JointVector<S, Dof> b = JointVector<S, Dof>::Zero();
  JointVector<S, Dof> c = JointVector<S, Dof>::Zero();

  // q_d, qd_d, qdd_d at tau; inv_dt = 1 / dt. At tau = 0, q is q_k bit for bit.
  void evaluate(S tau, S inv_dt, JointSetpoint<S, Dof>& out) const {
    out.q = start + cubic_offset(a, b, c, tau);
    out.qd = cubic_rate(a, b, c, tau) * inv_dt;
    out.qdd = cubic_curvature(b, c, tau) * (inv_dt * inv_dt);
  }
};

// The size-erased interface of every JointReference, and a view of a joint-vector
// buffer owned by someone else. Not copyable, for the reason ReferenceView gives
// (reference.hpp): a copy of a JointReference's view would be a silent slice that keeps
// reading its buffer with a stale size.
template <typename S, int Dof>
class JointReferenceView {
 public:
  using Vector = JointVector<S, Dof>;

  // An empty view (not ready()) until attach() succeeds.
  JointReferenceView() : capacity_(0), external_(true) {}
  ~JointReferenceView() = default;
  JointReferenceView(const JointReferenceView&) = delete;
  JointReferenceView& operator=(const JointReferenceView&) = delete;

  // Read `samples` in place on the grid of ticks_per_sample ticks of tick_period
  // seconds a sample. The buffer must outlive the view and must not change while a
  // servo pass runs on it (a learning update between passes may rewrite it: the view
  // then shows the new samples). Errors, and the view is then left empty:
  //   invalid_argument  ticks_per_sample < 1, a tick period not finite and > 0, or
  //                     this view is a JointReference (which reads only its own buffer);
  //   empty_input       fewer than two samples (index = their count);
  //   out_of_range      a pass through the samples would last more ticks than an int32
  //                     counts (index = the last sample);
  //   non_finite_input  a NaN or infinity in sample k (index = k).
  [[nodiscard]] Status attach(const JointSamples<S, Dof>& samples, std::int32_t ticks_per_sample, S tick_period) {
    if (!external_) return Status(StatusCode::invalid_argument);
    samples_ = nullptr;
    coded_ = JointSamples<S, Dof>();
    capacity_ = 0;
    size_ = 0;
    if (!valid_joint_grid(ticks_per_sample, tick_period)) return Status(StatusCode::invalid_argument);
    if (samples.size() < 2) return Status(StatusCode::empty_input, samples.size());
    if (!pass_ticks_fit(samples.size() - 1, ticks_per_sample)) return Status(StatusCode::out_of_range, samples.size() - 1);
    for (std::int32_t k = 0; k < samples.size(); ++k) {
      if (!all_finite(samples[k])) return Status(StatusCode::non_finite_input, k);
    }
    if (samples.compact()) {
      coded_ = samples;
    } else {
      samples_ = samples.data();
    }
    capacity_ = samples.size();
    size_ = samples.size();
    ticks_per_sample_ = ticks_per_sample;
    tick_period_ = tick_period;
    return Status::success();
  }

  [[nodiscard]] std::int32_t size() const { return size_; }
  [[nodiscard]] std::int32_t capacity() const { return capacity_; }
  [[nodiscard]] std::int32_t segments() const { return size_ > 1 ? size_ - 1 : 0; }
  // Servo ticks per grid interval (>= 1), and the tick period, s.
  [[nodiscard]] std::int32_t ticks_per_sample() const { return ticks_per_sample_; }
  [[nodiscard]] S tick_period() const { return tick_period_; }
  // The grid interval dt, s.
  [[nodiscard]] S dt() const { return S(ticks_per_sample_) * tick_period_; }
  // Ticks of a pass through the whole reference: segments() * ticks_per_sample() + 1
  // (0 when there are fewer than two samples).
  [[nodiscard]] std::int32_t pass_ticks() const {
    return size_ > 1 ? segments() * ticks_per_sample_ + 1 : 0;
  }
  // A pass can run on it: at least two samples.
  [[nodiscard]] bool ready() const { return size_ >= 2; }

  // Sample k (decoded, for a view of codes).
  [[nodiscard]] Vector sample(std::int32_t k) const { return samples_ != nullptr ? samples_[k] : coded_[k]; }
  [[nodiscard]] JointSamples<S, Dof> samples() const {
    return samples_ != nullptr || size_ == 0 ? JointSamples<S, Dof>(Span<const Vector>(samples_, size_)) : coded_;
  }

  // The Catmull-Rom tangent m_k (file comment), in rad per grid interval. Needs ready().
  [[nodiscard]] Vector tangent(std::int32_t k) const {
    const std::int32_t n = size_;
    if (n == 2) return sample(1) - sample(0);
    if (k == 0) return S(0.5) * (S(4) * sample(1) - S(3) * sample(0) - sample(2));
    if (k == n - 1) return S(0.5) * (S(3) * sample(n - 1) - S(4) * sample(n - 2) + sample(n - 3));
    return S(0.5) * (sample(k + 1) - sample(k - 1));
  }

  // The polynomial form of segment k, 0 <= k < segments().
  [[nodiscard]] JointSegment<S, Dof> segment(std::int32_t k) const {
    JointSegment<S, Dof> s;
    const Vector m0 = tangent(k);
    const Vector m1 = tangent(k + 1);
    const Vector start = sample(k);
    const Vector delta = sample(k + 1) - start;
    s.start = start;
    hermite_coefficients(delta, m0, m1, s.a, s.b, s.c);
    return s;
  }

  // The setpoint at tick n of the pass, 0 <= n < pass_ticks() (the last tick is the
  // end of the last segment). The servo evaluates the same segments incrementally.
  [[nodiscard]] JointSetpoint<S, Dof> at_tick(std::int32_t n) const {
    std::int32_t k = n / ticks_per_sample_;
    std::int32_t phase = n - k * ticks_per_sample_;
    if (k >= segments()) {
      k = segments() - 1;
      phase = ticks_per_sample_;
    }
    JointSetpoint<S, Dof> out;
    segment(k).evaluate(S(phase) / S(ticks_per_sample_), S(1) / dt(), out);
    return out;
  }

 protected:
  // The view of an owner's buffer (JointReference), which attach() refuses to redirect.
  explicit JointReferenceView(std::int32_t capacity) : capacity_(capacity), external_(false) {}

  const Vector* samples_ = nullptr;  // set by the owner (JointReference) or by attach(); read only
  JointSamples<S, Dof> coded_{};     // or, attached to codes, their view
  std::int32_t capacity_;
  std::int32_t size_ = 0;
  std::int32_t ticks_per_sample_ = 1;
  S tick_period_ = S(1);

 private:
  bool external_;  // a view of a buffer owned by someone else, which attach() may (re)set
};

// A joint reference of at most Capacity samples in a fixed buffer. Build it with
// reset(), then push_back() each sample; overwrite samples with set() (the learning
// step regenerates the reference by inverse kinematics, eq. 23). A reference must not
// be changed while a servo pass runs on it.
template <typename S, int Dof, std::int32_t Capacity>
class JointReference : public JointReferenceView<S, Dof> {
  static_assert(Capacity >= 2, "a joint reference needs at least two samples");
  static_assert(Dof >= 1, "a joint reference needs at least one joint");
  using Base = JointReferenceView<S, Dof>;

 public:
  using Vector = typename Base::Vector;
  static constexpr std::int32_t max_samples = Capacity;

  JointReference() : Base(Capacity) { this->samples_ = storage_.data(); }
  JointReference(const JointReference&) = delete;
  JointReference& operator=(const JointReference&) = delete;
  ~JointReference() = default;

  // A JointReference reads its own buffer only (JointReferenceView::attach() refuses it
  // with invalid_argument); a view of someone else's buffer is a JointReferenceView.
  Status attach(const JointSamples<S, Dof>& samples, std::int32_t ticks_per_sample, S tick_period) = delete;

  // Empty the reference and set its grid: 1 <= ticks_per_sample <= max_ticks_per_sample
  // ticks of tick_period seconds (finite, > 0) per grid interval. invalid_argument
  // otherwise, and the reference is left as it was.
  [[nodiscard]] Status reset(std::int32_t ticks_per_sample, S tick_period) {
    if (!valid_joint_grid(ticks_per_sample, tick_period)) return Status(StatusCode::invalid_argument);
    this->size_ = 0;
    this->ticks_per_sample_ = ticks_per_sample;
    this->tick_period_ = tick_period;
    return Status::success();
  }

  // Append sample size(). capacity_exceeded (index = Capacity) when full; out_of_range
  // (index = this sample) when a pass through it would last more ticks than an int32
  // counts; non_finite_input (index = this sample) when q has a NaN or infinity.
  // Nothing is appended on error.
  [[nodiscard]] Status push_back(const Vector& q) {
    const std::int32_t k = this->size_;
    if (k >= Capacity) return Status(StatusCode::capacity_exceeded, Capacity);
    if (!pass_ticks_fit(k, this->ticks_per_sample_)) return Status(StatusCode::out_of_range, k);
    if (!all_finite(q)) return Status(StatusCode::non_finite_input, k);
    storage_[static_cast<std::size_t>(k)] = q;
    this->size_ = k + 1;
    return Status::success();
  }

  // Overwrite sample k. out_of_range (index = k) unless 0 <= k < size();
  // non_finite_input (index = k); nothing written on error.
  [[nodiscard]] Status set(std::int32_t k, const Vector& q) {
    // (k >= Capacity is implied by size_ <= Capacity; spelled out for the compiler's
    // bounds analysis.)
    if (k < 0 || k >= this->size_ || k >= Capacity) return Status(StatusCode::out_of_range, k);
    if (!all_finite(q)) return Status(StatusCode::non_finite_input, k);
    storage_[static_cast<std::size_t>(k)] = q;
    return Status::success();
  }

 private:
  std::array<Vector, Capacity> storage_{};
};

}  // namespace contour
