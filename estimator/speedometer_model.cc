#include "estimator/speedometer_model.h"

#include <cmath>
#include <string>

namespace rimodo::estimator {

Status SpeedometerCalibration::Options::Check() const {
  auto positive = [](double v, const char* name) -> Status {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
    return Status::Ok();
  };
  for (auto [v, name] : {std::pair{scale_prior, "speedometer.scale_prior"}, {scale_prior_std, "speedometer.scale_prior_std"},
                         {delay_prior_std_s, "speedometer.delay_prior_std_s"},
                         {scale_walk_per_sqrt_s, "speedometer.scale_walk_per_sqrt_s"},
                         {reading_period_s, "speedometer.reading_period_s"}, {min_speed_mps, "SpeedometerCalibration::Options::min_speed_mps (not a config key)"},
                         {max_edge_sigma, "SpeedometerCalibration::Options::max_edge_sigma (not a config key)"}}) {
    if (Status s = positive(v, name); !s.ok()) return s;
  }
  if (!(delay_prior_s >= 0.0 && delay_prior_s <= 1.0)) {
    return MakeError("speedometer.delay_prior_s: must be in [0, 1] s, got " + std::to_string(delay_prior_s));
  }
  return Status::Ok();
}

SpeedometerCalibration::SpeedometerCalibration(const Options& options) : options_(options) {
  theta_ << options_.scale_prior, options_.scale_prior * options_.delay_prior_s;
  P_.setZero();
  P_(0, 0) = options_.scale_prior_std * options_.scale_prior_std;
  const double c_std = options_.scale_prior * options_.delay_prior_std_s;
  P_(1, 1) = c_std * c_std;
}

double SpeedometerCalibration::AddEdge(TimeNs t_ns, double edge_kph, double v_mps, double v_std_mps, double a_mps2) {
  if (std::abs(v_mps) < options_.min_speed_mps || !std::isfinite(v_mps) || !std::isfinite(a_mps2)) return 0.0;
  if (last_t_ns_) {
    const double dt = std::max(0.0, ToSeconds(t_ns - *last_t_ns_));
    P_(0, 0) += options_.scale_walk_per_sqrt_s * options_.scale_walk_per_sqrt_s * dt;
  }
  last_t_ns_ = t_ns;
  // z = E / 3.6 = h theta + n,  h = [|v|, -sign(v) a]
  const double sgn = v_mps < 0.0 ? -1.0 : 1.0;
  const Eigen::RowVector2d h(std::abs(v_mps), -sgn * a_mps2);
  const double z = edge_kph * kKphToMps;
  const double timing = std::abs(a_mps2) * theta_[0] * options_.reading_period_s / std::sqrt(12.0);
  const double r = timing * timing + theta_[0] * theta_[0] * v_std_mps * v_std_mps + 1e-8;
  const double innovation = z - h * theta_;
  double s = (h * P_ * h.transpose())(0, 0) + r;
  const double nis = innovation / std::sqrt(s);
  // An edge far outside is an outlier (a wheel spinning, a missed reading) and is not used; a run
  // of them means the estimate itself is wrong (early edges all at one acceleration cannot tell k
  // from d): then the edge is used, with P widened so the filter can move.
  if (edges_ >= 5 && std::abs(nis) > options_.max_edge_sigma) {
    ++outliers_;
    if (++consecutive_outliers_ < 3) return nis;
    P_ *= nis * nis / (options_.max_edge_sigma * options_.max_edge_sigma);
  }
  consecutive_outliers_ = 0;
  s = (h * P_ * h.transpose())(0, 0) + r;
  const Eigen::Vector2d K = P_ * h.transpose() / s;
  theta_ += K * innovation;
  P_ = (Eigen::Matrix2d::Identity() - K * h) * P_;
  P_ = 0.5 * (P_ + P_.transpose());
  ++edges_;
  return nis;
}

}  // namespace rimodo::estimator
