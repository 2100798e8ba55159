// The CAN side of the controllers (control/control_loop.h): decodes what they read (RIMODO_SPEED
// with its SOURCE and SPEED_STD_MPS, RIMODO_STATUS page 0, RIMODO_POSE, DBW_STATE,
// CRUISE_SETPOINT, and the car's speedometer for the comparison run), runs the loop when asked,
// and encodes DBW_LONG_CMD and DBW_STEER_CMD with COUNTER and CRC.
// What a received frame is worth (issue 16, AUTOSAR E2E profile 1 receive side):
//   - bad CRC or length, or a protected message that arrives without E2E (its DBC lost the
//     layout): corrupt, never used; for RIMODO_SPEED the gate sees it (ramp down) even if a good
//     frame follows before the step; for DBW_STATE it is a stale DBW state;
//   - its COUNTER judged by the input monitor (can/input_monitor.h, the [health] keys rimodo run
//     uses too): repeated (a duplicate), or a gap beyond health.max_delta_counter and every frame
//     after it until health.sync_frames in sequence: discarded and counted; the input ages (and
//     goes stale if it keeps happening);
//   - up to health.max_delta_counter - 1 frames lost before it: used (one lost frame is no reason to stop).
// The input monitor (inputs()) keeps each input's health and counts by the same verdicts.
// No I/O: `rimodo control` owns the sockets, the closed-loop simulation feeds it frames directly.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "can/messages/messages.h"
#include "can/frame.h"
#include "can/input_monitor.h"
#include "can/message_codec.h"
#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "control/control_loop.h"
#include "control/path_anchor.h"
#include "can/secoc_gate.h"
#include "dbc/database.h"
#include "dbc/secoc.h"

namespace rimodo::service {

struct ControlNodeOptions {
  control::ControlLoop::Options loop;
  // Which speed the cruise controller is fed: rimodo's (RIMODO_SPEED with its acceleration) or,
  // for comparison, the car's 1 km/h speedometer (the middle of its interval, the acceleration a
  // low-passed difference of it, as a controller without rimodo would have to do).
  enum class SpeedSource { kRimodo, kSpeedometer } speed_source = SpeedSource::kRimodo;
  std::string speedometer_message = messages::kDefaultSpeedometerMessage;
  std::string speedometer_signal = messages::kDefaultSpeedometerSignal;
  double speedometer_accel_tau_s = 0.3;
  double rate_hz = 50.0;
  // The input rules the estimator's pipeline uses too (can/input_monitor.h).
  can::InputMonitorOptions health;
  // The pose the trajectory controller steers on (issue 17): rimodo's odom pose (RIMODO_ODOM and
  // RIMODO_ODOM_YAW, continuous; the path is anchored in odom, see PathFrame) or, as before,
  // RIMODO_POSE (the map pose, GNSS-anchored: it carries the receiver's slow error and its
  // corrections into the steering).
  enum class PoseFrame { kOdom, kMap } pose_frame = PoseFrame::kOdom;
  control::PathAnchor::Options anchor;  // the map path's re-anchoring in odom
  // SecOC ([security]): with require, rimodo's authenticated messages (RIMODO_SPEED, RIMODO_ODOM,
  // ...) are used only once their RIMODO_AUTH frame proved them; a spoofer's frames, with a right
  // CRC and COUNTER but no MAC, are dropped and the input goes stale (the gate hands back).
  std::optional<dbc::SecOcKey> secoc_key;
  bool secoc_require = false;
  Status Check() const;
};

// What a path's coordinates are relative to.
//   kStart: the car's pose when control engages (x ahead, y to the left): no GNSS needed, and the
//           odom frame holds it without drift from the receiver;
//   kMap:   rimodo's local frame (RIMODO_POSE's; a WGS84 path is moved into it once RIMODO_ORIGIN
//           names it). With pose_frame odom it is placed in odom by RIMODO_MAP_ODOM at engagement,
//           and re-anchored at most once per control.reanchor_interval_s, smoothly (PathAnchor).
enum class PathFrame { kStart, kMap };
const char* ToString(PathFrame frame);

struct ControlNodeCounters {
  uint64_t frames_in = 0;
  uint64_t frames_used = 0;       // whose values were taken
  uint64_t bad_e2e = 0;           // corrupt: bad CRC or length
  uint64_t unprotected = 0;       // a protected message without E2E: refused
  uint64_t repeated = 0;          // COUNTER repeated: discarded
  uint64_t counter_jumps = 0;     // COUNTER beyond health.max_delta_counter (or re-synchronising): discarded
  uint64_t syncing = 0;           // a new COUNTER sequence (first frames, after a silence) not yet confirmed: held back
  uint64_t frames_lost = 0;       // frames missing before a used one (tolerated gaps)
  uint64_t commands_out = 0, encode_errors = 0;
  uint64_t unauthenticated = 0;  // SecOC: frames dropped without a valid authenticator
  uint64_t bad_mac = 0;          // authenticators that fit no frame (forged, or of another key)
  uint64_t replayed_auth = 0;    // authenticators replayed
};

// The inputs the node watches (can::InputMonitor's numbering).
enum class ControlInput {
  kSpeed = 0, kPose, kOrigin, kDbwState, kSetpoint, kSpeedometer, kStatus, kOdom, kOdomYaw, kMapOdom, kCount
};
const char* ToString(ControlInput input);

class ControlNode {
 public:
  // Checks the options (every field named by its config key) and binds the message schema with
  // the DBW messages required; the databases must outlive the node. The only way to make one.
  static Expected<std::unique_ptr<ControlNode>> Create(const ControlNodeOptions& options,
                                                       const dbc::Database& rimodo_dbc,
                                                       const dbc::Database& vehicle_dbc,
                                                       std::optional<control::Path> path,
                                                       PathFrame path_frame = PathFrame::kMap);
  void OnFrame(const can::TimedFrame& frame);  // through the SecOC gate when required
  // One control step at now_ns (the caller keeps the 50 Hz): appends DBW_LONG_CMD and DBW_STEER_CMD.
  const control::ControlOutputs& Step(can::TimeNs now_ns, std::vector<can::TimedFrame>* out);
  const control::ControlLoop& loop() const { return loop_; }
  void SetPath(control::Path path, PathFrame frame) {
    loop_.SetPath(std::move(path));
    path_frame_ = frame;
    path_active_ = true;
    anchor_.Clear();
  }
  // A path in WGS84 (lat_deg, lon_deg per point): followed once RIMODO_ORIGIN names rimodo's frame.
  void SetGeodeticPath(std::vector<Eigen::Vector2d> lat_lon_deg) { geo_path_ = std::move(lat_lon_deg); }
  bool has_path() const { return path_active_; }
  PathFrame path_frame() const { return path_frame_; }
  // The path's anchor in the tracked pose's frame (T_path_pose), once placed.
  const control::PathAnchor& anchor() const { return anchor_; }
  const ControlNodeCounters& counters() const { return counters_; }
  // SecOC's accepted freshness per data ID (security.freshness_file, kept by the daemon).
  std::map<uint16_t, uint64_t> secoc_accepted() const {
    return gate_ ? gate_->verifier().latest() : std::map<uint16_t, uint64_t>{};
  }
  void RestoreSecOcAccepted(const std::map<uint16_t, uint64_t>& latest) {
    if (!gate_) return;
    for (const auto& [id, value] : latest) gate_->verifier().Restore(id, value);
  }
  // Each input's health and counts, by the rules the estimator's pipeline uses.
  const can::InputMonitor& inputs() const { return inputs_; }
  // The ids it reads, for kernel filters: (id, extended).
  std::vector<std::pair<uint32_t, bool>> InputIds() const;

 private:
  ControlNode(const ControlNodeOptions& options, const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
              messages::Catalog catalog, std::optional<control::Path> path, PathFrame path_frame);
  void TrackedPose(can::TimeNs now_ns);
  void OnFrameChecked(const can::TimedFrame& frame);
  void Use(messages::MessageId id, const can::DecodedFrame& d, bool ok, control::TimeNs t);
  template <typename T>
  void Emit(const T& message, can::TimeNs now_ns, std::vector<can::TimedFrame>* out);

  ControlNodeOptions options_;
  const dbc::Database& rimodo_dbc_;
  const dbc::Database& vehicle_dbc_;
  messages::Catalog catalog_;
  can::MessageCodec rimodo_rx_, vehicle_rx_, tx_;
  can::InputMonitor inputs_;
  control::ControlLoop loop_;
  control::ControlInputs in_;
  control::ControlOutputs last_;
  std::optional<can::TimeNs> last_step_ns_;
  std::optional<std::pair<can::TimeNs, double>> last_speedo_;  // for its difference
  double speedo_accel_ = 0.0;
  bool speed_corrupt_ = false;  // a corrupt speed frame since the last step: the gate must see it
  std::optional<std::vector<Eigen::Vector2d>> geo_path_;  // waiting for RIMODO_ORIGIN
  bool path_active_ = false;
  PathFrame path_frame_ = PathFrame::kMap;
  // The poses as received (x_m, y_m, yaw_rad), each with its time and VALID.
  struct Received {
    can::TimeNs t_ns = 0;
    Eigen::Vector3d value = Eigen::Vector3d::Constant(NAN);
    bool valid = false;
  };
  Received map_pose_, odom_xy_, odom_yaw_, map_odom_;
  bool map_odom_new_ = false;  // a valid RIMODO_MAP_ODOM since the last step
  control::PathAnchor anchor_;
  ControlNodeCounters counters_;
  std::unique_ptr<dbc::SecOcDirectory> secoc_;
  std::unique_ptr<can::SecOcGate> gate_;
};

}  // namespace rimodo::service
