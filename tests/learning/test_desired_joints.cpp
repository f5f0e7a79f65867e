// C2 without a stored q_d (learning.hpp DesiredJoints, IlcBase::reset_by_ik): a contour
// received at run time keeps only its task reference, and the joint-space law solves q_d
// from it where it reads it. The expectation is the stored q_d of joint_reference_by_ik:
// on the Racer3 (a spherical wrist, the closed-form IK) the solve at sample k seeded
// with S^j[k] must give it back bit for bit, so reset_by_ik() must equal the table and
// three updates from the same logs must leave the same S, bit for bit, as the updates
// from the table; the same for the compact log. Errors: a size that does not match, and
// a sample whose IK fails names the sample.
#include "learning_cases.hpp"

#include <contour/racer3.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace {

// Case 2 at 500 Hz as the pil_load image holds it: the compact reference, q_d by IK from
// the Racer3's contour seed.
template <typename S>
struct RuntimeCase {
  CompactReference<S, 1100> ref;
  std::vector<V6<S>> q_d;
  SerialChain<S, 6> model = racer3::model<S>();
};

template <typename S>
std::unique_ptr<RuntimeCase<S>> runtime_case() {
  auto c = std::make_unique<RuntimeCase<S>>();
  REQUIRE(paper::sample_reference(paper::Case2Astroid<double>{}, S(500), c->ref).ok());
  c->q_d.resize(static_cast<std::size_t>(c->ref.size()));
  ChainData<S, 6> data;
  REQUIRE(joint_reference_by_ik(c->model, data, c->ref, racer3::contour_seed<S>(), IkOptions<S>{}, mspan(c->q_d)).ok());
  return c;
}

// The log of a pass that tracked S: S delayed by `lag` samples plus a smooth offset of
// about 0.2 mrad, the shape of a servo's following error.
template <typename S>
std::vector<V6<S>> lagging_log(Span<const V6<S>> s, int lag, int pass) {
  std::vector<V6<S>> log(static_cast<std::size_t>(s.size()));
  for (std::int32_t k = 0; k < s.size(); ++k) {
    const std::int32_t from = std::max<std::int32_t>(0, k - lag);
    V6<S> offset;
    for (int i = 0; i < 6; ++i) offset[i] = S(2e-4 * std::sin(0.01 * (k + 37 * i) + pass));
    log[static_cast<std::size_t>(k)] = s[from] + offset;
  }
  return log;
}

}  // namespace

TEST_CASE_TEMPLATE("DesiredJoints by IK gives C2 the stored q_d bit for bit: reset_by_ik and three updates", S, float,
                   double) {
  const auto c = runtime_case<S>();
  const std::int32_t n = c->ref.size();
  auto from_table = std::make_unique<JointIlc<S, 1100>>();
  auto by_ik = std::make_unique<JointIlc<S, 1100>>();
  REQUIRE(from_table->reset(cspan(c->q_d)).ok());
  REQUIRE(by_ik->reset_by_ik(c->model, c->ref, racer3::contour_seed<S>()).ok());
  CHECK(by_ik->size() == n);
  CHECK(bit_identical(c->q_d, by_ik->joint_reference()));
  const DesiredJoints<S> solved(c->model, c->ref);
  CHECK_FALSE(solved.stored());
  CHECK(solved.size() == n);
  // The accumulated form, which reads q_d three times a sample (the error, u^j = S^j - q_d
  // and the candidate q_d + Q (u^j + L e)); the increment form reads it once.
  LearningOptions<S> options;
  options.form = LearningForm::accumulated;
  for (int pass = 0; pass < 3; ++pass) {
    CAPTURE(pass);
    std::vector<V6<S>> log_a = lagging_log<S>(from_table->joint_reference(), 3, pass);
    std::vector<V6<S>> log_b = log_a;
    const LearningReport<S> ra = from_table->update(c->model, c->ref, cspan(c->q_d), mspan(log_a), options);
    const LearningReport<S> rb = by_ik->update(c->model, c->ref, solved, mspan(log_b), options);
    REQUIRE(ra.status.ok());
    REQUIRE(rb.status.ok());
    CHECK(ra.committed);
    CHECK(rb.committed);
    CHECK(bit_identical(joint_reference_copy<JointIlc<S, 1100>, S>(*from_table), by_ik->joint_reference()));
  }
  // The compact log: the same codes into both.
  const V6<S> lsb = V6<S>::Constant(S(3.125e-6));
  std::vector<V6<S>> log = lagging_log<S>(from_table->joint_reference(), 3, 7);
  Codes codes(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) {
    const V6<S> d = log[static_cast<std::size_t>(k)] - from_table->joint_reference(k);
    REQUIRE(encode16(d, V6<S>(lsb.cwiseInverse()), codes[static_cast<std::size_t>(k)]));
  }
  Codes codes_b = codes;
  const LearningReport<S> ra = from_table->update(c->model, c->ref, cspan(c->q_d), pass_log(codes, lsb), options);
  const LearningReport<S> rb = by_ik->update(c->model, c->ref, solved, pass_log(codes_b, lsb), options);
  REQUIRE(ra.status.ok());
  REQUIRE(rb.status.ok());
  CHECK(bit_identical(joint_reference_copy<JointIlc<S, 1100>, S>(*from_table), by_ik->joint_reference()));
}

TEST_CASE_TEMPLATE("DesiredJoints and reset_by_ik refuse sizes that do not match and name the sample IK cannot reach", S,
                   float, double) {
  const auto c = runtime_case<S>();
  auto ilc = std::make_unique<JointIlc<S, 1100>>();
  REQUIRE(ilc->reset_by_ik(c->model, c->ref, racer3::contour_seed<S>()).ok());
  // A DesiredJoints of another reference's length.
  auto other = std::make_unique<CompactReference<S, 1100>>();
  REQUIRE(paper::sample_reference(paper::Case2Astroid<double>{}, S(250), *other).ok());
  std::vector<V6<S>> log = lagging_log<S>(ilc->joint_reference(), 3, 0);
  const LearningReport<S> r = ilc->update(c->model, c->ref, DesiredJoints<S>(c->model, *other), mspan(log));
  CHECK(r.status == Status(StatusCode::invalid_argument, c->ref.size()));
  CHECK_FALSE(r.committed);
  // A DesiredJoints of another reference of the same length.
  auto twin = std::make_unique<CompactReference<S, 1100>>();
  REQUIRE(paper::sample_reference(paper::Case2Astroid<double>{}, S(500), *twin).ok());
  const LearningReport<S> r_twin = ilc->update(c->model, c->ref, DesiredJoints<S>(c->model, *twin), mspan(log));
  CHECK(r_twin.status == Status(StatusCode::invalid_argument, c->ref.size()));
  // A capacity too small, and a reference not finalized: the controller as it was.
  auto small = std::make_unique<JointIlc<S, 500>>();
  std::vector<V6<S>> head(c->q_d.begin(), c->q_d.begin() + 60);
  REQUIRE(small->reset(cspan(head)).ok());
  CHECK(small->reset_by_ik(c->model, c->ref, racer3::contour_seed<S>()) == Status(StatusCode::capacity_exceeded, 500));
  CHECK(small->size() == 60);
  // A reference whose sample 40 lies 3 m from the base: out of the arm's reach.
  auto far = std::make_unique<SampledReference<S, 100>>();
  REQUIRE(far->reset(S(0), S(0.002)).ok());
  for (std::int32_t k = 0; k < 60; ++k) {
    const Vec3<double> p = c->ref.sample_position(k).template cast<double>() + Vec3<double>(k == 40 ? 3.0 : 0.0, 0, 0);
    REQUIRE(far->push_back(p, Vec3<S>::Zero(), c->ref.sample_orientation(k)).ok());
  }
  CHECK(small->reset_by_ik(c->model, *far, racer3::contour_seed<S>()) == Status(StatusCode::invalid_argument));
  CHECK(small->size() == 60);
  REQUIRE(far->finalize().ok());
  const Status s = small->reset_by_ik(c->model, *far, racer3::contour_seed<S>());
  CHECK(s.index() == 40);
  CHECK_FALSE(s.ok());
  CHECK(small->size() == 0);

  // An update whose q_d cannot be solved at sample 40 (S^0 from the reachable q_d, the
  // update against the reference with the unreachable pose): refused with the IK's
  // status at 40, S intact, and the pass still scored to its end.
  REQUIRE(small->reset(cspan(head)).ok());
  const std::vector<V6<S>> before = joint_reference_copy<JointIlc<S, 500>, S>(*small);
  std::vector<V6<S>> far_log = lagging_log<S>(small->joint_reference(), 3, 0);
  const std::vector<V6<S>> log_copy = far_log;
  const LearningReport<S> rf = small->update(c->model, *far, DesiredJoints<S>(c->model, *far), mspan(far_log));
  CHECK_FALSE(rf.committed);
  CHECK(rf.status.index() == 40);
  CHECK(rf.status.code() == s.code());
  CHECK(bit_identical(before, small->joint_reference()));
  // The score of the same pass on its own: the update's is complete, bit for bit.
  ChainData<S, 6> data;
  const Result<PerformanceIndexes<S>> scored = score_pass(c->model, data, *far, cspan(log_copy));
  REQUIRE(scored.ok());
  CHECK(rf.indexes.eps_p_rms == scored.value().eps_p_rms);
  CHECK(rf.indexes.eps_p_max == scored.value().eps_p_max);
  CHECK(rf.indexes.dphi_rms == scored.value().dphi_rms);
  CHECK(rf.pass == 1);
}
