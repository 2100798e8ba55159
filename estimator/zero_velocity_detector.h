// Zero-velocity detection for a wheel, from its rim sensor and the speedometer.
//
// A turning wheel rotates gravity through its accelerometer's x/y axes; a standing one does not.
// So the wheel stands when, over the last window, the accelerometer's x/y spread is at noise level,
// the gyro's axle-rate spread is at noise level, and the speedometer (when there is one) reads 0.
// A wheel rolling at constant speed has a steady gyro rate too, which is why the accelerometer and
// not the gyro spread is the primary test (a gyro-only test would call a steady cruise "still" and
// let the bias absorb the rotation, the very weakness it is meant to fix).
#pragma once

#include <Eigen/Core>

#include "common/expected.h"
#include "common/ring_buffer.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class ZeroVelocityDetector {
 public:
  struct Options {
    double window_s = 0.3;
    double max_accel_std_mps2 = 0.15;   // rim accelerometer x/y spread at standstill (noise ~0.02)
    double max_gyro_std_radps = 0.01;   // axle-rate spread at standstill (noise ~0.0012)
    Status Check() const;
  };
  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit ZeroVelocityDetector(const Options& options) : options_(options) {}

  void AddGyro(TimeNs t_ns, double rate_z_radps);
  void AddAccel(TimeNs t_ns, const Eigen::Vector3d& accel_mps2);
  enum class Speedometer { kAbsent, kZero, kMoving };
  // Standstill needs the gyro at rest and an independent cue: the accelerometer at rest (when it
  // reports) or else the speedometer reading 0. With neither, the answer is no: a gyro alone cannot
  // tell standing from a steady roll.
  bool Standstill(TimeNs now_ns, Speedometer speedometer) const;
  bool has_accel() const { return !accel_.empty(); }

 private:
  struct Sample {
    TimeNs t_ns;
    Eigen::Vector3d v;
  };
  // The samples of the last window with their running sums, so that the spread costs O(1) per
  // sample (a 1 kHz gyro has 300 in a window). The sums are of v - ref (ref: a sample of the
  // window, so that the differences stay small and the variance keeps its digits) and are
  // recomputed from the samples every kResum removals, so rounding cannot accumulate.
  class Window {
   public:
    void Add(const Sample& s);
    void Trim(TimeNs oldest_ns);
    double MaxStd(int axes) const;
    size_t size() const { return q_.size(); }
    bool empty() const { return q_.empty(); }
    const Sample& front() const { return q_.front(); }
    const Sample& back() const { return q_.back(); }

   private:
    static constexpr int kResum = 4096;
    void Resum();
    RingBuffer<Sample> q_;  // not a std::deque: it allocated a block every 16 samples
    Eigen::Vector3d ref_ = Eigen::Vector3d::Zero(), sum_ = Eigen::Vector3d::Zero(), sum2_ = Eigen::Vector3d::Zero();
    int removals_ = 0;
  };
  Options options_;
  Window gyro_, accel_;
};

}  // namespace rimodo::estimator
