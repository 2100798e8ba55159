// Typed, timestamped measurements: what the estimator consumes. They carry the time the
// measurement was taken (kernel receive time live, log time in replay), never the wall clock.
#pragma once

#include <limits>

#include <Eigen/Core>
#include <cstdint>

namespace rimodo::estimator {

using TimeNs = int64_t;  // nanoseconds on the measurements' clock

inline double ToSeconds(TimeNs t_ns) { return static_cast<double>(t_ns) * 1e-9; }

enum class Wheel { kLeft = 0, kRight = 1 };

// One sample of the car's yaw-rate sensor (the ESC's), counter-clockwise positive (ISO 8855 z up).
struct YawRateSample {
  TimeNs t_ns = 0;
  double yaw_rate_radps = 0.0;
};

// One sample of a wheel-rim gyro, in the sensor's axes (z along the axle, out of the wheel).
struct WheelGyroSample {
  TimeNs t_ns = 0;
  Wheel wheel = Wheel::kLeft;
  Eigen::Vector3d rate_radps = Eigen::Vector3d::Zero();
  bool saturated = false;
};

// One sample of a wheel-rim accelerometer, in the sensor's axes.
struct WheelAccelSample {
  TimeNs t_ns = 0;
  Wheel wheel = Wheel::kLeft;
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
};

// The car's speedometer reading as displayed (1 km/h steps, 0 below 1 km/h).
struct SpeedometerReading {
  TimeNs t_ns = 0;
  double speed_kph = 0.0;
};

// A GNSS position fix (WGS84).
struct GnssFix {
  TimeNs t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double h_acc_m = 0.0;  // receiver's 1-sigma horizontal accuracy
  int fix_type = 0;      // 0 none .. 6 RTK fixed (GNSS_STATUS.FIX_TYPE)
};

// A receiver's velocity from carrier Doppler (GNSS_VEL): far better than differencing its positions
// (u-blox class: 0.05-0.1 m/s), and free of the position's slow, correlated error.
struct GnssVelocity {
  TimeNs t_ns = 0;
  double speed_mps = 0.0;      // horizontal speed over ground
  double speed_acc_mps = 0.0;  // receiver's 1-sigma speed accuracy
  double course_rad = std::numeric_limits<double>::quiet_NaN();  // ENU yaw of the velocity; NaN: none
};

// The drive-by-wire command's longitudinal acceleration (DBW_LONG_CMD): while the car follows it
// (enabled, the DBW ECU engaged, no driver override) a witness of how the speed changes, not of
// its value.
struct AccelerationCommand {
  TimeNs t_ns = 0;
  double accel_mps2 = 0.0;
  bool followed = false;
};

// A compass / INS heading, already converted to ENU yaw (counter-clockwise from east).
struct HeadingMeasurement {
  TimeNs t_ns = 0;
  double yaw_rad = 0.0;
  double yaw_std_rad = 0.0;
};

}  // namespace rimodo::estimator
