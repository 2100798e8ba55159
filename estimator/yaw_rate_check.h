// The car's yaw-rate sensor checked against the wheels (issue 17; no input is believed because its
// CRC fits): the sensor's corrected rate w_s against the wheels' difference w_d = (v_r - v_l) /
// track at each step where both wheels are in (measured, neither excluded nor saturated,
// calibrated), the radius ratio's doubt (its error and 3 sigma, times |v| / track: the caller's
// wheels_margin_radps) widening the margin. The sensor disagrees when
//   |w_s - w_d| > margin_radps + relative |w_d| + wheels_margin_radps.
// A disagreement that lasts persist_s faults the sensor: the heading takes the wheel gyros' step
// instead, the fault is counted, and what the sensor turned the heading by while it disagreed (the
// residual's integral) is returned for the caller to add to the heading's variance (it moved the
// pose before it was found). It is believed again after recover_s of agreement.
// A slow drift stays under that margin for long (0.05 rad/s: 0.5 rad in 10 s), so the headings
// are compared too: over the last window_s, the residual's integral against
//   heading_margin_rad + heading_relative * integral |w_d| dt + integral wheels_margin dt
// (the wheels' difference over a few seconds is good to the track's and the ratio's scale). A
// window beyond it faults the sensor at once, returning the window's integral.
// Beyond both: an offset under the margins is the GNSS course's to find (yaw_rate_sensor.h).
// What a fault returns is what the sensor's heading missed before it was found, to go into the
// variances of the frames it moved: the heading (the residual's integral over the window, or over
// the disagreement where that is larger) and, since the pose was driven on that heading, the
// position (the window's lateral displacement, integral v (integral r dt) dt, taken through the
// bins in time order). Without the second, a drift of 0.1 deg/s per second on the long cruise had
// moved odom 1.5 m sideways by the time it was found, against a sent 0.3 m std (178 RIMODO_ODOM
// frames beyond 3 sigma with VALID=1 over three seeds, before and after detection; 14 with it).
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class YawRateCheck {
 public:
  struct Options {
    double margin_radps = 0.05;   // 2.9 deg/s: the wheel difference's slip on a rough road, the sensor's lag
    double relative = 0.15;       // of the turn: the track's and the sensor's scale
    double persist_s = 0.5;
    double recover_s = 5.0;
    double window_s = 5.0;
    // The clean drives' largest window residual: 0.019 rad on a straight (e2o-urban, before the
    // radius ratio had converged), half the bound in turns and on WID trial02's real sensor; 0.03
    // found the drift of 0.1 deg/s per second on the long cruise only once odom was 1 m off.
    double heading_margin_rad = 0.02;
    double heading_relative = 0.1;
    Status Check() const;
  };
  explicit YawRateCheck(const Options& options) : options_(options) {}

  // What the sensor moved the pose by before this step faulted it (see the head).
  struct Missed {
    double heading_rad = 0.0;  // signed: the sensor's heading minus the wheels'
    double lateral_m = 0.0;    // the position error it caused, across the track (signed likewise)
  };
  // One comparison at the car's speed speed_mps (its sign ignored); returns what the sensor had
  // moved the pose by when this step faulted it.
  std::optional<Missed> Add(TimeNs t_ns, double sensor_radps, double wheels_radps, double wheels_margin_radps,
                            double speed_mps);
  bool faulted() const { return faulted_; }
  uint64_t checks() const { return checks_; }
  uint64_t faults() const { return faults_; }
  uint64_t recoveries() const { return recoveries_; }
  uint64_t heading_faults() const { return heading_faults_; }  // of faults(): by the window's headings

 private:
  Options options_;
  std::optional<TimeNs> last_t_ns_, disagree_since_ns_, agree_since_ns_;
  double disagree_rad_ = 0.0;  // the residual's integral over the disagreement
  double disagree_lateral_m_ = 0.0;  // and its lateral displacement, integral v disagree_rad_ dt
  // The window in kBins bins of window_s / kBins (no allocation per comparison): each bin the
  // residual's, |w_d|'s and the wheels' margin's integrals over its comparisons, the distance, and
  // the lateral displacement of the bin's own residual (integral v (integral_bin r dt) dt).
  static constexpr int kBins = 50;
  struct Bin {
    int64_t index = -1;  // which bin of time it holds (t / bin width); -1: empty
    double residual_rad = 0.0, turned_rad = 0.0, margin_rad = 0.0, distance_m = 0.0, lateral_m = 0.0;
  };
  std::array<Bin, kBins> window_{};
  void ClearWindow() { window_.fill(Bin{}); }
  // The window's lateral displacement up to bin `index`: each bin's own, plus its distance times
  // the heading the bins before it had gathered.
  double WindowLateral(int64_t index) const;
  bool faulted_ = false;
  uint64_t checks_ = 0, faults_ = 0, recoveries_ = 0, heading_faults_ = 0;
};

}  // namespace rimodo::estimator
