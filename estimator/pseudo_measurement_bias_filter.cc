#include "estimator/pseudo_measurement_bias_filter.h"

#include <string>

namespace rimodo::estimator {

Status PseudoMeasurementBiasFilter::Options::Check() const {
  if (!(noise_std_radps > 0.0) || !std::isfinite(noise_std_radps)) {
    return MakeError("PseudoMeasurementBiasFilter::Options::noise_std_radps (from sensor.gyro_noise_density_radps_sqrt_hz and "
                     "sensor.gyro_rate_hz): must be > 0");
  }
  if (!(initial_bias_std_radps > 0.0) || !std::isfinite(initial_bias_std_radps)) {
    return MakeError("sensor.gyro_zero_rate_level_radps: must be > 0 (the bias filter's prior)");
  }
  return Status::Ok();
}

PseudoMeasurementBiasFilter::PseudoMeasurementBiasFilter(const Options& options) : options_(options) {
  sigma_ = Eigen::Matrix3d::Identity() * options_.noise_std_radps * options_.noise_std_radps;
  covariance_ = Eigen::Matrix3d::Identity() * options_.initial_bias_std_radps * options_.initial_bias_std_radps;
}

void PseudoMeasurementBiasFilter::Update(const Eigen::Vector3d& rate_radps) {
  if (updates_ == 0) {
    // The measurement is quadratic in b: linearised far from the bias (|G - b^| >> sigma) the
    // filter takes half a step and then believes itself sure to sigma along that direction, and
    // stays stuck. So the first sample initialises it: b^ = G_0, P = Sigma.
    bias_ = rate_radps;
    covariance_ = sigma_;
    ++updates_;
    return;
  }
  const Eigen::Vector3d e = rate_radps - bias_;              // G_k - b^
  const double h = e.squaredNorm();                          // h_k(b^) = |G_k - b^|^2
  const double z = sigma_.trace();                           // E[|eps|^2] = tr Sigma
  const Eigen::RowVector3d H = -2.0 * e.transpose();         // eq. (2), derivative w.r.t. b
  const double R = 4.0 * e.dot(sigma_ * e) + 2.0 * (sigma_ * sigma_).trace();  // eq. (3)
  const double S = (H * covariance_ * H.transpose())(0, 0) + R;
  const Eigen::Vector3d K = covariance_ * H.transpose() / S;
  bias_ += K * (z - h);
  const Eigen::Matrix3d I_KH = Eigen::Matrix3d::Identity() - K * H;
  covariance_ = I_KH * covariance_ * I_KH.transpose() + K * R * K.transpose();  // Joseph form, as eq. (8)
  ++updates_;
}

}  // namespace rimodo::estimator
