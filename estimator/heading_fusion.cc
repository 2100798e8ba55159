#include "estimator/heading_fusion.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace rimodo::estimator {

HeadingFusion::HeadingFusion() : HeadingFusion(Options()) {}

HeadingFusion::HeadingFusion(const Options& options) : options_(options) {
  for (std::size_t i = 0; i < kMaxSources; ++i) {
    x_[i].setZero();
    P_[i] = Eigen::Vector2d(options.bias_prior_std_radps * options.bias_prior_std_radps,
                            options.scale_prior_std * options.scale_prior_std)
                .asDiagonal();
  }
}

bool HeadingFusion::Options::Valid() const {
  const double v[] = {horizon_s, difference_noise_radps, bias_prior_std_radps, scale_prior_std, bias_walk_radps_sqrt_s, scale_walk_per_sqrt_s};
  for (double f : v) {
    if (!(f > 0.0 && std::isfinite(f))) return false;
  }
  return true;
}

HeadingFusion::Disagreement HeadingFusion::disagreement(int source) const {
  if (source <= 0 || source >= static_cast<int>(kMaxSources)) return {};
  return {x_[source](0), x_[source](1), std::sqrt(P_[source](0, 0)), std::sqrt(P_[source](1, 1))};
}

HeadingFusion::Step HeadingFusion::Fuse(const Increment* increments, std::size_t count, double dt_s) {
  assert(count >= 1 && count <= kMaxSources && dt_s > 0.0);
  // Each other source against the reference: predict its [b, k], update with this step's difference
  // (H = [1, w_0], R their white noises as rates), and add what it says to the source's doubt.
  std::array<double, kMaxSources> doubt{}, dtheta{};
  const Increment* reference = nullptr;
  for (std::size_t i = 0; i < count; ++i) {
    assert(increments[i].source >= 0 && increments[i].source < static_cast<int>(kMaxSources));
    if (increments[i].source == 0) reference = &increments[i];
  }
  const Eigen::Matrix2d Q = Eigen::Vector2d(options_.bias_walk_radps_sqrt_s * options_.bias_walk_radps_sqrt_s * dt_s,
                                            options_.scale_walk_per_sqrt_s * options_.scale_walk_per_sqrt_s * dt_s)
                                .asDiagonal();
  for (std::size_t i = 0; i < count; ++i) {
    const Increment& in = increments[i];
    doubt[i] = in.doubt_rad;
    dtheta[i] = in.dtheta_rad;
    if (in.source == 0) continue;
    Eigen::Vector2d& x = x_[in.source];
    Eigen::Matrix2d& P = P_[in.source];
    P += Q;
    if (reference != nullptr) {
      const double w0 = reference->dtheta_rad / dt_s;
      const Eigen::Vector2d H(1.0, w0);
      const double R = (in.white_var_rad2 + reference->white_var_rad2) / (dt_s * dt_s) +
                       options_.difference_noise_radps * options_.difference_noise_radps;
      const double S = H.dot(P * H) + R;
      const Eigen::Vector2d K = P * H / S;
      x += K * ((in.dtheta_rad - reference->dtheta_rad) / dt_s - H.dot(x));
      P = (Eigen::Matrix2d::Identity() - K * H.transpose()) * P;
      P = 0.5 * (P + P.transpose());
      checked_[in.source] = true;
    }
    if (!checked_[in.source]) continue;
    // Down-weighted by what it is known to be off, not corrected by it: corrected, the simulated
    // e2o's fused odom drifted 7 % (a scale learnt in a turn's lags is no calibration).
    doubt[i] += (std::abs(x(0)) + std::sqrt(P(0, 0))) * dt_s + (std::abs(x(1)) + std::sqrt(P(1, 1))) * std::abs(in.dtheta_rad);
  }
  // c_i floored: a source with neither noise nor doubt in this step must not divide by 0.
  constexpr double kMinCost = 1e-30;
  const double horizon_steps = std::max(1.0, options_.horizon_s / dt_s);
  std::array<double, kMaxSources> inverse{};
  double sum_inverse = 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    inverse[i] = 1.0 / std::max(kMinCost, increments[i].white_var_rad2 / horizon_steps + doubt[i] * doubt[i]);
    sum_inverse += inverse[i];
  }
  Step out;
  double doubt_var = 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    const Increment& in = increments[i];
    const double a = inverse[i] / sum_inverse;
    out.weight[in.source] = a;
    out.dtheta_rad += a * dtheta[i];
    out.white_var_rad2 += a * a * in.white_var_rad2;
    doubt_var += a * a * doubt[i] * doubt[i];
  }
  out.doubt_rad = std::sqrt(doubt_var);
  out.heading_var_rad2 = out.white_var_rad2 + (2.0 * doubt_rad_ + out.doubt_rad) * out.doubt_rad;
  doubt_rad_ += out.doubt_rad;
  return out;
}

}  // namespace rimodo::estimator
