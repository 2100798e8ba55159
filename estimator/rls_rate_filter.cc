#include "estimator/rls_rate_filter.h"


namespace rimodo::estimator {

Status RlsRateFilter::Options::Check() const {
  if (!(forgetting_factor > 0.0 && forgetting_factor < 1.0)) return MakeError("filter.rls_forgetting_factor: must be in (0, 1)");
  if (!(initial_covariance > 0.0) || !std::isfinite(initial_covariance)) {
    return MakeError("RlsRateFilter::Options::initial_covariance (not a config key): must be > 0");
  }
  return Status::Ok();
}

RlsRateFilter::RlsRateFilter(const Options& options) : options_(options) {
  Reset(0.0);
}

void RlsRateFilter::Reset(double static_bias_radps) {
  static_bias_ = static_bias_radps;
  y_hat_ = static_bias_radps;
  // beta = [0, 0] would predict 0; start from the static bias: beta_1 n = b at n = 1.
  beta_ = Eigen::Vector2d(static_bias_radps, 0.0);
  P_ = Eigen::Matrix2d::Identity() * options_.initial_covariance;
  n_ = 1.0;
}

void RlsRateFilter::Update(double y, int samples_elapsed) {
  n_ += static_cast<double>(samples_elapsed);
  const Eigen::RowVector2d x(n_, y_hat_ - y);  // the paper's regressor x_n = [n, y^_{n-1} - y_n]
  const double lambda = options_.forgetting_factor;
  // eq. (14)
  const Eigen::Vector2d Px = P_ * x.transpose();
  P_ = (P_ - Px * Px.transpose() / (lambda + (x * Px)(0, 0))) / lambda;
  // eq. (13)
  const double prior = (x * beta_)(0, 0);
  beta_ += P_ * x.transpose() * (y - prior);
  y_hat_ = (x * beta_)(0, 0);
}

}  // namespace rimodo::estimator
