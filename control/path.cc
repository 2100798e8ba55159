#include "control/path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace rimodo::control {

Expected<Path> Path::FromPoints(std::vector<Eigen::Vector2d> points) {
  Path p;
  for (const Eigen::Vector2d& q : points) {
    if (!q.allFinite()) return MakeError("path: a waypoint is not a finite number");
    if (!p.points_.empty() && (q - p.points_.back()).norm() < 1e-6) continue;  // repeated point
    p.s_.push_back(p.points_.empty() ? 0.0 : p.s_.back() + (q - p.points_.back()).norm());
    p.points_.push_back(q);
  }
  if (p.points_.size() < 2) return MakeError("path: needs at least two distinct waypoints");
  return p;
}

Expected<std::vector<Eigen::Vector2d>> Path::ParseCsvRows(const std::string& text, const std::string& name,
                                                          const std::string& header) {
  std::istringstream in(text);
  std::string line;
  std::vector<Eigen::Vector2d> points;
  int n = 0;
  bool seen_header = false;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    if (!seen_header) {
      if (line.rfind(header, 0) != 0) return MakeError(name + ":" + std::to_string(n) + ": expected the header " + header);
      seen_header = true;
      continue;
    }
    const size_t comma = line.find(',');
    char* end = nullptr;
    const double x = std::strtod(line.c_str(), &end);
    const bool x_ok = comma != std::string::npos && end == line.c_str() + comma;
    double y = 0.0;
    bool y_ok = false;
    if (x_ok) {
      const char* ys = line.c_str() + comma + 1;
      y = std::strtod(ys, &end);
      y_ok = end != ys && (*end == '\0' || *end == ',');
    }
    if (!x_ok || !y_ok || !std::isfinite(x) || !std::isfinite(y)) {
      return MakeError(name + ":" + std::to_string(n) + ": expected two numbers " + header + ", got '" + line + "'");
    }
    points.emplace_back(x, y);
  }
  if (!seen_header) return MakeError(name + ": empty (expected the header " + header + ")");
  return points;
}

Expected<Path> Path::ParseCsv(const std::string& text, const std::string& name) {
  auto rows = ParseCsvRows(text, name, "x_m,y_m");
  if (!rows) return MakeError(rows.error());
  auto p = FromPoints(std::move(*rows));
  if (!p) return MakeError(name + ": " + p.error());
  return p;
}

Path::Projection Path::Project(const Eigen::Vector2d& p, size_t hint, double window_m) const {
  Projection best;
  double best_d2 = std::numeric_limits<double>::infinity();
  const size_t first = std::min(hint, points_.size() - 2);
  for (size_t i = first; i + 1 < points_.size(); ++i) {
    if (i > first + 1 && s_[i] - s_[first + 1] > window_m) break;  // the window starts past the hint's segment
    const Eigen::Vector2d a = points_[i], d = points_[i + 1] - a;
    const double len2 = d.squaredNorm();
    const double f = std::clamp((p - a).dot(d) / len2, 0.0, 1.0);
    const Eigen::Vector2d q = a + f * d;
    const double d2 = (p - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.segment = i;
      best.s_m = s_[i] + f * std::sqrt(len2);
      best.point = q;
      const double cross = d.x() * (p - a).y() - d.y() * (p - a).x();  // > 0: p left of a->b
      best.cross_track_m = std::copysign(std::sqrt(d2), cross);
    }
  }
  return best;
}

Eigen::Vector2d Path::PointAt(double s) const {
  if (s <= 0.0) return points_.front();
  if (s >= s_.back()) return points_.back();
  const size_t k = static_cast<size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin());
  const double f = (s - s_[k - 1]) / (s_[k] - s_[k - 1]);
  return points_[k - 1] + f * (points_[k] - points_[k - 1]);
}

}  // namespace rimodo::control
