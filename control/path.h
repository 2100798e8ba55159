// A path of waypoints in rimodo's local frame (x east, y north, metres), as the trajectory
// controller follows it. Parsed from CSV text ("x_m,y_m" header, then one waypoint per line; the
// caller reads the file; "lat_deg,lon_deg" for a path in WGS84, which the CAN side turns into the
// local frame once RIMODO_ORIGIN names it); errors name the line. Projection searches forward from a hint, so a
// path that crosses or closes on itself is followed in order.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/expected.h"

namespace rimodo::control {

class Path {
 public:
  // "name:line: why" on a bad line; at least two distinct waypoints.
  static Expected<Path> ParseCsv(const std::string& text, const std::string& name);
  // The rows of a two-column CSV under `header` ("x_m,y_m" or "lat_deg,lon_deg"), "name:line: why".
  static Expected<std::vector<Eigen::Vector2d>> ParseCsvRows(const std::string& text, const std::string& name,
                                                            const std::string& header);
  static Expected<Path> FromPoints(std::vector<Eigen::Vector2d> points);

  struct Projection {
    size_t segment = 0;       // waypoint index the nearest segment starts at
    double s_m = 0.0;         // arc length of the nearest point
    double cross_track_m = 0.0;  // signed: > 0 when the point is left of the path
    Eigen::Vector2d point = Eigen::Vector2d::Zero();
  };
  // The nearest point among the segments from hint_segment up to window_m of arc length beyond
  // the end of the hint's segment.
  Projection Project(const Eigen::Vector2d& p, size_t hint_segment, double window_m) const;
  Eigen::Vector2d PointAt(double s_m) const;  // clamped to the ends
  double length_m() const { return s_.back(); }
  size_t size() const { return points_.size(); }
  const std::vector<Eigen::Vector2d>& points() const { return points_; }

 private:
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> s_;  // cumulative arc length at each waypoint
};

}  // namespace rimodo::control
