#include "estimator/static_bias_estimator.h"

#include <cmath>

namespace rimodo::estimator {

Status StaticBiasEstimator::Options::Check() const {
  if (!(window_s > 0.0) || !std::isfinite(window_s)) return MakeError("bias.window_s: must be > 0 s, got " + std::to_string(window_s));
  if (!(max_still_std_radps > 0.0) || !std::isfinite(max_still_std_radps)) {
    return MakeError("bias.max_still_std_radps: must be > 0, got " + std::to_string(max_still_std_radps));
  }
  return Status::Ok();
}

StaticBiasEstimator::StaticBiasEstimator(const Options& options) : options_(options) {
}

void StaticBiasEstimator::Restart(TimeNs t_ns) {
  started_ = true;
  window_start_ns_ = t_ns;
  count_ = 0;
  mean_.setZero();
  m2_.setZero();
}

void StaticBiasEstimator::Add(TimeNs t_ns, const Eigen::Vector3d& rate_radps) {
  if (ready_) return;
  if (!started_) Restart(t_ns);
  // Welford's running mean and variance.
  ++count_;
  const Eigen::Vector3d delta = rate_radps - mean_;
  mean_ += delta / static_cast<double>(count_);
  m2_ += delta.cwiseProduct(rate_radps - mean_);
  if (count_ < 10) return;
  const Eigen::Vector3d var = m2_ / static_cast<double>(count_ - 1);
  const double max_var = options_.max_still_std_radps * options_.max_still_std_radps;
  if ((var.array() > max_var).any()) {
    ++restarts_;
    Restart(t_ns);
    return;
  }
  if (ToSeconds(t_ns - window_start_ns_) >= options_.window_s) {
    bias_ = mean_;
    bias_var_ = var / static_cast<double>(count_);
    ready_ = true;
  }
}

Eigen::Vector3d StaticBiasEstimator::bias_std_radps() const { return bias_var_.cwiseSqrt(); }

}  // namespace rimodo::estimator
