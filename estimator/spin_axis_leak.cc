#include "estimator/spin_axis_leak.h"

#include <algorithm>
#include <cmath>

namespace rimodo::estimator {

void SpinAxisLeak::Update(const Eigen::Vector2d& gxy, double omega, double dt) {
  if (!(dt > 0.0) || !std::isfinite(omega) || !gxy.allFinite()) return;
  // The tilt is fixed in the sensor: a silence (or a clock step) neither ages the fit nor makes the
  // one sample after it worth the gap. Before this cap, one sample after 10 s of silence held half
  // the fit for a minute (e2o: the wheels 3 % apart through their x/y yaw, 50 misleading frames).
  dt = std::min(dt, options_.max_sample_dt_s);
  const double keep = std::exp(-dt / options_.time_constant_s);
  // Weighted by dt, so the fit does not depend on the sample rate.
  s_xw_ = keep * s_xw_ + dt * omega * gxy;
  s_ww_ = keep * s_ww_ + dt * omega * omega;
}

Eigen::Vector2d SpinAxisLeak::leak() const {
  if (s_ww_ < options_.min_spin_radps2) return Eigen::Vector2d::Zero();
  return s_xw_ / s_ww_;  // m = sum(g_xy omega) / sum(omega^2)
}

}  // namespace rimodo::estimator
