// A contour received at run time: the image reads a CSV file over semihosting (the
// port's SemihostingFile, a byte source as a UART or fieldbus driver would be), checks
// it line by line with the library's reader (contour/contour_csv.hpp, the rules of the
// host's `./run sim --case FILE.csv`), builds its task reference, its joint reference
// q_d by inverse kinematics warm-started from the Racer3's contour seed, and runs the
// feasibility check (contour/feasibility.hpp) with the Racer3's limits and the
// experiments' payload (sim_host's racer3_setup.hpp), in float, before anything would
// move. tests/firmware/contour_load_matches_host.cpp runs it on good and
// bad files and checks that the host gives the same verdict at the same line, column,
// sample and joint.
//
//   qemu-system-arm ... -kernel contour_load.elf -append "FILE"
//
// Output (floats as console::write_float prints them: bits, then the decimal):
//   contour_load begin capacity <samples>
//   read status <code> problem <p> line <l> column <c> count <n> samples <n>
//   message <the reader's problem, with its line, column, field and count; or ok, N samples>
//   ik status <code> sample <k>                        (when the file was read)
//   feasibility status <code> sample <k> joint <j> check <c> value <float> overload <n>
//   q <k> <6 floats>                                   (first, middle and last sample)
//   contour_load end accepted|refused
// Exit status: 0 accepted, 1 refused (nothing would move), 2 usage or a file that
// cannot be opened. (code: the StatusCode as a number, p: the CsvProblem, c: the
// column from 0 (t) to 7 (qz) or -1, check: the FeasibilityCheck.)
#include "report_fields.hpp"

#include <contour/contour_csv.hpp>
#include <contour/dynamics.hpp>
#include <contour/feasibility.hpp>
#include <contour/kinematics.hpp>
#include <contour/learning.hpp>
#include <contour/port/cmdline.hpp>
#include <contour/port/console.hpp>
#include <contour/port/semihosting_file.hpp>
#include <contour/racer3.hpp>
#include <contour/racer3_dynamics.hpp>
#include <contour/reference.hpp>
#include <contour/sim/racer3_setup.hpp>
#include <contour/span.hpp>

#include <cstdint>

#ifndef CONTOUR_LOAD_CAPACITY
#error "CONTOUR_LOAD_CAPACITY (samples) is set by port/firmware/CMakeLists.txt"
#endif

namespace {

namespace console = contour::port;
using S = float;
constexpr std::int32_t capacity = CONTOUR_LOAD_CAPACITY;
using Sample = contour::LearningSample<S>;

// NOLINTBEGIN(cppcoreguidelines-avoid-non-const-global-variables): the workspaces live in .bss by design
contour::SampledReference<S, capacity> reference;
Sample q_d[capacity];
contour::ChainData<S, contour::learning_dof> chain_data;
contour::DynamicsData<S, contour::learning_dof> dynamics_data;
contour::port::SemihostingFile file;
char cmdline[256];
// NOLINTEND(cppcoreguidelines-avoid-non-const-global-variables)

using contour::firmware::write_field;

void write_read(const contour::CsvContourResult& r) {
  console::write("read");
  write_field("status", static_cast<std::int32_t>(r.status.code()));
  write_field("problem", static_cast<std::int32_t>(r.problem));
  write_field("line", r.line);
  write_field("column", r.column);
  write_field("count", r.count);
  write_field("samples", r.samples);
  console::write("\nmessage ");
  contour::firmware::write_csv_message(r);
  console::write("\n");
}

void write_joints(std::int32_t k) {
  console::write("q ");
  console::write_int(k);
  for (int j = 0; j < contour::learning_dof; ++j) {
    console::write(" ");
    console::write_float(q_d[k][j]);
  }
  console::write("\n");
}

// The verdict's exit status, after its line.
int finish(bool accepted) {
  console::write_line(accepted ? "contour_load end accepted" : "contour_load end refused");
  return accepted ? 0 : 1;
}

// q_d by inverse kinematics, then the feasibility check: what ./run sim does after
// reading the file.
int check_motion() {
  const contour::SerialChain<S, contour::learning_dof> chain = contour::racer3::model<S>();
  const contour::Span<Sample> joints(q_d, reference.size());
  const contour::Status ik = contour::joint_reference_by_ik(chain, chain_data, reference, contour::racer3::contour_seed<S>(),
                                                            contour::IkOptions<S>{}, joints);
  console::write("ik");
  write_field("status", static_cast<std::int32_t>(ik.code()));
  write_field("sample", ik.ok() ? -1 : ik.index());
  console::write("\n");
  if (!ik.ok()) return finish(false);
  const contour::RigidBodyModel<S, contour::learning_dof> body =
      contour::racer3::rigid_body_model<S>(contour::sim::racer3::payload_kg<S>());
  const contour::FeasibilityReport<S> f =
      contour::check_feasibility(chain, chain_data, body, dynamics_data, contour::racer3::motion_limits<S>(),
                                 contour::Span<const Sample>(q_d, reference.size()), reference.dt());
  console::write("feasibility");
  contour::firmware::write_feasibility_fields(f);
  console::write("\n");
  write_joints(0);
  write_joints(reference.size() / 2);
  write_joints(reference.size() - 1);
  return finish(f.status.ok());
}

// The file's path: the first word after the image's own.
const char* file_argument() {
  if (!console::semihosting_cmdline(cmdline, sizeof cmdline)) return nullptr;
  char* p = cmdline;
  while (*p != '\0' && *p != ' ') ++p;  // the image
  while (*p == ' ') ++p;
  char* end = p;
  while (*end != '\0' && *end != ' ') ++end;
  *end = '\0';
  return *p != '\0' ? p : nullptr;
}

}  // namespace

int main() {
  console::write("contour_load begin");
  write_field("capacity", capacity);
  console::write("\n");
  const char* path = file_argument();
  if (path == nullptr) {
    console::write_line("contour_load usage: -append \"FILE.csv\"");
    return 2;
  }
  if (!file.open(path)) {
    console::write("contour_load cannot open ");
    console::write_line(path);
    return 2;
  }
  const contour::CsvContourResult r = contour::read_csv_contour(file, reference);
  file.close();
  write_read(r);
  if (!r.ok()) return finish(false);
  return check_motion();
}
