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
static_assert(sizeof(ReferenceSample<float>) == 10 * sizeof(float), "ReferenceSample<float>: 10 floats (40 bytes)");
static_assert(alignof(ReferenceSample<float>) <= 16, "the sample table is 16-byte aligned");
static_assert(sizeof(Vec3<float>) == 3 * sizeof(float) && alignof(Vec3<float>) == alignof(float), "Vec3<float>");
static_assert(sizeof(BlockBound<float>) == 6 * sizeof(float) && alignof(BlockBound<float>) == alignof(float),
              "BlockBound<float>");
static_assert(sizeof(LearningSample<float>) == 6 * sizeof(float) && alignof(LearningSample<float>) == alignof(float),
              "LearningSample<float>");

// The task reference of one case as it lies in flash, for ReferenceView::attach(),
// which checks it (samples, grid and every search bound) before the image uses it.
inline ReferenceStorage<float> table_storage(const CaseTable& table) {
  // The tables hold exactly these objects' representations (see above); the view only
  // reads them.
  ReferenceStorage<float> s;
  s.samples = static_cast<const ReferenceSample<float>*>(static_cast<const void*>(table.samples));
  s.anchors = static_cast<const Vec3<float>*>(static_cast<const void*>(table.anchors));
  s.bounds = static_cast<const BlockBound<float>*>(static_cast<const void*>(table.bounds));
  s.super_bounds = static_cast<const BlockBound<float>*>(static_cast<const void*>(table.super_bounds));
  s.size = table.size;
  s.origin = Vec3<float>(table.origin[0], table.origin[1], table.origin[2]);
  s.t0 = table.t0;
  s.dt = table.dt;
  s.metric_begin = table.metric_begin;
  s.metric_end = table.metric_end;
  return s;
}

// q_d of a case as learning samples (flash).
inline Span<const LearningSample<float>> table_q_d(const CaseTable& table) {
  return Span<const LearningSample<float>>(static_cast<const LearningSample<float>*>(static_cast<const void*>(table.q_d)), table.size);
}

}  // namespace contour::pil
