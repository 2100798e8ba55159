// The fused heading (issue 17: "fused with the wheel gyros' x/y heading and the wheel difference
// into the best heading, with its std"; beyond the paper, whose heading is one INS's).
//
// Each step, every source that is in gives its heading increment dtheta_i with two variances:
// the white part r_i (averages over steps) and the doubt dS_i of its errors that do not average
// (a bias's sigma_b dt, a scale's sigma_k |dtheta|: the same sign step after step). The step is
// their minimum-variance combination over a horizon of H steps (the white part grows as H r_i, the
// doubt as H^2 dS_i^2: per step, c_i = dS_i^2 + r_i / H),
//   a_i = (1 / c_i) / sum_j (1 / c_j),
//   dtheta = sum_i a_i dtheta_i,   r = sum_i a_i^2 r_i,   dS = sqrt(sum_i a_i^2 dS_i^2),
// and, as each source's own heading does (yaw_rate_sensor.h), its doubt is added up at its worst:
// S += dS, var(dtheta) = r + (2 S + dS) dS.
// That is honest whatever the weights do from step to step: with each source's error fully
// correlated over time and independent of the others', the fused error after n steps has the std
// || sum_t v_t || with v_t = (a_i dS_i)_i, and the triangle inequality bounds it by
// sum_t ||v_t|| = S (fusion_test: a Monte Carlo of constant biases under changing weights).
// The sources' doubts are models, and a model can be optimistic (the wheel gyros' x/y read a
// gentle curve as straight, the wheel difference has the tyres' slip in turns). Source 0, when in,
// is the reference (the car's yaw-rate sensor): each other source's rate is compared with it by a
// two-state Kalman filter on their difference, d = w_i - w_0 = b_i + k_i w_0 + v (a bias and a
// scale, random walks; v their white noises), and its doubt gains what that filter says of it:
// dS_i += (|b^| + sigma_b) dt + (|k^| + sigma_k) |dtheta_i|. Until the turns have shown its scale, a
// source weighs little in them; one that agrees keeps its model's doubt; one that disagrees, from
// whichever side, weighs less. While the reference is out the filters only predict; a source never
// compared with one (a car without the sensor) keeps its model's doubt. Without this
// the fused odom drifted 1.50 % on the simulated e2o (its first turn read 1.3 % short: the x/y and
// the wheel difference had 45 % of it) and 3.25 % on WID trial02, against 0.32 % and 0.60 % on the
// sensor alone.
// Time is the caller's; nothing here reads a clock.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>

namespace rimodo::estimator {

class HeadingFusion {
 public:
  static constexpr std::size_t kMaxSources = 3;
  struct Options {
    double horizon_s = 60.0;  // the drift the weights minimise: over this long
    // The difference filter's priors and walks (a wheel's x/y axes or the wheel difference
    // against an ESC yaw-rate sensor).
    double bias_prior_std_radps = 0.005;
    double scale_prior_std = 0.05;
    double bias_walk_radps_sqrt_s = 1e-4;
    double scale_walk_per_sqrt_s = 1e-4;
    // The difference's noise beyond the two white noises: the sources' different lags and filters
    // (in a turn's onset the wheels' filtered rate trails the sensor's led one).
    double difference_noise_radps = 0.003;
    // Checked by the owner (OdometryEstimator::Options::Check): every field > 0 and finite.
    bool Valid() const;
  };
  // A source's error against the reference: w_i - w_0 = bias + scale w_0.
  struct Disagreement {
    double bias_radps = 0.0, scale = 0.0, bias_std_radps = 0.0, scale_std = 0.0;
  };
  struct Increment {
    int source = 0;               // 0 (the reference) to kMaxSources - 1, each at most once a step
    double dtheta_rad = 0.0;
    double white_var_rad2 = 0.0;  // r_i
    double doubt_rad = 0.0;       // dS_i
  };
  struct Step {
    double dtheta_rad = 0.0;
    double white_var_rad2 = 0.0;  // r
    double doubt_rad = 0.0;       // dS
    double heading_var_rad2 = 0.0;  // r + (2 S + dS) dS: what the heading's variance gains
    std::array<double, kMaxSources> weight{};  // a_i, by source
  };

  HeadingFusion();  // the default Options
  explicit HeadingFusion(const Options& options);

  // Combines one step of dt_s (> 0): its increments, 1 to kMaxSources of them, weighed for the drift
  // over options.horizon_s (the white part counts as r_i dt / horizon_s); adds its doubt to S.
  // Weighting by a step's own variance alone would follow the least noisy source, whose bias may be
  // the worst (the simulated e2o's fused odom: 1.99 % so).
  Step Fuse(const Increment* increments, std::size_t count, double dt_s);
  // A source's error against the reference (zeros for the reference).
  Disagreement disagreement(int source) const;
  double doubt_rad() const { return doubt_rad_; }  // S

 private:
  Options options_;
  double doubt_rad_ = 0.0;
  std::array<Eigen::Vector2d, kMaxSources> x_;  // [b, k] of each source against the reference
  std::array<Eigen::Matrix2d, kMaxSources> P_;
  std::array<bool, kMaxSources> checked_{};  // compared with the reference once: from then on its doubt has the filter's
};

}  // namespace rimodo::estimator
