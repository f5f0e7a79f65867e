// The plant's drives (scalar P) seen with the servo's scalar type S: the seam between a
// servo in float and a plant in double (or both in one type). Host and PIL only.
#pragma once

#include "contour/hal/hal.hpp"
#include "contour/racer3.hpp"
#include "contour/status.hpp"
#include "contour/sim/plant.hpp"
#include "contour/types.hpp"

namespace contour::sim {

template <typename S, typename P = double>
class DriveAdapter {
 public:
  using Vector = JointVector<S, contour::racer3::dof>;
  explicit DriveAdapter(PlantDrives<P, contour::racer3::dof>& drives) : drives_(&drives) {}
  [[nodiscard]] Status enable() { return drives_->enable(); }
  void disable() { drives_->disable(); }
  [[nodiscard]] bool enabled() const { return drives_->enabled(); }
  void command(const Vector& tau) { drives_->command(tau.template cast<P>()); }
  [[nodiscard]] hal::AxisStatus status(int axis) const { return drives_->status(axis); }
  // The plant sets its limits at reset(): read them each time.
  [[nodiscard]] const Vector& torque_limit() const {
    limit_ = drives_->torque_limit().template cast<S>();
    return limit_;
  }

 private:
  PlantDrives<P, contour::racer3::dof>* drives_;
  mutable Vector limit_ = Vector::Zero();
};

}  // namespace contour::sim
