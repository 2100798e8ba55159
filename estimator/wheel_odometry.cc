#include "estimator/wheel_odometry.h"

#include <string>

namespace rimodo::estimator {

Status WheelOptions::Check(const char* name) const {
  if (!(radius_m > 0.01 && radius_m < 2.0)) {
    return MakeError(std::string(name) + ".radius_m: must be in (0.01, 2) m, got " + std::to_string(radius_m));
  }
  if (axle_sign != 1 && axle_sign != -1) {
    return MakeError(std::string(name) + ".axle_sign: must be +1 or -1, got " + std::to_string(axle_sign));
  }
  return Status::Ok();
}

VehicleMotion MotionFromWheels(double left_mps, double right_mps, double track_m) {
  return VehicleMotion{0.5 * (left_mps + right_mps), (right_mps - left_mps) / track_m};
}

}  // namespace rimodo::estimator
