// The constant tables of the PIL image (generated at build time by sim_host/tools/pil_make_tables.cpp):
// per paper case the sampled task reference (the raw words of SampledReference<float>'s
// storage) and the original joint reference q_d. Plain floats and pointers only, so the
// tables are constant-initialised and stay in flash.
#pragma once

#include <cstdint>

namespace contour::pil {

struct CaseTable {
  const char* name;
  std::int32_t size;          // grid samples
  std::int32_t metric_begin;  // scored samples [metric_begin, metric_end)
  std::int32_t metric_end;
  std::int32_t blocks;
  std::int32_t super_blocks;
  float t0;
  float dt;
  float origin[3];
  const float* samples;       // size x ReferenceSample<float> (10 floats, 40 bytes)
  const float* anchors;       // reference_anchor_count(size) x Vec3<float>
  const float* bounds;        // blocks x BlockBound<float> (6 floats)
  const float* super_bounds;  // super_blocks x BlockBound<float>
  const float* q_d;           // size x 6 joint angles, rad
};

extern const CaseTable astroid_table;
extern const CaseTable ellipse_table;

}  // namespace contour::pil
