// The wire schema as types: one struct per message of dbc/rimodo.dbc and dbc/vehicles/e2o_dbw.dbc,
// in physical units (the DBC's), named with their frames and units. The signal names live in one
// place, message_catalog.cc, and are checked against the loaded DBCs at start-up (Catalog::Bind);
// producers and consumers (the pipeline, the control node, the simulator, the WID importer, eval,
// plot) exchange these structs, never strings.
#pragma once

#include <cstdint>

namespace rimodo::messages {

enum class Side : uint8_t { kLeft = 0, kRight = 1 };

// The car's speedometer in the project's vehicle DBC (dbc/vehicles/e2o_dbw.dbc); another car's DBC
// names its own ([vehicle] speedometer_message, speedometer_signal).
inline constexpr const char* kDefaultSpeedometerMessage = "VEHICLE_SPEED";
inline constexpr const char* kDefaultSpeedometerSignal = "SPEED_KPH";
// The car's yaw-rate sensor (the ESC's; opendbc: YAW_RATE, ESP_Gierrate), named by [vehicle]
// yaw_rate_message and yaw_rate_signal; optional.
inline constexpr const char* kDefaultYawRateMessage = "YAW_RATE";
inline constexpr const char* kDefaultYawRateSignal = "YAW_RATE_DEGPS";

// WHEEL_GYRO_L / WHEEL_GYRO_R (10 ms): one sample of a wheel-rim gyro, sensor axes (z along the axle).
struct WheelGyro {
  Side side = Side::kLeft;
  double gyro_x_radps = 0.0, gyro_y_radps = 0.0, gyro_z_radps = 0.0;
  int sample_counter = 0;  // the sensor's own 3-bit sample count
  bool saturated = false;  // the sample is at the gyro's full scale
};

// WHEEL_ACCEL_L / WHEEL_ACCEL_R (10 ms): the rim accelerometer, sensor axes.
struct WheelAccel {
  Side side = Side::kLeft;
  double acc_x_mps2 = 0.0, acc_y_mps2 = 0.0, acc_z_mps2 = 0.0;
  int sample_counter = 0;
};

// GNSS_FIX (200 ms, CAN FD): WGS84 position.
struct GnssFix {
  double lat_deg = 0.0, lon_deg = 0.0;
};

// GNSS_STATUS (200 ms): what the receiver says of its fix.
struct GnssStatus {
  int fix_type = 0;  // 0 none, 1 dead reckoning, 2 2D, 3 3D, 4 DGNSS, 5 RTK float, 6 RTK fixed
  int num_sats = 0;
  double h_acc_m = 0.0;
};

// GNSS_VEL (200 ms): Doppler speed over ground and course (clockwise from north).
struct GnssVel {
  double speed_mps = 0.0, course_deg = 0.0, s_acc_mps = 0.0;
};

// INS_HEADING (100 ms): compass heading, clockwise from (magnetic) north.
struct InsHeading {
  double yaw_deg = 0.0, yaw_acc_deg = 0.0;
};

// The car's speedometer (the vehicle DBC's message and signal named by the config).
struct Speedometer {
  double speed_kph = 0.0;
};

// The car's yaw-rate sensor: the signal's physical value in the DBC's unit (the config's
// vehicle.yaw_rate_scale turns it into rad/s, counter-clockwise positive).
struct YawRate {
  double value = 0.0;
};

// RIMODO_SPEED (10 ms): the fused longitudinal speed.
struct RimodoSpeed {
  double speed_mps = 0.0, accel_mps2 = 0.0, speed_std_mps = 0.0;
  int source = 0;  // estimator::SpeedSource
  bool valid = false;
};

// RIMODO_POSE (20 ms, CAN FD): x east, y north in rimodo's frame (RIMODO_ORIGIN), yaw from x.
struct RimodoPose {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  bool valid = false;
};

// RIMODO_POSE_STD (20 ms).
struct RimodoPoseStd {
  double x_std_m = 0.0, y_std_m = 0.0, yaw_std_rad = 0.0;
};

// RIMODO_WHEELS (10 ms): each wheel's speed and the yaw rate from their difference.
struct RimodoWheels {
  double left_mps = 0.0, right_mps = 0.0, yaw_rate_radps = 0.0;
};

// RIMODO_ORIGIN (1 s, CAN FD): the UTM zone and the origin of rimodo's frame.
struct RimodoOrigin {
  bool valid = false;
  int zone = 0;
  bool northp = false;
  double lat_deg = 0.0, lon_deg = 0.0;
};

// RIMODO_ODOM (20 ms, classic CAN): x, y in the odom frame (REP-105: the start pose).
struct RimodoOdom {
  double x_m = 0.0, y_m = 0.0;
  bool valid = false;
};

// RIMODO_ODOM_YAW (20 ms): the odom yaw, its std and the distance since the start.
struct RimodoOdomYaw {
  double yaw_rad = 0.0, yaw_std_rad = 0.0, distance_m = 0.0;
  bool valid = false;
};

// RIMODO_ODOM_COV (20 ms): the odom pose's x and y stds and the correlations of x, y and yaw.
struct RimodoOdomCov {
  double x_std_m = 0.0, y_std_m = 0.0, rho_xy = 0.0, rho_x_yaw = 0.0, rho_y_yaw = 0.0;
};

// RIMODO_POSE_COV (20 ms): the correlations of RIMODO_POSE's x, y and yaw (their stds are in
// RIMODO_POSE_STD).
struct RimodoPoseCov {
  double rho_xy = 0.0, rho_x_yaw = 0.0, rho_y_yaw = 0.0;
};

// RIMODO_MAP_ODOM (1 s, CAN FD): T_map_odom, the odom frame's origin in the map frame.
struct RimodoMapOdom {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  bool valid = false;
};

// RIMODO_STATUS (100 ms), multiplexed by PAGE: one struct per page.
// Page 0: state and input health.
struct RimodoStatusHealth {
  int state = 0;  // estimator::EstimatorState
  int health_gyro_l = 0, health_gyro_r = 0, health_speedometer = 0, health_gnss = 0, health_heading = 0;
  double dropped_frames = 0.0;
  double accel_std_mps2 = 0.0;
  int speed_fault = 0;  // estimator::SpeedFault: what the integrity checks found (0 none)
  // The car's yaw-rate sensor: its frames' health, invalid while its check against the wheels
  // faults it (the heading then on the wheel gyros).
  int health_yaw_rate = 0;
};
// Pages 1 (left) and 2 (right): a wheel's calibration.
struct RimodoStatusWheel {
  Side side = Side::kLeft;
  double gyro_bias_radps = 0.0, wheel_radius_m = 0.0;
};
// Page 3: the speed fusion's calibration and flags.
struct RimodoStatusSpeed {
  double speedo_scale = 0.0, speedo_scale_std = 0.0, wheel_ratio_err = 0.0;
  bool saturated_l = false, saturated_r = false, wheels_disagree = false, speedo_disagree = false;
  double speedo_delay_ms = 0.0;
};
// Page 4: the CAN side.
struct RimodoStatusIo {
  int bus_state = 0;
  bool link_down = false;
  double link_outages = 0.0, kernel_dropped = 0.0, tx_dropped = 0.0;
};

// DBW_STATE (vehicle DBC): what the drive-by-wire ECU says.
struct DbwState {
  bool engaged = false, brake_pedal = false, accel_pedal = false, steer_override = false, fault = false;
  int fault_code = 0;
  double steer_angle_deg = 0.0;
};

// DBW_LONG_CMD (vehicle DBC): the longitudinal command.
struct DbwLongCmd {
  bool enable = false;
  int state = 0;  // control::CruiseState
  double accel_cmd_mps2 = 0.0, throttle_pct = 0.0, brake_pct = 0.0;
};

// DBW_STEER_CMD (vehicle DBC): the steering command.
struct DbwSteerCmd {
  bool enable = false;
  double steer_angle_cmd_deg = 0.0, curvature_cmd_1pm = 0.0;
};

// CRUISE_SETPOINT (vehicle DBC): the driver's set speed (float32 on the wire, so a NaN can exist).
struct CruiseSetpoint {
  bool engage = false, cancel = false;
  double set_speed_mps = 0.0;
};

}  // namespace rimodo::messages
