// The posterior moments of a Gaussian prior on a scalar h ~ N(mu, s^2) observed through an interval
// likelihood: the reading says h lies in [lo, hi), with the interval's edges blurred by a Gaussian of
// std sigma_e (the uncertainty of the scale and timing that map the reading to h),
//   L(h) = Phi((hi - h) / sigma_e) - Phi((lo - h) / sigma_e).
// The posterior p(h) ~ N(h; mu, s^2) L(h) is not Gaussian; its mean and variance are exact in closed
// form (the interval-censored / probit result), with S^2 = s^2 + sigma_e^2, alpha = (lo - mu) / S,
// beta = (hi - mu) / S and Z = Phi(beta) - Phi(alpha):
//   E[h]   = mu + (s^2 / S) (phi(alpha) - phi(beta)) / Z
//   Var[h] = s^2 - (s^4 / S^2) [ (beta phi(beta) - alpha phi(alpha)) / Z + ((phi(alpha) - phi(beta)) / Z)^2 ]
// With sigma_e -> 0 these are the moments of the truncated normal. A Kalman filter that projects the
// posterior back onto a Gaussian with these moments (assumed-density filtering) uses a quantised
// reading as what it is, a set, not as a Gaussian around the interval's middle.
#pragma once

#include <cmath>
#include <limits>

namespace rimodo::estimator {

struct ScalarMoments {
  double mean = 0.0;
  double var = 0.0;
};

inline double NormalPdf(double x) { return 0.3989422804014327 * std::exp(-0.5 * x * x); }
inline double NormalCdf(double x) { return 0.5 * std::erfc(-x * M_SQRT1_2); }

// lo may be -inf and hi +inf. When the prior lies far outside the interval (Z underflows), the
// reading is taken as a Gaussian measurement of the nearer edge with the edge's spread.
inline ScalarMoments IntervalPosterior(double mu, double s2, double lo, double hi, double sigma_e) {
  const double S2 = s2 + sigma_e * sigma_e;
  const double S = std::sqrt(S2);
  const double alpha = (lo - mu) / S, beta = (hi - mu) / S;
  const double pa = std::isfinite(alpha) ? NormalPdf(alpha) : 0.0;
  const double pb = std::isfinite(beta) ? NormalPdf(beta) : 0.0;
  const double apa = std::isfinite(alpha) ? alpha * pa : 0.0;
  const double bpb = std::isfinite(beta) ? beta * pb : 0.0;
  // Z = Phi(beta) - Phi(alpha) computed on the side that keeps precision.
  const double Z = alpha > 0.0 ? NormalCdf(-alpha) - NormalCdf(-beta) : NormalCdf(beta) - NormalCdf(alpha);
  if (!(Z > 1e-12)) {
    const double edge = mu < lo ? lo : hi;
    return {mu + s2 / S2 * (edge - mu), std::max(s2 * sigma_e * sigma_e / S2, 1e-12)};
  }
  const double r = (pa - pb) / Z;
  ScalarMoments m;
  m.mean = mu + s2 / S * r;
  m.var = s2 - s2 * s2 / S2 * ((bpb - apa) / Z + r * r);
  if (!(m.var > 0.0)) m.var = 1e-12;
  return m;
}

}  // namespace rimodo::estimator
