// The PIL image's flash tables as the library's types, read where they lie with no
// copy: a case's task reference as a ReferenceStorage for ReferenceView::attach(), and
// its q_d as learning samples.
#pragma once

#include "pil_tables.hpp"

#include <contour/learning.hpp>
#include <contour/reference.hpp>
#include <contour/span.hpp>

#include <cstddef>
#include <cstdint>

namespace contour::pil {

// The flash tables are the raw words of these types (sim_host/tools/pil_make_tables.cpp): same layout on
// the host that wrote them and on the target.
using R = TableReal;
static_assert(sizeof(ReferenceSample<R>) == 10 * sizeof(R), "ReferenceSample<Real>: 10 numbers, no padding");
static_assert(alignof(ReferenceSample<R>) <= 16, "the sample table is 16-byte aligned");
static_assert(sizeof(Vec3<R>) == 3 * sizeof(R) && alignof(Vec3<R>) == alignof(R), "Vec3<Real>");
static_assert(sizeof(BlockBound<R>) == 6 * sizeof(R) && alignof(BlockBound<R>) == alignof(R), "BlockBound<Real>");
// Eigen aligns a 6-vector of double to 16 bytes; the q_d table is 16-byte aligned.
static_assert(sizeof(LearningSample<R>) == 6 * sizeof(R) && alignof(LearningSample<R>) <= 16,
              "LearningSample<Real>");

// The task reference of one case as it lies in flash, for ReferenceView::attach(),
// which checks it (samples, grid and every search bound) before the image uses it.
inline ReferenceStorage<R> table_storage(const CaseTable& table) {
  // The tables hold exactly these objects' representations (see above); the view only
  // reads them.
  ReferenceStorage<R> s;
  s.samples = static_cast<const ReferenceSample<R>*>(static_cast<const void*>(table.samples));
  s.anchors = static_cast<const Vec3<R>*>(static_cast<const void*>(table.anchors));
  s.bounds = static_cast<const BlockBound<R>*>(static_cast<const void*>(table.bounds));
  s.super_bounds = static_cast<const BlockBound<R>*>(static_cast<const void*>(table.super_bounds));
  s.size = table.size;
  s.origin = Vec3<R>(table.origin[0], table.origin[1], table.origin[2]);
  s.t0 = table.t0;
  s.dt = table.dt;
  s.metric_begin = table.metric_begin;
  s.metric_end = table.metric_end;
  return s;
}

// q_d of a case as learning samples (flash).
inline Span<const LearningSample<R>> table_q_d(const CaseTable& table) {
  return Span<const LearningSample<R>>(static_cast<const LearningSample<R>*>(static_cast<const void*>(table.q_d)), table.size);
}

}  // namespace contour::pil
