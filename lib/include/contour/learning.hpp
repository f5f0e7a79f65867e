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
// and S^{j+1}[k] = IK(X_c^{j+1}[k]) by solve_inverse_kinematics (ik_spherical.hpp: the
// closed form on a chain with a spherical wrist, as the Racer3's, damped least squares
// otherwise), seeded with the previous sample's new solution moved along the current
// reference,
//     seed_k = S^{j+1}[k-1] + (S^j[k] - S^j[k-1])   (seed_0 = S^j[0]),
// which is a compensation-increment away from the answer: the closed form takes the
// branch of the seed, the iterative solver starts next to it, and the joint reference
// stays on one IK branch along the contour. Figures of the update's cost, per stage,
// are `./run bench`'s learning_update_* and learning_stage_*.
//
// What is stored. The compensated task reference is not stored: X_c^j = F(S^j), the pose
// the joint reference commands. S^j was solved from X_c^j to the IK tolerance, so this is
// eq. (14) itself (F(S^j + delta q) = F(S^j) + Q L eps); what the IK leaves (<= its
// tolerance, 2e-6 m in float) is commanded, measured in the next pass and learned like
// any other error. That saves 6 scalars a sample. Per sample:
//     the joint reference S (6 scalars): 24 bytes in float, 48 in double,
// plus the pass log of measured joints (owned by the caller), which the update consumes
// as its work buffer: the error eps is written over the log sample it came from,
// filtered in place, and the candidate S^{j+1} written over it again; the commit writes
// it into S. The log comes in two formats:
//  * dense (Span of joint vectors): 24 bytes a sample in float, every quantity stored
//    as it is; 48 bytes a sample of learning state with S;
//  * compact (CompactPassLog, the servo's LogFormat::compact; compact_log.hpp): 16-bit
//    codes, 12 bytes a sample: the log as q^j - S^j[k] (the servo tracked S^j), the
//    error in options.compact's lsb (position, orientation; C2's joint error), the
//    candidate as its correction S^{j+1} - S^j; a value that does not fit refuses the
//    update (out_of_range, index = the sample). 36 bytes a sample with S: what lets
//    Case 1 (2,641 samples at 500 Hz) fit the Cortex-M4's 128 KB (port/firmware/pil).
//    The roundings (< 1 um and 1 urad at the TCP) are bounded in
//    tests/learning/test_compact.cpp.
// S itself can be kept in 16-bit codes (JointStorage::compact, joint_samples.hpp: the
// deviation from 16-sample chords, 13.9 bytes a sample in float, within half an lsb of
// 2^-25 rad or finer on a smooth reference), which with the compact log and a compact
// task reference is how a contour received at run time fits (port/firmware/pil).
// Nothing of it is duplicated; JointIlc reads q_d (24 bytes a sample in float) from a
// caller buffer, which may be in flash, or solves it from the original task reference
// as it reads it (DesiredJoints), so that a contour received at run time needs no q_d
// at all: reset_by_ik() solves S^0 = q_d straight into S. Fixed extras: the filter pad
// (PadCapacity x 6 scalars), one ChainData, a few scalars.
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
//  * out_of_range (index = the sample), compact log only: an error or a correction
//    beyond its codes' range (after the score, which is complete);
//  * C2 with q_d by IK (DesiredJoints): the IK's status (index = the sample) where q_d
//    cannot be solved, in the learning error (after the score, which is complete) or in
//    the candidate.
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
// caller's log, 24 n bytes dense or 12 n compact, plus the reference (42 n bytes of
// SampledReference with its search bounds, which a fixed contour can keep in flash, or
// 13.3 n of CompactReference in RAM, 19.3 n where the orientation varies), plus q_d
// where it is stored (24 n; none with reset_by_ik and DesiredJoints). Case 1 at 500 Hz
// (2,641 samples) is 95 KB for S + a compact log; Case 2 at 500 Hz (1,001 samples) 36 KB.
#pragma once

#include "contour/compact_log.hpp"
#include "contour/contour_error.hpp"
#include "contour/ik_spherical.hpp"
#include "contour/joint_samples.hpp"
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

// How the filtered error enters the joint reference.
enum class LearningForm : std::uint8_t {
  // The paper's eq. (23): the increment is filtered, S^{j+1} = S^j + Q L e^j (task space:
  // X_c^{j+1} = X_c^j + Q L eps^j). In lifted form e^{j+1} = (I - T Q L) e^j: wherever Q
  // is near 0 the iteration matrix has eigenvalues near 1, so what Q lets through in
  // small part (encoder noise, the IK's residue) accumulates over the passes and is
  // never forgotten.
  increment,
  // The whole correction u = S - q_d (task space: u = X_c - X_d, rotations as
  // so3_log(R_c R_d^T)) is filtered with the new error: u^{j+1} = Q (u^j + L e^j). The
  // lifted iteration matrix is Q (I - L T), a contraction wherever
  // |Q (1 - L T)| < 1, which Q's roll-off guarantees at high frequency; the price is a
  // residual error (1 - Q) / (1 - Q + Q L T) of the pass-0 error where Q < 1.
  accumulated,
};

template <typename S>
struct LearningOptions {
  S gain = S(1);  // L of eq. (14); the paper's L = 1
  // Q: the paper's 15 Hz, zeta 0.7, discretized at the reference grid's rate 1 / dt.
  bool apply_q = true;  // false: e = L eps (for tests)
  S q_cutoff_hz = paper_q_cutoff_hz<S>;
  S q_zeta = paper_q_zeta<S>;
  // Q's edges (q_filter.hpp): the odd reflection passes ramps; zeros make the lifted Q
  // a contraction, which the accumulated form's convergence rests on, and so does the
  // mirror with a pad of three time constants or more (pad below), which also passes a
  // constant at the ends, where zeros pull the correction towards 0.
  QEdge q_edge = QEdge::reflect;
  LearningForm form = LearningForm::increment;  // the paper's
  // Phase lead, grid samples: the correction of sample k is learned from the error
  // measured at sample k + lead (the last samples take the last error). A closed loop
  // lags its reference by its group delay; a P-type law learns with the wrong phase
  // above the frequency where that lag passes 90 degrees, and the lead moves that
  // frequency up. 0: the paper's P-type law.
  std::int32_t lead = 0;
  // Task-space learning (TaskIlc) only: the fraction of each filtered correction's
  // component along the reference's own motion at that sample that is removed, the
  // time-shift direction that the estimate's linearization cannot observe, [r_p'; omega_o]
  // for C4 (eq. 5 at the closest point) and [r_p'; 0] for C3 (detail::remove_time_shift):
  //     delta_t = r_p' . e_p / |r_p'|^2,   e -= time_shift_removal [r_p'; omega_o] delta_t.
  // In the accumulated form the filtered correction is the whole correction X_c - X_d,
  // so a fraction beta keeps (1 - beta) of its time shift at every pass: the lifted
  // iteration's eigenvalue there is (1 - beta) |Q| instead of |Q| ~ 1. 1 removes it all
  // at every update (the projection onto the normal plane); where the path stands
  // still nothing is removed. 0: the paper's law.
  S time_shift_removal = S(0);
  // C4 only: the half-width (s) of the time window of the closest-point search the
  // learning error uses, without the score's arc-length extension (contour_error.hpp):
  // the local estimate, which stays on the branch the motion is at where a lagging arm
  // cuts a cusp and the nearest contour point lies on the other branch. 0: the score's
  // window (cee.window). The score is always the closest point of cee, extension included.
  S learning_window = S(0);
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
  // The lsb of the error and correction codes of an update from a compact log.
  CompactScales<S> compact{};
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
                  o.max_joint_step > S(0) && o.pad >= 0 && o.lead >= 0 && o.learning_window >= S(0) &&
                  std::isfinite(o.learning_window) &&
                  o.time_shift_removal >= S(0) && o.time_shift_removal <= S(1) &&
                  (o.form == LearningForm::increment || o.form == LearningForm::accumulated) &&
                  (o.q_edge == QEdge::reflect || o.q_edge == QEdge::zero || o.q_edge == QEdge::mirror);
  return ok ? Status::success() : Status(StatusCode::invalid_argument);
}

template <typename S>
[[nodiscard]] inline S orientation_norm(const PerformanceIndexes<S>& p) {
  return std::sqrt(p.dphi_rms * p.dphi_rms + p.dtheta_rms * p.dtheta_rms + p.dpsi_rms * p.dpsi_rms);
}

// The work buffer of an update, over the caller's pass log, in one of two formats.
// The slot of sample k holds, in turn: the logged joints q^j[k] (joints(k)), the
// learning error eps^j[k] (put_error / get / set, which the Q filter uses), and the
// candidate S^{j+1}[k] (put_candidate; candidate() reads it back as it will be
// committed); commit() writes the candidates into S. put_* and set return false when a
// value cannot be stored (compact codes out of range).
//
// DenseWork: the log of joint vectors, every quantity stored as it is.
template <typename S>
class DenseWork {
 public:
  using Sample = LearningSample<S>;
  explicit DenseWork(Span<Sample> log) : log_(log) {}
  [[nodiscard]] std::int32_t size() const { return log_.size(); }
  [[nodiscard]] Status check() const { return check_samples(log_.data(), log_.size()); }
  [[nodiscard]] Sample joints(std::int32_t k) const { return log_[k]; }
  [[nodiscard]] bool put_error(std::int32_t k, const Sample& e) const { return set(k, e); }
  [[nodiscard]] const Sample& get(std::int32_t k) const { return log_[k]; }
  [[nodiscard]] bool set(std::int32_t k, const Sample& v) const {
    log_[k] = v;
    return true;
  }
  [[nodiscard]] bool put_candidate(std::int32_t k, const Sample& candidate, const Sample&) const {
    return set(k, candidate);
  }
  [[nodiscard]] Sample candidate(std::int32_t k, const Sample&) const { return log_[k]; }
  // The candidates into S (a joint store, joint_samples.hpp), in order.
  template <typename Store>
  [[nodiscard]] Status commit(Store& reference) const {
    reference.begin(log_.size());
    for (std::int32_t k = 0; k < log_.size(); ++k) reference.put(k, log_[k]);
    return reference.finish();
  }

  // non_finite_input (index = the sample) for a NaN or infinity.
  [[nodiscard]] static Status check_samples(const Sample* v, std::int32_t n) {
    for (std::int32_t k = 0; k < n; ++k) {
      if (!all_finite(v[k])) return Status(StatusCode::non_finite_input, k);
    }
    return Status::success();
  }

 private:
  Span<Sample> log_;
};

// CompactWork: the servo's compact log (compact_log.hpp), codes of q^j[k] - base[k]
// where base is the reference the pass tracked; the error and the correction as codes
// of CompactScales. The error's lsb is set by the update (task or joint error).
template <typename S>
class CompactWork {
 public:
  using Sample = LearningSample<S>;
  // Every value get() returns is a code (|c| <= 32767) times an error lsb of
  // CompactScales, which valid() bounds by 1: finite and within the Q filter's range.
  static constexpr bool bounded_samples = true;
  CompactWork(const CompactPassLog<S, learning_dof>& log, const JointSamples<S, learning_dof>& base,
              const CompactScales<S>& scales)
      : codes_(log.codes),
        size_(log.size),
        base_(base),
        log_lsb_(log.lsb),
        correction_lsb_(Sample::Constant(scales.correction)),
        correction_inv_(Sample::Constant(S(1) / scales.correction)) {}
  void set_error_lsb(const Sample& lsb) {
    error_lsb_ = lsb;
    error_inv_ = lsb.cwiseInverse();
  }
  [[nodiscard]] std::int32_t size() const { return size_; }
  // invalid_argument for a log without codes or with an lsb that is not finite and > 0.
  [[nodiscard]] Status check() const {
    if (codes_ == nullptr || base_.size() != size_) return Status(StatusCode::invalid_argument);
    for (int i = 0; i < learning_dof; ++i) {
      if (!std::isfinite(log_lsb_[i]) || !(log_lsb_[i] > S(0))) return Status(StatusCode::invalid_argument, i);
    }
    return Status::success();
  }
  [[nodiscard]] Sample joints(std::int32_t k) const { return base_[k] + decode16<S, learning_dof>(codes_[k], log_lsb_); }
  [[nodiscard]] bool put_error(std::int32_t k, const Sample& e) const { return set(k, e); }
  [[nodiscard]] Sample get(std::int32_t k) const { return decode16<S, learning_dof>(codes_[k], error_lsb_); }
  [[nodiscard]] bool set(std::int32_t k, const Sample& v) const { return encode16<S, learning_dof>(v, error_inv_, codes_[k]); }
  [[nodiscard]] bool put_candidate(std::int32_t k, const Sample& candidate, const Sample& current) const {
    return encode16<S, learning_dof>(Sample(candidate - current), correction_inv_, codes_[k]);
  }
  [[nodiscard]] Sample candidate(std::int32_t k, const Sample& current) const {
    return current + decode16<S, learning_dof>(codes_[k], correction_lsb_);
  }
  // The candidates into S (a joint store, joint_samples.hpp), in order: each sample is
  // read before it is put, as a store allows.
  template <typename Store>
  [[nodiscard]] Status commit(Store& reference) const {
    reference.begin(size_);
    for (std::int32_t k = 0; k < size_; ++k) {
      const Sample current = reference.get(k);
      reference.put(k, candidate(k, current));
    }
    return reference.finish();
  }

 private:
  Code16<learning_dof>* codes_;
  std::int32_t size_;
  JointSamples<S, learning_dof> base_;
  Sample log_lsb_;
  Sample correction_lsb_;
  Sample correction_inv_;
  Sample error_lsb_ = Sample::Ones();
  Sample error_inv_ = Sample::Ones();
};

}  // namespace detail

// The joint reference of a task reference, S^0 = IK(X) sample by sample, each solve
// warm-started from the previous sample's solution (the first from `seed`), so the
// whole path stays on the seed's IK branch. `out` must hold ref.size() samples
// (invalid_argument otherwise). On an IK failure the status is the IK's code with the
// sample as index (`report`, if given, is that sample's IK report); out[0, index) then
// hold the solutions found so far and the rest is untouched.
namespace detail {
// joint_reference_by_ik with each solution handed to put(k, q) in order.
template <typename S, typename Put>
[[nodiscard]] inline Status joint_reference_by_ik_to(const SerialChain<S, learning_dof>& model,
                                                     ChainData<S, learning_dof>& data, const ReferenceView<S>& ref,
                                                     const JointVector<S, learning_dof>& seed,
                                                     const IkOptions<S>& options, Put&& put, IkReport<S>* report) {
  JointVector<S, learning_dof> previous = seed;
  for (std::int32_t k = 0; k < ref.size(); ++k) {
    Pose<S> target;
    target.position = ref.sample_position(k);
    target.rotation = ref.sample_orientation(k).toRotationMatrix();
    JointVector<S, learning_dof> q = previous;
    const Status s = solve_inverse_kinematics(model, data, target, previous, options, q, report);
    if (!s.ok()) return Status(s.code(), k);
    put(k, q);
    previous = q;
  }
  return Status::success();
}
}  // namespace detail

template <typename S>
[[nodiscard]] inline Status joint_reference_by_ik(const SerialChain<S, learning_dof>& model,
                                                  ChainData<S, learning_dof>& data, const ReferenceView<S>& ref,
                                                  const JointVector<S, learning_dof>& seed, const IkOptions<S>& options,
                                                  Span<LearningSample<S>> out, IkReport<S>* report = nullptr) {
  if (out.size() != ref.size()) return Status(StatusCode::invalid_argument, ref.size());
  return detail::joint_reference_by_ik_to(
      model, data, ref, seed, options, [&](std::int32_t k, const LearningSample<S>& q) { out[k] = q; }, report);
}

// q_d, the original joint reference C2 learns against: a table of it (the caller's, in
// RAM or flash), or the inverse kinematics of the original task reference at each sample
// as it is needed, so that a controller keeps no copy (24 bytes a sample in float). The
// solve at sample k is solve_inverse_kinematics(X_d[k]) seeded with S^j[k], the joint
// reference the pass tracked: on a chain with a spherical wrist the closed form takes
// the seed's branch and its 2 pi turns and otherwise does not depend on it, so where it
// is well conditioned (ik_spherical.hpp) it gives back, bit for bit, the q_d that
// joint_reference_by_ik solved sample by sample; elsewhere its polish leaves it within
// the IK tolerances of that q_d. The cost is an IK solve at each read (an update reads
// each sample once in the increment form, three times in the accumulated one). It must
// be of the reference the update is given (JointIlc checks: invalid_argument).
template <typename S>
class DesiredJoints {
 public:
  using Sample = LearningSample<S>;

  // The table q_d.
  explicit DesiredJoints(Span<const Sample> table) : table_(table), size_(table.size()) {}
  // IK of `ref` (which must outlive this): size ref.size().
  DesiredJoints(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                const IkOptions<S>& options = {})
      : model_(&model), ref_(&ref), options_(options), size_(ref.size()) {}

  [[nodiscard]] std::int32_t size() const { return size_; }
  [[nodiscard]] bool stored() const { return ref_ == nullptr; }
  // The reference it solves from (nullptr for a table).
  [[nodiscard]] const ReferenceView<S>* reference() const { return ref_; }
  [[nodiscard]] const Span<const Sample>& table() const { return table_; }

  // q_d[k]: the table's, or the IK of the reference's sample k from `seed` with `data`
  // as scratch (its status with index k when the solve fails; `out` is then untouched).
  [[nodiscard]] Status at(std::int32_t k, const Sample& seed, ChainData<S, learning_dof>& data, Sample& out) const {
    if (ref_ == nullptr) {
      out = table_[k];
      return Status::success();
    }
    Pose<S> target;
    target.position = ref_->sample_position(k);
    target.rotation = ref_->sample_orientation(k).toRotationMatrix();
    const Status s = solve_inverse_kinematics(*model_, data, target, seed, options_, out);
    return s.ok() ? s : Status(s.code(), k);
  }

 private:
  Span<const Sample> table_{};
  const SerialChain<S, learning_dof>* model_ = nullptr;
  const ReferenceView<S>* ref_ = nullptr;
  IkOptions<S> options_{};
  std::int32_t size_ = 0;
};

namespace detail {

// What pass 1 of an update stores as the learning error (measure_pass): the error of
// `from` (q_d is read for LearnFrom::joint, seeded with seeds[k], S^j) times `gain`, shifted by `lead` samples (the phase lead), the C4 estimate in a
// window of `learning_window` s when > 0.
template <typename S>
struct LearningErrorSpec {
  LearnFrom from = LearnFrom::newton;
  const DesiredJoints<S>* q_d = nullptr;
  JointSamples<S, learning_dof> seeds{};
  S gain = S(1);
  std::int32_t lead = 0;
  S learning_window = S(0);
};

// The learning error of sample k (before the gain): q_d - q for C2; for C3 the line
// estimate; for C4 the contouring error `score` itself, or the paper's local estimate
// (the same search without the arc extension) where the extension was searched to an
// end or improved on the window, since only there can the two differ. `data` is the
// scratch of q_d's IK (DesiredJoints): the pass's FK workspace, whose pose `tcp` was taken.
template <typename S>
[[nodiscard]] inline Status learning_error(const ReferenceView<S>& ref, std::int32_t k, ChainData<S, learning_dof>& data,
                                           const JointVector<S, learning_dof>& q, const Pose<S>& tcp,
                                           const ContourError<S>& score, const GridPoint<S>& newton_start,
                                           const NewtonCeeOptions<S>& cee, const LearningErrorSpec<S>& spec,
                                           LearningSample<S>& e) {
  if (spec.from == LearnFrom::joint) {
    LearningSample<S> q_d;
    CONTOUR_TRY(spec.q_d->at(k, spec.seeds[k], data, q_d));
    e = q_d - q;
    return Status::success();
  }
  ContourError<S> local;
  const ContourError<S>* est = &score;
  if (spec.from == LearnFrom::line) {
    CONTOUR_TRY(line_contour_error(ref, k, tcp.position, tcp.rotation, local));
    est = &local;
  } else if (spec.learning_window > S(0) || score.outcome == CeeOutcome::beyond_window ||
             score.outcome == CeeOutcome::window_edge || score.outcome == CeeOutcome::reference_end) {
    NewtonCeeOptions<S> options = cee;
    if (spec.learning_window > S(0)) options.window = spec.learning_window;
    options.arc_min = S(0);
    options.arc_factor = S(0);
    CONTOUR_TRY(detail::newton_estimate(ref, k, tcp.position, tcp.rotation, options, local, &newton_start));
    est = &local;
  }
  e.template head<3>() = est->position;
  e.template tail<3>() = so3_log(est->rotation);
  return Status::success();
}

// Pass 1 of every update, and the score of any pass: forward kinematics of each logged
// sample and the score (Newton CEE, metric range) into `acc`; `visit(k, tcp, score)`
// sees every sample. With `learn`, also the learning error times the gain into the
// work buffer: the error of sample k into slot k - lead (the phase lead; the last
// `lead` slots take the last sample's error). Slot k still holds the log when sample k
// is read, since the writes so far went to slots up to k - lead. The first slot whose
// error cannot be stored is `unstored` (-1: none), and the first sample whose learning
// error cannot be formed (q_d's IK, DesiredJoints) is `unlearned` (its status, index =
// the sample; success: none); the score goes on to the end either way.
template <typename S, typename Work, typename Visitor>
[[nodiscard]] inline Status measure_pass(const SerialChain<S, learning_dof>& model, ChainData<S, learning_dof>& data,
                                         const ReferenceView<S>& ref, const Work& work,
                                         const NewtonCeeOptions<S>& cee, const LearningErrorSpec<S>* learn,
                                         IndexAccumulator<S>& acc, Visitor& visit, std::int32_t& unstored,
                                         Status& unlearned) {
  unstored = -1;
  unlearned = Status::success();
  const std::int32_t n = ref.size();
  // The options once for the pass (refused at the first sample, as newton_contour_error
  // would), and the pose of each sample from forward kinematics of finite joints: the
  // estimate without newton_contour_error's per-call checks.
  if (!check_cee_options(cee).ok()) return Status(StatusCode::invalid_argument, 0);
  LearningSample<S> e = LearningSample<S>::Zero();
  // The Newton search of each sample starts from the previous sample's t* one step on
  // (the first from its own time): same closest points, fewer iterations.
  GridPoint<S> guess = ref.at_sample(0);
  // And the window's search skipped where the last one's certificate still proves the
  // Newton point (WindowCertificate): the same scores.
  WindowCertificate<S> certificate;
  for (std::int32_t k = 0; k < n; ++k) {
    const JointVector<S, learning_dof> q = work.joints(k);
    const Status fk = forward_kinematics_pose(model, data, q);
    if (!fk.ok()) return Status(fk.code(), k);
    const Pose<S> tcp = data.tcp;
    ContourError<S> score;
    const GridPoint<S> newton_start = guess;
    const Status s = newton_estimate(ref, k, tcp.position, tcp.rotation, cee, score, &newton_start, &certificate);
    if (!s.ok()) return Status(s.code(), k);
    guess = next_guess(ref, score.t_star);
    if (k >= ref.metric_begin() && k < ref.metric_end()) acc.add(score);
    visit(k, tcp, score);
    if (learn == nullptr) continue;
    const Status le = learning_error(ref, k, data, q, tcp, score, newton_start, cee, *learn, e);
    if (!le.ok()) {
      if (unlearned.ok()) unlearned = Status(le.code(), k);
      continue;
    }
    e *= learn->gain;
    const std::int32_t slot = k - learn->lead;
    if (slot >= 0 && !work.put_error(slot, e) && unstored < 0) unstored = slot;
  }
  if (learn != nullptr) {
    for (std::int32_t slot = std::max<std::int32_t>(0, n - learn->lead); slot < n; ++slot) {
      if (!work.put_error(slot, e) && unstored < 0) unstored = slot;
    }
  }
  return Status::success();
}

// The reference's angular velocity at sample k, base frame, rad/s: the slerp segments
// (eq. 11) on either side, averaged (one-sided at the ends).
template <typename S>
[[nodiscard]] inline Vec3<S> reference_angular_velocity(const ReferenceView<S>& ref, std::int32_t k) {
  const std::int32_t n = ref.size();
  const auto segment = [&](std::int32_t i) -> Vec3<S> {
    return quaternion_log<S>(ref.sample_orientation(i + 1) * ref.sample_orientation(i).conjugate()) / ref.dt();
  };
  if (n < 2) return Vec3<S>::Zero();
  if (k <= 0) return segment(0);
  if (k >= n - 1) return segment(n - 2);
  return S(0.5) * (segment(k - 1) + segment(k));
}

// LearningOptions::time_shift_removal: the correction w of sample k less the fraction
// `beta` of its component along the reference's time-shift direction [r_p'; omega_o],
//     delta_t = r_p' . w_p / (|r_p'|^2 + |r_p''| |w_p|),   w -= beta [r_p'; omega_o] delta_t.
// The denominator is eq. (10)'s J_c'' for a point |w_p| off the path on the side r_p''
// bends to: far from a stop it is |r_p'|^2 and, at beta = 1, the position part is the
// orthogonal projection onto the normal plane; where the path stops (a cusp, whose
// closest point sees the error along the approach direction too) delta_t goes to 0 and
// nothing is removed. `orientation` false (C3's line approximation, which compares the
// orientation at the same time): the position part only, the line's own null direction.
template <typename S>
inline void remove_time_shift(const ReferenceView<S>& ref, std::int32_t k, S beta, bool orientation,
                              LearningSample<S>& w) {
  const PathPoint<S> r = ref.evaluate(ref.at_sample(k));
  const Vec3<S> wp = w.template head<3>();
  const S denominator = r.velocity.squaredNorm() + r.acceleration.norm() * wp.norm();
  if (!(denominator > S(0))) return;
  const S delta_t = beta * r.velocity.dot(wp) / denominator;
  w.template head<3>() -= r.velocity * delta_t;
  if (orientation) w.template tail<3>() -= reference_angular_velocity(ref, k) * delta_t;
}

template <typename S>
[[nodiscard]] inline Status check_log(const LearningSample<S>* log, std::int32_t n) {
  return DenseWork<S>::check_samples(log, n);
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

// The state shared by both controllers: the joint reference S (as it is, or in the codes
// of joint_samples.hpp), the filter pad, the kinematics workspace and the best pass so far.
template <typename S, std::int32_t Capacity, std::int32_t PadCapacity, JointStorage Storage = JointStorage::dense>
class IlcBase {
  static_assert(Capacity >= 2, "a learning grid needs at least two samples");
  static_assert(PadCapacity >= 1, "the Q filter needs a pad of at least one sample");
  using Store = std::conditional_t<Storage == JointStorage::dense, DenseJointStore<S, learning_dof, Capacity>,
                                   CompactJointStore<S, learning_dof, Capacity>>;

 public:
  using Sample = LearningSample<S>;
  static constexpr std::int32_t capacity = Capacity;
  static constexpr JointStorage storage = Storage;
  // Bytes of per-sample state (the joint reference; the codes with their share of the
  // blocks' anchors and exponents when compact); the pass log is the caller's.
  static constexpr double bytes_per_sample =
      Storage == JointStorage::dense
          ? double(sizeof(Sample))
          : double(sizeof(Code16<learning_dof>)) + double(sizeof(Sample) + learning_dof) / double(joint_block_size);

  // S^0 = `initial` (usually q_d, the IK of the original reference); forgets the passes.
  // capacity_exceeded (index = Capacity), empty_input (fewer than 2 samples),
  // non_finite_input (index = sample), and with JointStorage::compact out_of_range
  // (index = a sample beyond what the codes hold); nothing written on error.
  [[nodiscard]] Status reset(Span<const Sample> initial) {
    const std::int32_t n = initial.size();
    CONTOUR_TRY(check_size(n));
    CONTOUR_TRY(check_log(initial.data(), n));
    if constexpr (Storage == JointStorage::compact) {
      // out_of_range (index = the sample) for one the codes cannot hold, before anything is written.
      CONTOUR_TRY(Store::check_coding(
          n, [&](std::int32_t k) { return Sample(initial[k]); },
          [](std::int32_t, const Sample&) { return Status::success(); }));
    }
    start(0);
    reference_.begin(n);
    for (std::int32_t k = 0; k < n; ++k) reference_.put(k, initial[k]);
    CONTOUR_TRY(reference_.finish());
    size_ = n;
    return Status::success();
  }

  // S^0 = IK(X) of `ref` sample by sample (joint_reference_by_ik, from `seed`), solved
  // straight into S: a controller whose q_d is not stored elsewhere (DesiredJoints by IK).
  // Forgets the passes. capacity_exceeded (index = Capacity), empty_input (fewer than 2
  // samples), invalid_argument (the reference is not finalized): the controller is then
  // as it was; or the IK's status with the sample as index (`report`: that sample's IK
  // report), and the controller is left empty (size 0).
  [[nodiscard]] Status reset_by_ik(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                                   const JointVector<S, learning_dof>& seed, const IkOptions<S>& options = {},
                                   IkReport<S>* report = nullptr) {
    const std::int32_t n = ref.size();
    CONTOUR_TRY(check_size(n));
    if (!ref.finalized()) return Status(StatusCode::invalid_argument);
    start(0);
    reference_.begin(n);
    CONTOUR_TRY(joint_reference_by_ik_to(
        model, data_, ref, seed, options, [&](std::int32_t k, const Sample& q) { reference_.put(k, q); }, report));
    CONTOUR_TRY(reference_.finish());
    size_ = n;
    return Status::success();
  }

  [[nodiscard]] std::int32_t size() const { return size_; }
  [[nodiscard]] std::int32_t passes() const { return passes_; }
  [[nodiscard]] S best_position_rms() const { return best_position_rms_; }
  [[nodiscard]] S best_orientation_rms() const { return best_orientation_rms_; }
  // The joint input the servo tracks, S^j, as a view of either storage.
  [[nodiscard]] JointSamples<S, learning_dof> joint_samples() const { return reference_.view(size_); }
  // The same as the samples themselves (JointStorage::dense only).
  template <JointStorage T = Storage, std::enable_if_t<T == JointStorage::dense, int> = 0>
  [[nodiscard]] Span<const Sample> joint_reference() const {
    return reference_.span(size_);
  }
  // Sample k of S^j, 0 <= k < size().
  [[nodiscard]] Sample joint_reference(std::int32_t k) const { return reference_.get(k); }

 protected:
  IlcBase() = default;
  ~IlcBase() = default;

  // A new S^0 of n samples: capacity_exceeded (index = Capacity) or empty_input (index = n).
  [[nodiscard]] static Status check_size(std::int32_t n) {
    if (n > Capacity) return Status(StatusCode::capacity_exceeded, Capacity);
    if (n < 2) return Status(StatusCode::empty_input, n);
    return Status::success();
  }
  // S^0 of n samples in place: the passes forgotten.
  void start(std::int32_t n) {
    size_ = n;
    passes_ = 0;
    best_position_rms_ = std::numeric_limits<S>::infinity();
    best_orientation_rms_ = std::numeric_limits<S>::infinity();
  }
  IlcBase(const IlcBase&) = delete;
  IlcBase& operator=(const IlcBase&) = delete;

  // Q of the options on the reference's grid, and its pad: invalid_argument (index =
  // PadCapacity) for a pad beyond it, empty_input (index = pad + 1) for a pass of n
  // samples too short for it, or make_q_filter's status.
  [[nodiscard]] static Status make_filter(const LearningOptions<S>& o, const ReferenceView<S>& ref, std::int32_t n,
                                          Biquad<S>& q, std::int32_t& pad) {
    const Result<Biquad<S>> made = make_q_filter<S>(o.q_cutoff_hz, o.q_zeta, S(1) / ref.dt());
    if (!made.ok()) return made.status();
    q = made.value();
    pad = o.pad > 0 ? o.pad : suggested_pad(q, S(3), PadCapacity);
    if (pad > PadCapacity) return Status(StatusCode::invalid_argument, PadCapacity);
    if (n < pad + 1) return Status(StatusCode::empty_input, pad + 1);
    return Status::success();
  }

  // Checks, pass 1 (the score, and L times the error into the work buffer, shifted by
  // the lead) and the divergence guard; `q` is the options' filter.
  template <typename Work, typename Visitor>
  void measure(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref, Work& work,
               const DesiredJoints<S>* q_d, LearnFrom from, const LearningOptions<S>& o, Visitor& visit,
               LearningReport<S>& r, Biquad<S>& q) {
    r.status = check_learning_options(o);
    if (!r.status.ok()) return;
    const std::int32_t n = size_;
    if (n < 2 || !ref.finalized() || ref.size() != n || work.size() != n || o.lead >= n) {
      r.status = Status(StatusCode::invalid_argument, n);
      return;
    }
    if (o.apply_q) {
      r.status = make_filter(o, ref, n, q, r.pad);
      if (!r.status.ok()) return;
    }
    r.status = work.check();
    if (!r.status.ok()) return;

    IndexAccumulator<S> acc;
    std::int32_t unstored = -1;
    LearningErrorSpec<S> learn;
    learn.from = from;
    learn.q_d = q_d;
    learn.seeds = joint_samples();
    learn.gain = o.gain;
    learn.lead = o.lead;
    learn.learning_window = o.learning_window;
    Status unlearned;
    r.status = measure_pass(model, data_, ref, work, o.cee, &learn, acc, visit, unstored, unlearned);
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
    if (!unlearned.ok()) {
      r.status = unlearned;
    } else if (unstored >= 0) {
      r.status = Status(StatusCode::out_of_range, unstored);
    }
  }

  // LearningForm::accumulated: slot k += u^j[k], the correction the pass tracked
  // (correction(k) of the derived class). out_of_range (index = k) where it does not fit.
  template <typename Work, typename Correction>
  [[nodiscard]] static Status add_correction(Work& work, std::int32_t n, Correction&& correction) {
    for (std::int32_t k = 0; k < n; ++k) {
      const Result<Sample> u = correction(k);
      if (!u.ok()) return Status(u.status().code(), k);
      if (!work.set(k, Sample(work.get(k) + u.value()))) return Status(StatusCode::out_of_range, k);
    }
    return Status::success();
  }

  // Q on the work buffer, zero phase.
  template <typename Work>
  void filter(const Biquad<S>& q, const LearningOptions<S>& o, Work& work, LearningReport<S>& r) {
    if (o.apply_q) r.status = zero_phase_filter_store<S, learning_dof>(q, work, scratch_.span(r.pad), o.q_edge);
  }

  // The update of every controller after its own checks (eq. 23): pass 1 into the work
  // buffer (measure), u^j added in the accumulated form (`correction(k)`, a
  // Result<Sample>), Q, then sample by sample the candidate S^{j+1}[k] of the
  // controller (`candidate(k, current, out)`, a Status), stored, checked against the
  // joint limits and the step bound; S is committed only when every sample passed.
  template <typename Work, typename Visitor, typename Correction, typename Candidate>
  void learn(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref, Work& work,
             const DesiredJoints<S>* q_d, LearnFrom from, const LearningOptions<S>& o, Visitor& visit, Correction&& correction,
             Candidate&& candidate, LearningReport<S>& r) {
    Biquad<S> q;
    measure(model, ref, work, q_d, from, o, visit, r, q);
    if (!r.status.ok()) return;
    if (o.form == LearningForm::accumulated) {
      r.status = add_correction(work, size_, correction);
      if (!r.status.ok()) return;
    }
    filter(q, o, work, r);
    if (!r.status.ok()) return;
    for (std::int32_t k = 0; k < size_; ++k) {
      const Sample current = reference_.get(k);
      Sample next = current;
      r.status = candidate(k, current, next);
      if (!r.status.ok()) return;
      if (!work.put_candidate(k, next, current)) {
        r.status = Status(StatusCode::out_of_range, k);
        return;
      }
      r.status = check_candidate(model, o, work.candidate(k, current), current, k, r.joint);
      if (!r.status.ok()) return;
    }
    if constexpr (Storage == JointStorage::compact) {
      // The same checks on the candidates as the codes will hold them.
      r.status = Store::check_coding(
          size_, [&](std::int32_t k) { return work.candidate(k, reference_.get(k)); },
          [&](std::int32_t k, const Sample& coded) {
            return check_candidate(model, o, coded, reference_.get(k), k, r.joint);
          });
      if (!r.status.ok()) return;
    }
    r.status = work.commit(reference_);
    if (!r.status.ok()) {
      // Not reached for candidates that passed the checks above (check_coding codes them
      // as the commit does); S would then be partly rewritten, so the controller is emptied.
      size_ = 0;
      return;
    }
    r.committed = true;
  }

  Store reference_{};
  ZeroPhaseScratch<S, learning_dof, PadCapacity> scratch_{};
  ChainData<S, learning_dof> data_{};  // the pass's FK, and DesiredJoints' IK between
  std::int32_t size_ = 0;
  std::int32_t passes_ = 0;
  S best_position_rms_ = std::numeric_limits<S>::infinity();
  S best_orientation_rms_ = std::numeric_limits<S>::infinity();
};

}  // namespace detail

namespace detail {
// A read-only dense log, for the score.
template <typename S>
struct DenseReader {
  const LearningSample<S>* log;
  [[nodiscard]] LearningSample<S> joints(std::int32_t k) const { return log[k]; }
  [[nodiscard]] bool put_error(std::int32_t, const LearningSample<S>&) const { return false; }
};

template <typename S, typename Work, typename Visitor>
[[nodiscard]] inline Result<PerformanceIndexes<S>> score_work(const SerialChain<S, learning_dof>& model,
                                                              ChainData<S, learning_dof>& data,
                                                              const ReferenceView<S>& ref, const Work& work,
                                                              const NewtonCeeOptions<S>& cee, Visitor& visit) {
  IndexAccumulator<S> acc;
  std::int32_t unstored = -1;
  Status unlearned;
  CONTOUR_TRY(measure_pass(model, data, ref, work, cee, static_cast<const LearningErrorSpec<S>*>(nullptr), acc,
                           visit, unstored, unlearned));
  return acc.result();
}
}  // namespace detail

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
  return detail::score_work(model, data, ref, detail::DenseReader<S>{log.data()}, cee, visit);
}

// The same for a compact log (compact_log.hpp) of a pass that tracked `tracked` (the
// codes are deviations from it). The log is only read. invalid_argument also for a
// `tracked` of another size or an lsb that is not finite and > 0 (index = the joint).
template <typename S, typename Visitor = detail::NoVisit>
[[nodiscard]] inline Result<PerformanceIndexes<S>> score_pass(const SerialChain<S, learning_dof>& model,
                                                              ChainData<S, learning_dof>& data,
                                                              const ReferenceView<S>& ref,
                                                              const CompactPassLog<S, learning_dof>& log,
                                                              const detail::no_deduce<JointSamples<S, learning_dof>>& tracked,
                                                              const NewtonCeeOptions<S>& cee = {},
                                                              Visitor&& visit = Visitor{}) {
  if (!ref.finalized() || log.size != ref.size() || tracked.size() != ref.size()) {
    return Status(StatusCode::invalid_argument, ref.size());
  }
  const detail::CompactWork<S> work(log, tracked, CompactScales<S>{});
  CONTOUR_TRY(work.check());
  return detail::score_work(model, data, ref, work, cee, visit);
}

// C2: P-type joint-space ILC, S^{j+1} = S^j + Q L (q_d - q^j) (eq. 23 with the joint error).
template <typename S, std::int32_t Capacity, std::int32_t PadCapacity = 256, JointStorage Storage = JointStorage::dense>
class JointIlc : public detail::IlcBase<S, Capacity, PadCapacity, Storage> {
  using Base = detail::IlcBase<S, Capacity, PadCapacity, Storage>;

 public:
  using Sample = typename Base::Sample;

  // After pass j: `log` holds q^j at the reference's grid samples and is consumed as the
  // work buffer; q_d is the original joint reference (a table, or DesiredJoints: a table
  // or the IK of `ref` at each sample). Scored against `ref`.
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           Span<const Sample> q_d, Span<Sample> log, const LearningOptions<S>& options = {},
                           Visitor&& visit = Visitor{}) {
    return update(model, ref, DesiredJoints<S>(q_d), log, options, visit);
  }
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           const DesiredJoints<S>& q_d, Span<Sample> log, const LearningOptions<S>& options = {},
                           Visitor&& visit = Visitor{}) {
    detail::DenseWork<S> work(log);
    return run(model, ref, q_d, work, options, visit);
  }

  // The same from the servo's compact log of a pass that tracked S^j (this controller's
  // joint_reference()); the codes are consumed as the work buffer. The error and the
  // correction are stored as codes of options.compact: out_of_range (index = the
  // sample) when one does not fit (the update is refused, S intact).
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           Span<const Sample> q_d, const CompactPassLog<S, learning_dof>& log,
                           const LearningOptions<S>& options = {}, Visitor&& visit = Visitor{}) {
    return update(model, ref, DesiredJoints<S>(q_d), log, options, visit);
  }
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           const DesiredJoints<S>& q_d, const CompactPassLog<S, learning_dof>& log,
                           const LearningOptions<S>& options = {}, Visitor&& visit = Visitor{}) {
    detail::CompactWork<S> work(log, this->joint_samples(), options.compact);
    work.set_error_lsb(Sample::Constant(options.compact.joint_error));
    return run(model, ref, q_d, work, options, visit);
  }

 private:
  template <typename Work, typename Visitor>
  LearningReport<S> run(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                        const DesiredJoints<S>& q_d, Work& work, const LearningOptions<S>& options, Visitor& visit) {
    LearningReport<S> r;
    if (q_d.size() != this->size_ || (!q_d.stored() && q_d.reference() != &ref)) {
      r.status = Status(StatusCode::invalid_argument, this->size_);
      return r;
    }
    if (q_d.stored()) {
      if (const Status s = detail::check_log(q_d.table().data(), q_d.size()); !s.ok()) {
        r.status = s;
        return r;
      }
    }
    if (!valid(options.compact)) {
      r.status = Status(StatusCode::invalid_argument);
      return r;
    }
    const bool accumulated = options.form == LearningForm::accumulated;
    // u^j = S^j - q_d; the candidate S^j + Q L e (increment) or q_d + Q (u^j + L e)
    // (accumulated). q_d of sample k is read with S^j[k] as its IK seed.
    this->learn(
        model, ref, work, &q_d, detail::LearnFrom::joint, options, visit,
        [&](std::int32_t k) -> Result<Sample> {
          const Sample current = this->reference_.get(k);
          Sample desired;
          CONTOUR_TRY(q_d.at(k, current, this->data_, desired));
          return Sample(current - desired);
        },
        [&](std::int32_t k, const Sample& current, Sample& next) {
          if (!accumulated) {
            next = current + work.get(k);
            return Status::success();
          }
          Sample desired;
          CONTOUR_TRY(q_d.at(k, current, this->data_, desired));
          next = desired + work.get(k);
          return Status::success();
        },
        r);
    return r;
  }
};

// C3 (estimate = line) and C4 (estimate = newton): task-space ILC with compensation into
// the task reference and the joint reference regenerated by inverse kinematics.
template <typename S, std::int32_t Capacity, std::int32_t PadCapacity = 256, JointStorage Storage = JointStorage::dense>
class TaskIlc : public detail::IlcBase<S, Capacity, PadCapacity, Storage> {
  using Base = detail::IlcBase<S, Capacity, PadCapacity, Storage>;

 public:
  using Sample = typename Base::Sample;

  explicit TaskIlc(TaskErrorEstimate estimate = TaskErrorEstimate::newton) : estimate_(estimate) {}

  [[nodiscard]] TaskErrorEstimate estimate() const { return estimate_; }
  void set_estimate(TaskErrorEstimate estimate) { estimate_ = estimate; }

  // The compensated task reference X_c^j of sample k: F(S^j[k]). out_of_range (index = k).
  [[nodiscard]] Status compensated_pose(const SerialChain<S, learning_dof>& model, std::int32_t k,
                                        Pose<S>& out) {
    if (k < 0 || k >= this->size_) return Status(StatusCode::out_of_range, k);
    CONTOUR_TRY(forward_kinematics_pose(model, this->data_, this->reference_.get(k)));
    out = this->data_.tcp;
    return Status::success();
  }

  // After pass j: `log` holds q^j at the reference's grid samples and is consumed as the
  // work buffer. Errors are measured against `ref`, the original reference.
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           Span<Sample> log, const LearningOptions<S>& options = {}, Visitor&& visit = Visitor{}) {
    detail::DenseWork<S> work(log);
    return run(model, ref, work, options, visit);
  }

  // The same from the servo's compact log of a pass that tracked S^j (this controller's
  // joint_reference()); the codes are consumed as the work buffer. The error and the
  // correction are stored as codes of options.compact: out_of_range (index = the
  // sample) when one does not fit (the update is refused, S intact).
  template <typename Visitor = detail::NoVisit>
  LearningReport<S> update(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref,
                           const CompactPassLog<S, learning_dof>& log, const LearningOptions<S>& options = {},
                           Visitor&& visit = Visitor{}) {
    detail::CompactWork<S> work(log, this->joint_samples(), options.compact);
    Sample lsb;
    lsb.template head<3>().setConstant(options.compact.position);
    lsb.template tail<3>().setConstant(options.compact.orientation);
    work.set_error_lsb(lsb);
    return run(model, ref, work, options, visit);
  }

 private:
  template <typename Work, typename Visitor>
  LearningReport<S> run(const SerialChain<S, learning_dof>& model, const ReferenceView<S>& ref, Work& work,
                        const LearningOptions<S>& options, Visitor& visit) {
    LearningReport<S> r;
    if (!valid(options.compact)) {
      r.status = Status(StatusCode::invalid_argument);
      return r;
    }
    const detail::LearnFrom from =
        estimate_ == TaskErrorEstimate::line ? detail::LearnFrom::line : detail::LearnFrom::newton;
    ChainData<S, learning_dof>& data = this->data_;
    const bool accumulated = options.form == LearningForm::accumulated;
    // u^j = X_c^j - X_d: F(S^j[k]) against the reference sample, the rotation as
    // so3_log(R_c R_d^T) (base frame, as the orientation error).
    const auto correction = [&](std::int32_t k) -> Result<Sample> {
      CONTOUR_TRY(forward_kinematics_pose(model, data, this->reference_.get(k)));
      Sample u;
      u.template head<3>() = data.tcp.position - ref.sample_position(k);
      u.template tail<3>() =
          so3_log<S>(Mat3<S>(data.tcp.rotation * ref.sample_orientation(k).toRotationMatrix().transpose()));
      return u;
    };
    // The new task reference: X_c^j + e (increment) or X_d + e (accumulated), the
    // position added, the orientation composed on the left; then its IK, seeded from
    // the previous sample's new solution moved along S^j (the top of this file).
    const auto candidate = [&](std::int32_t k, const Sample& current, Sample& next) -> Status {
      Pose<S> base;
      if (accumulated) {
        base.position = ref.sample_position(k);
        base.rotation = ref.sample_orientation(k).toRotationMatrix();
      } else {
        const Status fk = forward_kinematics_pose(model, data, current);
        if (!fk.ok()) return Status(fk.code(), k);
        base = data.tcp;
      }
      Sample e = work.get(k);
      if (options.time_shift_removal > S(0)) {
        detail::remove_time_shift(ref, k, options.time_shift_removal, from == detail::LearnFrom::newton, e);
      }
      Pose<S> target;
      target.position = base.position + e.template head<3>();
      target.rotation.noalias() = so3_exp<S>(e.template tail<3>()) * base.rotation;
      JointVector<S, learning_dof> seed = current;
      if (k > 0) {
        const Sample before = this->reference_.get(k - 1);
        seed = work.candidate(k - 1, before) + (current - before);
      }
      const Status ik = solve_inverse_kinematics(model, data, target, seed, options.ik, next, &r.ik);
      r.ik_iterations_total += r.ik.iterations;
      r.ik_iterations_max = std::max(r.ik_iterations_max, static_cast<std::int32_t>(r.ik.iterations));
      if (!ik.ok()) {
        if (ik.code() == StatusCode::ik_joint_limit) r.joint = ik.index();
        return Status(ik.code(), k);
      }
      return Status::success();
    };
    this->learn(model, ref, work, static_cast<const DesiredJoints<S>*>(nullptr), from, options, visit, correction,
                candidate, r);
    return r;
  }

  TaskErrorEstimate estimate_;
};

}  // namespace contour
