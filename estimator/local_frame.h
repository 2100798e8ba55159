// The local planar frame rimodo's pose lives in: UTM (GeographicLib's UTMUPS) in the zone of the
// first fix, minus that fix's easting and northing, so the numbers stay small (metres from the
// start) and the factor graph's variables are well conditioned.
//
//   p_local = UTM_z0(lat, lon) - UTM_z0(lat0, lon0)   [east, north] in metres (grid, not true north)
//   yaw_grid = yaw_enu + gamma                          gamma: meridian convergence at the point
//
// The zone is the first fix's and stays so for the whole drive, so a drive that crosses a zone edge
// keeps a continuous frame (no 600 km jump); UTMUPS accepts a forced zone up to about 500 km from
// its central meridian (easting 0-1000 km), i.e. well beyond the edge (~330 km at the equator, less
// further north). Beyond that the conversion fails with an error (the caller re-anchors). The
// point scale k grows away from the central meridian (0.9996 on it, 1.0010 at a zone edge, ~1.002
// 170 km beyond): distances in the frame are k times ground distances, which the factor graph's
// wheel-scale variable partly absorbs; the error is under 0.1 % inside the zone. UPS (polar caps,
// beyond 84 N / 80 S) is handled by the same calls.
#pragma once

#include <Eigen/Core>
#include <string>

#include "common/expected.h"

namespace rimodo::estimator {

class LocalFrame {
 public:
  // The frame anchored at (lat0, lon0), in its standard UTM/UPS zone. Fails on invalid coordinates.
  static Expected<LocalFrame> At(double lat0_deg, double lon0_deg);

  // [east, north] of (lat, lon) in this frame; fails outside the zone's extended range.
  Expected<Eigen::Vector2d> ToLocal(double lat_deg, double lon_deg) const;
  // (lat, lon) of a local point.
  Expected<Eigen::Vector2d> ToGeodetic(const Eigen::Vector2d& p_local_m) const;
  // Meridian convergence gamma at (lat, lon) in radians: the angle from true north to grid north,
  // clockwise; a true-north heading minus gamma is the grid heading. yaw_grid = yaw_enu + gamma.
  Expected<double> ConvergenceRad(double lat_deg, double lon_deg) const;

  int zone() const { return zone_; }        // 0 = UPS, 1..60 UTM
  bool northp() const { return northp_; }
  std::string ZoneName() const;             // e.g. "32N"
  double lat0_deg() const { return lat0_deg_; }
  double lon0_deg() const { return lon0_deg_; }

 private:
  LocalFrame() = default;
  int zone_ = 0;
  bool northp_ = true;
  double x0_m_ = 0.0, y0_m_ = 0.0;
  double lat0_deg_ = 0.0, lon0_deg_ = 0.0;
};

}  // namespace rimodo::estimator
