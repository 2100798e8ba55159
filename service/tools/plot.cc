// rimodo plot: the truth, the GNSS fixes and rimodo's published pose and speed as one SVG, all in
// one frame (see truth.h): rimodo's local frame if any track has a valid RIMODO_ORIGIN, else the
// start point's. Two panels: (a) the path, x-y at equal scales; (b) speed against time.
#include <GeographicLib/LocalCartesian.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "service/tools/tool_commands.h"
#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/tools/truth.h"

namespace rimodo::service {

namespace {

constexpr size_t kMaxPointsPerLine = 4000;
constexpr double kGapS = 0.5;  // a longer gap between valid frames breaks the line

struct Point {
  double x, y;
};
using Line = std::vector<Point>;  // one unbroken stretch

struct Series {
  std::string id;       // data-series attribute: "truth", "gnss", "track-1", ...
  std::string legend;   // shown in the legend
  std::string colour;
  std::vector<Line> path;   // panel (a): x, y in metres
  std::vector<Line> speed;  // panel (b): t in seconds since t0, v in m/s
  bool dots = false;        // the GNSS fixes: dots, not a line
};

struct Track {
  std::string label;
  std::filesystem::path log;
  std::optional<OutputOrigin> origin;
  std::vector<double> pose_t;
  std::vector<Point> pose;
  std::vector<double> speed_t;
  std::vector<double> speed;
};

std::string XmlEscape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '\'': out += "&apos;"; break;
      case '"': out += "&quot;"; break;
      default:
        // Control characters are not allowed in XML 1.0 text.
        if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;
    }
  }
  return out;
}

// Splits at time gaps longer than kGapS.
std::vector<Line> SplitAtGaps(const std::vector<double>& t, const std::vector<Point>& p) {
  std::vector<Line> lines;
  for (size_t i = 0; i < p.size(); ++i) {
    if (i == 0 || t[i] - t[i - 1] > kGapS) lines.emplace_back();
    lines.back().push_back(p[i]);
  }
  return lines;
}

// Keeps every k-th point (and each line's last) so that all lines together have at most `max` points.
void Decimate(std::vector<Line>* lines, size_t max) {
  size_t n = 0;
  for (const Line& l : *lines) n += l.size();
  if (n <= max) return;
  const size_t stride = (n + max - 1) / max;
  for (Line& l : *lines) {
    Line kept;
    for (size_t i = 0; i < l.size(); i += stride) kept.push_back(l[i]);
    if ((l.size() - 1) % stride != 0) kept.push_back(l.back());
    l = std::move(kept);
  }
}

Expected<Track> ReadTrack(const std::string& spec, const messages::Catalog& catalog) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) {
    return MakeError(ErrorKind::kUsage, "--track '" + spec + "': expected LABEL=OUT.log");
  }
  Track track;
  track.label = spec.substr(0, eq);
  track.log = spec.substr(eq + 1);
  auto origin = ReadOutputOrigin(track.log, catalog);
  if (!origin) return MakeError(origin.kind(), origin.error());
  track.origin = *origin;
  if (track.origin && track.origin->other_values > 0) {
    spdlog::warn("plot: {} names {} other origins after the first; plotting in the first", track.log.string(),
                 track.origin->other_values);
  }
  auto reader = can::CandumpReader::Open(track.log);
  if (!reader) return MakeError(reader.kind(), reader.error());
  can::MessageCodec codec(catalog.database(messages::Bus::kRimodo));
  const dbc::Message* speed_msg = catalog.message(messages::MessageId::kRimodoSpeed);
  const dbc::Message* pose_msg = catalog.message(messages::MessageId::kRimodoPose);
  uint64_t speed_frames = 0, pose_frames = 0;
  while (auto f = reader->Next()) {
    const bool is_speed = f->frame.id == speed_msg->id && f->frame.extended == speed_msg->is_extended;
    const bool is_pose = f->frame.id == pose_msg->id && f->frame.extended == pose_msg->is_extended;
    if (!is_speed && !is_pose) continue;
    auto d = codec.Decode(f->frame);
    if (!d || d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) continue;
    const double t = static_cast<double>(f->t_ns) * 1e-9;
    (is_speed ? speed_frames : pose_frames) += 1;
    if (is_speed) {
      const auto s = catalog.Decode<messages::RimodoSpeed>(*d);
      if (!s || !s->valid) continue;
      track.speed_t.push_back(t);
      track.speed.push_back(s->speed_mps);
    } else {
      const auto p = catalog.Decode<messages::RimodoPose>(*d);
      if (!p || !p->valid) continue;
      track.pose_t.push_back(t);
      track.pose.push_back({p->x_m, p->y_m});
    }
  }
  if (reader->failed()) return MakeError(reader->status().kind(), reader->status().message());
  if (speed_frames == 0 && pose_frames == 0) {
    return MakeError(ErrorKind::kInput,
                     track.log.string() + ": no RIMODO_SPEED or RIMODO_POSE frame: not a log of rimodo's output");
  }
  if (track.pose.empty() && track.speed.empty()) {
    spdlog::warn("plot: {}: no valid RIMODO_POSE ({} frames) or RIMODO_SPEED ({} frames)", track.log.string(),
                 pose_frames, speed_frames);
  }
  return track;
}

// A tick step of 1, 2 or 5 times a power of ten giving about `target` intervals over `range`.
double NiceStep(double range, int target) {
  const double raw = range / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

struct Box {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  void Add(const Point& p) {
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y);
    y1 = std::max(y1, p.y);
  }
  bool empty() const { return !(x0 <= x1); }
};

// One panel's mapping from data to pixels.
struct Axes {
  double left, top, width, height;  // pixels
  double x0, x1, y0, y1;            // data
  double X(double x) const { return left + (x - x0) / (x1 - x0) * width; }
  double Y(double y) const { return top + (y1 - y) / (y1 - y0) * height; }
};

// Pads a degenerate or tight range to something plottable.
void Pad(double* lo, double* hi, double min_span, double fraction) {
  if (!(*hi - *lo >= min_span)) {
    const double mid = 0.5 * (*lo + *hi);
    *lo = mid - 0.5 * min_span;
    *hi = mid + 0.5 * min_span;
  }
  const double pad = fraction * (*hi - *lo);
  *lo -= pad;
  *hi += pad;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

std::string TickLabel(double v, double step) {
  if (std::abs(v) < 1e-9 * step) v = 0.0;
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

void DrawAxes(std::ostringstream& o, const Axes& a, const std::string& xlabel, const std::string& ylabel) {
  o << "<rect x='" << Num(a.left) << "' y='" << Num(a.top) << "' width='" << Num(a.width) << "' height='"
    << Num(a.height) << "' fill='none' stroke='#444'/>\n";
  const double xs = NiceStep(a.x1 - a.x0, 8), ys = NiceStep(a.y1 - a.y0, 6);
  o << "<g stroke='#ddd' stroke-width='1'>\n";
  for (double x = std::ceil(a.x0 / xs) * xs; x <= a.x1; x += xs) {
    o << "<line x1='" << Num(a.X(x)) << "' y1='" << Num(a.top) << "' x2='" << Num(a.X(x)) << "' y2='"
      << Num(a.top + a.height) << "'/>\n";
  }
  for (double y = std::ceil(a.y0 / ys) * ys; y <= a.y1; y += ys) {
    o << "<line x1='" << Num(a.left) << "' y1='" << Num(a.Y(y)) << "' x2='" << Num(a.left + a.width) << "' y2='"
      << Num(a.Y(y)) << "'/>\n";
  }
  o << "</g>\n<g fill='#222' font-size='11'>\n";
  for (double x = std::ceil(a.x0 / xs) * xs; x <= a.x1; x += xs) {
    o << "<text x='" << Num(a.X(x)) << "' y='" << Num(a.top + a.height + 14) << "' text-anchor='middle'>"
      << TickLabel(x, xs) << "</text>\n";
  }
  for (double y = std::ceil(a.y0 / ys) * ys; y <= a.y1; y += ys) {
    o << "<text x='" << Num(a.left - 5) << "' y='" << Num(a.Y(y) + 4) << "' text-anchor='end'>" << TickLabel(y, ys)
      << "</text>\n";
  }
  o << "</g>\n";
  o << "<text x='" << Num(a.left + 0.5 * a.width) << "' y='" << Num(a.top + a.height + 32)
    << "' text-anchor='middle'>" << XmlEscape(xlabel) << "</text>\n";
  o << "<text transform='translate(" << Num(a.left - 48) << "," << Num(a.top + 0.5 * a.height)
    << ") rotate(-90)' text-anchor='middle'>" << XmlEscape(ylabel) << "</text>\n";
}

void DrawSeries(std::ostringstream& o, const Axes& a, const Series& s, const std::vector<Line>& lines,
                const char* panel) {
  if (s.dots) {
    o << "<path class='" << panel << "' data-series='" << s.id << "' fill='none' stroke='" << s.colour
      << "' stroke-width='3' stroke-linecap='round' d='";
    for (const Line& l : lines) {
      for (const Point& p : l) o << "M" << Num(a.X(p.x)) << " " << Num(a.Y(p.y)) << "h0";
    }
    o << "'/>\n";
    return;
  }
  for (const Line& l : lines) {
    if (l.empty()) continue;
    o << "<polyline class='" << panel << "' data-series='" << s.id << "' fill='none' stroke='" << s.colour
      << "' stroke-width='" << (s.id == "truth" ? "2" : "1.2") << "' stroke-linejoin='round' points='";
    std::string last;
    for (size_t i = 0; i < l.size(); ++i) {
      std::string xy = Num(a.X(l[i].x)) + "," + Num(a.Y(l[i].y));
      if (xy == last && i + 1 != l.size()) continue;  // the same pixel: standing still
      o << (i ? " " : "") << xy;
      last = std::move(xy);
    }
    o << "'/>\n";
  }
}

std::string RenderSvg(const std::string& title, const std::string& frame_text, const std::vector<Series>& series) {
  // Layout: title and frame at the top, the path panel, the speed panel, the legend on the right.
  const double W = 1180, L = 80, plot_w = 800, legend_x = L + plot_w + 30;
  const double path_top = 70, path_h = 600, speed_top = path_top + path_h + 70, speed_h = 260;
  const double H = speed_top + speed_h + 50;

  // (a) Equal scales: the data's box, padded, widened in x or y to the panel's aspect.
  Box pb;
  for (const Series& s : series) {
    for (const Line& l : s.path) {
      for (const Point& p : l) pb.Add(p);
    }
  }
  std::ostringstream o;
  o << "<?xml version='1.0' encoding='UTF-8'?>\n";
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 " << W << " "
    << H << "' font-family='sans-serif' font-size='12'>\n";
  o << "<rect width='100%' height='100%' fill='white'/>\n";
  o << "<text x='" << L << "' y='26' font-size='16' font-weight='bold'>" << XmlEscape(title) << "</text>\n";
  o << "<text x='" << L << "' y='46' fill='#444'>" << XmlEscape(frame_text) << "</text>\n";

  if (!pb.empty()) {
    double x0 = pb.x0, x1 = pb.x1, y0 = pb.y0, y1 = pb.y1;
    Pad(&x0, &x1, 2.0, 0.04);
    Pad(&y0, &y1, 2.0, 0.04);
    const double m_per_px = std::max((x1 - x0) / plot_w, (y1 - y0) / path_h);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    const Axes a{L, path_top, plot_w, path_h, cx - 0.5 * plot_w * m_per_px, cx + 0.5 * plot_w * m_per_px,
                 cy - 0.5 * path_h * m_per_px, cy + 0.5 * path_h * m_per_px};
    o << "<g id='path-panel'>\n<text x='" << L << "' y='" << path_top - 8 << "' font-weight='bold'>(a) path</text>\n";
    DrawAxes(o, a, "x, east (m)", "y, north (m)");
    for (const Series& s : series) DrawSeries(o, a, s, s.path, "path");
    o << "</g>\n";
  }

  Box sb;
  for (const Series& s : series) {
    for (const Line& l : s.speed) {
      for (const Point& p : l) sb.Add(p);
    }
  }
  if (!sb.empty()) {
    double t0 = sb.x0, t1 = sb.x1, v0 = std::min(sb.y0, 0.0), v1 = sb.y1;
    Pad(&t0, &t1, 1.0, 0.0);
    Pad(&v0, &v1, 0.5, 0.05);
    const Axes a{L, speed_top, plot_w, speed_h, t0, t1, v0, v1};
    o << "<g id='speed-panel'>\n<text x='" << L << "' y='" << speed_top - 8
      << "' font-weight='bold'>(b) speed</text>\n";
    DrawAxes(o, a, "time since the start (s)", "speed (m/s)");
    for (const Series& s : series) DrawSeries(o, a, s, s.speed, "speed");
    o << "</g>\n";
  }

  o << "<g id='legend'>\n";
  double y = path_top + 10;
  for (const Series& s : series) {
    if (s.dots) {
      o << "<circle cx='" << legend_x + 12 << "' cy='" << y - 4 << "' r='2.5' fill='" << s.colour << "'/>\n";
    } else {
      o << "<line x1='" << legend_x << "' y1='" << y - 4 << "' x2='" << legend_x + 24 << "' y2='" << y - 4
        << "' stroke='" << s.colour << "' stroke-width='2'/>\n";
    }
    o << "<text class='legend' data-series='" << s.id << "' x='" << legend_x + 32 << "' y='" << y << "'>"
      << XmlEscape(s.legend) << "</text>\n";
    y += 20;
  }
  o << "</g>\n</svg>\n";
  return o.str();
}

}  // namespace

Status WritePlot(const PlotOptions& options) {
  if (options.output_svg.empty()) return MakeError(ErrorKind::kUsage, "plot: no output file (-o plot.svg)");
  if (options.truth_csv.empty() && options.gnss_log.empty() && options.tracks.empty()) {
    return MakeError(ErrorKind::kUsage, "plot: nothing to plot: give --truth, --gnss or --track");
  }
  auto dbs = LoadDatabases(ServiceConfig{});
  if (!dbs) return MakeError(dbs.kind(), dbs.error());
  const messages::Catalog& catalog = (*dbs)->catalog;

  std::optional<Truth> truth;
  if (!options.truth_csv.empty()) {
    auto t = ReadTruth(options.truth_csv);
    if (!t) return MakeError(t.kind(), t.error());
    truth = std::move(t).value();
  }
  std::vector<Track> tracks;
  for (const std::string& spec : options.tracks) {
    auto t = ReadTrack(spec, catalog);
    if (!t) return MakeError(t.kind(), t.error());
    tracks.push_back(std::move(t).value());
  }
  std::vector<GnssFixRecord> fixes;
  if (!options.gnss_log.empty()) {
    auto f = ReadGnssFixes(options.gnss_log, catalog);
    if (!f) return MakeError(f.kind(), f.error());
    fixes = std::move(f).value();
  }

  // The common frame: the first track's with a valid origin, else the start point's.
  const Track* anchor = nullptr;
  for (const Track& t : tracks) {
    if (t.origin) {
      anchor = &t;
      break;
    }
  }
  std::optional<estimator::LocalFrame> frame;
  std::string frame_text;
  char buf[256];
  if (anchor) {
    frame = anchor->origin->frame;
    std::snprintf(buf, sizeof(buf), "frame: UTM %s about %.7f, %.7f (RIMODO_ORIGIN of %s), x east, y north of grid",
                  frame->ZoneName().c_str(), frame->lat0_deg(), frame->lon0_deg(), anchor->label.c_str());
    frame_text = buf;
  } else {
    frame_text = "frame: the start point (no track has a valid RIMODO_ORIGIN), x east, y north";
  }
  spdlog::info("plot: {}", frame_text);

  // The time axis starts at the truth's first row, else at the first frame plotted.
  double t0 = INFINITY;
  if (truth) t0 = truth->rows.front().t_s;
  else {
    for (const Track& t : tracks) {
      if (!t.speed_t.empty()) t0 = std::min(t0, t.speed_t.front());
    }
  }

  const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
  std::vector<Series> series;
  if (truth) {
    Series s{"truth", "truth", "#000000", {}, {}, false};
    if (frame) {
      if (truth->has_geodetic) {
        if (Status st = ExpressInLocalFrame(*frame, &*truth); !st.ok()) return st;
      } else {
        spdlog::warn("plot: {} has no lat_deg,lon_deg columns: the truth is plotted in the start frame",
                     truth->path.string());
        s.legend += " (start frame: no lat/lon in the file)";
      }
    }
    Line path, speed;
    for (const TruthRow& r : truth->rows) {
      path.push_back({r.x_m, r.y_m});
      speed.push_back({r.t_s - t0, r.speed_mps});
    }
    s.path = {std::move(path)};
    s.speed = {std::move(speed)};
    series.push_back(std::move(s));
  }
  if (!fixes.empty()) {
    Series s{"gnss", "GNSS fixes", "#8a8a8a", {}, {}, true};
    Line dots;
    uint64_t outside = 0;
    if (frame) {
      for (const GnssFixRecord& f : fixes) {
        auto p = frame->ToLocal(f.lat_deg, f.lon_deg);
        if (p) dots.push_back({p->x(), p->y()});
        else ++outside;
      }
    } else {
      // ENU about the start point: the truth's first row if it has lat/lon, else the first fix.
      double lat0 = fixes.front().lat_deg, lon0 = fixes.front().lon_deg, dx = 0.0, dy = 0.0;
      if (truth && truth->has_geodetic) {
        lat0 = truth->rows.front().lat_deg;
        lon0 = truth->rows.front().lon_deg;
        dx = truth->rows.front().x_m;
        dy = truth->rows.front().y_m;
      } else {
        s.legend += " (about the first fix)";
      }
      const GeographicLib::LocalCartesian enu(lat0, lon0, 0.0);
      for (const GnssFixRecord& f : fixes) {
        double x, y, z;
        enu.Forward(f.lat_deg, f.lon_deg, 0.0, x, y, z);
        if (std::isfinite(x) && std::isfinite(y)) dots.push_back({x + dx, y + dy});
        else ++outside;
      }
    }
    if (outside > 0) spdlog::warn("plot: {}: {} GNSS fixes outside the frame, left out", options.gnss_log.string(), outside);
    s.path = {std::move(dots)};
    series.push_back(std::move(s));
  }
  for (size_t k = 0; k < tracks.size(); ++k) {
    const Track& t = tracks[k];
    Series s{"track-" + std::to_string(k + 1), t.label, palette[k % 8], {}, {}, false};
    std::vector<Point> pose = t.pose;
    std::vector<double> pose_t = t.pose_t;
    if (!t.origin) {
      s.legend += " (start frame: no valid RIMODO_ORIGIN)";
    } else if (t.origin->frame.lat0_deg() != frame->lat0_deg() || t.origin->frame.lon0_deg() != frame->lon0_deg()) {
      // Another origin: through WGS84 into the common frame.
      s.legend += " (moved from its own origin)";
      std::vector<Point> moved;
      std::vector<double> moved_t;
      for (size_t i = 0; i < pose.size(); ++i) {
        auto geo = t.origin->frame.ToGeodetic(Eigen::Vector2d(pose[i].x, pose[i].y));
        if (!geo) continue;
        auto p = frame->ToLocal(geo->x(), geo->y());
        if (!p) continue;
        moved.push_back({p->x(), p->y()});
        moved_t.push_back(pose_t[i]);
      }
      if (moved.size() < pose.size()) {
        spdlog::warn("plot: {}: {} poses outside the common frame, left out", t.log.string(), pose.size() - moved.size());
      }
      pose = std::move(moved);
      pose_t = std::move(moved_t);
    }
    if (t.pose.empty() && t.speed.empty()) s.legend += " (no valid output)";
    s.path = SplitAtGaps(pose_t, pose);
    std::vector<Point> speed;
    for (size_t i = 0; i < t.speed.size(); ++i) speed.push_back({t.speed_t[i] - t0, t.speed[i]});
    s.speed = SplitAtGaps(t.speed_t, speed);
    series.push_back(std::move(s));
  }
  for (Series& s : series) {
    Decimate(&s.path, kMaxPointsPerLine);
    Decimate(&s.speed, kMaxPointsPerLine);
  }

  std::string title = options.title;
  if (title.empty()) {
    title = "rimodo";
    if (truth) title += " " + truth->path.string();
    for (const Track& t : tracks) title += " " + t.label;
  }
  const std::string svg = RenderSvg(title, frame_text, series);
  std::ofstream out(options.output_svg, std::ios::trunc);
  if (!out) return MakeError("cannot create " + options.output_svg.string());
  out << svg;
  out.flush();
  if (!out) return MakeError("write error on " + options.output_svg.string());
  return Status::Ok();
}

int RunPlot(const PlotOptions& options) {
  if (Status s = WritePlot(options); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }
  std::printf("rimodo plot: wrote %s\n", options.output_svg.string().c_str());
  return kExitSuccess;
}

}  // namespace rimodo::service
