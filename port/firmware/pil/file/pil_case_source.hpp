// Where the pil_load image's contour comes from: a CSV file read at run time over
// semihosting (the port's SemihostingFile; a UART or fieldbus driver implements the same
// byte source), checked by the library's reader with the rules of the host's
// `./run sim --case FILE.csv`, its task reference built in RAM in codes
// (CompactReference). Its joint reference q_d is solved by inverse kinematics on the
// target straight into the learning state's S^0 (main.cpp, reset_learner), warm-started
// from the Racer3's contour seed as the host does, and C2 solves q_d again where it reads
// it (DesiredJoints): no copy of q_d is kept. The image's main (../main.cpp) is the
// pil's: the same passes.
//
// RAM per sample of Capacity: the task reference (9 B of codes, 13.3 with its share of
// the block tables and search bounds, in float), beside the learning state of main.cpp
// (S in 16-bit codes, 13.9 B, and the log, 12 B); and 6 B of codes for each of Turning
// samples whose orientation varies (CompactReference's code pool). A contour whose
// orientation varies over more samples than the codes hold is refused by the reader
// with what it needs and the pool's size (too_many_codes).
#pragma once

#include "report_fields.hpp"

#include <contour/contour_csv.hpp>
#include <contour/joint_reference.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/port/board.hpp>
#include <contour/port/console.hpp>
#include <contour/port/number_text.hpp>
#include <contour/port/semihosting_file.hpp>
#include <contour/racer3.hpp>
#include <contour/reference.hpp>
#include <contour/span.hpp>

#include <cmath>
#include <cstdint>

namespace contour::pil {

// Of Capacity samples, those whose orientation may vary (the reference's pool holds
// their rotation codes): the build's CONTOUR_PIL_LOAD_TURNING
// (port/firmware/pil_load_capacity.cmake).
#ifdef CONTOUR_PIL_LOAD_TURNING
inline constexpr std::int32_t load_turning = CONTOUR_PIL_LOAD_TURNING;
#else
inline constexpr std::int32_t load_turning = 0;
#endif

template <std::int32_t Capacity, std::int32_t Turning = load_turning>
class CaseSource {
 public:
  using Sample = LearningSample<port::Real>;
  // S^j as the learning state keeps it: in 16-bit codes (joint_samples.hpp), so that a
  // contour in RAM leaves room for its samples.
  static constexpr JointStorage joint_storage = JointStorage::compact;

  // The --case values the image takes, for its usage line.
  [[nodiscard]] static const char* words() { return "FILE.csv"; }

  // The --case word: a path as the debugger's host sees it. Refused when empty or when it
  // holds a control character, a quote or a backslash (summary.json quotes it as it is).
  [[nodiscard]] bool choose(const char* word) {
    if (word == nullptr || *word == '\0') return false;
    for (const char* c = word; *c != '\0'; ++c) {
      if (static_cast<unsigned char>(*c) < 0x20u || *c == '"' || *c == '\\' || *c == 0x7f) return false;
    }
    path_ = word;
    return true;
  }
  [[nodiscard]] const char* name() const { return path_; }

  // Reads the file into the task reference and points `ref` at it, with the grid's dt
  // and its servo ticks; q_d is left empty: the learning state solves it by inverse
  // kinematics (main.cpp, reset_learner). 0, or 1 after a message that names the file's
  // line and column (the reader's problem). The spacing must be a whole number of ticks
  // of `tick_rate_hz` (grid_ticks, joint_reference.hpp), as the host runner requires.
  [[nodiscard]] int load(port::Real tick_rate_hz, const ReferenceView<port::Real>*& ref, Span<const Sample>& q_d,
                         port::Real& dt, std::int32_t& ticks_per_sample) {
    if (!file_.open(path_)) {
      port::write("pil: error: cannot open ");
      port::write_line(path_);
      return 1;
    }
    const CsvContourResult r = read_csv_contour(file_, reference_);
    file_.close();
    if (!r.ok()) {
      port::write("pil: error: contour refused: ");
      firmware::write_csv_message(r);
      port::write("; nothing moved\n");
      return 1;
    }
    const GridTicks spacing = grid_ticks(double(reference_.dt()) * double(tick_rate_hz), ticks_per_sample);
    if (spacing != GridTicks::whole) {
      port::write("pil: error: contour refused: sample spacing ");
      port::write_scientific9(static_cast<double>(reference_.dt()));
      if (spacing == GridTicks::too_many) {
        port::write(" s is more than ");
        port::write_int(max_ticks_per_sample);
        port::write(" servo ticks");
      } else {
        port::write(" s is not a whole number of ");
        port::write_scientific9(1e3 / static_cast<double>(tick_rate_hz));
        port::write(" ms servo ticks");
      }
      port::write_line("; nothing moved");
      return 1;
    }
    ref = &reference_;
    q_d = Span<const Sample>();
    dt = reference_.dt();
    return 0;
  }

 private:
  const char* path_ = nullptr;
  port::SemihostingFile file_;
  CompactReference<port::Real, Capacity, compact_reference_code_bytes(Capacity, Turning)> reference_;
};

}  // namespace contour::pil
