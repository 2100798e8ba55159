#include "control/longitudinal_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rimodo::control {
namespace {

TEST(LongitudinalModel, ThePedalsItAsksForGiveTheAccelerationItWanted) {
  LongitudinalModel m({});
  for (double v : {0.5, 1.0, 2.0, 5.0, 10.0, 20.0}) {
    for (double a : {-3.5, -1.0, -0.3, -0.05, 0.0, 0.2, 1.0, 2.0}) {
      const Pedals p = m.PedalsFor(a, v);
      EXPECT_TRUE(p.throttle_pct == 0.0 || p.brake_pct == 0.0) << "both pedals at v " << v << " a " << a;
      const double reach = m.Acceleration({100.0, 0.0}, v);  // full throttle (power-limited at speed)
      if (a <= reach) EXPECT_NEAR(m.Acceleration(p, v), a, 1e-9) << "v " << v << " a " << a;
      else EXPECT_DOUBLE_EQ(p.throttle_pct, 100.0) << "v " << v << " a " << a;
    }
  }
}

TEST(LongitudinalModel, SaturatesThePedalWhereTheCarCannotFollow) {
  LongitudinalModel m({});
  // 19 kW at 20 m/s is 950 N: 2 m/s^2 (1800 N) is out of reach; full throttle, less acceleration.
  const Pedals p = m.PedalsFor(2.0, 20.0);
  EXPECT_DOUBLE_EQ(p.throttle_pct, 100.0);
  EXPECT_LT(m.Acceleration(p, 20.0), 1.0);
  const Pedals stop = m.PedalsFor(-20.0, 10.0);
  EXPECT_DOUBLE_EQ(stop.brake_pct, 100.0);
}

TEST(LongitudinalModel, LiftingThePedalRegeneratesAndTheBrakeHoldsTheCarOnASlope) {
  LongitudinalModel m({});
  EXPECT_LT(m.Acceleration({0.0, 0.0}, 10.0), -0.3);                    // one-pedal regen at speed
  EXPECT_GT(m.Acceleration({0.0, 0.0}, 0.5), -0.25);                    // fading out as it slows
  EXPECT_DOUBLE_EQ(m.Acceleration({0.0, 30.0}, 0.0, 0.05), 0.0);        // held on a 5 % slope
  EXPECT_LT(m.Acceleration({0.0, 0.0}, 0.0, 0.05), 0.0);                // and rolls back without
}

TEST(LongitudinalModel, OptionsNameTheBadField) {
  LongitudinalModel::Options o;
  o.mass_kg = 0.0;
  EXPECT_NE(o.Check().message().find("longitudinal.mass_kg"), std::string::npos);
  o = {};
  o.brake = {{0.0, 50.0, 40.0}, {0.0, 10.0, 20.0}};
  EXPECT_NE(o.Check().message().find("longitudinal.brake_pct"), std::string::npos);
  o = {};
  o.throttle = {{5.0, 100.0}, {0.0, 2000.0}};
  EXPECT_NE(o.Check().message().find("must start at 0 %"), std::string::npos);
}

}  // namespace
}  // namespace rimodo::control
