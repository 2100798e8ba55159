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
    double heading_margin_rad = 0.03;
    double heading_relative = 0.1;
    Status Check() const;
  };
  explicit YawRateCheck(const Options& options) : options_(options) {}

  // One comparison; returns the heading the sensor moved by while it disagreed (rad) when this
  // step faulted it.
  std::optional<double> Add(TimeNs t_ns, double sensor_radps, double wheels_radps, double wheels_margin_radps);
  bool faulted() const { return faulted_; }
  uint64_t checks() const { return checks_; }
  uint64_t faults() const { return faults_; }
  uint64_t recoveries() const { return recoveries_; }
  uint64_t heading_faults() const { return heading_faults_; }  // of faults(): by the window's headings

 private:
  Options options_;
  std::optional<TimeNs> last_t_ns_, disagree_since_ns_, agree_since_ns_;
  double disagree_rad_ = 0.0;  // the residual's integral over the disagreement
  // The window in kBins bins of window_s / kBins (no allocation per comparison): each bin the
  // residual's, |w_d|'s and the wheels' margin's integrals over its comparisons.
  static constexpr int kBins = 50;
  struct Bin {
    int64_t index = -1;  // which bin of time it holds (t / bin width); -1: empty
    double residual_rad = 0.0, turned_rad = 0.0, margin_rad = 0.0;
  };
  std::array<Bin, kBins> window_{};
  void ClearWindow() { window_.fill(Bin{}); }
  bool faulted_ = false;
  uint64_t checks_ = 0, faults_ = 0, recoveries_ = 0, heading_faults_ = 0;
};

}  // namespace rimodo::estimator
