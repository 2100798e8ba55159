// The paper's recursive least squares filter, eqs. (13)-(14), on one wheel gyro's axle rate.
//
//   beta_{n+1} = beta_n + P_{n+1} x_{n+1}^T (y_{n+1} - x_{n+1} beta_n)                    (13)
//   P_{n+1} = (P_n - P_n x^T x P_n / (lambda + x P_n x^T)) / lambda                       (14)
// with y_n = omega_z,n (the raw gyro rate) and the paper's regressor x_n = [n, y^_{n-1} - y_n].
//
// What it estimates: a local fit y_n ~ beta_1 n + beta_2 (y^_{n-1} - y_n) over the last
// ~1 / (1 - lambda) samples: beta_1 n is a linear trend in the sample index and beta_2 scales the
// latest prediction error, so y^_n = x_n beta_{n+1} is a smoothed rate that follows a ramp without
// lag. As the paper says, it is initialised from the static bias: y^_0 = b_static and the filtered
// rate is omega^_n = y^_n - b_static.
// Where it is weak: it does not estimate the bias at all (b_static is never revised, so bias drift
// goes straight into omega^); the regressor n grows without bound, so P's first diagonal shrinks
// like 1/n^2 and the conditioning worsens on long drives (mitigated here by counting n from the last
// reset, with resets on long gaps); and the regressor contains y_n itself (errors in variables),
// which pulls the fit towards the raw sample and leaves more noise than the Kalman filter.
#pragma once

#include <Eigen/Core>

#include "common/expected.h"

namespace rimodo::estimator {

class RlsRateFilter {
 public:
  struct Options {
    double forgetting_factor = 0.9;   // lambda, 0 < lambda < 1 (0.9 tracks best on a constant rate, see the test)
    double initial_covariance = 1e3;  // P_0 = this * I
    Status Check() const;
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit RlsRateFilter(const Options& options);

  void Reset(double static_bias_radps);
  // One sample y_n. A gap (lost samples) advances n by the number of sample periods it spans.
  void Update(double y_radps, int samples_elapsed = 1);

  double omega_radps() const { return y_hat_ - static_bias_; }
  double bias_radps() const { return static_bias_; }
  const Eigen::Vector2d& beta() const { return beta_; }

 private:
  Options options_;
  Eigen::Vector2d beta_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d P_;
  double n_ = 0.0;
  double y_hat_ = 0.0;
  double static_bias_ = 0.0;
};

}  // namespace rimodo::estimator
