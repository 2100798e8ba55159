// Gyro bias at standstill: the mean rate over a still window, per axis.
//
// While the vehicle stands, the measurement model of the paper's eq. (1) is G_k = b + eps_k, so the
// bias is the mean of G over the window, with standard error sigma / sqrt(N). Stillness is checked,
// not assumed: if the spread of any axis exceeds max_still_std_radps the window restarts.
// (The paper's recursive Kalman estimator of eqs. (1)-(3) replaces the plain mean in a later issue;
// this class keeps the interface it will fill: Add samples, ask ready() and bias().)
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class StaticBiasEstimator {
 public:
  struct Options {
    double window_s = 2.0;              // still time needed before the bias is trusted
    double max_still_std_radps = 0.05;  // spread above this on any axis means "moving": restart
    Status Check() const;
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit StaticBiasEstimator(const Options& options);

  void Add(TimeNs t_ns, const Eigen::Vector3d& rate_radps);

  bool ready() const { return ready_; }
  // Bias of each axis [rad/s]; meaningful once ready().
  const Eigen::Vector3d& bias_radps() const { return bias_; }
  // Standard error of bias_radps() per axis.
  Eigen::Vector3d bias_std_radps() const;
  uint64_t restarts() const { return restarts_; }

 private:
  void Restart(TimeNs t_ns);

  Options options_;
  bool ready_ = false;
  bool started_ = false;
  TimeNs window_start_ns_ = 0;
  uint64_t count_ = 0;
  Eigen::Vector3d mean_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d m2_ = Eigen::Vector3d::Zero();  // Welford's sum of squared deviations
  Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_var_ = Eigen::Vector3d::Zero();
  uint64_t restarts_ = 0;
};

}  // namespace rimodo::estimator
