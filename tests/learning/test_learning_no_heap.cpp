// The learning step allocates nothing: the counting global allocator of
// tests/support/alloc_counter.cpp (operator new/delete in every form, malloc & co.) and
// Eigen's own check (EIGEN_RUNTIME_NO_MALLOC, set_is_malloc_allowed(false)) are armed
// around each update, as in tests/test_no_heap.cpp. No doctest macro runs inside a
// guarded region; results are checked afterwards.
#include <contour/learning.hpp>
#include <contour/paper_cases.hpp>
#include <contour/racer3.hpp>

#include "support/alloc_counter.hpp"
#include "support/no_heap_region.hpp"

#include <doctest/doctest.h>

#include <array>
#include <memory>

#if !defined(EIGEN_RUNTIME_NO_MALLOC)
#error "test_learning_no_heap must be built with EIGEN_RUNTIME_NO_MALLOC (see tests/learning/CMakeLists.txt)"
#endif

namespace {

namespace alloc = contour::test::alloc;
using namespace contour;

using contour::test::NoHeapRegion;

constexpr std::int32_t n_max = 1100;  // Case 2 at 500 Hz: 1001 samples

template <typename S>
struct Setup {
  SampledReference<S, n_max> ref;
  std::array<Vec6<S>, n_max> q_d{};
  std::array<Vec6<S>, n_max> log{};
  JointIlc<S, n_max, 64> joint;
  TaskIlc<S, n_max, 64> task;
  SerialChain<S, 6> model = racer3::model<S>();
  std::int32_t n = 0;
};

template <typename S>
std::unique_ptr<Setup<S>> make_setup() {
  auto s = std::make_unique<Setup<S>>();
  REQUIRE(paper::sample_reference(paper::Case2Astroid<double>{}, S(500), s->ref).ok());
  s->n = s->ref.size();
  ChainData<S, 6> data;
  JointVector<S, 6> q;
  q << S(0), S(0.3), S(-0.5), S(0), S(1.0), S(0);
  IkOptions<S> first;
  first.max_iterations = 300;
  for (std::int32_t k = 0; k < s->n; ++k) {
    Pose<S> p;
    p.position = s->ref.sample_position(k);
    p.rotation = s->ref.sample_orientation(k).toRotationMatrix();
    JointVector<S, 6> next = q;
    REQUIRE(inverse_kinematics(s->model, data, p, q, k == 0 ? first : IkOptions<S>{}, next).ok());
    q = next;
    s->q_d[static_cast<std::size_t>(k)] = q;
  }
  return s;
}

template <typename S>
void fill_log(Setup<S>& s, Span<const Vec6<S>> reference) {
  for (std::int32_t k = 0; k < s.n; ++k) {
    Vec6<S> delta;
    delta << S(1e-3), S(-5e-4), S(4e-4), S(8e-4), S(-3e-4), S(5e-4);
    s.log[static_cast<std::size_t>(k)] = reference[k] - delta;
  }
}

}  // namespace

TEST_CASE_TEMPLATE("The learning updates, the Q filter and score_pass allocate nothing", S, float, double) {
  auto s = make_setup<S>();
  const Span<const Vec6<S>> q_d(s->q_d.data(), s->n);
  REQUIRE(s->joint.reset(q_d).ok());
  REQUIRE(s->task.reset(q_d).ok());
  const Span<Vec6<S>> log(s->log.data(), s->n);
  const Span<const Vec6<S>> clog(s->log.data(), s->n);
  Status st_joint, st_newton, st_line, st_filter, st_score;
  bool committed = true;
  ChainData<S, 6> data;
  ZeroPhaseScratch<S, 6, 64> scratch;
  alloc::Counts counts;
  {
    fill_log(*s, s->joint.joint_reference());
    NoHeapRegion region;
    const LearningReport<S> r = s->joint.update(s->model, s->ref, q_d, log);
    st_joint = r.status;
    committed = committed && r.committed;
    counts = region.counts();
  }
  CHECK(st_joint.ok());
  CHECK(counts.allocations == 0);
  CHECK(counts.releases == 0);
  for (const TaskErrorEstimate e : {TaskErrorEstimate::newton, TaskErrorEstimate::line}) {
    s->task.set_estimate(e);
    fill_log(*s, s->task.joint_reference());
    {
      NoHeapRegion region;
      const LearningReport<S> r = s->task.update(s->model, s->ref, log);
      (e == TaskErrorEstimate::newton ? st_newton : st_line) = r.status;
      committed = committed && r.committed;
      counts = region.counts();
    }
    CHECK(counts.allocations == 0);
    CHECK(counts.releases == 0);
  }
  CHECK(st_newton.ok());
  CHECK(st_line.ok());
  CHECK(committed);
  {
    fill_log(*s, q_d);
    NoHeapRegion region;
    const Result<Biquad<S>> q = make_paper_q_filter<S>(S(500));
    st_filter = q.ok() ? zero_phase_filter<S, 6>(q.value(), log, scratch.span(24)) : q.status();
    const Result<PerformanceIndexes<S>> scored = score_pass(s->model, data, s->ref, clog);
    st_score = scored.status();
    counts = region.counts();
  }
  CHECK(st_filter.ok());
  CHECK(st_score.ok());
  CHECK(counts.allocations == 0);
  CHECK(counts.releases == 0);
  // A refused update (forced divergence) allocates nothing either.
  fill_log(*s, s->task.joint_reference());
  for (std::int32_t k = 0; k < s->n; ++k) s->log[static_cast<std::size_t>(k)] += Vec6<S>::Constant(S(0.02));
  Status refused;
  {
    NoHeapRegion region;
    const LearningReport<S> r = s->task.update(s->model, s->ref, log);
    refused = r.status;
    counts = region.counts();
  }
  CHECK(refused == Status(StatusCode::learning_diverged));
  CHECK(counts.allocations == 0);
}
