// The wiring CAN <-> DBC <-> estimator, shared by `rimodo run` (live) and `rimodo replay`: decodes
// received frames into measurements, keeps the inputs' health, and produces the output frames due
// on the measurement clock. No I/O here: the callers own sockets and files, so a replay goes through
// exactly the code the daemon runs.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "can/bus_state.h"
#include "can/frame.h"
#include "can/secoc_gate.h"
#include "can/input_monitor.h"
#include "can/message_codec.h"
#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "estimator/odometry_estimator.h"
#include "service/node/config.h"

namespace rimodo::service {

// kCommand: DBW_LONG_CMD and DBW_STATE, optional (no controller, no command); not published and
// never a lost input (a controller that stops is no fault of rimodo's inputs).
// kYawRate: the car's yaw-rate sensor, optional: RIMODO_STATUS HEALTH_YAW_RATE (invalid also while
// its check against the wheels faults it); a lost input only where it is the heading (the heading
// then falls back to the wheel gyros).
enum class Input { kGyroLeft = 0, kGyroRight, kSpeedometer, kGnss, kHeading, kAccelLeft, kAccelRight, kCommand, kYawRate, kCount };
using Health = can::InputHealth;  // RIMODO_STATUS HEALTH_*
using can::ToString;
const char* ToString(Input input);

struct PipelineCounters {
  uint64_t frames_in = 0;
  uint64_t frames_used = 0;
  uint64_t unknown_id = 0;           // id in no loaded DBC (kernel filters make this rare live)
  uint64_t other_interface = 0;      // frame from an interface not in can.interfaces
  uint64_t bad_crc = 0;              // dropped
  uint64_t counter_jumps = 0;        // frames lost upstream, within health.max_delta_counter (the frame is used)
  uint64_t repeated = 0;             // dropped: the same COUNTER again (a duplicated frame)
  uint64_t wrong_sequence = 0;       // dropped: a COUNTER gap beyond health.max_delta_counter, until in sequence again
  uint64_t syncing = 0;              // held back: a new COUNTER sequence (first frames, after a silence) not yet
                                     // confirmed; not in dropped(): the silence is the input's health (stale)
  uint64_t too_short = 0;            // dropped: fewer bytes than the DBC's length
  uint64_t too_long = 0;             // dropped: more bytes than the DBC's length (a wrong DLC upstream)
  uint64_t decode_problems = 0;      // e.g. unknown multiplexor value
  uint64_t missing_signals = 0;      // a needed signal absent: dropped
  uint64_t error_frames = 0;
  uint64_t not_needed = 0;           // known messages rimodo does not use (accelerometers, its own outputs)
  uint64_t frames_out = 0;
  uint64_t encode_errors = 0;
  uint64_t schedule_skips = 0;       // output instants skipped after a jump in time
  uint64_t future_frames = 0;        // dropped: stamped far ahead of the newest frame (a clock fault)
  uint64_t clock_steps = 0;          // runs of such frames taken as the clock having stepped forward
  uint64_t pose_std_beyond_field = 0;  // RIMODO_POSE frames sent not VALID: the std beyond RIMODO_POSE_STD's fields
  uint64_t odom_std_beyond_field = 0;  // RIMODO_ODOM frames sent not VALID: the std beyond its COV/YAW fields
  // SecOC ([security] require): frames of authenticated messages dropped without a valid
  // authenticator (forged, or their authenticator lost), authenticators that fit no frame or
  // were replayed. Counted in dropped().
  uint64_t unauthenticated = 0;
  uint64_t bad_mac = 0;
  uint64_t replayed_auth = 0;
  uint64_t auth_frames_out = 0;  // authenticator frames rimodo sent for its outputs
  uint64_t dropped() const {
    return bad_crc + too_short + too_long + missing_signals + unknown_id + future_frames + repeated + wrong_sequence +
           unauthenticated;
  }
};

// What the I/O side knows about the interfaces (the daemon sets it; a replay has none of it).
struct IoStatus {
  bool link_down = false;        // some interface is down or gone now
  uint64_t link_outages = 0;     // times an interface went down or away
  uint64_t kernel_dropped = 0;   // SO_RXQ_OVFL: frames the kernel dropped for a full receive buffer
  uint64_t tx_dropped = 0;       // frames not sent: queue full, link down, write errors
};

class Pipeline {
 public:
  // Checks the config (ServiceConfig::Check, every option named by its key) and binds the message
  // schema to the databases (a missing message or signal is named); the databases must outlive
  // the pipeline. The only way to make one: no path skips the checks.
  static Expected<std::unique_ptr<Pipeline>> Create(const ServiceConfig& config, const dbc::Database& rimodo_dbc,
                                                    const dbc::Database& vehicle_dbc);

  // The (id, extended) pairs the inputs need, for the kernel filters.
  std::vector<std::pair<uint32_t, bool>> InputIds() const;

  // Feeds one received frame, then appends the outputs that came due by its time (OnFrame, then
  // AdvanceTo(frame.t_ns)): an output goes out with the input that made it due, and includes it.
  // `rimodo run` and `rimodo replay` both call this, so a replay takes the daemon's steps.
  void Process(const can::TimedFrame& frame, std::vector<can::TimedFrame>* out);

  // Feeds one received frame. A frame stamped more than kFutureLimitNs ahead of the newest one is
  // dropped (false): one frame from the far future must neither reach the estimator nor move the
  // output schedule past every later frame. kClockStepFrames such frames in a row are the clock
  // having stepped (or a long pause): the last of them is taken, and time goes on from it.
  // Also false for a frame the SecOC gate holds for its authenticator (security.require).
  bool OnFrame(const can::TimedFrame& frame);
  static constexpr can::TimeNs kFutureLimitNs = 2'000'000'000;
  // The newest stamp of the frames taken (a replay's end: where its last outputs are due).
  std::optional<can::TimeNs> newest_ns() const { return newest_ns_; }
  static constexpr int kClockStepFrames = 5;

  // Appends the output frames due at instants <= now_ns. Each carries the estimate at now_ns and
  // is stamped now_ns (RIMODO_SPEED is "stamped at the measurement time of the newest input"): the
  // schedule decides how often, the newest input what. The daemon's timer calls it for the
  // outputs no input frame came to carry.
  void AdvanceTo(can::TimeNs now_ns, std::vector<can::TimedFrame>* out);

  // The daemon's view of its sockets, published on RIMODO_STATUS page 4.
  void SetIoStatus(const IoStatus& status) { io_ = status; }

  const PipelineCounters& counters() const { return counters_; }
  // SecOC's freshness (security.freshness_file, kept by the daemon): the signer's next value (0 if
  // it does not sign), a start above what a previous run used, and the accepted values per data ID.
  uint64_t secoc_next_freshness() const { return signer_ ? signer_->next_freshness() : 0; }
  void StartSecOcFreshnessAt(uint64_t next);
  std::map<uint16_t, uint64_t> secoc_accepted() const;
  void RestoreSecOcAccepted(const std::map<uint16_t, uint64_t>& latest);
  // Each interface's bus state, from the error frames received on it.
  const std::map<std::string, can::BusStateTracker>& bus() const { return bus_; }
  can::BusState WorstBusState() const;
  Health InputHealth(Input input, can::TimeNs now_ns) const;
  const estimator::OdometryEstimator& estimator() const { return estimator_; }
  const dbc::Database& rimodo_dbc() const { return rimodo_dbc_; }
  const messages::Catalog& catalog() const { return catalog_; }
  // The GNSS radius hook and benchmarks reach the estimator through this.
  estimator::OdometryEstimator& mutable_estimator() { return estimator_; }
  // The localizer's solver elsewhere (localization.solve_inline false: the daemon's solver thread,
  // the batch replay): the work queued since the last call (none if nothing), the options of a
  // solver like the inline one, and its solution back (estimator/localizer_solver.h).
  std::optional<estimator::LocalizerWork> TakeSolverWork() {
    estimator::LocalizerWork work = estimator_.TakeLocalizerWork();
    if (work.empty()) return std::nullopt;
    return work;
  }
  estimator::LocalizerSolver::Options SolverOptions() const { return estimator_.localizer_solver_options(); }
  void ApplySolution(const estimator::LocalizerSolution& solution) { estimator_.ApplyLocalizerSolution(solution); }

 private:
  struct Schedule {
    int64_t period_ns = 0;
    std::optional<can::TimeNs> next_ns;
  };
  struct Route {
    Input input;
    messages::MessageId id;
    const dbc::Message* message;
    can::MessageCodec* codec;
  };

  Pipeline(const ServiceConfig& config, const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
           messages::Catalog catalog);
  // Feeds a typed input; false if the frame lacked a signal.
  bool Use(const Route& route, const can::DecodedFrame& decoded, can::TimeNs t_ns);
  void OnFrameInTime(const can::TimedFrame& frame);
  template <typename T>
  void Emit(const T& message, can::TimeNs t_ns, std::vector<can::TimedFrame>* out);
  void EmitSpeed(can::TimeNs t_ns, std::vector<can::TimedFrame>* out);
  void EmitPose(can::TimeNs t_ns, std::vector<can::TimedFrame>* out);
  void EmitOdom(can::TimeNs t_ns, std::vector<can::TimedFrame>* out);  // with RIMODO_POSE, at its rate
  void EmitStatus(can::TimeNs t_ns, std::vector<can::TimedFrame>* out);
  void EmitOrigin(can::TimeNs t_ns, std::vector<can::TimedFrame>* out);
  void Judged(Input input, can::FrameVerdict verdict, can::TimeNs t_ns);
  bool Due(Schedule& s, can::TimeNs now_ns);

  // SecOC: the directory of rimodo.dbc, the gate on the inputs (security.require) and the signer
  // of the outputs (a key and security.sign). Null when off.
  bool SecOcIn(const can::TimedFrame& tf);  // false: the frame was held, nothing is due
  std::unique_ptr<dbc::SecOcDirectory> secoc_;
  std::unique_ptr<can::SecOcGate> gate_;
  std::unique_ptr<can::SecOcFrameSigner> signer_;

  ServiceConfig config_;
  const dbc::Database& rimodo_dbc_;
  const dbc::Database& vehicle_dbc_;
  messages::Catalog catalog_;
  can::MessageCodec rx_rimodo_;
  can::MessageCodec rx_vehicle_;
  can::MessageCodec tx_;
  estimator::OdometryEstimator estimator_;
  std::map<std::pair<uint32_t, bool>, Route> routes_;
  can::DecodedFrame decoded_;  // the frame being handled, decoded (reused: no allocation per frame)
  can::InputMonitor inputs_;
  std::optional<int> gnss_fix_type_;
  std::optional<double> gnss_h_acc_m_;
  // A GNSS_FIX waits for its GNSS_STATUS (sent right after it: the fix type and accuracy are that
  // epoch's, so a receiver that drops from RTK fixed to float is not believed at 1 cm for one more
  // fix). The next GNSS_FIX or GNSS_VEL without a status between takes it with the last status.
  std::optional<estimator::GnssFix> gnss_fix_waiting_;
  void FlushGnssFix();
  std::optional<messages::DbwState> dbw_state_;  // the last DBW_STATE: does the car follow DBW_LONG_CMD
  can::TimeNs dbw_state_t_ns_ = 0;
  Schedule speed_, pose_, status_, origin_;
  std::optional<can::TimeNs> newest_ns_;  // the newest frame's stamp taken so far
  int future_run_ = 0;                    // frames in a row stamped beyond kFutureLimitNs
  PipelineCounters counters_;
  std::map<std::string, can::BusStateTracker> bus_;
  IoStatus io_;
  estimator::SpeedFault logged_fault_ = estimator::SpeedFault::kNone;  // the integrity fault last logged
};

}  // namespace rimodo::service
