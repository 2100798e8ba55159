#include "estimator/rate_kalman_filter.h"

#include <Eigen/Dense>
#include <cmath>

namespace rimodo::estimator {

Status RateKalmanFilter::Options::Check() const {
  // Built by OdometryEstimator::Options::RateFilterOptions from the config: each field is named by
  // the key it comes from.
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(nominal_period_s)) return MakeError("sensor.gyro_rate_hz: must be > 0 (the filter's sample period)");
  if (!positive(q_w)) return MakeError("filter.wheel_accel_std_radps2: must be > 0 (the filter's q_w)");
  if (!positive(q_b)) return MakeError("sensor.gyro_bias_walk_radps_sqrt_s: must be > 0 (the filter's q_b)");
  if (!positive(q_n)) return MakeError("sensor.gyro_noise_density_radps_sqrt_hz: must be > 0 (the filter's q_n)");
  if (!positive(standstill_time_constant_s)) {
    return MakeError("RateKalmanFilter::Options::standstill_time_constant_s (not a config key): must be > 0");
  }
  if (!(max_period_s > nominal_period_s) || !std::isfinite(max_period_s)) {
    return MakeError("estimator.max_sample_gap_s: must exceed the sample period 1 / sensor.gyro_rate_hz");
  }
  return Status::Ok();
}

RateKalmanFilter::Options RateKalmanFilter::Options::FromDatasheet(double noise_density_radps_sqrt_hz,
                                                                   double bias_walk_radps_sqrt_s,
                                                                   double wheel_accel_std_radps2, double rate_hz) {
  Options o;
  o.nominal_period_s = 1.0 / rate_hz;
  const double bandwidth_hz = 0.5 * rate_hz;
  o.q_n = noise_density_radps_sqrt_hz * noise_density_radps_sqrt_hz * bandwidth_hz;
  o.q_b = bias_walk_radps_sqrt_s * bias_walk_radps_sqrt_s * o.nominal_period_s;
  const double dw = wheel_accel_std_radps2 * o.nominal_period_s;
  o.q_w = dw * dw;
  return o;
}

Eigen::Vector2d RateKalmanFilter::SteadyStateGain(double q_w, double q_b, double q_n) {
  const Eigen::RowVector2d H(1.0, 1.0);
  const Eigen::Matrix2d Q = Eigen::Vector2d(q_w, q_b).asDiagonal();
  Eigen::Matrix2d P = Q * 1e3;
  Eigen::Vector2d K = Eigen::Vector2d::Zero();
  for (int i = 0; i < 2'000'000; ++i) {
    const Eigen::Matrix2d P_prior = P + Q;                                    // eq. (6), F = I
    const Eigen::Vector2d K_new = P_prior * H.transpose() / (H * P_prior * H.transpose() + q_n);  // eq. (7)
    const Eigen::Matrix2d I_KH = Eigen::Matrix2d::Identity() - K_new * H;
    P = I_KH * P_prior * I_KH.transpose() + K_new * q_n * K_new.transpose();  // eq. (8)
    if ((K_new - K).cwiseAbs().maxCoeff() < 1e-15 * std::max(1.0, K_new.cwiseAbs().maxCoeff()) && i > 10) {
      return K_new;
    }
    K = K_new;
  }
  return K;  // the gain converges even though P grows without bound along [1, -1]
}

RateKalmanFilter::RateKalmanFilter(const Options& options)
    : options_(options), gain_(SteadyStateGain(options.q_w, options.q_b, options.q_n)) {
}

void RateKalmanFilter::Reset(double omega_radps, double bias_radps) { x_ = Eigen::Vector2d(omega_radps, bias_radps); }

void RateKalmanFilter::Update(double z, double dt_s, bool standstill) {
  if (!(dt_s > 0.0)) return;
  if (dt_s > options_.max_period_s) {
    x_[0] = z - x_[1];  // after a long gap: restart the rate from the measurement
    return;
  }
  if (options_.adaptation == BiasAdaptation::kAtStandstill) {
    if (standstill) {
      // omega is known to be 0: the bias follows Z with a first-order filter, discretised exactly.
      const double a = 1.0 - std::exp(-dt_s / options_.standstill_time_constant_s);
      x_[1] += a * (z - x_[1]);
      x_[0] = 0.0;
      return;
    }
    // Moving: the bias is frozen; omega tracks with the bandwidth of the full filter.
    const double lambda = (gain_[0] + gain_[1]) / options_.nominal_period_s;
    x_[0] += (1.0 - std::exp(-lambda * dt_s)) * (z - x_[1] - x_[0]);
    return;
  }
  // The paper's filter, eqs. (9)-(11), for the actual period dt_s.
  const Eigen::Vector2d c = gain_ / options_.nominal_period_s;  // continuous-time gains
  const double lambda1 = c[0] + c[1];                            // eigenvalues: lambda1, 0
  Eigen::Matrix2d S;
  S << c[0], 1.0, c[1], -1.0;                                    // eigenvectors of m = c H
  const Eigen::Matrix2d S_inv = S.inverse();
  const double e = std::exp(-lambda1 * dt_s);
  const Eigen::Matrix2d exp_m = S * Eigen::Vector2d(e, 1.0).asDiagonal() * S_inv;                  // e^{-mT}
  const Eigen::Matrix2d int_exp_m = S * Eigen::Vector2d((1.0 - e) / lambda1, dt_s).asDiagonal() * S_inv;  // eq. (11)
  x_ = exp_m * x_ + int_exp_m * c * z;                                                              // eq. (10)
}

}  // namespace rimodo::estimator
