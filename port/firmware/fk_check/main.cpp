// Forward kinematics and the geometric Jacobian of the default robot (Racer3 with its
// default tool) in the board's scalar (float on the Cortex-M4F, double on the
// Cortex-M7), on the configurations of fk_check_configs.hpp. Every value is printed as
// its IEEE-754 bit pattern (8 hex digits for a float, 16 for a double);
// tests/firmware/fk_matches_host.cpp runs this image in QEMU and compares each value with the same computation on the host.
//
// Output, one record per line, all matrices row-major:
//   fk_check begin <config count>
//   config <i> <name>
//   q <i> <6 values>           the joint values actually used
//   status <i> <code> <message>
//   position <i> <3 values>    TCP position, base frame, m
//   rotation <i> <9 values>    TCP rotation, base frame
//   jacobian <i> <row> <6 values>
//   fk_check end
#include "fk_check_configs.hpp"

#include <contour/kinematics.hpp>
#include <contour/port/board.hpp>
#include <contour/port/console.hpp>
#include <contour/racer3.hpp>

#include <cstdint>

namespace {

namespace console = contour::port;
namespace fk_check = contour::fk_check;
constexpr int dof = fk_check::joint_count;
using Real = contour::port::Real;

// Static, so the workspace is counted in .bss by the size report rather than hidden
// in the stack; the model is built by a static constructor, as a drive would build it.
const contour::SerialChain<Real, dof> model = contour::racer3::model<Real>();
contour::ChainData<Real, dof> data;  // NOLINT(cppcoreguidelines-avoid-non-const-global-variables): see above

void write_record_start(const char* key, int config) {
  console::write(key);
  console::write(" ");
  console::write_int(config);
}

void write_value(Real v) {
  if constexpr (sizeof(Real) == sizeof(float)) {
    console::write_float(static_cast<float>(v));
  } else {
    console::write_double(static_cast<double>(v));
  }
}

// All entries, row-major, then the end of the line.
template <typename Derived>
void write_values(const Eigen::MatrixBase<Derived>& values) {
  for (Eigen::Index row = 0; row < values.rows(); ++row) {
    for (Eigen::Index col = 0; col < values.cols(); ++col) {
      console::write(" ");
      write_value(values(row, col));
    }
  }
  console::write("\n");
}

// Returns false when the computation failed; the results are printed either way so
// that the host sees the same status.
bool check_config(int index) {
  const fk_check::Config& config = fk_check::configs[index];
  // The configuration's float values, exactly (a float converts to double without rounding).
  const contour::JointVector<Real, dof> q = Eigen::Map<const contour::JointVector<float, dof>>(config.q).cast<Real>();

  const contour::Status status = contour::forward_kinematics_jacobian(model, data, q);

  write_record_start("config", index);
  console::write(" ");
  console::write_line(config.name);
  write_record_start("q", index);
  write_values(q.transpose());
  write_record_start("status", index);
  console::write(" ");
  console::write_int(static_cast<std::int32_t>(status.code()));
  console::write(" ");
  console::write_line(status.message());
  write_record_start("position", index);
  write_values(data.tcp.position.transpose());
  write_record_start("rotation", index);
  write_values(data.tcp.rotation);
  for (int row = 0; row < 6; ++row) {
    write_record_start("jacobian", index);
    console::write(" ");
    console::write_int(row);
    write_values(data.jacobian.row(row));
  }
  return status.ok();
}

}  // namespace

int main() {
  console::write("fk_check begin ");
  console::write_int(fk_check::config_count);
  console::write("\n");
  int failures = 0;
  for (int index = 0; index < fk_check::config_count; ++index) {
    if (!check_config(index)) ++failures;
  }
  console::write_line("fk_check end");
  // Every configuration is finite and inside the joint limits: a failed status is a bug.
  return failures == 0 ? 0 : 1;
}
