// The constant tables of the PIL image (generated at build time by sim_host/tools/pil_make_tables.cpp):
// per paper case the sampled task reference (the raw words of SampledReference<Real>'s
// storage) and the original joint reference q_d, in the board's scalar Real (float on
// the Cortex-M4F, double on the Cortex-M7). Plain numbers and pointers only, so the
// tables are constant-initialised and stay in flash.
#pragma once

#include <contour/port/board.hpp>

#include <cstdint>

namespace contour::pil {

using TableReal = port::Real;

struct CaseTable {
  const char* name;
  std::int32_t size;          // grid samples
  std::int32_t metric_begin;  // scored samples [metric_begin, metric_end)
  std::int32_t metric_end;
  std::int32_t blocks;
  std::int32_t super_blocks;
  TableReal t0;
  TableReal dt;
  TableReal origin[3];
  const TableReal* samples;       // size x ReferenceSample<TableReal> (10 numbers)
  const TableReal* anchors;       // reference_anchor_count(size) x Vec3<TableReal>
  const TableReal* bounds;        // blocks x BlockBound<TableReal> (6 numbers)
  const TableReal* super_bounds;  // super_blocks x BlockBound<TableReal>
  const TableReal* q_d;           // size x 6 joint angles, rad
};

extern const CaseTable astroid_table;
extern const CaseTable ellipse_table;

}  // namespace contour::pil
