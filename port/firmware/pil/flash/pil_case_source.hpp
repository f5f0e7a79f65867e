// Where the pil image's contour comes from: the paper's two cases, whose task reference
// and q_d were generated at build time into constant tables in flash
// (sim_host/tools/pil_make_tables.cpp). The tables are checked before use (attach()):
// a sample or a search bound that does not hold would go on unnoticed.
#pragma once

#include "pil_tables.hpp"
#include "pil_tables_size.hpp"
#include "pil_views.hpp"
#include "report_fields.hpp"

#include <contour/joint_reference.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/port/board.hpp>
#include <contour/port/console.hpp>
#include <contour/reference.hpp>
#include <contour/span.hpp>

#include <cstdint>
#include <cstring>

namespace contour::pil {

template <std::int32_t Capacity>
class CaseSource {
 public:
  using Sample = LearningSample<port::Real>;
  static_assert(Capacity >= astroid_samples, "the image must hold at least Case 2 (the astroid)");
  // S^j as the learning state keeps it: as it is (the contour is in flash, RAM is S and the log).
  static constexpr JointStorage joint_storage = JointStorage::dense;

  // The --case values the image takes, for its usage line.
  [[nodiscard]] static const char* words() { return "astroid|ellipse"; }

  [[nodiscard]] bool choose(const char* word) {
    if (word == nullptr) return false;
    if (std::strcmp(word, "astroid") == 0) {
      table_ = &astroid_table;
    } else if (std::strcmp(word, "ellipse") == 0) {
      table_ = &ellipse_table;
    } else {
      return false;
    }
    return true;
  }
  [[nodiscard]] const char* name() const { return table_->name; }

  // Attaches its view to the case's flash tables, points `ref` at it and q_d at the case's
  // joint reference, with the grid's dt and its servo ticks: 0, or 1 after the message (a
  // case longer than Capacity, tables that do not check, a grid that is not whole ticks).
  [[nodiscard]] int load(port::Real tick_rate_hz, const ReferenceView<port::Real>*& ref, Span<const Sample>& q_d,
                         port::Real& dt, std::int32_t& ticks_per_sample) {
    const CaseTable& table = *table_;
    if (table.size > Capacity) {
      port::write("pil: error: case ");
      port::write(table.name);
      port::write(" has ");
      port::write_int(table.size);
      port::write(" grid samples; this image holds ");
      port::write_int(Capacity);
      port::write(" (CONTOUR_PIL_CAPACITY)\n");
      return 1;
    }
    if (const Status s = view_.attach(table_storage(table)); !s.ok()) {
      port::write("pil: error: the case's flash tables are not a valid reference (samples, grid or search bounds): ");
      firmware::write_status(s);
      port::write("\n");
      return 1;
    }
    if (grid_ticks(double(table.dt) * double(tick_rate_hz), ticks_per_sample) != GridTicks::whole) {
      port::write_line("pil: error: the case's flash tables' grid is not a whole number of servo ticks");
      return 1;
    }
    ref = &view_;
    q_d = table_q_d(table);
    dt = table.dt;
    return 0;
  }

 private:
  const CaseTable* table_ = nullptr;
  ReferenceView<port::Real> view_;
};

}  // namespace contour::pil
