#include "estimator/local_frame.h"

#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/UTMUPS.hpp>
#include <gtest/gtest.h>

namespace rimodo::estimator {
namespace {

struct Place {
  const char* name;
  double lat, lon;
};
// Across zones, both hemispheres, near the antimeridian, and in the polar caps (UPS).
const Place kPlaces[] = {{"Zurich 32N", 47.3769, 8.5417},   {"Chennai 44N", 13.0827, 80.2707},
                         {"Sydney 56S", -33.8688, 151.2093}, {"Sao Paulo 23S", -23.5505, -46.6333},
                         {"Fiji 60S", -17.7, 179.9},         {"Samoa 2S", -13.8, -171.8},
                         {"Quito 17S", -0.18, -78.47},       {"Svalbard 33X", 78.22, 15.65},
                         {"Alert UPS N", 84.5, -62.3},       {"McMurdo UPS S", -80.5, 166.7}};

TEST(LocalFrame, RoundTripsEveryPlaceThroughItsLocalCoordinates) {
  for (const auto& p : kPlaces) {
    auto f = LocalFrame::At(p.lat, p.lon);
    ASSERT_TRUE(f) << p.name << ": " << f.error();
    for (double de : {-2000.0, 0.0, 350.0, 5000.0}) {
      for (double dn : {-3000.0, 0.0, 1234.5}) {
        auto ll = f->ToGeodetic({de, dn});
        ASSERT_TRUE(ll) << p.name;
        auto back = f->ToLocal((*ll)[0], (*ll)[1]);
        ASSERT_TRUE(back) << p.name;
        EXPECT_NEAR((*back)[0], de, 1e-6) << p.name;
        EXPECT_NEAR((*back)[1], dn, 1e-6) << p.name;
      }
    }
  }
}

TEST(LocalFrame, AgreesWithGeographicLibsUtmAndItsGeodesicDistances) {
  const GeographicLib::Geodesic& g = GeographicLib::Geodesic::WGS84();
  for (const auto& p : kPlaces) {
    auto f = LocalFrame::At(p.lat, p.lon);
    ASSERT_TRUE(f);
    int zone;
    bool northp;
    double x0, y0, x1, y1;
    GeographicLib::UTMUPS::Forward(p.lat, p.lon, zone, northp, x0, y0);
    EXPECT_EQ(zone, f->zone()) << p.name;
    EXPECT_EQ(northp, f->northp()) << p.name;
    // 1 km to the north-east: the local offset is GeographicLib's UTM difference, and its length
    // is the geodesic distance times the point scale (0.9996 .. 1.001 inside a zone, ~0.994 .. 1 in UPS).
    double lat2, lon2;
    g.Direct(p.lat, p.lon, 45.0, 1000.0, lat2, lon2);
    GeographicLib::UTMUPS::Forward(lat2, lon2, zone, northp, x1, y1, f->zone());
    auto d = f->ToLocal(lat2, lon2);
    ASSERT_TRUE(d);
    EXPECT_NEAR((*d)[0], x1 - x0, 1e-6) << p.name;
    EXPECT_NEAR((*d)[1], y1 - y0, 1e-6) << p.name;
    EXPECT_NEAR(d->norm(), 1000.0, 6.0) << p.name;
  }
}

TEST(LocalFrame, StaysContinuousAcrossAZoneEdgeInTheFirstFixsZone) {
  // Zone 32 ends at 12 E; drive east from 11.99 E to 13.5 E at 48 N in 100 m steps.
  const GeographicLib::Geodesic& g = GeographicLib::Geodesic::WGS84();
  auto f = LocalFrame::At(48.0, 11.99);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->ZoneName(), "32n");
  double lat = 48.0, lon = 11.99;
  Eigen::Vector2d prev = *f->ToLocal(lat, lon);
  while (lon < 13.5) {
    double lat2, lon2;
    g.Direct(lat, lon, 90.0, 100.0, lat2, lon2);
    auto p = f->ToLocal(lat2, lon2);
    ASSERT_TRUE(p) << lon2;
    const double step = (*p - prev).norm();
    EXPECT_GT(step, 99.9) << "at " << lon2;  // k >= 0.9996
    EXPECT_LT(step, 100.3) << "at " << lon2;  // k ~ 1.002 at 1.5 deg beyond the edge
    prev = *p;
    lat = lat2;
    lon = lon2;
  }
}

TEST(LocalFrame, StaysContinuousAcrossTheEquator) {
  auto f = LocalFrame::At(0.0005, 30.0);
  ASSERT_TRUE(f);
  auto north = f->ToLocal(0.0005, 30.0);
  auto south = f->ToLocal(-0.0005, 30.0);
  ASSERT_TRUE(north && south);
  EXPECT_NEAR(((*north) - (*south)).norm(), 110.6, 0.5);
  auto back = f->ToGeodetic(*south);
  ASSERT_TRUE(back);
  EXPECT_NEAR((*back)[0], -0.0005, 1e-9);
}

TEST(LocalFrame, ReportsAPointTooFarFromTheZoneAsAnError) {
  auto f = LocalFrame::At(48.0, 9.0);
  ASSERT_TRUE(f);
  auto far = f->ToLocal(48.0, 30.0);  // 21 deg east: far beyond any extended zone
  ASSERT_FALSE(far);
  EXPECT_NE(far.error().find("32n"), std::string::npos) << far.error();
  EXPECT_FALSE(LocalFrame::At(91.0, 0.0));
  EXPECT_FALSE(LocalFrame::At(NAN, 0.0));
}

TEST(LocalFrame, GivesTheConvergenceThatTurnsTrueHeadingsIntoGridHeadings) {
  auto f = LocalFrame::At(48.0, 9.0);  // zone 32, central meridian 9 E
  ASSERT_TRUE(f);
  EXPECT_NEAR(*f->ConvergenceRad(48.0, 9.0), 0.0, 1e-12);
  // East of the central meridian in the north, grid north is clockwise of true north.
  const double gamma = *f->ConvergenceRad(48.0, 11.0);
  EXPECT_GT(gamma, 0.0);
  EXPECT_NEAR(gamma, (2.0 * M_PI / 180.0) * std::sin(48.0 * M_PI / 180.0), 2e-4);  // ~ dlon sin(lat)
  // A path due true north at 11 E: its grid heading (yaw_grid = yaw_enu + gamma) matches the
  // direction of its local displacement.
  const Eigen::Vector2d a = *f->ToLocal(48.0, 11.0), b = *f->ToLocal(48.001, 11.0);
  const double yaw_grid = std::atan2(b.y() - a.y(), b.x() - a.x());
  EXPECT_NEAR(yaw_grid, M_PI / 2.0 + gamma, 1e-5);
}

}  // namespace
}  // namespace rimodo::estimator
