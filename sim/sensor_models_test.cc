// The receiver models (sensor_models.h): the RTK receiver's modes and errors.
#include "sim/sensor_models.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rimodo::sim {
namespace {

TEST(GnssErrorProcess, AnRtkReceiverIsCentimetresWhenFixedDecimetresInFloatAndSaysWhichItIs) {
  GnssModel m;
  m.rtk.enabled = true;
  GnssErrorProcess p(m, 7);
  double fixed_sq = 0.0, float_sq = 0.0;
  int fixed = 0, floating = 0, missing = 0, jumps = 0;
  int last_type = 6;
  for (int k = 0; k < 5 * 3600; ++k) {  // an hour at 5 Hz
    const auto e = p.Step(0.2 * k, 0.2);
    if (!e) {
      ++missing;
      continue;
    }
    const double sq = e->east_m * e->east_m + e->north_m * e->north_m;
    if (e->fix_type == 6) {
      fixed_sq += sq;
      ++fixed;
      EXPECT_DOUBLE_EQ(e->reported_h_acc_m, m.rtk.fixed_reported_h_acc_m);
    } else {
      ASSERT_EQ(e->fix_type, 5);
      float_sq += sq;
      ++floating;
      EXPECT_DOUBLE_EQ(e->reported_h_acc_m, m.rtk.float_reported_h_acc_m);
    }
    if (e->fix_type != last_type) ++jumps;
    last_type = e->fix_type;
  }
  const double fixed_rms = std::sqrt(fixed_sq / fixed), float_rms = std::sqrt(float_sq / floating);
  EXPECT_GT(fixed, 2 * floating) << "mostly fixed";
  EXPECT_GT(floating, 500) << "but float after slips and outages";
  EXPECT_GT(p.outages(), 5u);
  EXPECT_GT(missing, 0);
  EXPECT_GE(p.float_episodes(), p.outages()) << "every outage ends in float";
  EXPECT_GT(jumps, 20);
  EXPECT_LT(fixed_rms, 0.02);  // 2-D: sqrt(2) x 0.01
  EXPECT_GT(float_rms, 0.15);
  EXPECT_LT(float_rms, 0.6);
  // What the receiver reports covers what it is (h_acc >= the 2-D RMS, mode by mode).
  EXPECT_LE(fixed_rms, m.rtk.fixed_reported_h_acc_m * 1.2);
  EXPECT_LE(float_rms, m.rtk.float_reported_h_acc_m);
}

TEST(GnssErrorProcess, AConsumerReceiverReportsAThreeDimensionalFixWithItsModelsAccuracy) {
  GnssModel m;
  GnssErrorProcess p(m, 7);
  const auto e = p.Step(0.0, 0.2);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->fix_type, 3);
  EXPECT_DOUBLE_EQ(e->reported_h_acc_m, m.reported_h_acc_m);
}

}  // namespace
}  // namespace rimodo::sim
