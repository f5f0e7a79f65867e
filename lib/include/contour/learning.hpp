// The learning step after each pass (paper Section III-C): the ILC update of eq. (23),
// S^{j+1} = S^j + delta q^j, for the three learning controllers of Section IV-B:
//
//  C2  JointIlc (P-type, joint space):  S^{j+1} = S^j + Q L (q_d - q^j),
//      q_d the original joint reference, q^j the joints measured in pass j.
//  C3  TaskIlc, estimate = line  (cross-coupled ILC): eps^j from line_contour_error
//      (the tracking error normal to the tangent; the orientation tracking error).
//  C4  TaskIlc, estimate = newton (Newton-ILC): eps^j from newton_contour_error (eqs.
//      6-10) with the synchronized orientation error (eqs. 4, 11).
//
// Task-space compensation (eq. 14, X + Q L eps). For each grid sample k the measured TCP
// pose is F(q^j[k]) (forward kinematics of the logged joints) and the 6-DOF error is
//     eps = [eps_p; eps_o],  eps_p = r_p(t*) - p,  eps_o = so3_log(R_o(t*) Theta^T),
// always against the ORIGINAL reference. Both parts are corrections (contour_error.hpp):
// eps_p displaces the TCP onto the contour and exp(eps_o) rotates the actual orientation
// onto the reference. So, with e = Q L eps (Q zero-phase, q_filter.hpp),
//     p_c^{j+1} = p_c^j + e_p,     R_c^{j+1} = so3_exp(e_o) R_c^j,
// and S^{j+1}[k] = IK(X_c^{j+1}[k]) by damped least squares warm-started from the
// previous sample's new solution moved along the current reference,
//     seed_k = S^{j+1}[k-1] + (S^j[k] - S^j[k-1])   (seed_0 = S^j[0]),
// which is the previous sample's solution plus the path increment: it stays on that
// solution's IK branch and starts a compensation-increment away from the answer. On
// Case 1 at 1 kHz the IK then takes 1.8 iterations a sample on the first update and 1.0
// on later ones in double. In float the seed is usually already within the IK tolerance
// (2e-6 m, 4e-6 rad) and is taken as it is (0.4 and 0.02 iterations a sample): the
// correction is carried along the path from the last sample that was re-solved, and
// the regenerated pose is within that tolerance of X_c^{j+1}. A tighter float tolerance
// (options.ik, 3e-7 m tested) converges too and lowers the float floor by ~20% at 2 um.
//
// Cost on the host (-O2, Case 1 at 1 kHz, median per sample, a shared 2-core machine):
// C4 2.0-2.6 us in double, 1.35-1.7 us in float; C3 about the same; C2 0.75-1.0 us;
// of which the score (FK + Newton CEE) is 0.7-0.9 us and Q on 6 channels 21 ns.
//
// What is stored. The compensated task reference is not stored: X_c^j = F(S^j), the pose
// the joint reference commands. S^j was solved from X_c^j to the IK tolerance, so this is
// eq. (14) itself (F(S^j + delta q) = F(S^j) + Q L eps); what the IK leaves (<= its
// tolerance, 2e-6 m in float) is commanded, measured in the next pass and learned like
// any other error. That saves 6 scalars a sample. Per sample:
//     the joint reference S (6 scalars): 24 bytes in float, 48 in double,
// plus the pass log of measured joints (6 scalars, owned by the caller), which the update
// consumes as its work buffer: the error eps is written over the log sample it came from,
// filtered in place, and the candidate S^{j+1} written over it again; the commit copies
// it into S. So the learning state of a contour is 48 bytes a sample in float (S + log),
// and nothing of it is duplicated; JointIlc reads q_d (24 bytes a sample in float) from
// a caller buffer, which may be in flash. Fixed extras: the filter pad (PadCapacity x 6
// scalars), one ChainData, a few scalars.
//
// The guard. The update is refused, S keeps its values bit for bit, and the status says
// why, when:
//  * learning_diverged: the pass just measured has a position rms above
//    growth_bound x (the best pass so far) + position_floor, or an orientation rms (the
//    norm of the three angle rms) above growth_bound x best + orientation_floor;
//  * ik_not_converged / ik_singular (index = the sample; the IkReport is in the report),
//    or ik_joint_limit (index = the sample, report.joint = the joint): the regenerated
//    joint reference would cross a joint limit (less joint_limit_margin);
//  * learning_rejected (index = the sample): one joint of one sample would move by more
//    than max_joint_step in one update (a jump to another IK branch);
//  * non_finite_input (index = the sample) in the log; invalid_argument for sizes that do
//    not match or bad options; empty_input when the pass is shorter than the filter pad.
// The guard's error is the score below (the same for every controller). After a refusal
// the log holds partial work; S is intact. The pass still counts for the best rms.
//
// The score. Every update also returns the performance indexes of the pass just
// measured (Section IV-A), from the Newton CEE and the synchronized orientation error
// against the original reference over its metric range only, whatever the controller
// learns from; score_pass() gives them for a pass without learning (C1). An optional
// visitor, visit(k, tcp_pose, newton_error), sees every sample of the pass as it is
// scored (for a trace), before the log sample is overwritten.
//
// Memory budget (float): a contour of n grid samples needs 24 n bytes here (S) plus the
// caller's 24 n bytes of log, plus the reference (40 n bytes of SampledReference, which
// a fixed contour could keep in flash). Case 1 at 500 Hz (2,641 samples) is 127 KB for
// S + log alone; Case 2 at 500 Hz (1,001 samples) is 48 KB, 88 KB with its reference.
#pragma once

#include "contour/contour_error.hpp"
#include "contour/kinematics.hpp"
#include "contour/q_filter.hpp"
#include "contour/reference.hpp"
#include "contour/rotation.hpp"
#include "contour/span.hpp"
#include "contour/status.hpp"
#include "contour/types.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace contour {

inline constexpr int learning_dof = 6;

// One grid sample of a learning buffer: a joint vector, or the 6-DOF error [eps_p; eps_o].
template <typename S> using LearningSample = Vec6<S>;

// What a TaskIlc learns from.
enum class TaskErrorEstimate : std::uint8_t {
  line,    // C3: line-approximation contour error, orientation tracking error
  newton,  // C4: Newton contour error, synchronized orientation error
};

template <typename S>
struct LearningOptions {
  S gain = S(1);  // L of eq. (14); the paper's L = 1
  // Q: the paper's 15 Hz, zeta 0.7, discretized at the reference grid's rate 1 / dt.
  bool apply_q = true;  // false: e = L eps (for tests)
  S q_cutoff_hz = paper_q_cutoff_hz<S>;
  S q_zeta = paper_q_zeta<S>;
  // Filter pad, samples; 0 = three time constants of Q's poles (suggested_pad), capped
  // at the class's PadCapacity.
  std::int32_t pad = 0;
  // The guard (see the top of the file).
  S growth_bound = S(1.5);
  S position_floor = S(1e-6);     // m
  S orientation_floor = S(1e-5);  // rad
  S joint_limit_margin = S(0);    // rad, kept inside each joint limit
  // rad, the largest change of a joint at a sample in one update: catches a jump to
  // another IK branch (a wrist flip moves joints by ~pi), not a large correction. Near
  // the Case 2 cusps a 1 mm error lets the Newton t* slide tens of ms along the stalled
  // path, and the synchronized orientation error then holds R_o(t*) R_o(t)^T, tens of
  // mrad, which L = 3 turned into a 0.05 rad step of joint 6.
  S max_joint_step = S(0.25);
  NewtonCeeOptions<S> cee{};
  IkOptions<S> ik{};
};

// The outcome of one update. status ok means S^{j+1} was committed.
template <typename S>
struct [[nodiscard]] LearningReport {
  Status status{};
  bool committed = false;
  // The pass just measured: Newton CEE against the original reference, metric range.
  PerformanceIndexes<S> indexes{};
  S position_rms = S(0);     // = indexes.eps_p_rms, m
  S orientation_rms = S(0);  // sqrt(dphi_rms^2 + dtheta_rms^2 + dpsi_rms^2), rad
  S best_position_rms = S(0);     // best pass so far, this one included
  S best_orientation_rms = S(0);
  std::int32_t pass = 0;      // passes measured since reset, this one included
  std::int32_t pad = 0;       // filter pad used
  std::int32_t joint = -1;    // ik_joint_limit / learning_rejected: the joint
  IkReport<S> ik{};           // ik_*: the report of the failing sample (else of the last)
  std::int32_t ik_iterations_total = 0;  // TaskIlc: IK iterations over all samples
  std::int32_t ik_iterations_max = 0;    // and the most at one sample
};

namespace detail {

struct NoVisit {
  template <typename... A>
  void operator()(const A&...) const {}
};

enum class LearnFrom : std::uint8_t { joint, line, newton };

template <typename S>
[[nodiscard]] inline Status check_learning_options(const LearningOptions<S>& o) {
  const bool ok = std::isfinite(o.gain) && o.gain > S(0) && std::isfinite(o.growth_bound) && o.growth_bound >= S(1) &&
                  std::isfinite(o.position_floor) && o.position_floor >= S(0) &&
                  std::isfinite(o.orientation_floor) && o.orientation_floor >= S(0) &&
                  std::isfinite(o.joint_limit_margin) && o.joint_limit_margin >= S(0) &&
                  o.max_joint_step > S(0) && o.pad >= 0;
  return ok ? Status::success() : Status(StatusCode::invalid_argument);
}

template <typename S>
[[nodiscard]] inline S orientation_norm(const PerformanceIndexes<S>& p) {
  return std::sqrt(p.dphi_rms * p.dphi_rms + p.dtheta_rms * p.dtheta_rms + p.dpsi_rms * p.dpsi_rms);
}

// Pass 1 of every update: forward kinematics of each logged sample, the score (Newton
// CEE, metric range) and the learning error written to work[k] (which may be the log
// itself: log[k] is read before work[k] is written). q_d is read for LearnFrom::joint.
template <typename S, typename Visitor>
[[nodiscard]] inline Status measure_pass(const SerialChain<S, learning_dof>& model, ChainData<S, learning_dof>& data,
                                         const ReferenceView<S>& ref, const LearningSample<S>* log,
                                         const LearningSample<S>* q_d, LearnFrom from, const NewtonCeeOptions<S>& cee,
                                         LearningSample<S>* work, IndexAccumulator<S>& acc, Visitor& visit) {
  const std::int32_t n = ref.size();
  for (std::int32_t k = 0; k < n; ++k) {
    const JointVector<S, learning_dof> q = log[k];
    const Status fk = forward_kinematics(model, data, q);
    if (!fk.ok()) return Status(fk.code(), k);
    const Pose<S> tcp = data.tcp;
    ContourError<S> score;
    Status s = newton_contour_error(ref, k, tcp.position, tcp.rotation, cee, score);
    if (!s.ok()) return Status(s.code(), k);
    if (k >= ref.metric_begin() && k < ref.metric_end()) acc.add(score);
    visit(k, tcp, score);
    if (work == nullptr) continue;
    if (from == LearnFrom::joint) {
      work[k] = q_d[k] - q;
    } else {
      ContourError<S> line;
      const ContourError<S>* e = &score;
      if (from == LearnFrom::line) {
        s = line_contour_error(ref, k, tcp.position, tcp.rotation, line);
        if (!s.ok()) return Status(s.code(), k);
        e = &line;
      }
      work[k].template head<3>() = e->position;
      work[k].template tail<3>() = so3_log(e->rotation);
    }
  }
  return Status::success();
}

template <typename S>
[[nodiscard]] inline Status check_log(const LearningSample<S>* log, std::int32_t n) {
  for (std::int32_t k = 0; k < n; ++k) {
    if (!all_finite(log[k])) return Status(StatusCode::non_finite_input, k);
  }
  return Status::success();
}

// Joint limits (less the margin) and the step bound of a candidate sample; on failure
// `joint` names the joint.
template <typename S>
[[nodiscard]] inline Status check_candidate(const SerialChain<S, learning_dof>& model, const LearningOptions<S>& o,
                                            const LearningSample<S>& candidate, const LearningSample<S>& current,
                                            std::int32_t k, std::int32_t& joint) {
  for (int i = 0; i < learning_dof; ++i) {
    const DhJoint<S>& j = model.joints[static_cast<std::size_t>(i)];
    if (!(candidate[i] >= j.q_min + o.joint_limit_margin && candidate[i] <= j.q_max - o.joint_limit_margin)) {
      joint = i;
      return Status(StatusCode::ik_joint_limit, k);
    }
  }
  for (int i = 0; i < learning_dof; ++i) {
    if (!(std::abs(candidate[i] - current[i]) <= o.max_joint_step)) {
      joint = i;
      return Status(StatusCode::learning_rejected, k);
    }
  }
  return Status::success();
}

// The state shared by both controllers: the joint reference S, the filter pad, the
// kinematics workspace and the best pass so far.
template <typename S, std::int32_t Capacity, std::int32_t PadCapacity>
class IlcBase {
  static_assert(Capacity >= 2, "a learning grid needs at least two samples");
  static_assert(PadCapacity >= 1, "the Q filter needs a pad of at least one sample");

 public:
  using Sample = LearningSample<S>;
  static constexpr std::int32_t capacity = Capacity;
  // Bytes of per-sample state (the joint reference); the pass log is the caller's.
  static constexpr std::size_t bytes_per_sample = sizeof(Sample);

  // S^0 = `initial` (usually q_d, the IK of the original reference); forgets the passes.
  // capacity_exceeded (index = Capacity), empty_input (fewer than 2 samples),
  // non_finite_input (index = sample); nothing written on error.
  [[nodiscard]] Status reset(Span<const Sample> initial) {
    const std::int32_t n = initial.size();
    if (n > Capacity) return Status(StatusCode::capacity_exceeded, Capacity);
    if (n < 2) return Status(StatusCode::empty_input, n);
    CONTOUR_TRY(check_log(initial.data(), n));
    std::copy(initial.begin(), initial.end(), reference_.begin());
    size_ = n;
    passes_ = 0;
    best_position_rms_ = std::numeric_limits<S>::infinity();
    best_orientation_rms_ = std::numeric_limits<S>::infinity();
    return Status::success();
  }

  [[nodiscard]] std::int32_t size() const { return size_; }
  [[nodiscard]] std::int32_t passes() const { return passes_; }
  [[nodiscard]] S best_position_rms() const { return best_position_rms_; }
  [[nodiscard]] S best_orientation_rms() const { return best_orientation_rms_; }
  // The joint input the servo tracks, S^j.
  [[nodiscard]] Span<const Sample> joint_reference() const { return Span<const Sample>(reference_.data(), size_); }
  [[nodiscard]] const Sample& joint_reference(std::int32_t k) const { return reference_[static_cast<std::size_t>(k)]; }

 protected:
  IlcBase() = default;
  ~IlcBase() = default;
  IlcBase(const IlcBase&) = delete;
  IlcBase& operator=(const IlcBase&) = delete;

  // Checks, pass 1 and the divergence guard, then Q and L on the work buffer.
  template <typename Visitor>
  void measure_and_filter(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                          Span<Sample> log, const Sample* q_d, LearnFrom from, const LearningOptions<S>& o,
                          Visitor& visit, LearningReport<S>& r) {
    r.status = check_learning_options(o);
    if (!r.status.ok()) return;
    const std::int32_t n = size_;
    if (n < 2 || !ref.finalized() || ref.size() != n || log.size() != n) {
      r.status = Status(StatusCode::invalid_argument, n);
      return;
    }
    Biquad<S> q;
    if (o.apply_q) {
      const Result<Biquad<S>> made = make_q_filter<S>(o.q_cutoff_hz, o.q_zeta, S(1) / ref.dt());
      if (!made.ok()) {
        r.status = made.status();
        return;
      }
      q = made.value();
      r.pad = o.pad > 0 ? o.pad : suggested_pad(q, S(3), PadCapacity);
      if (r.pad > PadCapacity) {
        r.status = Status(StatusCode::invalid_argument, PadCapacity);
        return;
      }
      if (n < r.pad + 1) {
        r.status = Status(StatusCode::empty_input, r.pad + 1);
        return;
      }
    }
    r.status = check_log(log.data(), n);
    if (!r.status.ok()) return;

    IndexAccumulator<S> acc;
    r.status = measure_pass(model, data_, ref, log.data(), q_d, from, o.cee, log.data(), acc, visit);
    if (!r.status.ok()) return;
    r.indexes = acc.result();
    r.position_rms = r.indexes.eps_p_rms;
    r.orientation_rms = orientation_norm(r.indexes);
    const bool diverged = passes_ > 0 &&
                          (r.position_rms > o.growth_bound * best_position_rms_ + o.position_floor ||
                           r.orientation_rms > o.growth_bound * best_orientation_rms_ + o.orientation_floor);
    ++passes_;
    best_position_rms_ = std::min(best_position_rms_, r.position_rms);
    best_orientation_rms_ = std::min(best_orientation_rms_, r.orientation_rms);
    r.pass = passes_;
    r.best_position_rms = best_position_rms_;
    r.best_orientation_rms = best_orientation_rms_;
    if (diverged) {
      r.status = Status(StatusCode::learning_diverged);
      return;
    }
    if (o.apply_q) {
      r.status = zero_phase_filter<S, learning_dof>(q, log, scratch_.span(r.pad));
      if (!r.status.ok()) return;
    }
    for (std::int32_t k = 0; k < n; ++k) log[k] *= o.gain;
  }

  void commit(Span<const Sample> candidate) {
    std::copy(candidate.begin(), candidate.end(), reference_.begin());
  }

  std::array<Sample, static_cast<std::size_t>(Capacity)> reference_{};
  ZeroPhaseScratch<S, learning_dof, PadCapacity> scratch_{};
  ChainData<S, learning_dof> data_{};
  std::int32_t size_ = 0;
  std::int32_t passes_ = 0;
  S best_position_rms_ = std::numeric_limits<S>::infinity();
  S best_orientation_rms_ = std::numeric_limits<S>::infinity();
};

}  // namespace detail

// The joint reference of a task reference, S^0 = IK(X) sample by sample, each solve
// warm-started from the previous sample's solution (the first from `seed`), so the
// whole path stays on the seed's IK branch. `out` must hold ref.size() samples
// (invalid_argument otherwise). On an IK failure the status is the IK's code with the
// sample as index (`report`, if given, is that sample's IK report); out[0, index) then
// hold the solutions found so far and the rest is untouched.
template <typename S>
[[nodiscard]] inline Status joint_reference_by_ik(const SerialChain<S, learning_dof>& model,
                                                  ChainData<S, learning_dof>& data, const ReferenceView<S>& ref,
                                                  const JointVector<S, learning_dof>& seed, const IkOptions<S>& options,
                                                  Span<LearningSample<S>> out, IkReport<S>* report = nullptr) {
  if (out.size() != ref.size()) return Status(StatusCode::invalid_argument, ref.size());
  JointVector<S, learning_dof> previous = seed;
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    Pose<S> target;
    target.position = ref.sample_position(k);
    target.rotation = ref.sample_orientation(k).toRotationMatrix();
    JointVector<S, learning_dof> q = previous;
    const Status s = inverse_kinematics(model, data, target, previous, options, q, report);
    if (!s.ok()) return Status(s.code(), k);
    out[k] = q;
    previous = q;
  }
  return Status::success();
}

// The indexes of a pass without learning (C1, or any pass): Newton CEE and synchronized
// orientation error of F(log[k]) against `ref` over its metric range; `visit(k, tcp,
// error)` sees every sample. Errors: invalid_argument (sizes, reference not finalized),
// non_finite_input (index = the sample).
template <typename S, typename Visitor = detail::NoVisit>
[[nodiscard]] inline Result<PerformanceIndexes<S>> score_pass(const SerialChain<S, learning_dof>& model,
                                                              ChainData<S, learning_dof>& data,
                                                              const ReferenceView<S>& ref,
                                                              Span<const LearningSample<S>> log,
                                                              const NewtonCeeOptions<S>& cee = {},
                                                              Visitor&& visit = Visitor{}) {
  if (!ref.finalized() || log.size() != ref.size()) return Status(StatusCode::invalid_argument, ref.size());
  CONTOUR_TRY(detail::check_log(log.data(), log.size()));
  IndexAccumulator<S> acc;
  CONTOUR_TRY(detail::measure_pass(model, data, ref, log.data(), static_cast<const LearningSample<S>*>(nullptr),
                                   detail::LearnFrom::newton, cee, static_cast<LearningSample<S>*>(nullptr), acc,
                                   visit));
  return acc.result();
}

// C2: P-type joint-space ILC, S^{j+1} = S^j + Q L (q_d - q^j) (eq. 23 with the joint error).
template <typename S, std::int32_t Capacity, std::int32_t PadCapacity = 256>
class JointIlc : public detail::IlcBase<S, Capacity, PadCapacity> {
  using Base = detail::IlcBase<S, Capacity, PadCapacity>;

 public:
  using Sample = typename Base::Sample;

  // After pass j: `log` holds q^j at the reference's grid samples and is consumed as the
  // work buffer; q_d is the original joint reference. Scored against `ref`.
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           Span<const Sample> q_d, Span<Sample> log, const LearningOptions<S>& options = {},
                           Visitor&& visit = Visitor{}) {
    LearningReport<S> r;
    if (q_d.size() != this->size_) {
      r.status = Status(StatusCode::invalid_argument, this->size_);
      return r;
    }
    if (const Status s = detail::check_log(q_d.data(), q_d.size()); !s.ok()) {
      r.status = s;
      return r;
    }
    this->measure_and_filter(model, ref, log, q_d.data(), detail::LearnFrom::joint, options, visit, r);
    if (!r.status.ok()) return r;
    // Candidate S^{j+1} over the filtered error, sample by sample; then commit.
    for (std::int32_t k = 0; k < this->size_; ++k) {
      const Sample& current = this->reference_[static_cast<std::size_t>(k)];
      const Sample candidate = current + log[k];
      r.status = detail::check_candidate(model, options, candidate, current, k, r.joint);
      if (!r.status.ok()) return r;
      log[k] = candidate;
    }
    this->commit(Span<const Sample>(log.data(), log.size()));
    r.committed = true;
    return r;
  }
};

// C3 (estimate = line) and C4 (estimate = newton): task-space ILC with compensation into
// the task reference and the joint reference regenerated by inverse kinematics.
template <typename S, std::int32_t Capacity, std::int32_t PadCapacity = 256>
class TaskIlc : public detail::IlcBase<S, Capacity, PadCapacity> {
  using Base = detail::IlcBase<S, Capacity, PadCapacity>;

 public:
  using Sample = typename Base::Sample;

  explicit TaskIlc(TaskErrorEstimate estimate = TaskErrorEstimate::newton) : estimate_(estimate) {}

  [[nodiscard]] TaskErrorEstimate estimate() const { return estimate_; }
  void set_estimate(TaskErrorEstimate estimate) { estimate_ = estimate; }

  // The compensated task reference X_c^j of sample k: F(S^j[k]). out_of_range (index = k).
  [[nodiscard]] Status compensated_pose(const SerialChain<S, learning_dof>& model, std::int32_t k,
                                        Pose<S>& out) {
    if (k < 0 || k >= this->size_) return Status(StatusCode::out_of_range, k);
    CONTOUR_TRY(forward_kinematics(model, this->data_, this->reference_[static_cast<std::size_t>(k)]));
    out = this->data_.tcp;
    return Status::success();
  }

  // After pass j: `log` holds q^j at the reference's grid samples and is consumed as the
  // work buffer. Errors are measured against `ref`, the original reference.
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           Span<Sample> log, const LearningOptions<S>& options = {}, Visitor&& visit = Visitor{}) {
    LearningReport<S> r;
    const detail::LearnFrom from =
        estimate_ == TaskErrorEstimate::line ? detail::LearnFrom::line : detail::LearnFrom::newton;
    this->measure_and_filter(model, ref, log, static_cast<const Sample*>(nullptr), from, options, visit, r);
    if (!r.status.ok()) return r;
    ChainData<S, learning_dof>& data = this->data_;
    for (std::int32_t k = 0; k < this->size_; ++k) {
      const Sample& current = this->reference_[static_cast<std::size_t>(k)];
      // X_c^{j+1} = X_c^j + e: position added, orientation composed on the left.
      const Status fk = forward_kinematics(model, data, current);
      if (!fk.ok()) {
        r.status = Status(fk.code(), k);
        return r;
      }
      const Sample e = log[k];
      Pose<S> target;
      target.position = data.tcp.position + e.template head<3>();
      target.rotation.noalias() = so3_exp<S>(e.template tail<3>()) * data.tcp.rotation;
      JointVector<S, learning_dof> seed = current;
      if (k > 0) seed = log[k - 1] + (current - this->reference_[static_cast<std::size_t>(k) - 1]);
      JointVector<S, learning_dof> candidate = current;
      const Status ik = inverse_kinematics(model, data, target, seed, options.ik, candidate, &r.ik);
      r.ik_iterations_total += r.ik.iterations;
      r.ik_iterations_max = std::max(r.ik_iterations_max, static_cast<std::int32_t>(r.ik.iterations));
      if (!ik.ok()) {
        if (ik.code() == StatusCode::ik_joint_limit) r.joint = ik.index();
        r.status = Status(ik.code(), k);
        return r;
      }
      r.status = detail::check_candidate(model, options, candidate, current, k, r.joint);
      if (!r.status.ok()) return r;
      log[k] = candidate;
    }
    this->commit(Span<const Sample>(log.data(), log.size()));
    r.committed = true;
    return r;
  }

 private:
  TaskErrorEstimate estimate_;
};

}  // namespace contour
