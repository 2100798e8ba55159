// GNSS + compass + dead reckoning localisation: the front end of the factor graph (pose_graph.h).
//
// Front end (the measurement thread: AddStep / AddGnss / AddHeading / Pose):
//   - the local frame is anchored at the first fix with fix_type >= 2 (local_frame.h);
//   - a node per GNSS epoch (at most one per min_node_spacing_s); the odometry between nodes is
//     preintegrated and split at the fix's time stamp (odometry_preintegrator.h, the paper's
//     interpolation); a fix stamped ahead of the odometry waits for the step that spans it;
//   - a chi-square gate on each fix against the prediction (the newest solution composed with the
//     dead reckoning since, with both covariances): d^2 = nu^T (P_pred + R)^-1 nu > gate_chi2 (2 dof)
//     rejects it (counted); after gate_reacquire_fixes consecutive rejections the fix is taken again
//     (the prediction, not the GNSS, is then the one that is wrong);
//   - the compass reading nearest the node (within heading_max_age_s) becomes a heading factor:
//     z_grid = yaw_compass + declination + gamma (local_frame.h);
//   - Pose(now): the newest solved pose composed with the dead reckoning since it (its nodes'
//     increments and the open one), the translation scaled by the solved wheel scale s, the
//     covariance propagated to first order through ComposePose's Jacobians.
// Solver side (localizer_solver.h): the queued nodes and factors go to a LocalizerSolver, which
// solves and returns an immutable LocalizerSolution that the front end takes (ApplySolution).
// With solve_inline the front end runs its own solver after each node (replay: deterministic);
// otherwise the owner takes the queued work (TakeWork), solves it wherever it likes (a service on a
// thread of its own, a batch replay once at the end) and hands the solution back. Nothing here
// locks: the Localizer is used from one thread, and so is a solver.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <map>
#include <optional>
#include <vector>

#include "common/expected.h"
#include "estimator/local_frame.h"
#include "estimator/measurements.h"
#include "estimator/localizer_solver.h"
#include "estimator/odometry_preintegrator.h"
#include "estimator/pose_graph.h"

namespace rimodo::estimator {

struct LocalizedPose {
  TimeNs t_ns = 0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();  // x_m east, y_m north (grid), yaw from grid east
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  bool valid = false;
};

struct LocalizerCounters {
  uint64_t fixes = 0, fixes_used = 0, fixes_gated = 0, fixes_reacquired = 0, fixes_late = 0, fixes_decimated = 0;
  uint64_t odometry_gaps = 0;  // silences of the odometry (or skipped steps) taken as unknown motion
  uint64_t skipped_steps = 0;  // SkipStep: odometry the speed's checks did not believe
  uint64_t fixes_bad = 0;  // outside the frame's zone, or invalid
  uint64_t fixes_aligning = 0;  // before the graph starts, while the heading is found from the motion
  uint64_t headings_used = 0;
  uint64_t courses_used = 0;    // GNSS courses over ground put on their fix's node
  uint64_t odometry_nodes = 0;  // nodes without a fix (outages)
  uint64_t nodes = 0, solves = 0, solver_failures = 0, covariance_failures = 0;
};

class Localizer {
 public:
  struct Options {
    PoseGraph::Options graph;
    OdometryPreintegrator::Options odometry;
    double gnss_white_std_m = 0.5;          // the fix-to-fix noise; the slow part is the graph's beta
    // An RTK receiver's fixes (GNSS_STATUS FIX_TYPE 5 float, 6 fixed) with a reported accuracy h
    // below the graph's beta std: h is taken as the fix's whole error, split into white (h / 2) and
    // a beta of its own (h sqrt(3) / 2, correlated over rtk_bias_time_s), one regime per mode, so a
    // change of mode starts a new beta (PoseGraph's GnssBiasModel). h is floored at
    // rtk_accuracy_floor_m. Off: every fix is a consumer fix (not config keys).
    bool use_rtk_accuracy = true;
    double rtk_bias_time_s = 30.0;
    double rtk_accuracy_floor_m = 0.01;
    double gate_chi2 = 13.8;                // 2 dof, 99.9 %
    int gate_reacquire_fixes = 50;          // 10 s at 5 Hz: longer than a multipath episode
    // This many fixes in a row beyond the gate: the receiver and the pose disagree by more than
    // the pose's std says it can be off; one of them is wrong and the pose may be, so it is
    // disputed (Pose().disputed, RIMODO_POSE VALID=0) until a fix passes the gate again.
    int gate_dispute_fixes = 2;
    // Odometry silent this long (a lost bus, a clock step): the motion over the gap is unknown,
    // up to max_speed_mps in any direction and any turn (not config keys).
    double odometry_gap_s = 1.0;
    double max_speed_mps = 70.0;
    double gate_max_prediction_s = 120.0;   // gate only on a solution at most this old (outages included)
    double min_node_spacing_s = 0.1;
    double max_node_gap_s = 1.0;            // without fixes, an odometry-only node this often
    bool use_compass = true;
    double compass_declination_rad = 0.0;
    double compass_std_floor_rad = 0.5 * M_PI / 180.0;
    double heading_max_age_s = 0.1;
    // The GNSS course over ground (GNSS_VEL) as a yaw factor on its fix's node, above this speed;
    // its std: the receiver's speed accuracy over the speed, the antenna's sideslip in turns (lever
    // arm ahead of the rear axle times the yaw rate, over the speed) and a floor.
    bool use_gnss_course = true;
    double course_min_speed_mps = 3.0;
    double course_lever_arm_m = 1.5;
    double course_std_floor_rad = 0.01;
    double initial_yaw_std_rad = M_PI;      // without a compass and without alignment (align_distance_m 0)
    // Without a compass (use_compass false) the graph starts only once the car has moved this far: the heading is then
    // the GNSS chord's direction minus the dead-reckoned chord's (a coarse alignment). Started with
    // an unknown yaw, the robust GNSS loss and the gate would take the fixes for outliers.
    double align_distance_m = 20.0;
    double covariance_period_s = 1.0;
    bool solve_inline = true;
    // Inline, solve at most this often (0: after every node). The nodes in between wait in the
    // queue; the pose meanwhile is the last solution composed with dead reckoning.
    double solve_period_s = 0.0;
    Status Check() const;
  };

  explicit Localizer(const Options& options);

  // Front end. A dead-reckoning step over (previous, t_ns] at the configured radius.
  void AddStep(TimeNs t_ns, double ds_m, double dtheta_rad, const Eigen::Matrix2d& Q);
  // A step whose odometry is not to be believed (the speed's checks found a fault): left out, and
  // the motion from the last believed step to the next is unknown, as across a silence, however
  // short (forged payloads on long-cruise: their 10 s of distances had taught the graph a wheel
  // scale 4.5 % off, which the receiver's bias then hid: the pose 50 m off while VALID).
  void SkipStep();
  void AddGnss(const GnssFix& fix);
  void AddHeading(const HeadingMeasurement& heading);
  // The receiver's velocity: its course becomes a yaw factor on the node of the fix it came with.
  void AddGnssVelocity(const GnssVelocity& velocity);
  LocalizedPose Pose(TimeNs now_ns) const;
  const std::optional<LocalFrame>& frame() const { return frame_; }
  // Fixes have come but the graph waits for the motion to give the heading (no compass).
  bool aligning() const { return align_anchor_.has_value(); }
  // The fixes and the pose disagree (Options::gate_dispute_fixes): the pose may be off by more
  // than its covariance says.
  bool disputed() const { return disputed_; }
  // The odometry since the last believed step is unknown (SkipStep, or a silence not yet closed by
  // a fix): the pose is where the car was, not where it is.
  bool odometry_unknown() const { return skipped_ || gap_pending_; }
  LocalizerCounters counters() const;

  // Solver side. The nodes and factors queued since the last call (empty if none), oldest first:
  // for a solver that does not run inline (solve_inline false).
  LocalizerWork TakeWork();
  bool work_pending() const { return !queue_.empty(); }
  // A solve's result: counted; if usable, the newest solution Pose() composes from.
  void ApplySolution(const LocalizerSolution& solution);
  // How to make a solver like the inline one (a solver off the front end's thread, a batch solve).
  LocalizerSolver::Options solver_options() const;

  using Calibration = LocalizerCalibration;
  Calibration calibration() const;
  // The inline solver's graph, for tests and benchmarks (empty without solve_inline).
  const PoseGraph& graph() const { return solver_.graph(); }

 private:
  using Command = LocalizerCommand;
  using Solution = LocalizerSolution;
  void ProcessFix(const GnssFix& fix, const Eigen::Vector2d& p_local);
  // The receiver's error model for a fix: its white std and its beta (Options::use_rtk_accuracy).
  struct FixErrorModel {
    double white_std_m = 0.0;
    GnssBiasModel bias;
  };
  FixErrorModel ErrorModelFor(const GnssFix& fix) const;
  Eigen::Vector2d AntennaOffset(double yaw_rad) const;
  void AddOdometryNode();
  void MaybeSolveInline(TimeNs t_ns);
  std::optional<std::pair<double, double>> HeadingFactorAt(TimeNs t_ns, double lat_deg, double lon_deg) const;
  // The solution composed with the increments since it up to node `upto` (inclusive), then `open`.
  LocalizedPose Compose(const Solution& s, const OdometryIncrement* open) const;

  Options options_;
  // Front end.
  std::optional<LocalFrame> frame_;
  OdometryPreintegrator preintegrator_;
  std::optional<TimeNs> last_step_t_ns_;
  double step_yaw_rate_radps_ = 0.0;  // of the newest dead-reckoning step
  bool step_forward_ = true;
  std::optional<std::pair<double, double>> last_fix_lat_lon_;
  std::optional<std::pair<GnssFix, Eigen::Vector2d>> pending_fix_;
  std::optional<GnssVelocity> pending_velocity_;  // came while its fix waited for the odometry
  std::optional<std::pair<TimeNs, Eigen::Vector2d>> align_anchor_;  // aligning: the first fix
  std::optional<TimeNs> last_node_t_ns_;
  uint64_t next_id_ = 0;
  std::map<uint64_t, OdometryIncrement> increments_;  // node id -> increment from the previous node
  std::optional<HeadingMeasurement> heading_;
  int consecutive_gated_ = 0;
  bool disputed_ = false;  // gate_dispute_fixes in a row gated, and none passed the gate since
  bool skipped_ = false;      // SkipStep since the last AddStep
  bool gap_pending_ = false;  // the odometry was silent: the next node with a fix starts at the fix
  std::vector<Command> queue_;
  std::optional<Solution> solution_;
  LocalizerCounters counters_;
  // The inline solver (solve_inline).
  LocalizerSolver solver_;
  std::optional<TimeNs> last_inline_solve_t_ns_;
};

}  // namespace rimodo::estimator
