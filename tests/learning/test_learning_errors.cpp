// The error paths of the learning step (lib/include/contour/learning.hpp) and of the Q
// filter (lib/include/contour/q_filter.hpp), in float and double.
//
// What is checked, and against what:
//  * Every refusal returns its exact StatusCode and the index the documentation gives it
//    (the sample, the joint, the pad capacity, the number of samples needed; -1 where
//    none applies), and the joint reference S is bit for bit what it was (memcmp against
//    a copy taken before). Refusals documented as "before anything is written" also
//    leave the caller's log untouched, and those before the score leave passes() as it
//    was.
//  * The expected sample of a refusal is made by construction: a log that is exact
//    (error 0, code 0) everywhere but at one chosen sample, or the first sample at which
//    the documented rule (S^{j+1} = S^j + L e against the joint limits less the margin)
//    is broken, evaluated here sample by sample.
//  * Q filter: Jury's conditions derived by hand for cut-offs whose coefficients round
//    (a2 = 1 when 2 zeta W is below half an ulp of 1, d = 0 when W^2 underflows, a2 = -1
//    when 2 / (zeta + 1) is), and for every cut-off of a sweep near Nyquist: a filter
//    that is returned satisfies Jury's conditions exactly (evaluated in long double on
//    the stored coefficients), one that is refused is refused with (invalid_argument, 0).
//  * zero_phase_filter_store on a store that refuses its j-th write: the filter stops at
//    that write and names its sample (forward pass: sample j - 1; backward pass, which
//    runs from the last sample down: sample 2n - j), and the samples the backward pass
//    had already finished are those of the unrefused run, bit for bit.
//
// Not reachable through the public API, so not tested here: a null `base` of the compact
// work buffer (always S, or a `tracked` span of ref.size() >= 2 samples, which a Span
// cannot have with a null pointer); a failure of line_contour_error after
// newton_contour_error accepted the same sample (same input checks; its result cannot
// overflow where Newton's did not); forward kinematics of S failing in compensated_pose
// and in the TaskIlc candidate loop (S is finite: reset checks it and only candidates
// that passed the joint-limit comparisons, false for NaN and inf, are committed); the
// pad clamps of ZeroPhaseScratch::span inside an update (the pad is already within
// [1, PadCapacity]); and make_q_filter's isfinite(d) / isfinite(a2) (an overflowing n
// makes d = 0, refused by d > 0 first).
#include <contour/compact_log.hpp>
#include <contour/learning.hpp>
#include <contour/q_filter.hpp>
#include <contour/racer3.hpp>

#include "learning_cases.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace {


// v[k][i], out of line: g++'s -Wnull-dereference cannot always see (it depends on the
// optimization level) that a vector copied from a non-empty one is not empty.
template <typename S>
[[gnu::noinline]] S& element(std::vector<V6<S>>& v, std::int32_t k, int i) {
  return v.at(static_cast<std::size_t>(k))[i];
}

template <typename S>
bool same_bits(const std::vector<V6<S>>& a, const std::vector<V6<S>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(V6<S>)) == 0;
}

// Nothing learned: no pass counted, the joint reference still q_d bit for bit.
template <typename S, typename Learner>
void check_nothing_learned(const std::vector<V6<S>>& q_d, const Learner& learner) {
  CHECK(learner.passes() == 0);
  CHECK(bit_identical(q_d, learner.joint_reference()));
}

// The servo's log lsb for the Racer3 set: 0.1 rad following-error limit / code_limit.
template <typename S>
V6<S> racer3_log_lsb() {
  return V6<S>::Constant(S(0.1) / S(code_limit));
}

// A new reference holding the first `count` samples of `from` (sample `moved` shifted by
// `shift`), finalized or not.
template <typename S>
std::unique_ptr<SampledReference<S, capacity>> copy_reference(const ReferenceView<S>& from, std::int32_t count,
                                                              bool finalize, std::int32_t moved = -1,
                                                              const Vec3<S>& shift = Vec3<S>::Zero()) {
  auto r = std::make_unique<SampledReference<S, capacity>>();
  REQUIRE(r->reset(from.t0(), from.dt()).ok());
  for (std::int32_t k = 0; k < count; ++k) {
    const Vec3<S> p = k == moved ? Vec3<S>(from.sample_position(k) + shift) : from.sample_position(k);
    REQUIRE(r->push_back(p, from.sample_velocity(k), from.sample_orientation(k)).ok());
  }
  if (finalize) REQUIRE(r->finalize().ok());
  return r;
}

enum class Field { gain, growth_bound, position_floor, orientation_floor, joint_limit_margin, max_joint_step, time_shift_removal };

const char* field_name(Field f) {
  switch (f) {
    case Field::gain: return "gain";
    case Field::growth_bound: return "growth_bound";
    case Field::position_floor: return "position_floor";
    case Field::orientation_floor: return "orientation_floor";
    case Field::joint_limit_margin: return "joint_limit_margin";
    case Field::max_joint_step: return "max_joint_step";
    case Field::time_shift_removal: return "time_shift_removal";
  }
  return "?";
}

template <typename S>
void set_field(LearningOptions<S>& o, Field f, S v) {
  switch (f) {
    case Field::gain: o.gain = v; break;
    case Field::growth_bound: o.growth_bound = v; break;
    case Field::position_floor: o.position_floor = v; break;
    case Field::orientation_floor: o.orientation_floor = v; break;
    case Field::joint_limit_margin: o.joint_limit_margin = v; break;
    case Field::max_joint_step: o.max_joint_step = v; break;
    case Field::time_shift_removal: o.time_shift_removal = v; break;
  }
}

// Jury's conditions for z^2 + a1 z + a2 (a1 = d - 1 - a2) on the stored coefficients,
// in long double: |a2| < 1, 1 + a1 + a2 = d > 0, 1 - a1 + a2 = 2 + 2 a2 - d > 0. The
// sums are exact there for coefficients near 1 (64-bit significand).
template <typename S>
bool jury_stable(const Biquad<S>& q) {
  const long double d = static_cast<long double>(q.d), a2 = static_cast<long double>(q.a2);
  return std::isfinite(d) && std::isfinite(a2) && d > 0 && a2 < 1 && a2 > -1 && 2 + 2 * a2 - d > 0;
}

// A sample store that refuses its `refuse_call`-th write (1-based; 0: none) and counts
// the writes; get() returns by value, as the compact work buffer does.
template <typename S>
struct RefusingStore {
  std::vector<V6<S>>* data;
  std::int32_t refuse_call = 0;
  std::int32_t calls = 0;
  [[nodiscard]] std::int32_t size() const { return static_cast<std::int32_t>(data->size()); }
  [[nodiscard]] V6<S> get(std::int32_t k) const { return (*data)[static_cast<std::size_t>(k)]; }
  [[nodiscard]] bool set(std::int32_t k, const V6<S>& v) {
    ++calls;
    if (calls == refuse_call) return false;
    (*data)[static_cast<std::size_t>(k)] = v;
    return true;
  }
};

}  // namespace

TEST_CASE_TEMPLATE("Learning options: each invalid field refuses the update before the log is touched", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  auto joint = std::make_unique<JointIlc<S, capacity>>();
  auto task = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(joint->reset(cspan(c->q_d)).ok());
  REQUIRE(task->reset(cspan(c->q_d)).ok());
  // A pass with a small joint offset, which the default options accept (checked last).
  std::vector<V6<S>> pass = c->q_d;
  for (auto& q : pass) q -= V6<S>::Constant(S(1e-4));
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const struct {
    Field field;
    S value;
  } bad[] = {
      {Field::gain, S(0)},
      {Field::gain, S(-1)},
      {Field::gain, nan},
      {Field::gain, inf},
      {Field::growth_bound, std::nextafter(S(1), S(0))},  // just below 1
      {Field::growth_bound, S(0)},
      {Field::growth_bound, nan},
      {Field::growth_bound, inf},
      {Field::position_floor, S(-1e-9)},
      {Field::position_floor, nan},
      {Field::position_floor, inf},
      {Field::orientation_floor, S(-1e-9)},
      {Field::orientation_floor, nan},
      {Field::orientation_floor, inf},
      {Field::joint_limit_margin, S(-1e-9)},
      {Field::joint_limit_margin, nan},
      {Field::joint_limit_margin, inf},
      {Field::max_joint_step, S(0)},
      {Field::max_joint_step, S(-0.1)},
      {Field::max_joint_step, nan},
      {Field::time_shift_removal, S(-1e-3)},
      {Field::time_shift_removal, std::nextafter(S(1), S(2))},  // just above 1
      {Field::time_shift_removal, nan},
  };
  auto refused_untouched = [&](const LearningOptions<S>& options) {
    std::vector<V6<S>> log = pass;
    const LearningReport<S> rj = joint->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
    CHECK(rj.status == Status(StatusCode::invalid_argument));
    CHECK_FALSE(rj.committed);
    CHECK(rj.pass == 0);
    CHECK(same_bits(log, pass));
    const LearningReport<S> rt = task->update(c->model, c->ref, mspan(log), options);
    CHECK(rt.status == Status(StatusCode::invalid_argument));
    CHECK_FALSE(rt.committed);
    CHECK(rt.pass == 0);
    CHECK(same_bits(log, pass));
  };
  for (const auto& b : bad) {
    CAPTURE(field_name(b.field));
    CAPTURE(static_cast<double>(b.value));
    LearningOptions<S> options;
    set_field(options, b.field, b.value);
    refused_untouched(options);
  }
  {
    CAPTURE("pad = -1");
    LearningOptions<S> options;
    options.pad = -1;
    refused_untouched(options);
  }
  check_nothing_learned(c->q_d, *joint);
  check_nothing_learned(c->q_d, *task);
  // The bounds themselves are valid: growth_bound 1, floors and margin 0.
  LearningOptions<S> edge;
  edge.growth_bound = S(1);
  edge.position_floor = S(0);
  edge.orientation_floor = S(0);
  edge.joint_limit_margin = S(0);
  std::vector<V6<S>> log = pass;
  const LearningReport<S> rj = joint->update(c->model, c->ref, cspan(c->q_d), mspan(log), edge);
  CHECK(rj.status.ok());
  CHECK(rj.committed);
  log = pass;
  const LearningReport<S> rt = task->update(c->model, c->ref, mspan(log), edge);
  CHECK(rt.status.ok());
  CHECK(rt.committed);
}

TEST_CASE_TEMPLATE("Learning update: no grid, an unfinalized or other-sized reference, logs of other sizes", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  std::vector<V6<S>> log = c->q_d;
  for (auto& q : log) q -= V6<S>::Constant(S(1e-4));
  const std::vector<V6<S>> original = log;

  // Before any reset S has no samples: the grid is refused (index = its size, 0).
  {
    auto task = std::make_unique<TaskIlc<S, capacity>>();
    auto joint = std::make_unique<JointIlc<S, capacity>>();
    CHECK(task->joint_reference().size() == 0);
    LearningReport<S> r = task->update(c->model, c->ref, mspan(log));
    CHECK(r.status == Status(StatusCode::invalid_argument, 0));
    // C2: q_d of n samples against S of none; an empty q_d matches S and reaches the grid check.
    r = joint->update(c->model, c->ref, cspan(c->q_d), mspan(log));
    CHECK(r.status == Status(StatusCode::invalid_argument, 0));
    r = joint->update(c->model, c->ref, Span<const V6<S>>(), mspan(log));
    CHECK(r.status == Status(StatusCode::invalid_argument, 0));
    CHECK(task->passes() == 0);
    CHECK(joint->passes() == 0);
    CHECK(same_bits(log, original));
  }

  auto task = std::make_unique<TaskIlc<S, capacity>>();
  auto joint = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(task->reset(cspan(c->q_d)).ok());
  REQUIRE(joint->reset(cspan(c->q_d)).ok());
  // reset with fewer than two samples: empty_input naming the count; S, its size and the
  // pass count as they were (one pass measured first).
  {
    std::vector<V6<S>> first = original;
    const LearningReport<S> r = task->update(c->model, c->ref, mspan(first));
    REQUIRE(r.committed);
    const auto before = joint_reference_copy<TaskIlc<S, capacity>, S>(*task);
    CHECK(task->reset(Span<const V6<S>>(c->q_d.data(), 1)) == Status(StatusCode::empty_input, 1));
    CHECK(task->reset(Span<const V6<S>>()) == Status(StatusCode::empty_input, 0));
    CHECK(task->size() == n);
    CHECK(task->passes() == 1);
    CHECK(bit_identical(before, task->joint_reference()));
    REQUIRE(task->reset(cspan(c->q_d)).ok());
    CHECK(task->passes() == 0);
  }

  auto unfinalized = copy_reference(c->ref, n, false);
  auto shorter = copy_reference(c->ref, n - 1, true);
  std::vector<V6<S>> longer_log = original;
  longer_log.push_back(original.back());
  const std::vector<V6<S>> longer_original = longer_log;
  LearningReport<S> r = task->update(c->model, *unfinalized, mspan(log));
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  r = joint->update(c->model, *unfinalized, cspan(c->q_d), mspan(log));
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  r = task->update(c->model, *shorter, mspan(log));
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  r = task->update(c->model, c->ref, Span<V6<S>>(log.data(), n - 1));
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  r = task->update(c->model, c->ref, mspan(longer_log));
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  r = joint->update(c->model, c->ref, cspan(c->q_d), mspan(longer_log));
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  CHECK(same_bits(log, original));
  CHECK(same_bits(longer_log, longer_original));
  // A compact log one sample short.
  Codes codes(static_cast<std::size_t>(n), Code16<6>{});
  const Codes codes_before = codes;
  CompactPassLog<S, 6> short_log = pass_log(codes, racer3_log_lsb<S>());
  short_log.size = n - 1;
  r = task->update(c->model, c->ref, short_log);
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  r = joint->update(c->model, c->ref, cspan(c->q_d), short_log);
  CHECK(r.status == Status(StatusCode::invalid_argument, n));
  CHECK(codes == codes_before);
  check_nothing_learned(c->q_d, *task);
  check_nothing_learned(c->q_d, *joint);
}

TEST_CASE_TEMPLATE("Learning update: a pad above PadCapacity, or a pass shorter than pad + 1, is refused", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  std::vector<V6<S>> pass = c->q_d;
  for (auto& q : pass) q -= V6<S>::Constant(S(1e-4));
  // PadCapacity 8: pad 9 names the capacity; pad 8 is used as it is; the suggested pad
  // (23 at 500 Hz: 3 time constants 1 / (zeta wn T) = 3 x 7.58 samples) is capped at 8.
  {
    auto ilc = std::make_unique<TaskIlc<S, capacity, 8>>();
    REQUIRE(ilc->reset(cspan(c->q_d)).ok());
    LearningOptions<S> options;
    options.pad = 9;
    std::vector<V6<S>> log = pass;
    LearningReport<S> r = ilc->update(c->model, c->ref, mspan(log), options);
    CHECK(r.status == Status(StatusCode::invalid_argument, 8));
    r = ilc->update(c->model, c->ref, Span<V6<S>>(log.data(), c->ref.size() - 1));
    CHECK(r.status == Status(StatusCode::invalid_argument, c->ref.size()));
    CHECK(same_bits(log, pass));
    CHECK(ilc->passes() == 0);
    CHECK(bit_identical(c->q_d, ilc->joint_reference()));
    options.pad = 8;
    r = ilc->update(c->model, c->ref, mspan(log), options);
    CHECK(r.status.ok());
    CHECK(r.pad == 8);
    log = pass;
    options.pad = 0;
    r = ilc->update(c->model, c->ref, mspan(log), options);
    CHECK(r.status.ok());
    CHECK(r.pad == 8);
  }
  // A 12-sample grid: pad 11 fits (12 = pad + 1 samples), pad 12 does not (13 needed), nor
  // the suggested 23 (24 needed). Without Q the pad is not used at all.
  {
    const std::int32_t m = 12;
    auto ref = copy_reference(c->ref, m, true);
    const std::vector<V6<S>> s0(c->q_d.begin(), c->q_d.begin() + m);
    const std::vector<V6<S>> short_pass(pass.begin(), pass.begin() + m);
    auto ilc = std::make_unique<TaskIlc<S, capacity>>();
    REQUIRE(ilc->reset(cspan(s0)).ok());
    LearningOptions<S> options;
    std::vector<V6<S>> log = short_pass;
    LearningReport<S> r = ilc->update(c->model, *ref, mspan(log), options);
    CHECK(r.status == Status(StatusCode::empty_input, 24));
    CHECK(r.pad == 23);
    options.pad = 12;
    r = ilc->update(c->model, *ref, mspan(log), options);
    CHECK(r.status == Status(StatusCode::empty_input, 13));
    CHECK(same_bits(log, short_pass));
    CHECK(ilc->passes() == 0);
    CHECK(bit_identical(s0, ilc->joint_reference()));
    options.pad = 11;
    r = ilc->update(c->model, *ref, mspan(log), options);
    CHECK(r.status.ok());
    CHECK(r.committed);
    log = short_pass;
    options.pad = 100000;
    options.apply_q = false;
    r = ilc->update(c->model, *ref, mspan(log), options);
    CHECK(r.status.ok());
    CHECK(r.pad == 0);
  }
}

TEST_CASE_TEMPLATE("Learning update and score_pass: a failure of kinematics or of the Newton CEE names the sample", S,
                   float, double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  ChainData<S, 6> data;
  // Forward kinematics: a compact log with the largest finite lsb, code 0 everywhere (the
  // joints are S[k] exactly) but 2 at sample k0, where the joint is 2 x max = inf.
  {
    const std::int32_t k0 = 417;
    Code16<6> bump{};
    bump[3] = 2;
    Codes codes;
    for (std::int32_t k = 0; k < n; ++k) codes.push_back(k == k0 ? bump : Code16<6>{});
    const Codes original = codes;
    const V6<S> huge = V6<S>::Constant(std::numeric_limits<S>::max());
    for (const TaskErrorEstimate estimate : {TaskErrorEstimate::newton, TaskErrorEstimate::line}) {
      CAPTURE(static_cast<int>(estimate));
      auto task = std::make_unique<TaskIlc<S, capacity>>(estimate);
      REQUIRE(task->reset(cspan(c->q_d)).ok());
      codes = original;
      const LearningReport<S> r = task->update(c->model, c->ref, pass_log(codes, huge));
      CHECK(r.status == Status(StatusCode::non_finite_input, k0));
      CHECK_FALSE(r.committed);
      CHECK(task->passes() == 0);  // the pass was not scored
      CHECK(bit_identical(c->q_d, task->joint_reference()));
    }
    auto joint = std::make_unique<JointIlc<S, capacity>>();
    REQUIRE(joint->reset(cspan(c->q_d)).ok());
    codes = original;
    const LearningReport<S> r = joint->update(c->model, c->ref, cspan(c->q_d), pass_log(codes, huge));
    CHECK(r.status == Status(StatusCode::non_finite_input, k0));
    CHECK(joint->passes() == 0);
    CHECK(bit_identical(c->q_d, joint->joint_reference()));
    // score_pass reads the same log without writing it.
    codes = original;
    const Result<PerformanceIndexes<S>> scored = score_pass(c->model, data, c->ref, pass_log(codes, huge), cspan(c->q_d));
    CHECK(scored.status() == Status(StatusCode::non_finite_input, k0));
    CHECK(codes == original);
  }
  // The Newton CEE refuses its options at the first sample scored.
  NewtonCeeOptions<S> bad_cee[5];
  bad_cee[0].window = S(0);
  bad_cee[1].window = std::numeric_limits<S>::infinity();
  bad_cee[2].step_size = std::numeric_limits<S>::quiet_NaN();
  bad_cee[3].tolerance = S(0);
  bad_cee[4].max_iterations = -1;
  std::vector<V6<S>> pass = c->q_d;
  for (auto& q : pass) q -= V6<S>::Constant(S(1e-4));
  auto task = std::make_unique<TaskIlc<S, capacity>>(TaskErrorEstimate::line);
  auto joint = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(task->reset(cspan(c->q_d)).ok());
  REQUIRE(joint->reset(cspan(c->q_d)).ok());
  for (int i = 0; i < 5; ++i) {
    CAPTURE(i);
    LearningOptions<S> options;
    options.cee = bad_cee[i];
    std::vector<V6<S>> log = pass;
    LearningReport<S> r = task->update(c->model, c->ref, mspan(log), options);
    CHECK(r.status == Status(StatusCode::invalid_argument, 0));
    log = pass;
    r = joint->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
    CHECK(r.status == Status(StatusCode::invalid_argument, 0));
    const Result<PerformanceIndexes<S>> scored = score_pass(c->model, data, c->ref, cspan(pass), bad_cee[i]);
    CHECK(scored.status() == Status(StatusCode::invalid_argument, 0));
  }
  check_nothing_learned(c->q_d, *task);
  check_nothing_learned(c->q_d, *joint);
}

TEST_CASE_TEMPLATE("score_pass and compact updates: sizes, unfinalized references, bad logs and lsb are refused", S,
                   float, double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  ChainData<S, 6> data;
  auto unfinalized = copy_reference(c->ref, n, false);
  // Dense.
  CHECK(score_pass(c->model, data, *unfinalized, cspan(c->q_d)).status() == Status(StatusCode::invalid_argument, n));
  CHECK(score_pass(c->model, data, c->ref, Span<const V6<S>>(c->q_d.data(), n - 1)).status() ==
        Status(StatusCode::invalid_argument, n));
  std::vector<V6<S>> log = c->q_d;
  element(log, 600, 2) = std::numeric_limits<S>::quiet_NaN();
  CHECK(score_pass(c->model, data, c->ref, cspan(log)).status() == Status(StatusCode::non_finite_input, 600));
  log = c->q_d;
  element(log, n - 1, 5) = -std::numeric_limits<S>::infinity();
  CHECK(score_pass(c->model, data, c->ref, cspan(log)).status() == Status(StatusCode::non_finite_input, n - 1));

  // Compact: codes 0 against tracked = q_d decode to q_d exactly, so the score is the
  // dense score of q_d bit for bit.
  const V6<S> lsb = racer3_log_lsb<S>();
  Codes codes(static_cast<std::size_t>(n), Code16<6>{});
  const Codes original = codes;
  const Result<PerformanceIndexes<S>> dense = score_pass(c->model, data, c->ref, cspan(c->q_d));
  const Result<PerformanceIndexes<S>> compact = score_pass(c->model, data, c->ref, pass_log(codes, lsb), cspan(c->q_d));
  REQUIRE(dense.ok());
  REQUIRE(compact.ok());
  CHECK(compact.value().eps_p_rms == dense.value().eps_p_rms);
  CHECK(compact.value().eps_p_max == dense.value().eps_p_max);
  CHECK(compact.value().dpsi_rms == dense.value().dpsi_rms);
  CHECK(score_pass(c->model, data, *unfinalized, pass_log(codes, lsb), cspan(c->q_d)).status() ==
        Status(StatusCode::invalid_argument, n));
  CompactPassLog<S, 6> short_log = pass_log(codes, lsb);
  short_log.size = n - 1;
  CHECK(score_pass(c->model, data, c->ref, short_log, cspan(c->q_d)).status() == Status(StatusCode::invalid_argument, n));
  CHECK(score_pass(c->model, data, c->ref, pass_log(codes, lsb), Span<const V6<S>>(c->q_d.data(), n - 1)).status() ==
        Status(StatusCode::invalid_argument, n));
  CompactPassLog<S, 6> no_codes = pass_log(codes, lsb);
  no_codes.codes = nullptr;
  CHECK(score_pass(c->model, data, c->ref, no_codes, cspan(c->q_d)).status() == Status(StatusCode::invalid_argument));

  // An lsb that is not finite and > 0 names its joint, in score_pass and in both updates.
  auto task = std::make_unique<TaskIlc<S, capacity>>();
  auto joint = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(task->reset(cspan(c->q_d)).ok());
  REQUIRE(joint->reset(cspan(c->q_d)).ok());
  const struct {
    int joint;
    S value;
  } bad_lsb[] = {{0, std::numeric_limits<S>::quiet_NaN()},
                 {5, std::numeric_limits<S>::infinity()},
                 {2, -lsb[2]},
                 {1, S(0)}};
  for (const auto& b : bad_lsb) {
    CAPTURE(b.joint);
    CompactPassLog<S, 6> bad = pass_log(codes, lsb);
    bad.lsb[b.joint] = b.value;
    CHECK(score_pass(c->model, data, c->ref, bad, cspan(c->q_d)).status() == Status(StatusCode::invalid_argument, b.joint));
    LearningReport<S> r = task->update(c->model, c->ref, bad);
    CHECK(r.status == Status(StatusCode::invalid_argument, b.joint));
    r = joint->update(c->model, c->ref, cspan(c->q_d), bad);
    CHECK(r.status == Status(StatusCode::invalid_argument, b.joint));
  }
  LearningReport<S> r = joint->update(c->model, c->ref, cspan(c->q_d), no_codes);
  CHECK(r.status == Status(StatusCode::invalid_argument));
  CHECK(codes == original);
  check_nothing_learned(c->q_d, *task);
  check_nothing_learned(c->q_d, *joint);
}

TEST_CASE_TEMPLATE("Guard: the orientation clause and the position clause each refuse a pass on their own", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  auto ilc = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  // Pass 1 measures q_d itself: both rms at the IK floor.
  std::vector<V6<S>> log = c->q_d;
  const LearningReport<S> first = ilc->update(c->model, c->ref, mspan(log));
  REQUIRE(first.committed);
  const S best_p = first.best_position_rms, best_o = first.best_orientation_rms;
  const auto rotation = [](double, Vec3<S>& dp, Vec3<S>& dw) {
    dp.setZero();
    dw = Vec3<S>(S(1.2e-3), S(-1.6e-3), S(0));  // 2 mrad about a fixed axis
  };
  const auto translation = [](double, Vec3<S>& dp, Vec3<S>& dw) {
    dp = Vec3<S>(S(1e-3), S(-1e-3), S(5e-4));
    dw.setZero();
  };
  // A 2 mrad rotation: the orientation rms grows far past 1.5 x best + 1e-5 rad while the
  // position clause cannot trip (position_floor 1 m).
  LearningOptions<S> options;
  options.position_floor = S(1);
  auto before = joint_reference_copy<TaskIlc<S, capacity>, S>(*ilc);
  pose_offset_plant(*c, ilc->joint_reference(), rotation, log);
  LearningReport<S> r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status == Status(StatusCode::learning_diverged));
  CHECK_FALSE(r.committed);
  CHECK(r.orientation_rms > options.growth_bound * best_o + options.orientation_floor);
  CHECK(r.position_rms <= options.growth_bound * best_p + options.position_floor);
  CHECK(r.pass == 2);
  CHECK(r.best_orientation_rms == best_o);  // the pass counted, the best is still pass 1
  CHECK(bit_identical(before, ilc->joint_reference()));
  // A millimetre translation with the orientation clause out of reach (1 rad).
  options = LearningOptions<S>{};
  options.orientation_floor = S(1);
  pose_offset_plant(*c, ilc->joint_reference(), translation, log);
  r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status == Status(StatusCode::learning_diverged));
  CHECK(r.position_rms > options.growth_bound * best_p + options.position_floor);
  CHECK(r.orientation_rms <= options.growth_bound * best_o + options.orientation_floor);
  CHECK(r.pass == 3);
  CHECK(bit_identical(before, ilc->joint_reference()));
  // With both clauses out of reach the rotation pass is learned.
  options.position_floor = S(1);
  pose_offset_plant(*c, ilc->joint_reference(), rotation, log);
  r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status.ok());
  CHECK(r.committed);
  CHECK(ilc->passes() == 4);
}

TEST_CASE_TEMPLATE("C2: a joint error beyond the filter's range, or past the lower joint limit, names its sample", S,
                   float, double) {
  auto c = make_case<S>(2, 500);
  auto ilc = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  // q = q_d + big at joint 1 of samples 300 and 700: e = q_d - q = -big there, beyond the
  // filter's sqrt(max) (1.8e19 in float, 1.3e154 in double), 0 elsewhere. The log is
  // finite, so forward kinematics and the score accept it (the pass counts).
  const S big = is_double<S> ? S(1e160) : S(1e20);
  std::vector<V6<S>> pass = c->q_d;
  element(pass, 300, 1) += big;
  element(pass, 700, 1) += big;
  std::vector<V6<S>> log = pass;
  LearningReport<S> r = ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log));
  CHECK(r.status == Status(StatusCode::out_of_range, 300));
  CHECK_FALSE(r.committed);
  CHECK(r.pass == 1);
  CHECK(bit_identical(c->q_d, ilc->joint_reference()));
  // Without Q the candidate q_d - big is below joint 1's lower limit at sample 300.
  LearningOptions<S> options;
  options.apply_q = false;
  log = pass;
  r = ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
  CHECK(r.status == Status(StatusCode::ik_joint_limit, 300));
  CHECK(r.joint == 1);
  CHECK(bit_identical(c->q_d, ilc->joint_reference()));
}

TEST_CASE_TEMPLATE("Guard: the lower joint limit and its margin are refused naming sample and joint", S, float,
                   double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  // Joint 3 (index 2) against a lower limit 10 mrad below its smallest value in q_d, and
  // a dip of 20 mrad where it is smallest.
  S q_min = S(1e9);
  std::int32_t k_min = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    if (c->q_d[static_cast<std::size_t>(k)][2] < q_min) q_min = c->q_d[static_cast<std::size_t>(k)][2], k_min = k;
  }
  SerialChain<S, 6> tight = c->model;
  tight.joints[2].q_min = q_min - S(0.01);
  const auto dip = [k_min](std::int32_t k) {
    return S(0.02) * static_cast<S>(std::exp(-0.5 * std::pow((k - k_min) / 30.0, 2)));
  };
  // q = S + dip, so e = q_d - q and the candidate S + L e (L = 1, no Q) sits about `dip`
  // below q_d: the expected sample is the first whose candidate, formed as the rule
  // says, is below the limit (plus the margin).
  std::vector<V6<S>> pass = c->q_d;
  for (std::int32_t k = 0; k < n; ++k) element(pass, k, 2) += dip(k);
  auto first_below = [&](S margin) {
    for (std::int32_t k = 0; k < n; ++k) {
      const S s = c->q_d[static_cast<std::size_t>(k)][2];
      const S candidate = s + S(1) * (s - pass[static_cast<std::size_t>(k)][2]);
      if (!(candidate >= tight.joints[2].q_min + margin)) return k;
    }
    return std::int32_t(-1);
  };
  auto ilc = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  LearningOptions<S> options;
  options.apply_q = false;
  for (const S margin : {S(0), S(0.015)}) {
    CAPTURE(static_cast<double>(margin));
    options.joint_limit_margin = margin;
    const std::int32_t expected = first_below(margin);
    REQUIRE(expected >= 0);
    REQUIRE(expected <= k_min);
    std::vector<V6<S>> log = pass;
    const LearningReport<S> r = ilc->update(tight, c->ref, cspan(c->q_d), mspan(log), options);
    CHECK(r.status == Status(StatusCode::ik_joint_limit, expected));
    CHECK(r.joint == 2);
    CHECK(bit_identical(c->q_d, ilc->joint_reference()));
    MESSAGE(precision<S>(), ": margin ", static_cast<double>(margin), " rad: lower limit crossed at sample ", expected,
            " (dip centred at ", k_min, ")");
  }
  // The same pass against the untightened model is learned.
  std::vector<V6<S>> log = pass;
  options.joint_limit_margin = S(0);
  const LearningReport<S> r = ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
  CHECK(r.status.ok());
}

TEST_CASE_TEMPLATE("Guard: a TaskIlc joint step above max_joint_step is refused at its sample", S, float, double) {
  auto c = make_case<S>(2, 500);
  auto ilc = std::make_unique<TaskIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  // The pass is q_d (error at the IK floor: the regenerated samples move by micro-radians
  // at most) but for sample k0, where joint 2 is 2 mrad off: the TCP is about a millimetre
  // and 2 mrad away there, and its correction moves joints by milliradians. Without Q
  // nothing spreads to the neighbours, so a step bound of 0.1 mrad is first broken at k0.
  const std::int32_t k0 = 640;
  std::vector<V6<S>> pass = c->q_d;
  element(pass, k0, 1) += S(2e-3);
  LearningOptions<S> options;
  options.apply_q = false;
  options.max_joint_step = S(1e-4);
  std::vector<V6<S>> log = pass;
  LearningReport<S> r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status == Status(StatusCode::learning_rejected, k0));
  CHECK(r.joint >= 0);
  CHECK(r.joint < 6);
  CHECK_FALSE(r.committed);
  CHECK(bit_identical(c->q_d, ilc->joint_reference()));
  // The default bound (0.25 rad) lets the same pass through.
  options.max_joint_step = LearningOptions<S>{}.max_joint_step;
  log = pass;
  r = ilc->update(c->model, c->ref, mspan(log), options);
  CHECK(r.status.ok());
  CHECK(r.committed);
}

TEST_CASE_TEMPLATE("C2: a non-finite q_d, invalid compact scales, and a correction beyond its codes are refused", S,
                   float, double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  auto ilc = std::make_unique<JointIlc<S, capacity>>();
  REQUIRE(ilc->reset(cspan(c->q_d)).ok());
  std::vector<V6<S>> pass = c->q_d;
  for (auto& q : pass) q -= V6<S>::Constant(S(1e-4));
  // q_d is checked before anything is written.
  for (const std::int32_t bad : {321, 0, n - 1}) {
    CAPTURE(bad);
    std::vector<V6<S>> q_d = c->q_d;
    element(q_d, bad, bad % 6) =
        bad == 0 ? std::numeric_limits<S>::infinity() : std::numeric_limits<S>::quiet_NaN();
    std::vector<V6<S>> log = pass;
    const LearningReport<S> r = ilc->update(c->model, c->ref, cspan(q_d), mspan(log));
    CHECK(r.status == Status(StatusCode::non_finite_input, bad));
    CHECK(same_bits(log, pass));
  }
  // Compact scales are options of every update, dense ones included.
  for (int which = 0; which < 4; ++which) {
    CAPTURE(which);
    LearningOptions<S> options;
    if (which == 0) options.compact.joint_error = S(0);
    if (which == 1) options.compact.correction = std::numeric_limits<S>::quiet_NaN();
    if (which == 2) options.compact.position = S(-1e-6);
    if (which == 3) options.compact.orientation = std::numeric_limits<S>::infinity();
    std::vector<V6<S>> log = pass;
    const LearningReport<S> r = ilc->update(c->model, c->ref, cspan(c->q_d), mspan(log), options);
    CHECK(r.status == Status(StatusCode::invalid_argument));
    CHECK(same_bits(log, pass));
  }
  CHECK(ilc->passes() == 0);
  CHECK(bit_identical(c->q_d, ilc->joint_reference()));
  // Compact log of a pass that tracked S = q_d: code 0 (q = S exactly, e = 0) before
  // sample k0, 100 codes (0.31 mrad) on joint 5 from k0 on. Without Q and with L = 1 the
  // correction is e itself: 0 before k0, and from k0 on 0.31 mrad, which fits the error
  // codes (lsb 1.9 urad) but not correction codes of 1e-9 rad (+-32 urad).
  const std::int32_t k0 = 555;
  Code16<6> step{};
  step[4] = 100;
  Codes codes;
  for (std::int32_t k = 0; k < n; ++k) codes.push_back(k < k0 ? Code16<6>{} : step);
  LearningOptions<S> options;
  options.apply_q = false;
  options.compact.correction = S(1e-9);
  const LearningReport<S> r = ilc->update(c->model, c->ref, cspan(c->q_d), pass_log(codes, racer3_log_lsb<S>()), options);
  CHECK(r.status == Status(StatusCode::out_of_range, k0));
  CHECK_FALSE(r.committed);
  CHECK(r.pass == 1);
  CHECK(bit_identical(c->q_d, ilc->joint_reference()));
}

TEST_CASE_TEMPLATE("TaskIlc: set_estimate selects the learned error; compensated_pose refuses samples outside S", S,
                   float, double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  auto newton = std::make_unique<TaskIlc<S, capacity>>();
  auto line = std::make_unique<TaskIlc<S, capacity>>(TaskErrorEstimate::line);
  auto switched = std::make_unique<TaskIlc<S, capacity>>();
  CHECK(newton->estimate() == TaskErrorEstimate::newton);
  CHECK(line->estimate() == TaskErrorEstimate::line);
  switched->set_estimate(TaskErrorEstimate::line);
  CHECK(switched->estimate() == TaskErrorEstimate::line);
  REQUIRE(newton->reset(cspan(c->q_d)).ok());
  REQUIRE(line->reset(cspan(c->q_d)).ok());
  REQUIRE(switched->reset(cspan(c->q_d)).ok());
  // A pass lagging the reference by two samples: the Newton error (synchronized at t*)
  // and the line error (tangent-normal part, orientation at the sample's own time) differ.
  std::vector<V6<S>> pass(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) pass[static_cast<std::size_t>(k)] = c->q_d[static_cast<std::size_t>(std::max(k - 2, 0))];
  std::vector<V6<S>> log = pass;
  REQUIRE(newton->update(c->model, c->ref, mspan(log)).committed);
  log = pass;
  REQUIRE(line->update(c->model, c->ref, mspan(log)).committed);
  log = pass;
  REQUIRE(switched->update(c->model, c->ref, mspan(log)).committed);
  const auto s_line = joint_reference_copy<TaskIlc<S, capacity>, S>(*line);
  CHECK(bit_identical(s_line, switched->joint_reference()));
  CHECK_FALSE(bit_identical(s_line, newton->joint_reference()));
  switched->set_estimate(TaskErrorEstimate::newton);
  CHECK(switched->estimate() == TaskErrorEstimate::newton);
  // compensated_pose: out_of_range naming the sample, the output untouched.
  Pose<S> out;
  out.position = Vec3<S>(S(7), S(8), S(9));
  const Pose<S> sentinel = out;
  CHECK(newton->compensated_pose(c->model, -1, out) == Status(StatusCode::out_of_range, -1));
  CHECK(newton->compensated_pose(c->model, n, out) == Status(StatusCode::out_of_range, n));
  CHECK(out.position == sentinel.position);
  CHECK(out.rotation == sentinel.rotation);
  REQUIRE(newton->compensated_pose(c->model, n - 1, out).ok());
  ChainData<S, 6> data;
  REQUIRE(forward_kinematics(c->model, data, JointVector<S, 6>(newton->joint_reference(n - 1))).ok());
  CHECK(out.position == data.tcp.position);  // X_c = F(S), the same arithmetic
}

TEST_CASE_TEMPLATE("joint_reference_by_ik: the output size, and an IK failure naming its sample", S, float, double) {
  auto c = make_case<S>(2, 500);
  const std::int32_t n = c->ref.size();
  ChainData<S, 6> data;
  const IkOptions<S> ik{};
  const std::vector<V6<S>> sentinel(static_cast<std::size_t>(n), V6<S>::Constant(S(7)));
  std::vector<V6<S>> out = sentinel;
  CHECK(joint_reference_by_ik(c->model, data, c->ref, racer3::contour_seed<S>(), ik, Span<V6<S>>(out.data(), n - 1)) ==
        Status(StatusCode::invalid_argument, n));
  CHECK(same_bits(out, sentinel));
  // Invalid IK options: the IK's own status at sample 0.
  IkOptions<S> no_iterations;
  no_iterations.max_iterations = 0;
  CHECK(joint_reference_by_ik(c->model, data, c->ref, racer3::contour_seed<S>(), no_iterations, mspan(out)) ==
        Status(StatusCode::invalid_argument, 0));
  CHECK(same_bits(out, sentinel));
  // The whole reference: every sample solved to the IK tolerance.
  REQUIRE(joint_reference_by_ik(c->model, data, c->ref, racer3::contour_seed<S>(), ik, mspan(out)).ok());
  auto solved_within_tolerance = [&](const ReferenceView<S>& ref, std::int32_t k) {
    if (!forward_kinematics(c->model, data, JointVector<S, 6>(out[static_cast<std::size_t>(k)])).ok()) return false;
    const Vec6<S> e = pose_error(reference_pose(ref, k), data.tcp);
    return e.template head<3>().norm() <= ik.position_tolerance && e.template tail<3>().norm() <= ik.orientation_tolerance;
  };
  std::int32_t unsolved = 0;
  for (std::int32_t k = 0; k < n; ++k) unsolved += solved_within_tolerance(c->ref, k) ? 0 : 1;
  CHECK(unsolved == 0);
  // Sample k0 moved 2 m up, out of the arm's reach (0.76 m from the shoulder): the IK
  // fails there after its iteration cap; out[0, k0) holds solutions, the rest is untouched.
  const std::int32_t k0 = 480;
  auto moved = copy_reference(c->ref, n, true, k0, Vec3<S>(S(0), S(0), S(2)));
  out = sentinel;
  IkReport<S> report;
  const Status st = joint_reference_by_ik(c->model, data, *moved, racer3::contour_seed<S>(), ik, mspan(out), &report);
  CHECK(st.index() == k0);
  CHECK((st.code() == StatusCode::ik_not_converged || st.code() == StatusCode::ik_singular));
  CHECK(report.iterations == ik.max_iterations);
  CHECK(report.position_error > S(1));
  unsolved = 0;
  for (std::int32_t k = 0; k < k0; ++k) unsolved += solved_within_tolerance(*moved, k) ? 0 : 1;
  CHECK(unsolved == 0);
  CHECK(std::memcmp(out.data() + k0, sentinel.data() + k0, static_cast<std::size_t>(n - k0) * sizeof(V6<S>)) == 0);
}

TEST_CASE_TEMPLATE("make_q_filter: Jury's check refuses coefficients that round a pole onto the unit circle", S, float,
                   double) {
  const S eps = std::numeric_limits<S>::epsilon();
  const S fs = S(1000);
  // W = tan(pi fc / fs) = 0.031 eps: 2 zeta W = 0.044 eps is below half an ulp on either
  // side of 1, so 1 -+ 2 zeta W + W^2 both round to 1 and a2 = 1, a pole pair on the circle.
  CHECK(make_q_filter<S>(fs * eps / S(100), S(0.7), fs).status() == Status(StatusCode::invalid_argument, 0));
  // W = 3e4 eps: a2 = 1 - 4 zeta W is below 1 by about 10^5 ulps, the filter is accepted.
  const Result<Biquad<S>> low = make_q_filter<S>(fs * eps * S(1e4), S(0.7), fs);
  REQUIRE(low.ok());
  CHECK(jury_stable(low.value()));
  // W ~ 3.7e-38 (float) / 7e-308 (double): W^2 underflows to 0, and so does d = 4 W^2 / n.
  CHECK(make_q_filter<S>(fs * std::numeric_limits<S>::min(), S(0.7), fs).status() ==
        Status(StatusCode::invalid_argument, 0));
  // W = 1 (fc = fs / 4): a2 = (2 - 2 zeta) / (2 + 2 zeta) = -1 + 2 / (zeta + 1), which
  // rounds to -1 for zeta = 1 / eps^2 (2 eps^2 is far below the ulp there): a real pole on -1.
  CHECK(make_q_filter<S>(fs / S(4), S(1) / (eps * eps), fs).status() == Status(StatusCode::invalid_argument, 0));
  // zeta = max: 2 zeta W overflows, n = inf, d = 0.
  CHECK(make_q_filter<S>(fs / S(4), std::numeric_limits<S>::max(), fs).status() ==
        Status(StatusCode::invalid_argument, 0));
  // The argument checks come first: cut-off not finite or not positive (index 0).
  CHECK(make_q_filter<S>(S(0), S(0.7), fs).status() == Status(StatusCode::invalid_argument, 0));
  CHECK(make_q_filter<S>(-std::numeric_limits<S>::min(), S(0.7), fs).status() == Status(StatusCode::invalid_argument, 0));
  CHECK(make_q_filter<S>(std::numeric_limits<S>::quiet_NaN(), S(0.7), fs).status() ==
        Status(StatusCode::invalid_argument, 0));
  // zeta: 1e-3 is the smallest accepted.
  CHECK(make_q_filter<S>(S(15), S(1e-3), fs).ok());
  CHECK(make_q_filter<S>(S(15), std::nextafter(S(1e-3), S(0)), fs).status() == Status(StatusCode::invalid_argument, 1));
  CHECK(make_q_filter<S>(S(15), std::numeric_limits<S>::infinity(), fs).status() ==
        Status(StatusCode::invalid_argument, 1));
  CHECK(make_q_filter<S>(S(15), S(0.7), std::numeric_limits<S>::quiet_NaN()).status() ==
        Status(StatusCode::invalid_argument, 2));

  // Near Nyquist W = tan(pi fc / fs) grows without bound, 1 - a1 + a2 = 4 / n shrinks
  // below the roundoff of d and a2 (and in float pi rounded up can push the tangent past
  // pi / 2). Whatever the rounding, a returned filter satisfies Jury's conditions on its
  // stored coefficients and a refused one says (invalid_argument, 0).
  std::vector<S> cutoffs;
  if (is_double<S>) {
    for (int i = 0; i < 4000; ++i) cutoffs.push_back(S(499.9) + S(0.1) * static_cast<S>(i) / S(4000));
    S f = S(500);
    for (int i = 0; i < 64; ++i) cutoffs.push_back(f = std::nextafter(f, S(0)));
  } else {
    for (S f = S(499.9); f < S(500); f = std::nextafter(f, S(500))) cutoffs.push_back(f);
  }
  cutoffs.push_back(S(500));  // Nyquist itself: refused by the argument check
  int refused = 0, unstable = 0, wrong_status = 0;
  for (const S fc : cutoffs) {
    const Result<Biquad<S>> q = make_q_filter<S>(fc, S(0.7), fs);
    if (q.ok()) {
      unstable += jury_stable(q.value()) ? 0 : 1;
    } else {
      ++refused;
      wrong_status += q.status() == Status(StatusCode::invalid_argument, 0) ? 0 : 1;
    }
  }
  MESSAGE(precision<S>(), ": ", cutoffs.size(), " cut-offs in [499.9, 500] Hz at 1 kHz: ", refused, " refused");
  CHECK(unstable == 0);
  CHECK(wrong_status == 0);
}

TEST_CASE_TEMPLATE("make_paper_q_filter and suggested_pad: edges", S, float, double) {
  for (const S rate : {S(500), S(1000)}) {
    const Result<Biquad<S>> paper = make_paper_q_filter<S>(rate);
    const Result<Biquad<S>> explicit_q = make_q_filter<S>(S(15), S(0.7), rate);
    REQUIRE(paper.ok());
    REQUIRE(explicit_q.ok());
    CHECK(paper.value().d == explicit_q.value().d);
    CHECK(paper.value().a2 == explicit_q.value().a2);
  }
  CHECK(make_paper_q_filter<S>(S(0)).status() == Status(StatusCode::invalid_argument, 2));
  CHECK(make_paper_q_filter<S>(std::numeric_limits<S>::quiet_NaN()).status() == Status(StatusCode::invalid_argument, 2));
  CHECK(make_paper_q_filter<S>(S(30)).status() == Status(StatusCode::invalid_argument, 0));  // 15 Hz is its Nyquist

  // The paper's Q at 1 kHz decays by e in 1 / (zeta wn T) = 15.16 samples (continuous
  // prototype; the bilinear map moves it by O((wn T)^2), 1e-4 relative): 3 of them are
  // 45.47 samples, rounded up to 46. At 500 Hz: 22.74 -> 23.
  const Result<Biquad<S>> q = make_paper_q_filter<S>(S(1000));
  REQUIRE(q.ok());
  CHECK(suggested_pad(q.value(), S(3), 256) == 46);
  CHECK(suggested_pad(make_paper_q_filter<S>(S(500)).value(), S(3), 256) == 23);
  CHECK(suggested_pad(q.value(), S(3), 47) == 46);
  CHECK(suggested_pad(q.value(), S(3), 46) == 46);
  CHECK(suggested_pad(q.value(), S(3), 40) == 40);
  CHECK(suggested_pad(q.value(), S(0), 256) == 1);   // at least 1
  CHECK(suggested_pad(q.value(), S(-2), 256) == 1);
  CHECK(suggested_pad(q.value(), std::numeric_limits<S>::infinity(), 256) == 256);
  CHECK(suggested_pad(q.value(), std::numeric_limits<S>::quiet_NaN(), 256) == 256);
  // Poles at 0 (a2 = 0, an FIR): no decay time, pad 1. Poles on the circle (a2 = 1):
  // never decays, the whole capacity.
  Biquad<S> fir;
  fir.a2 = S(0);
  CHECK(suggested_pad(fir, S(3), 256) == 1);
  Biquad<S> marginal;
  marginal.a2 = S(1);
  CHECK(suggested_pad(marginal, S(3), 256) == 256);
}

TEST_CASE_TEMPLATE("zero_phase_filter_store: a store that refuses a write stops the filter at that sample", S, float,
                   double) {
  const Result<Biquad<S>> made = make_paper_q_filter<S>(S(1000));
  REQUIRE(made.ok());
  const Biquad<S> q = made.value();
  const std::int32_t n = 100, pad = 16;
  std::vector<V6<S>> x(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) {
    for (int i = 0; i < 6; ++i) x[static_cast<std::size_t>(k)][i] = static_cast<S>(std::sin(0.05 * k * (i + 1)) + 0.1 * i);
  }
  std::vector<V6<S>> scratch(static_cast<std::size_t>(pad));
  const Span<V6<S>> pad_span(scratch.data(), pad);
  // Unrefused, the store gives the plain buffer's result bit for bit: n forward writes
  // then n backward writes.
  std::vector<V6<S>> plain = x;
  REQUIRE(zero_phase_filter<S, 6>(q, mspan(plain), pad_span).ok());
  std::vector<V6<S>> y = x;
  RefusingStore<S> full{&y, 0};
  REQUIRE(zero_phase_filter_store<S, 6>(q, full, pad_span).ok());
  CHECK(full.calls == 2 * n);
  CHECK(same_bits(y, plain));
  // Refused at write j: forward (j <= n) writes sample j - 1; backward (j > n) writes
  // sample 2n - j, from the last down.
  for (const std::int32_t j : {1, 37, n, n + 1, n + 25, 2 * n}) {
    CAPTURE(j);
    y = x;
    RefusingStore<S> store{&y, j};
    const std::int32_t sample = j <= n ? j - 1 : 2 * n - j;
    CHECK(zero_phase_filter_store<S, 6>(q, store, pad_span) == Status(StatusCode::out_of_range, sample));
    CHECK(store.calls == j);  // nothing written after the refusal
    bool as_expected = true;
    for (std::int32_t k = sample + 1; k < n; ++k) {
      // forward: not reached yet (the input); backward: already final (the full result).
      const V6<S>& want = j <= n ? x[static_cast<std::size_t>(k)] : plain[static_cast<std::size_t>(k)];
      as_expected = as_expected && std::memcmp(&y[static_cast<std::size_t>(k)], &want, sizeof(V6<S>)) == 0;
    }
    CHECK(as_expected);
  }
  // The input checks come before any write.
  {
    y = x;
    element(y, 40, 2) = std::numeric_limits<S>::quiet_NaN();
    RefusingStore<S> store{&y, 0};
    CHECK(zero_phase_filter_store<S, 6>(q, store, pad_span) == Status(StatusCode::non_finite_input, 40));
    CHECK(store.calls == 0);
    y = x;
    element(y, 70, 5) = is_double<S> ? S(1e160) : S(1e20);  // above sqrt(max)
    CHECK(zero_phase_filter_store<S, 6>(q, store, pad_span) == Status(StatusCode::out_of_range, 70));
    CHECK(zero_phase_filter_store<S, 6>(q, store, Span<V6<S>>()) == Status(StatusCode::invalid_argument));
    std::vector<V6<S>> short_x(x.begin(), x.begin() + pad);
    RefusingStore<S> short_store{&short_x, 0};
    CHECK(zero_phase_filter_store<S, 6>(q, short_store, pad_span) == Status(StatusCode::empty_input, pad + 1));
    CHECK(store.calls == 0);
    CHECK(short_store.calls == 0);
    // The plain buffer, one channel: the same pad and length checks, nothing written.
    using V1 = Eigen::Matrix<S, 1, 1>;
    std::vector<V1> one(static_cast<std::size_t>(pad), V1::Constant(S(0.5))), one_pad = one;
    const std::vector<V1> one_before = one;
    CHECK(zero_phase_filter<S, 1>(q, Span<V1>(one.data(), pad), Span<V1>()) == Status(StatusCode::invalid_argument));
    CHECK(zero_phase_filter<S, 1>(q, Span<V1>(one.data(), pad), Span<V1>(one_pad.data(), pad)) ==
          Status(StatusCode::empty_input, pad + 1));
    CHECK(std::memcmp(one.data(), one_before.data(), one.size() * sizeof(V1)) == 0);
  }
  // The learning classes' scratch (6 channels, 256 samples) clamps its span to [0, 256].
  auto ws = std::make_unique<ZeroPhaseScratch<S, 6, 256>>();
  CHECK(ws->span(-3).size() == 0);
  CHECK(ws->span(300).size() == 256);
  CHECK(ws->span(46).size() == 46);
  CHECK(ws->span(46).data() == ws->pad.data());
}
