// Views that let the library read the PIL image's data where it lies, with no copy:
//  - TableReference: a ReferenceView<float> over a CaseTable in flash;
//  - JointReferenceOver: a JointReferenceView over a joint-vector buffer owned by someone
//    else (the learning controller's S^j, or q_d in flash), so the servo tracks S^j
//    directly instead of a per-pass copy of it.
#pragma once

#include "pil_tables.hpp"

#include <contour/joint_reference.hpp>
#include <contour/learning.hpp>
#include <contour/reference.hpp>
#include <contour/span.hpp>
#include <contour/status.hpp>

#include <cstddef>
#include <cstdint>

namespace contour::pil {

// The flash tables are the raw words of these types (sim_host/tools/pil_make_tables.cpp): same layout on
// the host that wrote them and on the target.
static_assert(sizeof(ReferenceSample<float>) == 12 * sizeof(float), "ReferenceSample<float>: 12 floats (48 bytes)");
static_assert(alignof(ReferenceSample<float>) <= 16, "the sample table is 16-byte aligned");
static_assert(sizeof(Vec3<float>) == 3 * sizeof(float) && alignof(Vec3<float>) == alignof(float), "Vec3<float>");
static_assert(sizeof(BlockBound<float>) == 6 * sizeof(float) && alignof(BlockBound<float>) == alignof(float),
              "BlockBound<float>");
static_assert(sizeof(LearningSample<float>) == 6 * sizeof(float) && alignof(LearningSample<float>) == alignof(float),
              "LearningSample<float>");

// The task reference of one case, read from flash. Finalized by construction (the
// generator finalized the SampledReference it dumped).
class TableReference : public ReferenceView<float> {
 public:
  explicit TableReference(const CaseTable& table) : ReferenceView<float>(table.size) {
    // The tables hold exactly these objects' representations (see above); the view
    // only reads them.
    samples_ = static_cast<const ReferenceSample<float>*>(static_cast<const void*>(table.samples));
    anchors_ = static_cast<const Vec3<float>*>(static_cast<const void*>(table.anchors));
    bounds_ = static_cast<const BlockBound<float>*>(static_cast<const void*>(table.bounds));
    super_bounds_ = static_cast<const BlockBound<float>*>(static_cast<const void*>(table.super_bounds));
    size_ = table.size;
    origin_ = Vec3<float>(table.origin[0], table.origin[1], table.origin[2]);
    t0_ = table.t0;
    dt_ = table.dt;
    metric_begin_ = table.metric_begin;
    metric_end_ = table.metric_end;
    finalized_ = table.size >= 2 && table.metric_begin < table.metric_end;
  }
  TableReference(const TableReference&) = delete;
  TableReference& operator=(const TableReference&) = delete;
  ~TableReference() = default;
};

// q_d of a case as learning samples (flash).
inline Span<const LearningSample<float>> table_q_d(const CaseTable& table) {
  return Span<const LearningSample<float>>(static_cast<const LearningSample<float>*>(static_cast<const void*>(table.q_d)), table.size);
}

// A joint reference over a buffer it does not own. The buffer must outlive the view and
// stay unchanged while a servo pass runs on it (the learning update runs between passes).
template <typename S, int Dof>
class JointReferenceOver : public JointReferenceView<S, Dof> {
  using Base = JointReferenceView<S, Dof>;

 public:
  using Vector = typename Base::Vector;
  JointReferenceOver() : Base(0) {}
  JointReferenceOver(const JointReferenceOver&) = delete;
  JointReferenceOver& operator=(const JointReferenceOver&) = delete;
  ~JointReferenceOver() = default;

  // invalid_argument for fewer than two samples, ticks_per_sample < 1 or a tick period
  // that is not finite and > 0; the view is left as it was.
  [[nodiscard]] Status attach(Span<const Vector> samples, std::int32_t ticks_per_sample, S tick_period) {
    if (samples.size() < 2 || ticks_per_sample < 1 || !std::isfinite(tick_period) || !(tick_period > S(0))) {
      return Status(StatusCode::invalid_argument);
    }
    this->samples_ = samples.data();
    this->capacity_ = samples.size();
    this->size_ = samples.size();
    this->ticks_per_sample_ = ticks_per_sample;
    this->tick_period_ = tick_period;
    return Status::success();
  }
};

}  // namespace contour::pil
