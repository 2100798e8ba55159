// Static gyro bias by the paper's Kalman filter with a pseudo-measurement, eqs. (1)-(3).
//
// Model, eq. (1): at standstill the true rate is 0, so G_k = b + eps_k, eps_k ~ N(0, Sigma).
//
// The pseudo-measurement. The paper gives only its observation model H_k = 2(G_k - b)^T, eq. (2),
// and variance R_k = 4 (G_k - b)^T Sigma (G_k - b) + 2 tr(Sigma^2), eq. (3). Both follow from the
// squared magnitude of the bias-removed rate:
//   y_k = |G_k - b|^2 = eps_k^T eps_k,   E[y_k] = tr Sigma,   Var[y_k] = 2 tr(Sigma^2)  (Gaussian eps).
// So z = tr Sigma is a measurement of the function h_k(b) = |G_k - b|^2. Linearised about the
// current estimate b^: dh/db = -2 (G_k - b^)^T, i.e. the paper's H_k up to its sign (the paper
// differentiates with respect to -b; with the sign as written the update would run away from the
// bias, so the code uses the derivative as it is). Its variance is the Gaussian variance of y_k
// evaluated at b^: the first-order term 4 (G_k - b^)^T Sigma (G_k - b^) (noise on G propagated
// through h) plus the second-order term 2 tr(Sigma^2) of eq. (3). Both are recomputed every step.
// The update is the standard (extended) Kalman one:
//   S = H P H^T + R,  K = P H^T / S,  b^ += K (tr Sigma - h(b^)),  P = (I-KH) P (I-KH)^T + K R K^T.
//
// The measurement is quadratic, so linearising it far from the bias fails (the filter becomes sure of
// a wrong value after one step); the first sample therefore initialises b^ = G_0, P = Sigma, and the
// prior initial_bias_std_radps only bounds that first guess.
//
// Where it is weak (measured in pseudo_measurement_bias_filter_test.cc): one scalar per sample for a
// 3-vector, and near convergence H is itself noise, so it extracts about a fifth of the information
// of the plain mean: its bias error is about twice that of StaticBiasEstimator's mean over the same
// window, which is the efficient estimator of the same model (a linear KF with H = I). rimodo uses
// the mean by default and keeps this filter selectable (bias.method = "paper").
#pragma once

#include <Eigen/Core>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class PseudoMeasurementBiasFilter {
 public:
  struct Options {
    double noise_std_radps = 0.0012;      // per-axis white noise per sample: Sigma = noise^2 I
    double initial_bias_std_radps = 0.2;  // prior: the datasheet's zero-rate level
    Status Check() const;
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit PseudoMeasurementBiasFilter(const Options& options);

  // One standstill sample G_k.
  void Update(const Eigen::Vector3d& rate_radps);

  const Eigen::Vector3d& bias_radps() const { return bias_; }
  Eigen::Vector3d bias_std_radps() const { return covariance_.diagonal().cwiseSqrt(); }
  const Eigen::Matrix3d& covariance() const { return covariance_; }
  uint64_t updates() const { return updates_; }

 private:
  Options options_;
  Eigen::Matrix3d sigma_;
  Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance_;
  uint64_t updates_ = 0;
};

}  // namespace rimodo::estimator
