// S in 16-bit codes (joint_samples.hpp, JointStorage::compact), as the pil_load image
// keeps the joint reference of a contour it reads at run time. Expectations:
//  - the codes' bound, computed here independently: each decoded sample within half the
//    lsb of its block (the least power of two that codes the block's largest deviation
//    from its chord, the chord recomputed here in long double) plus the rounding of the
//    sum, and every anchor (a block's first sample, the last sample) bit for bit;
//  - the in-place rewrite a learning update makes: a sample read while the store is being
//    rewritten is the old sample, and the result equals a fresh store of the new samples;
//  - the controllers: an update of a compact controller is, bit for bit, the update of a
//    dense controller holding the decoded S, coded (JointIlc and TaskIlc, both forms, the
//    dense and the compact log); reset_by_ik equals reset from the IK's table; the servo's
//    view and the score read the codes as they read the decoded samples;
//  - the refusal of a sample that cannot be coded.
#include "learning_cases.hpp"

#include <contour/joint_reference.hpp>
#include <contour/joint_samples.hpp>
#include <contour/racer3.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

namespace {

constexpr std::int32_t cap = 30000;
template <typename S>
using CompactTask = TaskIlc<S, cap, 256, JointStorage::compact>;
template <typename S>
using CompactJoint = JointIlc<S, cap, 256, JointStorage::compact>;

template <typename S>
std::vector<V6<S>> decoded(const JointSamples<S, 6>& v) {
  std::vector<V6<S>> out(static_cast<std::size_t>(v.size()));
  for (std::int32_t k = 0; k < v.size(); ++k) out[static_cast<std::size_t>(k)] = v[k];
  return out;
}

template <typename S>
bool same_bits(const std::vector<V6<S>>& a, const std::vector<V6<S>>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(V6<S>)) == 0;
}

// The bound of the file comment for samples q stored and d decoded; the worst error in
// units of the bound, < 1 when every sample meets it. Anchors must match bit for bit.
template <typename S>
double worst_against_bound(const std::vector<V6<S>>& q, const std::vector<V6<S>>& d) {
  const std::int32_t n = static_cast<std::int32_t>(q.size());
  double worst = 0;
  for (std::int32_t b = 0; b * joint_block_size < n; ++b) {
    const std::int32_t first = b * joint_block_size;
    const std::int32_t len = std::min(joint_block_size, n - 1 - first);
    const std::int32_t next = first + len;
    const std::int32_t count = std::min(joint_block_size, n - first);
    CHECK(std::memcmp(&q[std::size_t(first)], &d[std::size_t(first)], sizeof(V6<S>)) == 0);
    for (int i = 0; i < 6; ++i) {
      long double largest = 0;
      for (std::int32_t m = 0; m < count; ++m) {
        const long double a0 = static_cast<long double>(q[std::size_t(first)][i]);
        const long double a1 = static_cast<long double>(q[std::size_t(next)][i]);
        const long double chord = len > 0 ? a0 + (a1 - a0) * m / len : a0;
        largest = std::max(largest, std::abs(static_cast<long double>(q[std::size_t(first + m)][i]) - chord));
      }
      // The least power of two lsb with largest / lsb < code_limit (at least 2^-126).
      long double lsb = std::ldexp(1.0L, -126);
      while (largest / lsb >= static_cast<long double>(code_limit)) lsb *= 2;
      for (std::int32_t m = 0; m < count; ++m) {
        const long double value = static_cast<long double>(q[std::size_t(first + m)][i]);
        const long double ulp = std::abs(value) * static_cast<long double>(std::numeric_limits<S>::epsilon()) +
                                static_cast<long double>(std::numeric_limits<S>::min());
        const long double bound = lsb + 4 * ulp;
        const long double e = std::abs(static_cast<long double>(d[std::size_t(first + m)][i]) - value);
        worst = std::max(worst, double(e / bound));
      }
    }
  }
  CHECK(std::memcmp(&q.back(), &d.back(), sizeof(V6<S>)) == 0);
  return worst;
}

// A smooth joint path of n samples: a different cubic and sine per joint.
template <typename S>
std::vector<V6<S>> smooth_path(std::int32_t n, double scale) {
  std::vector<V6<S>> q(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) {
    const double t = 0.002 * k;
    for (int i = 0; i < 6; ++i) {
      q[std::size_t(k)][i] = S(0.3 * (i - 2.5) + scale * (std::sin(1.7 * t + i) + 0.2 * t * t * t));
    }
  }
  return q;
}

}  // namespace

TEST_CASE_TEMPLATE("compact S: both paper cases at 500 Hz and 1 kHz within half an lsb of a block's chord", S,
                   float, double) {
  for (const int which : {1, 2}) {
    for (const double rate : {500.0, 1000.0}) {
      CAPTURE(which);
      CAPTURE(rate);
      const auto c = make_case<S>(which, rate);
      auto ilc = std::make_unique<CompactTask<S>>();
      REQUIRE(ilc->reset(cspan(c->q_d)).ok());
      const std::vector<V6<S>> d = decoded(ilc->joint_samples());
      const double worst = worst_against_bound(c->q_d, d);
      double rad = 0;
      for (std::size_t k = 0; k < d.size(); ++k) rad = std::max(rad, double((d[k] - c->q_d[k]).cwiseAbs().maxCoeff()));
      MESSAGE(precision<S>(), " case ", which, " at ", rate, " Hz: decoded within ", rad, " rad (", worst,
              " of the bound)");
      CHECK(worst <= 0.5);
      for (std::int32_t k = 0; k < ilc->size(); ++k) {
        REQUIRE(std::memcmp(&d[std::size_t(k)], ilc->joint_reference(k).data(), sizeof(V6<S>)) == 0);
      }
    }
  }
  // What a sample costs, from the size of two controllers 1,600 samples apart: 12 bytes
  // of codes and a block's anchor (6 S) and exponents (6 bytes) per 16.
  const double slope =
      double(sizeof(TaskIlc<S, 3200, 256, JointStorage::compact>) - sizeof(TaskIlc<S, 1600, 256, JointStorage::compact>)) /
      1600.0;
  // (The two sizes may differ in the class's padding: at most its alignment.)
  const double padding = double(alignof(TaskIlc<S, 1600, 256, JointStorage::compact>)) / 1600.0;
  CHECK(std::abs(slope - (12.0 + (6.0 * sizeof(S) + 6.0) / 16.0)) <= padding);
  CHECK(std::abs(CompactTask<S>::bytes_per_sample - slope) <= padding);
  CHECK(double(sizeof(TaskIlc<S, 3200>) - sizeof(TaskIlc<S, 1600>)) / 1600.0 == 6.0 * sizeof(S));
}

TEST_CASE_TEMPLATE("compact S: every length's last block, anchors bit for bit, and a rest of zero deviation", S, float,
                   double) {
  for (const std::int32_t n : {2, 3, 15, 16, 17, 18, 31, 32, 33, 47, 49, 250}) {
    CAPTURE(n);
    const std::vector<V6<S>> q = smooth_path<S>(n, 0.5);
    auto ilc = std::make_unique<CompactTask<S>>();
    REQUIRE(ilc->reset(cspan(q)).ok());
    CHECK(ilc->size() == n);
    CHECK(worst_against_bound(q, decoded(ilc->joint_samples())) <= 0.5);
  }
  // A joint moving on a chord by steps of a power of two: decoded bit for bit (what the
  // last block's chord rounds is coded far below an ulp).
  std::vector<V6<S>> line(40);
  for (std::size_t k = 0; k < line.size(); ++k) line[k] = V6<S>::Constant(S(0.25) + S(k) * S(0.0625));
  auto ilc = std::make_unique<CompactTask<S>>();
  REQUIRE(ilc->reset(cspan(line)).ok());
  CHECK(same_bits(line, decoded(ilc->joint_samples())));
}

namespace {

// A store of Capacity rewritten in place from path q to path next, n samples: every
// sample read before it is put is the old one, and the result is a fresh store's.
template <typename S, std::int32_t Capacity>
void rewrite_in_place(std::int32_t n) {
  CAPTURE(n);
  CAPTURE(Capacity);
  const std::vector<V6<S>> q = smooth_path<S>(n, 0.5);
  const std::vector<V6<S>> next = smooth_path<S>(n, 0.52);
  auto store = std::make_unique<detail::CompactJointStore<S, 6, Capacity>>();
  store->begin(n);
  for (std::int32_t k = 0; k < n; ++k) store->put(k, q[std::size_t(k)]);
  REQUIRE(store->finish().ok());
  const std::vector<V6<S>> old = decoded(store->view(n));
  store->begin(n);
  bool reads_old = true;
  for (std::int32_t k = 0; k < n; ++k) {
    const V6<S> read = store->get(k);
    reads_old = reads_old && std::memcmp(&read, &old[std::size_t(k)], sizeof(V6<S>)) == 0;
    store->put(k, next[std::size_t(k)]);
  }
  REQUIRE(store->finish().ok());
  CHECK(reads_old);
  auto fresh = std::make_unique<detail::CompactJointStore<S, 6, Capacity>>();
  fresh->begin(n);
  for (std::int32_t k = 0; k < n; ++k) fresh->put(k, next[std::size_t(k)]);
  REQUIRE(fresh->finish().ok());
  const std::vector<V6<S>> result = decoded(store->view(n));
  CHECK(same_bits(result, decoded(fresh->view(n))));
  // check_coding gives, without writing, the values the codes then hold.
  std::vector<V6<S>> previewed(static_cast<std::size_t>(n));
  REQUIRE(detail::CompactJointStore<S, 6, Capacity>::check_coding(
              n, [&](std::int32_t k) { return next[std::size_t(k)]; },
              [&](std::int32_t k, const V6<S>& v) {
                previewed[std::size_t(k)] = v;
                return Status::success();
              })
              .ok());
  CHECK(same_bits(previewed, result));
}

}  // namespace

TEST_CASE_TEMPLATE("compact S: rewritten in place, every sample read before it is put is the old one", S, float,
                   double) {
  for (const std::int32_t n : {2, 16, 17, 33, 203, 256}) rewrite_in_place<S, 256>(n);
  for (const std::int32_t n : {2, 49, 249, 250}) rewrite_in_place<S, 250>(n);  // a capacity of part of a block
  // A sample that is not finite is not stored, and named: by finish() after writing, by
  // check_coding before; at a block's anchor too (sample 64), not at the chord before it.
  for (const std::int32_t bad : {57, 64}) {
    CAPTURE(bad);
    std::vector<V6<S>> q = smooth_path<S>(203, 0.5);
    q[std::size_t(bad)][3] = std::numeric_limits<S>::quiet_NaN();
    auto store = std::make_unique<detail::CompactJointStore<S, 6, 256>>();
    store->begin(203);
    for (std::int32_t k = 0; k < 203; ++k) store->put(k, q[std::size_t(k)]);
    CHECK(store->finish() == Status(StatusCode::non_finite_input, bad));
    CHECK(detail::CompactJointStore<S, 6, 256>::check_coding(
              203, [&](std::int32_t k) { return q[std::size_t(k)]; },
              [](std::int32_t, const V6<S>&) { return Status::success(); }) ==
          Status(StatusCode::non_finite_input, bad));
  }
  // A finish() before every sample of begin(n) was put.
  auto store = std::make_unique<detail::CompactJointStore<S, 6, 256>>();
  store->begin(40);
  store->put(0, V6<S>::Zero());
  CHECK(store->finish() == Status(StatusCode::invalid_argument));
  // A finite sample beyond what the codes hold (a deviation above code_limit 2^126, which
  // only double can hold): reset() refuses it with its index and keeps S as it was.
  if constexpr (is_double<S>) {
    std::vector<V6<S>> q = smooth_path<S>(40, 0.5);
    auto ilc = std::make_unique<CompactTask<S>>();
    REQUIRE(ilc->reset(cspan(q)).ok());
    const std::vector<V6<S>> before = decoded(ilc->joint_samples());
    std::vector<V6<S>> huge = q;
    huge[21][0] = 1e45;
    CHECK(ilc->reset(cspan(huge)) == Status(StatusCode::out_of_range, 21));
    CHECK(ilc->size() == 40);
    CHECK(same_bits(before, decoded(ilc->joint_samples())));
  }
  // A zero of either sign at an anchor and at the last sample, as it is.
  std::vector<V6<S>> z = smooth_path<S>(33, 0.5);
  z[16][2] = S(-0.0);
  z[32][1] = S(-0.0);
  auto ilc = std::make_unique<CompactTask<S>>();
  REQUIRE(ilc->reset(cspan(z)).ok());
  const std::vector<V6<S>> d = decoded(ilc->joint_samples());
  CHECK(std::signbit(d[16][2]));
  CHECK(std::signbit(d[32][1]));
}

TEST_CASE_TEMPLATE("compact S: an update is the dense controller's update of the decoded S, coded, bit for bit", S,
                   float, double) {
  const auto c = make_case<S>(2, 500.0);
  const std::int32_t n = c->ref.size();
  for (const LearningForm form : {LearningForm::increment, LearningForm::accumulated}) {
    CAPTURE(int(form));
    LearningOptions<S> options;
    options.form = form;
    auto task = std::make_unique<CompactTask<S>>();
    auto joint = std::make_unique<CompactJoint<S>>();
    REQUIRE(task->reset(cspan(c->q_d)).ok());
    REQUIRE(joint->reset(cspan(c->q_d)).ok());
    for (int pass = 0; pass < 3; ++pass) {
      CAPTURE(pass);
      // Dense controllers holding the decoded S, and the same log of a pass that tracked it.
      const std::vector<V6<S>> s_task = decoded(task->joint_samples());
      const std::vector<V6<S>> s_joint = decoded(joint->joint_samples());
      auto task_dense = std::make_unique<TaskIlc<S, cap>>();
      auto joint_dense = std::make_unique<JointIlc<S, cap>>();
      REQUIRE(task_dense->reset(cspan(s_task)).ok());
      REQUIRE(joint_dense->reset(cspan(s_joint)).ok());
      std::vector<V6<S>> log_task(s_task.size()), log_joint(s_joint.size());
      for (std::size_t k = 0; k < s_task.size(); ++k) {
        for (int i = 0; i < 6; ++i) {
          const S offset = S(2e-4 * std::sin(0.01 * (double(k) + 37 * i) + pass));
          log_task[k][i] = s_task[k > 3 ? k - 3 : 0][i] + offset;
          log_joint[k][i] = s_joint[k > 3 ? k - 3 : 0][i] + offset;
        }
      }
      if (pass < 2) {
        // The dense log.
        std::vector<V6<S>> a = log_task, b = log_task, e = log_joint, f = log_joint;
        const LearningReport<S> rt = task->update(c->model, c->ref, mspan(a), options);
        const LearningReport<S> rtd = task_dense->update(c->model, c->ref, mspan(b), options);
        const LearningReport<S> rj = joint->update(c->model, c->ref, cspan(c->q_d), mspan(e), options);
        const LearningReport<S> rjd = joint_dense->update(c->model, c->ref, cspan(c->q_d), mspan(f), options);
        REQUIRE(rt.committed);
        REQUIRE(rtd.committed);
        REQUIRE(rj.committed);
        REQUIRE(rjd.committed);
        CHECK(rt.indexes.eps_p_rms == rtd.indexes.eps_p_rms);
      } else {
        // The compact log, its codes relative to the S each pass tracked.
        const V6<S> lsb = V6<S>::Constant(S(3.125e-6));
        Codes ct(static_cast<std::size_t>(n)), cj(static_cast<std::size_t>(n));
        for (std::int32_t k = 0; k < n; ++k) {
          REQUIRE(encode16(V6<S>(log_task[std::size_t(k)] - s_task[std::size_t(k)]), V6<S>(lsb.cwiseInverse()),
                           ct[std::size_t(k)]));
          REQUIRE(encode16(V6<S>(log_joint[std::size_t(k)] - s_joint[std::size_t(k)]), V6<S>(lsb.cwiseInverse()),
                           cj[std::size_t(k)]));
        }
        Codes ct2 = ct, cj2 = cj;
        REQUIRE(task->update(c->model, c->ref, pass_log(ct, lsb), options).committed);
        REQUIRE(task_dense->update(c->model, c->ref, pass_log(ct2, lsb), options).committed);
        REQUIRE(joint->update(c->model, c->ref, cspan(c->q_d), pass_log(cj, lsb), options).committed);
        REQUIRE(joint_dense->update(c->model, c->ref, cspan(c->q_d), pass_log(cj2, lsb), options).committed);
      }
      // The compact S is the dense S^{j+1} coded: a fresh compact store of it.
      auto coded_task = std::make_unique<CompactTask<S>>();
      auto coded_joint = std::make_unique<CompactJoint<S>>();
      REQUIRE(coded_task->reset(task_dense->joint_reference()).ok());
      REQUIRE(coded_joint->reset(joint_dense->joint_reference()).ok());
      CHECK(same_bits(decoded(task->joint_samples()), decoded(coded_task->joint_samples())));
      CHECK(same_bits(decoded(joint->joint_samples()), decoded(coded_joint->joint_samples())));
      CHECK(task->passes() == pass + 1);
    }
  }
}

TEST_CASE_TEMPLATE("compact S: reset_by_ik, the servo's view and the score read the codes as the decoded samples", S,
                   float, double) {
  const auto c = make_case<S>(1, 500.0);
  const std::int32_t n = c->ref.size();
  std::vector<V6<S>> table(static_cast<std::size_t>(n));
  ChainData<S, 6> data;
  REQUIRE(joint_reference_by_ik(c->model, data, c->ref, racer3::contour_seed<S>(), IkOptions<S>{}, mspan(table)).ok());
  auto from_table = std::make_unique<CompactTask<S>>();
  auto by_ik = std::make_unique<CompactTask<S>>();
  REQUIRE(from_table->reset(cspan(table)).ok());
  REQUIRE(by_ik->reset_by_ik(c->model, c->ref, racer3::contour_seed<S>()).ok());
  const std::vector<V6<S>> d = decoded(from_table->joint_samples());
  CHECK(same_bits(d, decoded(by_ik->joint_samples())));
  // The servo's view of the codes and of the decoded copy: the same setpoint at every tick.
  JointReferenceView<S, 6> coded, plain;
  REQUIRE(coded.attach(from_table->joint_samples(), 10, S(2e-4)).ok());
  REQUIRE(plain.attach(cspan(d), 10, S(2e-4)).ok());
  CHECK(coded.samples().compact());
  CHECK(coded.samples().data() == nullptr);
  CHECK(coded.pass_ticks() == plain.pass_ticks());
  bool same = true;
  for (std::int32_t t = 0; t < coded.pass_ticks(); t += 7) {
    const JointSetpoint<S, 6> a = coded.at_tick(t), b = plain.at_tick(t);
    same = same && std::memcmp(a.q.data(), b.q.data(), sizeof(a.q)) == 0 &&
           std::memcmp(a.qd.data(), b.qd.data(), sizeof(a.qd)) == 0;
  }
  CHECK(same);
  // The score of a compact log against the codes and against the decoded copy.
  const V6<S> lsb = V6<S>::Constant(S(3.125e-6));
  Codes codes(static_cast<std::size_t>(n));
  for (std::int32_t k = 0; k < n; ++k) {
    V6<S> dev;
    for (int i = 0; i < 6; ++i) dev[i] = S(1e-4 * std::sin(0.02 * k + i));
    REQUIRE(encode16(dev, V6<S>(lsb.cwiseInverse()), codes[std::size_t(k)]));
  }
  const Result<PerformanceIndexes<S>> a = score_pass(c->model, data, c->ref, pass_log(codes, lsb), from_table->joint_samples());
  const Result<PerformanceIndexes<S>> b = score_pass(c->model, data, c->ref, pass_log(codes, lsb), cspan(d));
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(a.value().eps_p_rms == b.value().eps_p_rms);
  CHECK(a.value().eps_p_max == b.value().eps_p_max);
  CHECK(a.value().dpsi_rms == b.value().dpsi_rms);
  // An empty view is refused by the servo's view, which is then empty.
  CHECK(coded.attach(JointSamples<S, 6>(), 10, S(2e-4)) == Status(StatusCode::empty_input, 0));
  CHECK_FALSE(coded.ready());
}
