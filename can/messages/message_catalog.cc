#include "can/messages/message_catalog.h"

#include <cassert>
#include <cmath>
#include <bitset>
#include <map>
#include <span>

#include "dbc/e2e.h"

namespace rimodo::messages {

namespace {

// ---- The schema: every message's DBC name and the signals its struct reads and writes. ----------
// Each message's field indices (the enum) index its signal names (the array beside it).

enum GyroField { kGyroX, kGyroY, kGyroZ, kGyroSampleCounter, kGyroSaturated };
const std::vector<const char*> kGyroSignals = {"GYRO_X", "GYRO_Y", "GYRO_Z", "SAMPLE_COUNTER", "SATURATED"};

enum AccelField { kAccX, kAccY, kAccZ, kAccSampleCounter };
const std::vector<const char*> kAccelSignals = {"ACC_X", "ACC_Y", "ACC_Z", "SAMPLE_COUNTER"};

enum FixField { kFixLat, kFixLon };
const std::vector<const char*> kFixSignals = {"LAT_DEG", "LON_DEG"};

enum GnssStatusField { kStFixType, kStNumSats, kStHAcc };
const std::vector<const char*> kGnssStatusSignals = {"FIX_TYPE", "NUM_SATS", "H_ACC_M"};

enum GnssVelField { kVelSpeed, kVelCourse, kVelSAcc };
const std::vector<const char*> kGnssVelSignals = {"SPEED_MPS", "COURSE_DEG", "S_ACC_MPS"};

enum HeadingField { kHdgYaw, kHdgYawAcc };
const std::vector<const char*> kHeadingSignals = {"YAW_DEG", "YAW_ACC_DEG"};

enum SpeedField { kSpdSpeed, kSpdAccel, kSpdStd, kSpdSource, kSpdValid };
const std::vector<const char*> kSpeedSignals = {"SPEED_MPS", "ACCEL_MPS2", "SPEED_STD_MPS", "SOURCE", "VALID"};

enum PoseField { kPoseX, kPoseY, kPoseYaw, kPoseValid };
const std::vector<const char*> kPoseSignals = {"X_M", "Y_M", "YAW_RAD", "VALID"};

enum PoseStdField { kPoseStdX, kPoseStdY, kPoseStdYaw };
const std::vector<const char*> kPoseStdSignals = {"X_STD_M", "Y_STD_M", "YAW_STD_RAD"};

enum WheelsField { kWhlLeft, kWhlRight, kWhlYawRate };
const std::vector<const char*> kWheelsSignals = {"LEFT_MPS", "RIGHT_MPS", "YAW_RATE_RADPS"};

enum OriginField { kOrgValid, kOrgZone, kOrgNorthp, kOrgLat, kOrgLon };
const std::vector<const char*> kOriginSignals = {"VALID", "ZONE", "NORTHP", "LAT_DEG", "LON_DEG"};

enum OdomField { kOdomX, kOdomY, kOdomValid };
const std::vector<const char*> kOdomSignals = {"X_M", "Y_M", "VALID"};

enum OdomYawField { kOdomYaw, kOdomYawStd, kOdomDistance, kOdomYawValid };
const std::vector<const char*> kOdomYawSignals = {"YAW_RAD", "YAW_STD_RAD", "DISTANCE_M", "VALID"};

enum OdomCovField { kOdomCovX, kOdomCovY, kOdomCovRhoXy, kOdomCovRhoXYaw, kOdomCovRhoYYaw };
const std::vector<const char*> kOdomCovSignals = {"X_STD_M", "Y_STD_M", "RHO_XY", "RHO_X_YAW", "RHO_Y_YAW"};
enum PoseCovField { kPoseCovRhoXy, kPoseCovRhoXYaw, kPoseCovRhoYYaw };
const std::vector<const char*> kPoseCovSignals = {"RHO_XY", "RHO_X_YAW", "RHO_Y_YAW"};

enum StatusField {
  kStaPage,
  // page 0
  kStaState, kStaHealthGyroL, kStaHealthGyroR, kStaHealthSpeedo, kStaHealthGnss, kStaHealthHeading, kStaHealthYawRate, kStaDropped,
  kStaAccelStd, kStaSpeedFault,
  // pages 1, 2
  kStaBiasL, kStaRadiusL, kStaBiasR, kStaRadiusR,
  // page 3
  kStaSpeedoScale, kStaSpeedoScaleStd, kStaRatioErr, kStaSatL, kStaSatR, kStaWheelsDisagree, kStaSpeedoDisagree,
  kStaSpeedoDelay,
  // page 4
  kStaBusState, kStaLinkDown, kStaLinkOutages, kStaKernelDropped, kStaTxDropped,
};
const std::vector<const char*> kStatusSignals = {
    "PAGE",
    "STATE", "HEALTH_GYRO_L", "HEALTH_GYRO_R", "HEALTH_SPEEDOMETER", "HEALTH_GNSS", "HEALTH_HEADING", "HEALTH_YAW_RATE",
    "DROPPED_FRAMES",
    "ACCEL_STD_MPS2", "SPEED_FAULT",
    "GYRO_BIAS_L_RADPS", "WHEEL_RADIUS_L_M", "GYRO_BIAS_R_RADPS", "WHEEL_RADIUS_R_M",
    "SPEEDO_SCALE", "SPEEDO_SCALE_STD", "WHEEL_RATIO_ERR", "SATURATED_L", "SATURATED_R", "WHEELS_DISAGREE",
    "SPEEDO_DISAGREE", "SPEEDO_DELAY_MS",
    "BUS_STATE", "LINK_DOWN", "LINK_OUTAGES", "KERNEL_DROPPED", "TX_DROPPED"};

enum SpeedoField { kSpeedoKph };
enum YawRateField { kYawRateValue };

enum DbwStateField { kDbwEngaged, kDbwBrake, kDbwAccel, kDbwSteerOverride, kDbwFault, kDbwFaultCode, kDbwSteerAngle };
const std::vector<const char*> kDbwStateSignals = {"ENGAGED",        "BRAKE_PEDAL", "ACCEL_PEDAL",    "STEER_OVERRIDE",
                                                   "FAULT",          "FAULT_CODE",  "STEER_ANGLE_DEG"};

enum LongCmdField { kLongEnable, kLongState, kLongAccel, kLongThrottle, kLongBrake };
const std::vector<const char*> kLongCmdSignals = {"ENABLE", "STATE", "ACCEL_CMD_MPS2", "THROTTLE_PCT", "BRAKE_PCT"};

enum SteerCmdField { kSteerEnable, kSteerAngle, kSteerCurvature };
const std::vector<const char*> kSteerCmdSignals = {"ENABLE", "STEER_ANGLE_CMD_DEG", "CURVATURE_CMD_1PM"};

enum SetpointField { kSetEngage, kSetCancel, kSetSpeed };
const std::vector<const char*> kSetpointSignals = {"ENGAGE", "CANCEL", "SET_SPEED_MPS"};

enum class Need { kRequired, kOptional, kDbw };

struct Spec {
  Bus bus;
  std::string name;
  Need need;
  std::vector<const char*> signals;
};

std::array<Spec, kMessageCount> Schema(const CatalogOptions& o) {
  return {{
      {Bus::kRimodo, "WHEEL_GYRO_L", Need::kRequired, kGyroSignals},
      {Bus::kRimodo, "WHEEL_GYRO_R", Need::kRequired, kGyroSignals},
      {Bus::kRimodo, "WHEEL_ACCEL_L", Need::kOptional, kAccelSignals},
      {Bus::kRimodo, "WHEEL_ACCEL_R", Need::kOptional, kAccelSignals},
      {Bus::kRimodo, "GNSS_FIX", Need::kRequired, kFixSignals},
      {Bus::kRimodo, "GNSS_STATUS", Need::kRequired, kGnssStatusSignals},
      {Bus::kRimodo, "GNSS_VEL", Need::kOptional, kGnssVelSignals},
      {Bus::kRimodo, "INS_HEADING", Need::kRequired, kHeadingSignals},
      {Bus::kRimodo, "RIMODO_SPEED", Need::kRequired, kSpeedSignals},
      {Bus::kRimodo, "RIMODO_POSE", Need::kRequired, kPoseSignals},
      {Bus::kRimodo, "RIMODO_POSE_STD", Need::kRequired, kPoseStdSignals},
      {Bus::kRimodo, "RIMODO_WHEELS", Need::kRequired, kWheelsSignals},
      {Bus::kRimodo, "RIMODO_ORIGIN", Need::kRequired, kOriginSignals},
      {Bus::kRimodo, "RIMODO_STATUS", Need::kRequired, kStatusSignals},
      {Bus::kRimodo, "RIMODO_ODOM", Need::kRequired, kOdomSignals},
      {Bus::kRimodo, "RIMODO_ODOM_YAW", Need::kRequired, kOdomYawSignals},
      {Bus::kRimodo, "RIMODO_ODOM_COV", Need::kRequired, kOdomCovSignals},
      {Bus::kRimodo, "RIMODO_MAP_ODOM", Need::kRequired, kPoseSignals},
      {Bus::kRimodo, "RIMODO_POSE_COV", Need::kRequired, kPoseCovSignals},
      {Bus::kVehicle, o.speedometer_message, Need::kRequired, {o.speedometer_signal.c_str()}},
      {Bus::kVehicle, o.yaw_rate_message, Need::kOptional, {o.yaw_rate_signal.c_str()}},
      {Bus::kVehicle, "DBW_STATE", Need::kDbw, kDbwStateSignals},
      {Bus::kVehicle, "DBW_LONG_CMD", Need::kDbw, kLongCmdSignals},
      {Bus::kVehicle, "DBW_STEER_CMD", Need::kDbw, kSteerCmdSignals},
      {Bus::kVehicle, "CRUISE_SETPOINT", Need::kDbw, kSetpointSignals},
  }};
}

// The values of one decoded frame, by field index.
class Fields {
 public:
  Fields(const dbc::Message& message, const std::vector<std::string>& names) : message_(&message), names_(&names) {}
  void Set(int field, double v) {
    values_[static_cast<size_t>(field)] = v;
    has_.set(static_cast<size_t>(field));
  }
  bool Read(int field, double* out) {
    if (!has_.test(static_cast<size_t>(field))) return Missing(field);
    *out = values_[static_cast<size_t>(field)];
    return true;
  }
  bool Read(int field, int* out) {
    double v = 0.0;
    if (!Read(field, &v)) return false;
    *out = static_cast<int>(v);
    return true;
  }
  bool Read(int field, bool* out) {
    double v = 0.0;
    if (!Read(field, &v)) return false;
    *out = v != 0.0;
    return true;
  }
  bool Has(int field) const { return has_.test(static_cast<size_t>(field)); }
  double Value(int field) const { return values_[static_cast<size_t>(field)]; }
  // A page's struct asked of another page.
  bool WrongPage(int page) {
    if (error_.empty()) {
      error_ = "message " + message_->name + ": page " + std::to_string(static_cast<int>(values_[0])) +
               ", not page " + std::to_string(page);
    }
    return false;
  }
  Error error() const { return MakeError(error_); }

 private:
  bool Missing(int field) {
    if (error_.empty()) error_ = "message " + message_->name + ": no signal " + (*names_)[static_cast<size_t>(field)] + " in this frame";
    return false;
  }
  const dbc::Message* message_;
  const std::vector<std::string>* names_;
  std::array<double, 32> values_{};
  std::bitset<32> has_;
  std::string error_;
};

// The values to encode, by field index (only those set are given to the codec: the others are 0 raw).
// A fixed array (as Fields): encoding an output frame allocates nothing.
struct Values {
  std::array<std::pair<int, double>, 32> set;
  size_t size = 0;
  void Set(int field, double v) {
    for (size_t i = 0; i < size; ++i) {
      if (set[i].first == field) {  // set again: the last value counts
        set[i].second = v;
        return;
      }
    }
    assert(size < set.size() && "more fields than Fields holds");
    set[size++] = {field, v};
  }
  void Set(int field, bool v) { Set(field, v ? 1.0 : 0.0); }
  void Set(int field, int v) { Set(field, static_cast<double>(v)); }
};

// ---- Per type: which message(s) it is, and its fields. ----------------------------------------------

template <typename T>
struct Traits;

template <>
struct Traits<WheelGyro> {
  static bool Is(MessageId id) { return id == MessageId::kWheelGyroL || id == MessageId::kWheelGyroR; }
  static MessageId IdOf(const WheelGyro& m) { return m.side == Side::kLeft ? MessageId::kWheelGyroL : MessageId::kWheelGyroR; }
  static bool From(MessageId id, Fields& f, WheelGyro* m) {
    m->side = id == MessageId::kWheelGyroL ? Side::kLeft : Side::kRight;
    return f.Read(kGyroX, &m->gyro_x_radps) && f.Read(kGyroY, &m->gyro_y_radps) && f.Read(kGyroZ, &m->gyro_z_radps) &&
           f.Read(kGyroSampleCounter, &m->sample_counter) && f.Read(kGyroSaturated, &m->saturated);
  }
  static void To(const WheelGyro& m, Values* v) {
    v->Set(kGyroX, m.gyro_x_radps);
    v->Set(kGyroY, m.gyro_y_radps);
    v->Set(kGyroZ, m.gyro_z_radps);
    v->Set(kGyroSampleCounter, m.sample_counter);
    v->Set(kGyroSaturated, m.saturated);
  }
};

template <>
struct Traits<WheelAccel> {
  static bool Is(MessageId id) { return id == MessageId::kWheelAccelL || id == MessageId::kWheelAccelR; }
  static MessageId IdOf(const WheelAccel& m) {
    return m.side == Side::kLeft ? MessageId::kWheelAccelL : MessageId::kWheelAccelR;
  }
  static bool From(MessageId id, Fields& f, WheelAccel* m) {
    m->side = id == MessageId::kWheelAccelL ? Side::kLeft : Side::kRight;
    return f.Read(kAccX, &m->acc_x_mps2) && f.Read(kAccY, &m->acc_y_mps2) && f.Read(kAccZ, &m->acc_z_mps2) &&
           f.Read(kAccSampleCounter, &m->sample_counter);
  }
  static void To(const WheelAccel& m, Values* v) {
    v->Set(kAccX, m.acc_x_mps2);
    v->Set(kAccY, m.acc_y_mps2);
    v->Set(kAccZ, m.acc_z_mps2);
    v->Set(kAccSampleCounter, m.sample_counter);
  }
};

// A message that is one schema entry.
template <MessageId kId>
struct Single {
  static bool Is(MessageId id) { return id == kId; }
  template <typename T>
  static MessageId IdOf(const T&) {
    return kId;
  }
};

template <>
struct Traits<GnssFix> : Single<MessageId::kGnssFix> {
  static bool From(MessageId, Fields& f, GnssFix* m) { return f.Read(kFixLat, &m->lat_deg) && f.Read(kFixLon, &m->lon_deg); }
  static void To(const GnssFix& m, Values* v) {
    v->Set(kFixLat, m.lat_deg);
    v->Set(kFixLon, m.lon_deg);
  }
};

template <>
struct Traits<GnssStatus> : Single<MessageId::kGnssStatus> {
  static bool From(MessageId, Fields& f, GnssStatus* m) {
    return f.Read(kStFixType, &m->fix_type) && f.Read(kStNumSats, &m->num_sats) && f.Read(kStHAcc, &m->h_acc_m);
  }
  static void To(const GnssStatus& m, Values* v) {
    v->Set(kStFixType, m.fix_type);
    v->Set(kStNumSats, m.num_sats);
    v->Set(kStHAcc, m.h_acc_m);
  }
};

template <>
struct Traits<GnssVel> : Single<MessageId::kGnssVel> {
  static bool From(MessageId, Fields& f, GnssVel* m) {
    return f.Read(kVelSpeed, &m->speed_mps) && f.Read(kVelCourse, &m->course_deg) && f.Read(kVelSAcc, &m->s_acc_mps);
  }
  static void To(const GnssVel& m, Values* v) {
    v->Set(kVelSpeed, m.speed_mps);
    v->Set(kVelCourse, m.course_deg);
    v->Set(kVelSAcc, m.s_acc_mps);
  }
};

template <>
struct Traits<InsHeading> : Single<MessageId::kInsHeading> {
  static bool From(MessageId, Fields& f, InsHeading* m) {
    return f.Read(kHdgYaw, &m->yaw_deg) && f.Read(kHdgYawAcc, &m->yaw_acc_deg);
  }
  static void To(const InsHeading& m, Values* v) {
    v->Set(kHdgYaw, m.yaw_deg);
    v->Set(kHdgYawAcc, m.yaw_acc_deg);
  }
};

template <>
struct Traits<Speedometer> : Single<MessageId::kSpeedometer> {
  static bool From(MessageId, Fields& f, Speedometer* m) { return f.Read(kSpeedoKph, &m->speed_kph); }
  static void To(const Speedometer& m, Values* v) { v->Set(kSpeedoKph, m.speed_kph); }
};

template <>
struct Traits<YawRate> : Single<MessageId::kYawRate> {
  static bool From(MessageId, Fields& f, YawRate* m) { return f.Read(kYawRateValue, &m->value); }
  static void To(const YawRate& m, Values* v) { v->Set(kYawRateValue, m.value); }
};

template <>
struct Traits<RimodoSpeed> : Single<MessageId::kRimodoSpeed> {
  static bool From(MessageId, Fields& f, RimodoSpeed* m) {
    return f.Read(kSpdSpeed, &m->speed_mps) && f.Read(kSpdAccel, &m->accel_mps2) && f.Read(kSpdStd, &m->speed_std_mps) &&
           f.Read(kSpdSource, &m->source) && f.Read(kSpdValid, &m->valid);
  }
  static void To(const RimodoSpeed& m, Values* v) {
    v->Set(kSpdSpeed, m.speed_mps);
    v->Set(kSpdAccel, m.accel_mps2);
    v->Set(kSpdStd, m.speed_std_mps);
    v->Set(kSpdSource, m.source);
    v->Set(kSpdValid, m.valid);
  }
};

template <>
struct Traits<RimodoPose> : Single<MessageId::kRimodoPose> {
  static bool From(MessageId, Fields& f, RimodoPose* m) {
    return f.Read(kPoseX, &m->x_m) && f.Read(kPoseY, &m->y_m) && f.Read(kPoseYaw, &m->yaw_rad) &&
           f.Read(kPoseValid, &m->valid);
  }
  static void To(const RimodoPose& m, Values* v) {
    v->Set(kPoseX, m.x_m);
    v->Set(kPoseY, m.y_m);
    v->Set(kPoseYaw, m.yaw_rad);
    v->Set(kPoseValid, m.valid);
  }
};

template <>
struct Traits<RimodoPoseStd> : Single<MessageId::kRimodoPoseStd> {
  static bool From(MessageId, Fields& f, RimodoPoseStd* m) {
    return f.Read(kPoseStdX, &m->x_std_m) && f.Read(kPoseStdY, &m->y_std_m) && f.Read(kPoseStdYaw, &m->yaw_std_rad);
  }
  static void To(const RimodoPoseStd& m, Values* v) {
    v->Set(kPoseStdX, m.x_std_m);
    v->Set(kPoseStdY, m.y_std_m);
    v->Set(kPoseStdYaw, m.yaw_std_rad);
  }
};

template <>
struct Traits<RimodoOdom> : Single<MessageId::kRimodoOdom> {
  static bool From(MessageId, Fields& f, RimodoOdom* m) {
    return f.Read(kOdomX, &m->x_m) && f.Read(kOdomY, &m->y_m) && f.Read(kOdomValid, &m->valid);
  }
  static void To(const RimodoOdom& m, Values* v) {
    v->Set(kOdomX, m.x_m);
    v->Set(kOdomY, m.y_m);
    v->Set(kOdomValid, m.valid);
  }
};

template <>
struct Traits<RimodoOdomYaw> : Single<MessageId::kRimodoOdomYaw> {
  static bool From(MessageId, Fields& f, RimodoOdomYaw* m) {
    return f.Read(kOdomYaw, &m->yaw_rad) && f.Read(kOdomYawStd, &m->yaw_std_rad) &&
           f.Read(kOdomDistance, &m->distance_m) && f.Read(kOdomYawValid, &m->valid);
  }
  static void To(const RimodoOdomYaw& m, Values* v) {
    v->Set(kOdomYaw, m.yaw_rad);
    v->Set(kOdomYawStd, m.yaw_std_rad);
    v->Set(kOdomDistance, m.distance_m);
    v->Set(kOdomYawValid, m.valid);
  }
};

template <>
struct Traits<RimodoOdomCov> : Single<MessageId::kRimodoOdomCov> {
  static bool From(MessageId, Fields& f, RimodoOdomCov* m) {
    return f.Read(kOdomCovX, &m->x_std_m) && f.Read(kOdomCovY, &m->y_std_m) && f.Read(kOdomCovRhoXy, &m->rho_xy) &&
           f.Read(kOdomCovRhoXYaw, &m->rho_x_yaw) && f.Read(kOdomCovRhoYYaw, &m->rho_y_yaw);
  }
  static void To(const RimodoOdomCov& m, Values* v) {
    v->Set(kOdomCovX, m.x_std_m);
    v->Set(kOdomCovY, m.y_std_m);
    v->Set(kOdomCovRhoXy, m.rho_xy);
    v->Set(kOdomCovRhoXYaw, m.rho_x_yaw);
    v->Set(kOdomCovRhoYYaw, m.rho_y_yaw);
  }
};

template <>
struct Traits<RimodoPoseCov> : Single<MessageId::kRimodoPoseCov> {
  static bool From(MessageId, Fields& f, RimodoPoseCov* m) {
    return f.Read(kPoseCovRhoXy, &m->rho_xy) && f.Read(kPoseCovRhoXYaw, &m->rho_x_yaw) &&
           f.Read(kPoseCovRhoYYaw, &m->rho_y_yaw);
  }
  static void To(const RimodoPoseCov& m, Values* v) {
    v->Set(kPoseCovRhoXy, m.rho_xy);
    v->Set(kPoseCovRhoXYaw, m.rho_x_yaw);
    v->Set(kPoseCovRhoYYaw, m.rho_y_yaw);
  }
};

// RIMODO_MAP_ODOM has RIMODO_POSE's signals.
template <>
struct Traits<RimodoMapOdom> : Single<MessageId::kRimodoMapOdom> {
  static bool From(MessageId, Fields& f, RimodoMapOdom* m) {
    return f.Read(kPoseX, &m->x_m) && f.Read(kPoseY, &m->y_m) && f.Read(kPoseYaw, &m->yaw_rad) &&
           f.Read(kPoseValid, &m->valid);
  }
  static void To(const RimodoMapOdom& m, Values* v) {
    v->Set(kPoseX, m.x_m);
    v->Set(kPoseY, m.y_m);
    v->Set(kPoseYaw, m.yaw_rad);
    v->Set(kPoseValid, m.valid);
  }
};

template <>
struct Traits<RimodoWheels> : Single<MessageId::kRimodoWheels> {
  static bool From(MessageId, Fields& f, RimodoWheels* m) {
    return f.Read(kWhlLeft, &m->left_mps) && f.Read(kWhlRight, &m->right_mps) && f.Read(kWhlYawRate, &m->yaw_rate_radps);
  }
  static void To(const RimodoWheels& m, Values* v) {
    v->Set(kWhlLeft, m.left_mps);
    v->Set(kWhlRight, m.right_mps);
    v->Set(kWhlYawRate, m.yaw_rate_radps);
  }
};

template <>
struct Traits<RimodoOrigin> : Single<MessageId::kRimodoOrigin> {
  static bool From(MessageId, Fields& f, RimodoOrigin* m) {
    return f.Read(kOrgValid, &m->valid) && f.Read(kOrgZone, &m->zone) && f.Read(kOrgNorthp, &m->northp) &&
           f.Read(kOrgLat, &m->lat_deg) && f.Read(kOrgLon, &m->lon_deg);
  }
  static void To(const RimodoOrigin& m, Values* v) {
    v->Set(kOrgValid, m.valid);
    if (!m.valid) return;  // an origin not yet known: the rest 0 raw
    v->Set(kOrgZone, m.zone);
    v->Set(kOrgNorthp, m.northp);
    v->Set(kOrgLat, m.lat_deg);
    v->Set(kOrgLon, m.lon_deg);
  }
};

// RIMODO_STATUS: a page's struct reads only if PAGE is its page.
bool ReadPage(Fields& f, int page) {
  double p = -1.0;
  if (!f.Read(kStaPage, &p)) return false;
  return static_cast<int>(p) == page || f.WrongPage(page);
}

template <>
struct Traits<RimodoStatusHealth> : Single<MessageId::kRimodoStatus> {
  static bool From(MessageId, Fields& f, RimodoStatusHealth* m) {
    return ReadPage(f, 0) && f.Read(kStaState, &m->state) && f.Read(kStaHealthGyroL, &m->health_gyro_l) &&
           f.Read(kStaHealthGyroR, &m->health_gyro_r) && f.Read(kStaHealthSpeedo, &m->health_speedometer) &&
           f.Read(kStaHealthGnss, &m->health_gnss) && f.Read(kStaHealthHeading, &m->health_heading) &&
           f.Read(kStaHealthYawRate, &m->health_yaw_rate) &&
           f.Read(kStaDropped, &m->dropped_frames) && f.Read(kStaAccelStd, &m->accel_std_mps2) &&
           f.Read(kStaSpeedFault, &m->speed_fault);
  }
  static void To(const RimodoStatusHealth& m, Values* v) {
    v->Set(kStaPage, 0);
    v->Set(kStaState, m.state);
    v->Set(kStaHealthGyroL, m.health_gyro_l);
    v->Set(kStaHealthGyroR, m.health_gyro_r);
    v->Set(kStaHealthSpeedo, m.health_speedometer);
    v->Set(kStaHealthGnss, m.health_gnss);
    v->Set(kStaHealthHeading, m.health_heading);
    v->Set(kStaHealthYawRate, m.health_yaw_rate);
    v->Set(kStaDropped, m.dropped_frames);
    v->Set(kStaAccelStd, m.accel_std_mps2);
    v->Set(kStaSpeedFault, m.speed_fault);
  }
};

template <>
struct Traits<RimodoStatusWheel> : Single<MessageId::kRimodoStatus> {
  static bool From(MessageId, Fields& f, RimodoStatusWheel* m) {
    if (f.Has(kStaPage) && static_cast<int>(f.Value(kStaPage)) == 2) {
      m->side = Side::kRight;
      return f.Read(kStaBiasR, &m->gyro_bias_radps) && f.Read(kStaRadiusR, &m->wheel_radius_m);
    }
    m->side = Side::kLeft;
    return ReadPage(f, 1) && f.Read(kStaBiasL, &m->gyro_bias_radps) && f.Read(kStaRadiusL, &m->wheel_radius_m);
  }
  static void To(const RimodoStatusWheel& m, Values* v) {
    const bool left = m.side == Side::kLeft;
    v->Set(kStaPage, left ? 1 : 2);
    v->Set(left ? kStaBiasL : kStaBiasR, m.gyro_bias_radps);
    v->Set(left ? kStaRadiusL : kStaRadiusR, m.wheel_radius_m);
  }
};

template <>
struct Traits<RimodoStatusSpeed> : Single<MessageId::kRimodoStatus> {
  static bool From(MessageId, Fields& f, RimodoStatusSpeed* m) {
    return ReadPage(f, 3) && f.Read(kStaSpeedoScale, &m->speedo_scale) &&
           f.Read(kStaSpeedoScaleStd, &m->speedo_scale_std) && f.Read(kStaRatioErr, &m->wheel_ratio_err) &&
           f.Read(kStaSatL, &m->saturated_l) && f.Read(kStaSatR, &m->saturated_r) &&
           f.Read(kStaWheelsDisagree, &m->wheels_disagree) && f.Read(kStaSpeedoDisagree, &m->speedo_disagree) &&
           f.Read(kStaSpeedoDelay, &m->speedo_delay_ms);
  }
  static void To(const RimodoStatusSpeed& m, Values* v) {
    v->Set(kStaPage, 3);
    v->Set(kStaSpeedoScale, m.speedo_scale);
    v->Set(kStaSpeedoScaleStd, m.speedo_scale_std);
    v->Set(kStaRatioErr, m.wheel_ratio_err);
    v->Set(kStaSatL, m.saturated_l);
    v->Set(kStaSatR, m.saturated_r);
    v->Set(kStaWheelsDisagree, m.wheels_disagree);
    v->Set(kStaSpeedoDisagree, m.speedo_disagree);
    v->Set(kStaSpeedoDelay, m.speedo_delay_ms);
  }
};

template <>
struct Traits<RimodoStatusIo> : Single<MessageId::kRimodoStatus> {
  static bool From(MessageId, Fields& f, RimodoStatusIo* m) {
    return ReadPage(f, 4) && f.Read(kStaBusState, &m->bus_state) && f.Read(kStaLinkDown, &m->link_down) &&
           f.Read(kStaLinkOutages, &m->link_outages) && f.Read(kStaKernelDropped, &m->kernel_dropped) &&
           f.Read(kStaTxDropped, &m->tx_dropped);
  }
  static void To(const RimodoStatusIo& m, Values* v) {
    v->Set(kStaPage, 4);
    v->Set(kStaBusState, m.bus_state);
    v->Set(kStaLinkDown, m.link_down);
    v->Set(kStaLinkOutages, m.link_outages);
    v->Set(kStaKernelDropped, m.kernel_dropped);
    v->Set(kStaTxDropped, m.tx_dropped);
  }
};

template <>
struct Traits<DbwState> : Single<MessageId::kDbwState> {
  static bool From(MessageId, Fields& f, DbwState* m) {
    return f.Read(kDbwEngaged, &m->engaged) && f.Read(kDbwBrake, &m->brake_pedal) && f.Read(kDbwAccel, &m->accel_pedal) &&
           f.Read(kDbwSteerOverride, &m->steer_override) && f.Read(kDbwFault, &m->fault) &&
           f.Read(kDbwFaultCode, &m->fault_code) && f.Read(kDbwSteerAngle, &m->steer_angle_deg);
  }
  static void To(const DbwState& m, Values* v) {
    v->Set(kDbwEngaged, m.engaged);
    v->Set(kDbwBrake, m.brake_pedal);
    v->Set(kDbwAccel, m.accel_pedal);
    v->Set(kDbwSteerOverride, m.steer_override);
    v->Set(kDbwFault, m.fault);
    v->Set(kDbwFaultCode, m.fault_code);
    v->Set(kDbwSteerAngle, m.steer_angle_deg);
  }
};

template <>
struct Traits<DbwLongCmd> : Single<MessageId::kDbwLongCmd> {
  static bool From(MessageId, Fields& f, DbwLongCmd* m) {
    return f.Read(kLongEnable, &m->enable) && f.Read(kLongState, &m->state) && f.Read(kLongAccel, &m->accel_cmd_mps2) &&
           f.Read(kLongThrottle, &m->throttle_pct) && f.Read(kLongBrake, &m->brake_pct);
  }
  static void To(const DbwLongCmd& m, Values* v) {
    v->Set(kLongEnable, m.enable);
    v->Set(kLongState, m.state);
    v->Set(kLongAccel, m.accel_cmd_mps2);
    v->Set(kLongThrottle, m.throttle_pct);
    v->Set(kLongBrake, m.brake_pct);
  }
};

template <>
struct Traits<DbwSteerCmd> : Single<MessageId::kDbwSteerCmd> {
  static bool From(MessageId, Fields& f, DbwSteerCmd* m) {
    return f.Read(kSteerEnable, &m->enable) && f.Read(kSteerAngle, &m->steer_angle_cmd_deg) &&
           f.Read(kSteerCurvature, &m->curvature_cmd_1pm);
  }
  static void To(const DbwSteerCmd& m, Values* v) {
    v->Set(kSteerEnable, m.enable);
    v->Set(kSteerAngle, m.steer_angle_cmd_deg);
    v->Set(kSteerCurvature, m.curvature_cmd_1pm);
  }
};

template <>
struct Traits<CruiseSetpoint> : Single<MessageId::kCruiseSetpoint> {
  static bool From(MessageId, Fields& f, CruiseSetpoint* m) {
    return f.Read(kSetEngage, &m->engage) && f.Read(kSetCancel, &m->cancel) && f.Read(kSetSpeed, &m->set_speed_mps);
  }
  static void To(const CruiseSetpoint& m, Values* v) {
    v->Set(kSetEngage, m.engage);
    v->Set(kSetCancel, m.cancel);
    v->Set(kSetSpeed, m.set_speed_mps);
  }
};

}  // namespace

Expected<Catalog> Catalog::Bind(const dbc::Database& rimodo, const dbc::Database& vehicle,
                                const CatalogOptions& options) {
  Catalog c;
  c.rimodo_ = &rimodo;
  c.vehicle_ = &vehicle;
  const std::array<Spec, kMessageCount> schema = Schema(options);
  for (size_t i = 0; i < kMessageCount; ++i) {
    const Spec& spec = schema[i];
    const bool vehicle_bus = spec.bus == Bus::kVehicle;
    const dbc::Database& db = vehicle_bus ? vehicle : rimodo;
    const std::string& db_name = vehicle_bus ? options.vehicle_dbc_name : options.rimodo_dbc_name;
    const bool speedometer = static_cast<MessageId>(i) == MessageId::kSpeedometer;
    const bool yaw_rate = static_cast<MessageId>(i) == MessageId::kYawRate;
    c.bound_[i].bus = spec.bus;
    const dbc::Message* m = db.FindMessage(spec.name);
    if (m == nullptr) {
      const bool needed = spec.need == Need::kRequired || (spec.need == Need::kDbw && options.require_dbw);
      c.bound_[i].name = spec.name;
      if (!needed) continue;
      if (speedometer) return MakeError(ErrorKind::kConfig, "vehicle.speedometer_message: " + db_name + " has no message " + spec.name);
      return MakeError(ErrorKind::kConfig, db_name + ": has no message " + spec.name);
    }
    Bound& b = c.bound_[i];
    b.name = spec.name;
    b.signal_names.assign(spec.signals.begin(), spec.signals.end());
    b.field_of_signal.assign(m->signals.size(), -1);
    b.signal_of_field.assign(spec.signals.size(), nullptr);
    b.round_up_field.assign(spec.signals.size(), 0);
    if (spec.signals.size() > 32) return MakeError(spec.name + ": more than 32 fields in the schema");  // Fields, Values
    for (size_t field = 0; field < spec.signals.size(); ++field) {
      const dbc::Signal* s = m->FindSignal(spec.signals[field]);
      if (s == nullptr) {
        if (speedometer || yaw_rate) {
          return MakeError(ErrorKind::kConfig, std::string(speedometer ? "vehicle.speedometer_signal" : "vehicle.yaw_rate_signal") +
                           ": message " + spec.name + " in " + db_name + " has no signal " + spec.signals[field]);
        }
        return MakeError(ErrorKind::kConfig, db_name + ": message " + spec.name + " has no signal " + spec.signals[field]);
      }
      b.field_of_signal[static_cast<size_t>(s - m->signals.data())] = static_cast<int>(field);
      b.signal_of_field[field] = s;
      b.round_up_field[field] = s->name.find("_STD") != std::string::npos && s->factor > 0.0;
    }
    // The contract's E2E is part of the schema: a DBC that drops it for one of these messages would
    // turn the CRC and COUNTER checks off without a word. (The car's speedometer and yaw-rate
    // sensor are the car's DBC's: their protection, if any, is its own.)
    if (options.require_e2e && !speedometer && !yaw_rate && !dbc::FindE2eLayout(*m)) {
      return MakeError(ErrorKind::kConfig, db_name + ": message " + spec.name +
                                               " has no E2E protection (attribute E2EDataID with CRC and COUNTER "
                                               "signals): its frames could not be checked");
    }
    c.messages_[i] = m;
  }
  return c;
}

// The schema says which DBC each message is in (an enumerator's place in MessageId does not).
Bus Catalog::bus(MessageId id) const { return bound_[static_cast<size_t>(id)].bus; }

std::optional<MessageId> Catalog::Identify(const dbc::Message* message) const {
  if (message == nullptr) return std::nullopt;
  for (size_t i = 0; i < kMessageCount; ++i) {
    if (messages_[i] == message) return static_cast<MessageId>(i);
  }
  return std::nullopt;
}

std::optional<MessageId> Catalog::Identify(Bus bus_of, uint32_t can_id, bool extended) const {
  for (size_t i = 0; i < kMessageCount; ++i) {
    const dbc::Message* m = messages_[i];
    if (m != nullptr && bus(static_cast<MessageId>(i)) == bus_of && m->id == can_id && m->is_extended == extended) {
      return static_cast<MessageId>(i);
    }
  }
  return std::nullopt;
}

template <typename T>
Expected<T> Catalog::Decode(const can::DecodedFrame& frame) const {
  const std::optional<MessageId> id = Identify(frame.message);
  if (!id || !Traits<T>::Is(*id)) {
    return MakeError("message " + (frame.message ? frame.message->name : std::string("?")) + " is not the one asked for");
  }
  const Bound& b = bound_[static_cast<size_t>(*id)];
  Fields fields(*frame.message, b.signal_names);
  for (const dbc::DecodedSignal& s : frame.result.signals) {
    const auto index = static_cast<size_t>(s.signal - frame.message->signals.data());
    if (index < b.field_of_signal.size() && b.field_of_signal[index] >= 0) fields.Set(b.field_of_signal[index], s.value);
  }
  T out;
  if (!Traits<T>::From(*id, fields, &out)) return fields.error();
  return out;
}

template <typename T>
Expected<can::Frame> Catalog::Encode(const T& message, can::MessageCodec& codec,
                                     const dbc::EncodeOptions& options) const {
  const MessageId id = Traits<T>::IdOf(message);
  const Bound& b = bound_[static_cast<size_t>(id)];
  if (messages_[static_cast<size_t>(id)] == nullptr) return MakeError("message " + b.name + " is not in the DBC");
  Values values;
  Traits<T>::To(message, &values);
  const dbc::Message* m = messages_[static_cast<size_t>(id)];
  if (&codec.database() == &database(b.bus)) {
    // The frame path: the bound signals, no names looked up, nothing allocated.
    std::array<dbc::SignalValue, 32> given;
    for (size_t i = 0; i < values.size; ++i) {
      const auto field = static_cast<size_t>(values.set[i].first);
      double v = values.set[i].second;
      const dbc::Signal& sig = *b.signal_of_field[field];
      // An uncertainty is rounded up to its field's resolution (as below).
      if (b.round_up_field[field] && std::isfinite(v)) v = sig.offset + std::ceil((v - sig.offset) / sig.factor - 1e-9) * sig.factor;
      given[i] = {&sig, v};
    }
    return codec.Encode(*m, std::span<const dbc::SignalValue>(given.data(), values.size), options);
  }
  // A codec of another database (a copy of the DBC): by the message's and the signals' names.
  std::map<std::string, double> physical;
  for (size_t i = 0; i < values.size; ++i) physical[b.signal_names[static_cast<size_t>(values.set[i].first)]] = values.set[i].second;
  // An uncertainty is rounded up to its field's resolution, never to the nearest step: a 0.014 m
  // std sent as 0.01 m would claim more than the estimate knows (an RTK pose was beyond 3 sent
  // sigma in 6 % of its frames for that alone).
  for (const dbc::Signal& sig : messages_[static_cast<size_t>(id)]->signals) {
    if (sig.name.find("_STD") == std::string::npos || !(sig.factor > 0.0)) continue;
    auto it = physical.find(sig.name);
    if (it == physical.end() || !std::isfinite(it->second)) continue;
    const double steps = (it->second - sig.offset) / sig.factor;
    it->second = sig.offset + std::ceil(steps - 1e-9) * sig.factor;
  }
  return codec.Encode(b.name, physical, options);
}

#define RIMODO_MESSAGE_TYPE(T)                                                   \
  template Expected<T> Catalog::Decode<T>(const can::DecodedFrame&) const; \
  template Expected<can::Frame> Catalog::Encode<T>(const T&, can::MessageCodec&, const dbc::EncodeOptions&) const;
RIMODO_MESSAGE_TYPE(WheelGyro)
RIMODO_MESSAGE_TYPE(WheelAccel)
RIMODO_MESSAGE_TYPE(GnssFix)
RIMODO_MESSAGE_TYPE(GnssStatus)
RIMODO_MESSAGE_TYPE(GnssVel)
RIMODO_MESSAGE_TYPE(InsHeading)
RIMODO_MESSAGE_TYPE(Speedometer)
RIMODO_MESSAGE_TYPE(YawRate)
RIMODO_MESSAGE_TYPE(RimodoSpeed)
RIMODO_MESSAGE_TYPE(RimodoPose)
RIMODO_MESSAGE_TYPE(RimodoPoseStd)
RIMODO_MESSAGE_TYPE(RimodoWheels)
RIMODO_MESSAGE_TYPE(RimodoOrigin)
RIMODO_MESSAGE_TYPE(RimodoOdom)
RIMODO_MESSAGE_TYPE(RimodoOdomYaw)
RIMODO_MESSAGE_TYPE(RimodoOdomCov)
RIMODO_MESSAGE_TYPE(RimodoMapOdom)
RIMODO_MESSAGE_TYPE(RimodoPoseCov)
RIMODO_MESSAGE_TYPE(RimodoStatusHealth)
RIMODO_MESSAGE_TYPE(RimodoStatusWheel)
RIMODO_MESSAGE_TYPE(RimodoStatusSpeed)
RIMODO_MESSAGE_TYPE(RimodoStatusIo)
RIMODO_MESSAGE_TYPE(DbwState)
RIMODO_MESSAGE_TYPE(DbwLongCmd)
RIMODO_MESSAGE_TYPE(DbwSteerCmd)
RIMODO_MESSAGE_TYPE(CruiseSetpoint)
#undef RIMODO_MESSAGE_TYPE

}  // namespace rimodo::messages
