// The paper's Kalman filter on X = [omega, b]^T, eqs. (4)-(12), run as a steady-state filter.
//
// Model, eqs. (4)-(5): omega' = n_w, b' = w_b (both random walks), Z = H X + v with H = [1 1],
// Q = diag(q_w, q_b), R = q_n. Offline, eqs. (6)-(8) are iterated with F = I until the gain
// converges to K_s = [k1, k2]^T (P itself diverges along the unobservable direction [1, -1]). The
// continuous-time filter of eq. (9), X' = -K H X + K Z, is discretised exactly for each actual
// sample period T (eq. (10)) through the eigen-decomposition of eq. (11): m = K H has eigenvalues
// lambda_1 = k1 + k2 and lambda_2 = 0, so e^{-mT} = S diag(e^{-lambda_1 T}, 1) S^-1 and
// int_0^T e^{-mt} dt = S diag((1 - e^{-lambda_1 T}) / lambda_1, T) S^-1. omega^ and b^ are the
// two components, eq. (12). The gains of eqs. (6)-(8) are per sample; the continuous gains are
// K_s / T_nominal, so a lost sample (T = 2 T_nominal) is handled exactly.
//
// Noise parameters from the datasheet (config): q_n = (noise density)^2 * bandwidth (the per-sample
// white noise), q_b = (bias random walk)^2 * T, q_w = (wheel angular acceleration std * T)^2.
//
// The weakness (eq. (9)'s m has a zero eigenvalue along [1, -1]): any change of the input splits
// along [k1, k2], so the bias state takes k2 / (k1 + k2) of every rate change and keeps it. On a
// long steady drive the bias estimate follows the true rotation that way. The fix
// (BiasAdaptation::kAtStandstill, the default): the bias state is frozen while the wheel moves
// (the filter then runs with K = [k1 + k2, 0]^T, which keeps the same bandwidth for omega) and
// adapts only when a zero-velocity detector says the wheel stands, with omega known to be 0.
#pragma once

#include <Eigen/Core>

#include "common/expected.h"
#include "estimator/measurements.h"

namespace rimodo::estimator {

class RateKalmanFilter {
 public:
  enum class BiasAdaptation {
    kAlways,        // the paper's filter as written
    kAtStandstill,  // bias frozen while moving, updated at zero velocity (rimodo's default)
  };
  struct Options {
    double nominal_period_s = 0.005;
    double q_w = 1e-4;   // rate process noise variance per sample [rad^2/s^2]
    double q_b = 1e-11;  // bias random-walk variance per sample
    double q_n = 1.5e-6; // measurement noise variance [rad^2/s^2]
    BiasAdaptation adaptation = BiasAdaptation::kAtStandstill;
    double standstill_time_constant_s = 1.0;  // bias averaging at standstill
    double max_period_s = 0.2;                // longer gaps restart the rate state
    Status Check() const;

    // q_w, q_b, q_n from the sensor's datasheet figures and the vehicle's dynamics.
    static Options FromDatasheet(double noise_density_radps_sqrt_hz, double bias_walk_radps_sqrt_s,
                                 double wheel_accel_std_radps2, double rate_hz);
  };

  // The options must pass Check(); the constructor does not check them: the owner
  // (OdometryEstimator::Options::Check) checks them once at start-up.
  explicit RateKalmanFilter(const Options& options);

  // Steady-state gain of eqs. (6)-(8), iterated to convergence.
  static Eigen::Vector2d SteadyStateGain(double q_w, double q_b, double q_n);

  void Reset(double omega_radps, double bias_radps);
  // One sample Z taken dt_s after the previous one. `standstill` = the zero-velocity detector's word.
  void Update(double z_radps, double dt_s, bool standstill);

  double omega_radps() const { return x_[0]; }  // eq. (12)
  double bias_radps() const { return x_[1]; }
  const Eigen::Vector2d& gain() const { return gain_; }

 private:
  Options options_;
  Eigen::Vector2d gain_;       // K_s, per sample
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();
};

}  // namespace rimodo::estimator
