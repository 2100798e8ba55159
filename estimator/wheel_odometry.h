// Wheel speed from a rim gyro and vehicle motion from the two rear wheels.
//
// A sensor whose z axis lies along the axle measures the wheel's spin rate omega about it (plus
// bias); the wheel's forward speed is v = r * s * (g_z - b_z), with s = +1 or -1 per wheel because the
// left and right sensors face opposite ways (z out of each wheel). For a differential drive with
// track b: v = (v_l + v_r) / 2, yaw rate = (v_r - v_l) / b (the rate form of eq. (16)).
#pragma once

#include "common/expected.h"

namespace rimodo::estimator {

struct WheelOptions {
  double radius_m = 0.165;  // rolling radius
  int axle_sign = 1;        // +1: gyro z positive when rolling forward; -1: negative
  Status Check(const char* name) const;  // name: the key prefix, "wheels.left" or "wheels.right"
};

// v = r * s * (g_z - b_z)
inline double WheelSpeedMps(double gyro_z_radps, double bias_z_radps, const WheelOptions& wheel) {
  return wheel.radius_m * static_cast<double>(wheel.axle_sign) * (gyro_z_radps - bias_z_radps);
}

struct VehicleMotion {
  double speed_mps = 0.0;
  double yaw_rate_radps = 0.0;
};

// track_m > 0 (vehicle.track_m, checked by OdometryEstimator::Options::Check at start-up).
VehicleMotion MotionFromWheels(double left_mps, double right_mps, double track_m);

}  // namespace rimodo::estimator
