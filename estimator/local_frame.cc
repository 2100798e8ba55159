#include "estimator/local_frame.h"

#include <GeographicLib/UTMUPS.hpp>

#include <cmath>

namespace rimodo::estimator {

Expected<LocalFrame> LocalFrame::At(double lat0_deg, double lon0_deg) {
  if (!std::isfinite(lat0_deg) || !std::isfinite(lon0_deg) || std::abs(lat0_deg) > 90.0) {
    return MakeError("local frame: invalid origin (" + std::to_string(lat0_deg) + ", " + std::to_string(lon0_deg) + ")");
  }
  LocalFrame f;
  try {
    double gamma, k;
    GeographicLib::UTMUPS::Forward(lat0_deg, lon0_deg, f.zone_, f.northp_, f.x0_m_, f.y0_m_, gamma, k);
  } catch (const std::exception& e) {
    return MakeError(std::string("local frame: ") + e.what());
  }
  f.lat0_deg_ = lat0_deg;
  f.lon0_deg_ = lon0_deg;
  return f;
}

Expected<Eigen::Vector2d> LocalFrame::ToLocal(double lat_deg, double lon_deg) const {
  try {
    int zone;
    bool northp;
    double x, y, gamma, k;
    GeographicLib::UTMUPS::Forward(lat_deg, lon_deg, zone, northp, x, y, gamma, k, zone_);
    // Forward keeps the hemisphere of the point; the frame keeps the origin's (a drive across the
    // equator goes on in the origin's northings, 10 000 km false northing apart).
    if (northp != northp_) y += northp_ ? -10'000'000.0 : 10'000'000.0;
    return Eigen::Vector2d(x - x0_m_, y - y0_m_);
  } catch (const std::exception& e) {
    return MakeError(std::string("local frame ") + ZoneName() + ": " + e.what());
  }
}

Expected<Eigen::Vector2d> LocalFrame::ToGeodetic(const Eigen::Vector2d& p_local_m) const {
  try {
    double x = p_local_m.x() + x0_m_, y = p_local_m.y() + y0_m_;
    bool northp = northp_;
    if (zone_ != GeographicLib::UTMUPS::UPS) {
      if (northp_ && y < 0.0) { y += 10'000'000.0; northp = false; }
      else if (!northp_ && y >= 10'000'000.0) { y -= 10'000'000.0; northp = true; }
    }
    double lat, lon;
    GeographicLib::UTMUPS::Reverse(zone_, northp, x, y, lat, lon);
    return Eigen::Vector2d(lat, lon);
  } catch (const std::exception& e) {
    return MakeError(std::string("local frame ") + ZoneName() + ": " + e.what());
  }
}

Expected<double> LocalFrame::ConvergenceRad(double lat_deg, double lon_deg) const {
  try {
    int zone;
    bool northp;
    double x, y, gamma, k;
    GeographicLib::UTMUPS::Forward(lat_deg, lon_deg, zone, northp, x, y, gamma, k, zone_);
    return gamma * M_PI / 180.0;
  } catch (const std::exception& e) {
    return MakeError(std::string("local frame ") + ZoneName() + ": " + e.what());
  }
}

std::string LocalFrame::ZoneName() const { return GeographicLib::UTMUPS::EncodeZone(zone_, northp_); }

}  // namespace rimodo::estimator
