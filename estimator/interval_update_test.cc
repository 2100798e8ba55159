#include "estimator/interval_update.h"

#include <gtest/gtest.h>

namespace rimodo::estimator {
namespace {

// Moments by brute-force integration of N(h; mu, s^2) L(h) on a fine grid.
ScalarMoments Numeric(double mu, double s2, double lo, double hi, double se) {
  double z = 0, m1 = 0, m2 = 0;
  const double s = std::sqrt(s2);
  for (double h = mu - 12 * s; h <= mu + 12 * s; h += s * 1e-4) {
    const double prior = NormalPdf((h - mu) / s);
    const double like = se > 0 ? NormalCdf((hi - h) / se) - NormalCdf((lo - h) / se) : (h >= lo && h < hi ? 1.0 : 0.0);
    z += prior * like;
    m1 += prior * like * h;
    m2 += prior * like * h * h;
  }
  const double mean = m1 / z;
  return {mean, m2 / z - mean * mean};
}

TEST(IntervalPosterior, MatchesNumericIntegrationInsideAcrossAndOutsideTheInterval) {
  struct Case { double mu, s2, lo, hi, se; };
  for (const Case& c : {Case{1.0, 0.04, 0.9, 1.2, 0.01}, Case{1.0, 1.0, 0.9, 1.2, 0.05}, Case{0.5, 0.01, 0.9, 1.2, 0.02},
                        Case{1.5, 0.09, 0.9, 1.2, 0.0}, Case{0.0, 0.25, -0.3, 0.3, 0.1}}) {
    const ScalarMoments exact = IntervalPosterior(c.mu, c.s2, c.lo, c.hi, c.se);
    const ScalarMoments num = Numeric(c.mu, c.s2, c.lo, c.hi, c.se);
    EXPECT_NEAR(exact.mean, num.mean, 1e-4) << c.mu << " " << c.s2;
    EXPECT_NEAR(exact.var, num.var, 1e-4 * c.s2 + 1e-7) << c.mu << " " << c.s2;
  }
}

TEST(IntervalPosterior, AWidePriorBecomesTheUniformIntervalsMoments) {
  const ScalarMoments m = IntervalPosterior(0.0, 1e6, 2.0, 3.0, 0.0);
  EXPECT_NEAR(m.mean, 2.5, 1e-6);
  EXPECT_NEAR(m.var, 1.0 / 12.0, 1e-6);
}

TEST(IntervalPosterior, ANarrowPriorInsideTheIntervalIsLeftAlone) {
  const ScalarMoments m = IntervalPosterior(2.5, 1e-6, 2.0, 3.0, 0.01);
  EXPECT_NEAR(m.mean, 2.5, 1e-9);
  EXPECT_NEAR(m.var, 1e-6, 1e-10);
}

TEST(IntervalPosterior, APriorFarOutsideMovesToTheNearerEdge) {
  const ScalarMoments m = IntervalPosterior(10.0, 1e-4, 2.0, 3.0, 0.05);
  EXPECT_TRUE(std::isfinite(m.mean));
  EXPECT_LT(m.mean, 10.0);
  EXPECT_GT(m.var, 0.0);
}

}  // namespace
}  // namespace rimodo::estimator
