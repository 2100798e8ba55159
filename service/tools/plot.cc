// rimodo plot: the truth, the GNSS fixes, the car's speedometer and rimodo's published pose, odom
// and speed as one SVG (or PNG), all in one frame (see truth.h): rimodo's local frame if any track
// has a valid RIMODO_ORIGIN, else the start point's. Panels (plot_svg.h draws them):
//   (a) the path, x-y at equal scales: truth, GNSS fixes, each track's map pose (RIMODO_POSE) and
//       odom track (RIMODO_ODOM, put on the truth as eval scores it, else by RIMODO_MAP_ODOM);
//   (b) speed against time: truth, the speedometer's 1 km/h staircase, each track;
//   (c) speed error: RIMODO_SPEED minus the truth at its instants, in the ±1σ and ±2σ bands of
//       the SPEED_STD_MPS sent with it, shaded where VALID=0;
//   (d) position error: |map pose - truth| and |odom - truth| against time;
//   then one panel per unit of the --signal MSG.SIG asked for.
#include <Eigen/Geometry>
#include <GeographicLib/LocalCartesian.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/plan.h"
#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/tools/plot_svg.h"
#include "service/tools/tool_commands.h"
#include "service/tools/truth.h"

namespace rimodo::service {

namespace {

using plot::Line;
using plot::LineSeries;
using plot::Panel;
using plot::Point;

constexpr size_t kMaxPointsPerLine = 4000;  // per series: every line of it together
constexpr double kGapS = 0.5;               // a longer gap between valid frames breaks the line
constexpr double kSignalGapS = 5.0;         // the same for a --signal (multiplexed pages are slower)
constexpr double kFadeAboveS = 600.0;       // a longer drive's path is drawn fading from early to late
constexpr double kFadeStretchS = 300.0;     // ... in stretches of about this long (at most kMaxStretches)
constexpr int kMaxStretches = 24;

struct SpeedSample {
  double t_s, speed_mps, std_mps;
  bool valid;
};

struct Track {
  std::string label;
  std::filesystem::path log;
  std::optional<OutputOrigin> origin;
  std::vector<double> pose_t;
  std::vector<Point> pose;  // valid RIMODO_POSE, map frame
  std::vector<SpeedSample> speed;  // every RIMODO_SPEED, VALID or not
  std::vector<std::pair<double, Eigen::Vector2d>> odom;  // valid RIMODO_ODOM, odom frame
  std::optional<Eigen::Vector3d> map_odom;  // the first valid RIMODO_MAP_ODOM: x_m, y_m, yaw_rad
};

// Splits at time gaps longer than gap_s.
std::vector<Line> SplitAtGaps(const std::vector<double>& t, const std::vector<Point>& p, double gap_s = kGapS) {
  std::vector<Line> lines;
  for (size_t i = 0; i < p.size(); ++i) {
    if (i == 0 || t[i] - t[i - 1] > gap_s) lines.emplace_back();
    lines.back().push_back(p[i]);
  }
  return lines;
}

// The stride that keeps `n` points to at most `max`.
size_t Stride(size_t n, size_t max) { return n <= max ? 1 : (n + max - 1) / max; }

// Keeps every k-th point (and each line's last) so that all lines together have at most `max` points.
template <typename T>
void Decimate(std::vector<std::vector<T>>* lines, size_t max) {
  size_t n = 0;
  for (const auto& l : *lines) n += l.size();
  const size_t stride = Stride(n, max);
  if (stride == 1) return;
  for (auto& l : *lines) {
    if (l.empty()) continue;
    std::vector<T> kept;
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
  auto is = [](const can::Frame& f, const dbc::Message* m) {
    return m != nullptr && f.id == m->id && f.extended == m->is_extended;
  };
  const dbc::Message* speed_msg = catalog.message(messages::MessageId::kRimodoSpeed);
  const dbc::Message* pose_msg = catalog.message(messages::MessageId::kRimodoPose);
  const dbc::Message* odom_msg = catalog.message(messages::MessageId::kRimodoOdom);
  const dbc::Message* map_odom_msg = catalog.message(messages::MessageId::kRimodoMapOdom);
  uint64_t speed_frames = 0, pose_frames = 0;
  while (auto f = reader->Next()) {
    const bool is_speed = is(f->frame, speed_msg), is_pose = is(f->frame, pose_msg);
    const bool is_odom = is(f->frame, odom_msg), is_map_odom = is(f->frame, map_odom_msg);
    if (!is_speed && !is_pose && !is_odom && !is_map_odom) continue;
    auto d = codec.Decode(f->frame);
    if (!d || d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) continue;
    const double t = static_cast<double>(f->t_ns) * 1e-9;
    if (is_speed) {
      ++speed_frames;
      if (const auto s = catalog.Decode<messages::RimodoSpeed>(*d)) {
        track.speed.push_back({t, s->speed_mps, s->speed_std_mps, s->valid});
      }
    } else if (is_pose) {
      ++pose_frames;
      const auto p = catalog.Decode<messages::RimodoPose>(*d);
      if (!p || !p->valid) continue;
      track.pose_t.push_back(t);
      track.pose.push_back({p->x_m, p->y_m});
    } else if (is_odom) {
      const auto o = catalog.Decode<messages::RimodoOdom>(*d);
      if (o && o->valid) track.odom.emplace_back(t, Eigen::Vector2d(o->x_m, o->y_m));
    } else if (!track.map_odom) {
      const auto m = catalog.Decode<messages::RimodoMapOdom>(*d);
      if (m && m->valid) track.map_odom = Eigen::Vector3d(m->x_m, m->y_m, m->yaw_rad);
    }
  }
  if (reader->failed()) return MakeError(reader->status().kind(), reader->status().message());
  if (speed_frames == 0 && pose_frames == 0) {
    return MakeError(ErrorKind::kInput,
                     track.log.string() + ": no RIMODO_SPEED or RIMODO_POSE frame: not a log of rimodo's output");
  }
  const bool any_valid_speed =
      std::any_of(track.speed.begin(), track.speed.end(), [](const SpeedSample& s) { return s.valid; });
  if (track.pose.empty() && !any_valid_speed) {
    spdlog::warn("plot: {}: no valid RIMODO_POSE ({} frames) or RIMODO_SPEED ({} frames)", track.log.string(),
                 pose_frames, speed_frames);
  }
  return track;
}

// --signal MSG.SIG: the message and signal in the DBCs given.
struct SignalRequest {
  std::string text;
  const dbc::Message* message = nullptr;
  const dbc::Signal* signal = nullptr;
  std::vector<double> t_s, value;
};

std::string MessageList(const std::vector<const dbc::Database*>& dbs) {
  std::string names;
  for (const dbc::Database* db : dbs) {
    for (const dbc::Message& m : db->messages()) names += (names.empty() ? "" : ", ") + m.name;
  }
  return names;
}

Expected<SignalRequest> FindSignal(const std::string& text, const std::vector<const dbc::Database*>& dbs) {
  const size_t dot = text.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == text.size()) {
    return MakeError(ErrorKind::kUsage, "--signal '" + text + "': expected MESSAGE.SIGNAL, e.g. RIMODO_STATUS.SPEEDO_SCALE");
  }
  const std::string msg = text.substr(0, dot), sig = text.substr(dot + 1);
  SignalRequest r;
  r.text = text;
  for (const dbc::Database* db : dbs) {
    if ((r.message = db->FindMessage(msg)) != nullptr) break;
  }
  if (r.message == nullptr) {
    return MakeError(ErrorKind::kUsage, "--signal " + text + ": no message " + msg + " in the DBCs; they have: " +
                                            MessageList(dbs));
  }
  r.signal = r.message->FindSignal(sig);
  if (r.signal == nullptr) {
    std::string names;
    for (const dbc::Signal& s : r.message->signals) names += (names.empty() ? "" : ", ") + s.name;
    return MakeError(ErrorKind::kUsage, "--signal " + text + ": " + msg + " has no signal " + sig + "; it has: " + names);
  }
  return r;
}

// Each request's values from the logs (frames of a message whose multiplexor does not select the
// signal are skipped; the CRC is not checked here: rimodo decode does that).
Status ReadSignals(const std::vector<std::filesystem::path>& logs, std::vector<SignalRequest>* requests) {
  std::map<const dbc::Message*, dbc::DecodePlan> plans;
  for (const SignalRequest& r : *requests) plans.try_emplace(r.message, *r.message);
  std::vector<dbc::DecodedSignal> out;
  for (const auto& log : logs) {
    auto reader = can::CandumpReader::Open(log);
    if (!reader) return MakeError(reader.kind(), reader.error());
    while (auto f = reader->Next()) {
      for (auto& [message, plan] : plans) {
        if (f->frame.id != message->id || f->frame.extended != message->is_extended) continue;
        out.resize(plan.signal_count());
        const size_t n = plan.DecodeInto(f->frame.payload(), out);
        for (SignalRequest& r : *requests) {
          if (r.message != message) continue;
          for (size_t i = 0; i < n; ++i) {
            if (out[i].signal == r.signal) {
              r.t_s.push_back(static_cast<double>(f->t_ns) * 1e-9);
              r.value.push_back(out[i].value);
            }
          }
        }
      }
    }
    if (reader->failed()) return MakeError(reader->status().kind(), reader->status().message());
  }
  return Status::Ok();
}

// The drive's stretches for the fading path: nullopt = one stretch (a short drive).
struct Fade {
  double t_begin = 0.0, t_end = 0.0;
  int stretches = 1;
  double Opacity(int k) const { return 0.25 + 0.75 * (k + 1) / stretches; }
  int StretchOf(double t) const {
    const int k = static_cast<int>((t - t_begin) / (t_end - t_begin) * stretches);
    return std::clamp(k, 0, stretches - 1);
  }
};

// A path series (t, p) into the panel: one LineSeries per stretch of the fade, decimated together.
void AddPath(Panel* panel, const LineSeries& base, const std::vector<double>& t, const std::vector<Point>& p,
             const Fade& fade) {
  std::vector<LineSeries> parts(static_cast<size_t>(fade.stretches), base);
  for (int k = 0; k < fade.stretches; ++k) parts[static_cast<size_t>(k)].opacity = base.opacity * (fade.stretches > 1 ? fade.Opacity(k) : 1.0);
  // Points per stretch; each stretch also takes the next one's first point, so that they join.
  std::vector<std::vector<double>> ts(parts.size());
  std::vector<std::vector<Point>> ps(parts.size());
  for (size_t i = 0; i < p.size(); ++i) {
    const size_t k = static_cast<size_t>(fade.StretchOf(t[i]));
    if (i > 0 && k > 0 && !ps[k - 1].empty() && ts[k].empty() && t[i] - ts[k - 1].back() <= kGapS) {
      ts[k - 1].push_back(t[i]);
      ps[k - 1].push_back(p[i]);
    }
    ts[k].push_back(t[i]);
    ps[k].push_back(p[i]);
  }
  size_t n = 0;
  for (size_t k = 0; k < parts.size(); ++k) {
    parts[k].lines = base.dots ? std::vector<Line>{ps[k]} : SplitAtGaps(ts[k], ps[k]);
    n += ps[k].size();
  }
  const size_t stride = Stride(n, kMaxPointsPerLine);
  for (size_t k = 0; k < parts.size(); ++k) {
    if (stride > 1) Decimate(&parts[k].lines, std::max<size_t>(1, ps[k].size() / stride));
    if (!parts[k].lines.empty()) panel->series.push_back(std::move(parts[k]));
  }
}

std::string Format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

// "husky-loop · 312 s · 1.42 km · 2023-11-14 22:13 UTC": the name of the drive (the folder
// `rimodo sim -o DIR` or a recording wrote its truth.csv and input.log into), its duration and
// distance (the truth's, else the first track's pose), its start date (the log's clock, if it is a
// date: candump -L stamps are UNIX time).
std::string MakeTitle(const std::string& name, double duration_s, double distance_m, double start_unix_s) {
  std::string title = name.empty() ? "rimodo" : name;
  if (duration_s > 0.0) title += " · " + Format(duration_s >= 100.0 ? "%.0f s" : "%.1f s", duration_s);
  if (distance_m > 0.0) {
    title += " · " + (distance_m >= 1000.0 ? Format("%.2f km", distance_m / 1000.0) : Format("%.0f m", distance_m));
  }
  if (start_unix_s > 946684800.0) {  // after 2000-01-01: a date, not a clock since boot
    const std::time_t t = static_cast<std::time_t>(start_unix_s);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[40];
    std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M UTC", &tm);
    title += std::string(" · ") + buf;
  }
  return title;
}

double PathLength(const std::vector<Point>& p) {
  double d = 0.0;
  for (size_t i = 1; i < p.size(); ++i) d += std::hypot(p[i].x - p[i - 1].x, p[i].y - p[i - 1].y);
  return d;
}

// The drive's name: the folder holding the first input given (the truth, the input log, a track's
// log, a --log).
std::string DriveName(const PlotOptions& o) {
  std::vector<std::filesystem::path> inputs{o.truth_csv, o.gnss_log};
  for (const std::string& spec : o.tracks) inputs.push_back(spec.substr(spec.find('=') + 1));
  inputs.insert(inputs.end(), o.signal_logs.begin(), o.signal_logs.end());
  for (const auto& p : inputs) {
    if (p.empty()) continue;
    const std::string dir = std::filesystem::absolute(p).parent_path().filename().string();
    if (!dir.empty() && dir != "." && dir != "/") return dir;
  }
  return "";
}

}  // namespace

Status WritePlot(const PlotOptions& options) {
  if (options.output_svg.empty()) return MakeError(ErrorKind::kUsage, "plot: no output file (-o plot.svg)");
  if (options.truth_csv.empty() && options.gnss_log.empty() && options.tracks.empty() && options.signals.empty()) {
    return MakeError(ErrorKind::kUsage, "plot: nothing to plot: give --truth, --input, --track or --signal");
  }
  ServiceConfig config;
  if (!options.config.empty()) {
    auto c = LoadConfig(options.config);
    if (!c) return MakeError(c.kind(), c.error());
    config = *c;
  }
  auto dbs = LoadDatabases(config);
  if (!dbs) return MakeError(dbs.kind(), dbs.error());
  const messages::Catalog& catalog = (*dbs)->catalog;

  // --signal first: a misspelt name fails before the logs are read.
  std::vector<dbc::Database> signal_dbs;
  for (const auto& path : options.signal_dbcs) {
    auto db = dbc::Database::LoadFile(path);
    if (!db) return MakeError(db.kind(), db.error());
    signal_dbs.push_back(std::move(db).value());
  }
  std::vector<const dbc::Database*> signal_db_ptrs;
  for (const dbc::Database& db : signal_dbs) signal_db_ptrs.push_back(&db);
  if (signal_db_ptrs.empty()) signal_db_ptrs = {&(*dbs)->rimodo, &(*dbs)->vehicle};
  std::vector<SignalRequest> signals;
  for (const std::string& text : options.signals) {
    auto r = FindSignal(text, signal_db_ptrs);
    if (!r) return MakeError(r.kind(), r.error());
    signals.push_back(std::move(r).value());
  }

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
  std::vector<SpeedometerRecord> speedometer;
  if (!options.gnss_log.empty()) {
    // An input log without GNSS (a dead-reckoning drive) still has its speedometer.
    auto f = ReadGnssFixes(options.gnss_log, catalog, /*require_fix=*/false);
    if (!f) return MakeError(f.kind(), f.error());
    fixes = std::move(f).value();
    if (fixes.empty()) spdlog::warn("plot: {}: no GNSS_FIX frame: no fixes drawn", options.gnss_log.string());
    auto s = ReadSpeedometer(options.gnss_log, catalog, /*require=*/false);
    if (!s) return MakeError(s.kind(), s.error());
    speedometer = std::move(s).value();
    if (speedometer.empty()) {
      spdlog::warn("plot: {}: no {} frame: no speedometer drawn (the config's [vehicle] speedometer_message)",
                   options.gnss_log.string(), config.speedometer_message);
    }
  }
  if (!signals.empty()) {
    std::vector<std::filesystem::path> logs = options.signal_logs;
    if (logs.empty()) {
      for (const Track& t : tracks) logs.push_back(t.log);
      if (!options.gnss_log.empty()) logs.push_back(options.gnss_log);
    }
    if (logs.empty()) return MakeError(ErrorKind::kUsage, "plot --signal: no log to read it from (--log OUT.log)");
    if (Status s = ReadSignals(logs, &signals); !s.ok()) return s;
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
  double t0 = INFINITY, t_last = -INFINITY;
  if (truth) {
    t0 = truth->rows.front().t_s;
    t_last = truth->rows.back().t_s;
  } else {
    auto span = [&](double t) {
      t0 = std::min(t0, t);
      t_last = std::max(t_last, t);
    };
    for (const Track& t : tracks) {
      for (const SpeedSample& s : t.speed) span(s.t_s);
      for (double ts : t.pose_t) span(ts);
    }
    for (const GnssFixRecord& f : fixes) span(f.t_s);
    for (const SpeedometerRecord& s : speedometer) span(s.t_s);
    for (const SignalRequest& r : signals) {
      for (double ts : r.t_s) span(ts);
    }
    if (!std::isfinite(t0)) t0 = t_last = 0.0;
  }
  Fade fade;
  if (t_last - t0 > kFadeAboveS) {
    fade.t_begin = t0;
    fade.t_end = t_last;
    fade.stretches = std::min(kMaxStretches, static_cast<int>(std::ceil((t_last - t0) / kFadeStretchS)));
  }

  plot::Figure fig;
  Panel path{.id = "path", .title = "(a) path", .x_label = "x, east (m)", .y_label = "y, north (m)",
             .height_px = 600, .equal_scales = true};
  Panel speed{.id = "speed", .title = "(b) speed", .x_label = "time since the start (s)", .y_label = "speed (m/s)",
              .height_px = 260, .include_zero = true};
  Panel speed_error{.id = "speed-error",
                    .title = "(c) speed error: rimodo - truth, in rimodo's sent ±1σ and ±2σ (SPEED_STD_MPS); "
                             "shaded: VALID=0",
                    .x_label = "time since the start (s)", .y_label = "speed error (m/s)", .height_px = 220,
                    .include_zero = true};
  Panel position_error{.id = "position-error", .title = "(d) position error against the truth",
                       .x_label = "time since the start (s)", .y_label = "position error (m)", .height_px = 220,
                       .include_zero = true};
  using Kind = plot::LegendEntry::Kind;

  const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
  std::vector<double> truth_t;
  std::vector<Point> truth_xy;
  double distance_m = 0.0;
  if (truth) {
    std::string legend = "truth";
    if (frame) {
      if (truth->has_geodetic) {
        if (Status st = ExpressInLocalFrame(*frame, &*truth); !st.ok()) return st;
      } else {
        spdlog::warn("plot: {} has no lat_deg,lon_deg columns: the truth is plotted in the start frame",
                     truth->path.string());
        legend += " (start frame: no lat/lon in the file)";
      }
    }
    Line v;
    for (const TruthRow& r : truth->rows) {
      truth_t.push_back(r.t_s);
      truth_xy.push_back({r.x_m, r.y_m});
      v.push_back({r.t_s - t0, r.speed_mps});
    }
    distance_m = PathLength(truth_xy);
    AddPath(&path, {.id = "truth", .colour = "#000000", .width_px = 2}, truth_t, truth_xy, fade);
    LineSeries s{.id = "truth", .colour = "#000000", .lines = {std::move(v)}, .width_px = 2};
    Decimate(&s.lines, kMaxPointsPerLine);
    speed.series.push_back(std::move(s));
    fig.legend.push_back({"truth", legend, "#000000", Kind::kLine});
  }
  if (!fixes.empty()) {
    std::string legend = "GNSS fixes";
    std::vector<Point> dots;
    std::vector<double> dots_t;
    uint64_t outside = 0;
    if (frame) {
      for (const GnssFixRecord& f : fixes) {
        auto p = frame->ToLocal(f.lat_deg, f.lon_deg);
        if (!p) {
          ++outside;
          continue;
        }
        dots.push_back({p->x(), p->y()});
        dots_t.push_back(f.t_s);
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
        legend += " (about the first fix)";
      }
      const GeographicLib::LocalCartesian enu(lat0, lon0, 0.0);
      for (const GnssFixRecord& f : fixes) {
        double x, y, z;
        enu.Forward(f.lat_deg, f.lon_deg, 0.0, x, y, z);
        if (!std::isfinite(x) || !std::isfinite(y)) {
          ++outside;
          continue;
        }
        dots.push_back({x + dx, y + dy});
        dots_t.push_back(f.t_s);
      }
    }
    if (outside > 0) {
      spdlog::warn("plot: {}: {} GNSS fixes outside the frame, left out", options.gnss_log.string(), outside);
    }
    AddPath(&path, {.id = "gnss", .colour = "#8a8a8a", .dots = true}, dots_t, dots, Fade{});
    fig.legend.push_back({"gnss", legend, "#8a8a8a", Kind::kDots});
  }
  if (!speedometer.empty()) {
    std::vector<double> t;
    std::vector<Point> v;
    for (const SpeedometerRecord& s : speedometer) {
      t.push_back(s.t_s);
      v.push_back({s.t_s - t0, s.speed_mps});
    }
    LineSeries s{.id = "speedometer", .colour = "#e08a00", .lines = SplitAtGaps(t, v), .width_px = 1,
                 .steps = true};
    Decimate(&s.lines, kMaxPointsPerLine / 2);  // a step line draws two points for each
    speed.series.push_back(std::move(s));
    fig.legend.push_back({"speedometer", "speedometer (" + config.speedometer_message + "." + config.speedometer_signal +
                                             ", 1 km/h steps)",
                          "#e08a00", Kind::kLine});
  }

  const double align_m = options.align_start_m > 0.0 ? options.align_start_m : 20.0;
  std::vector<double> abs_errors_mps, two_sigma_mps;  // for the speed error panel's y range
  bool any_band = false, any_invalid = false;
  for (size_t k = 0; k < tracks.size(); ++k) {
    const Track& t = tracks[k];
    const std::string id = "track-" + std::to_string(k + 1), colour = palette[k % 8];
    std::string legend = t.label;
    std::vector<Point> pose = t.pose;
    std::vector<double> pose_t = t.pose_t;
    bool own_frame = true;  // the pose is in the plot's frame as published
    if (!t.origin) {
      legend += " (start frame: no valid RIMODO_ORIGIN)";
    } else if (t.origin->frame.lat0_deg() != frame->lat0_deg() || t.origin->frame.lon0_deg() != frame->lon0_deg()) {
      // Another origin: through WGS84 into the common frame.
      legend += " (moved from its own origin)";
      own_frame = false;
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
    const bool any_valid_speed =
        std::any_of(t.speed.begin(), t.speed.end(), [](const SpeedSample& s) { return s.valid; });
    if (t.pose.empty() && !any_valid_speed) legend += " (no valid output)";
    AddPath(&path, {.id = id, .colour = colour}, pose_t, pose, fade);
    fig.legend.push_back({id, legend, colour, Kind::kLine});

    // The odom track: onto the truth as eval scores it, else by the first RIMODO_MAP_ODOM.
    std::vector<Point> odom;
    std::vector<double> odom_t;
    std::string odom_how;
    if (truth && !t.odom.empty()) {
      const StartChordAlignment a = AlignByStartChord(t.odom, truth->rows, align_m);
      if (a.aligned) {
        for (const auto& [ts, p] : t.odom) {
          const Eigen::Vector2d q = a.Apply(p);
          odom.push_back({q.x(), q.y()});
          odom_t.push_back(ts);
        }
        odom_how = "on the truth by its first " + Format("%.0f", align_m) + " m, as eval";
      } else {
        spdlog::warn("plot: {}: the odom track never moved {} m: not drawn", t.log.string(), align_m);
      }
    } else if (!t.odom.empty() && t.map_odom && own_frame) {
      const Eigen::Rotation2Dd r((*t.map_odom)(2));
      for (const auto& [ts, p] : t.odom) {
        const Eigen::Vector2d q = r * p + t.map_odom->head<2>();
        odom.push_back({q.x(), q.y()});
        odom_t.push_back(ts);
      }
      odom_how = "by the first RIMODO_MAP_ODOM";
    }
    if (!odom.empty()) {
      AddPath(&path, {.id = id + "-odom", .colour = colour, .width_px = 1, .dash = "5,3"}, odom_t, odom, fade);
      fig.legend.push_back({id + "-odom", t.label + " odom (RIMODO_ODOM, " + odom_how + ")", colour, Kind::kDashed});
    }

    // Speed, and its error against the truth with the std bands and the VALID=0 spans.
    std::vector<double> vt;
    std::vector<Point> v;
    std::vector<double> et;
    std::vector<Point> e;
    plot::Band band1{.id = id, .colour = colour, .opacity = 0.30, .sigma = 1};
    plot::Band band2{.id = id, .colour = colour, .opacity = 0.12, .sigma = 2};
    plot::Shading invalid{.id = id + "-invalid"};
    double invalid_since = NAN;  // t of the first frame of a VALID=0 stretch (NAN: none open)
    double last_et = -INFINITY;
    for (const SpeedSample& s : t.speed) {
      if (!s.valid) {
        if (std::isnan(invalid_since)) invalid_since = s.t_s - t0;
        continue;
      }
      if (!std::isnan(invalid_since)) {
        invalid.spans.push_back({invalid_since, s.t_s - t0});
        invalid_since = NAN;
      }
      vt.push_back(s.t_s);
      v.push_back({s.t_s - t0, s.speed_mps});
      if (!truth || s.t_s < truth->rows.front().t_s || s.t_s > truth->rows.back().t_s) continue;
      const double err = s.speed_mps - TruthAt(truth->rows, s.t_s).speed_mps;
      if (s.t_s - last_et > kGapS || band1.stretches.empty()) {
        band1.stretches.emplace_back();
        band2.stretches.emplace_back();
      }
      last_et = s.t_s;
      et.push_back(s.t_s);
      e.push_back({s.t_s - t0, err});
      band1.stretches.back().push_back({s.t_s - t0, -s.std_mps, s.std_mps});
      band2.stretches.back().push_back({s.t_s - t0, -2 * s.std_mps, 2 * s.std_mps});
      abs_errors_mps.push_back(std::abs(err));
      two_sigma_mps.push_back(2 * s.std_mps);
    }
    if (!std::isnan(invalid_since)) invalid.spans.push_back({invalid_since, t.speed.back().t_s - t0});
    LineSeries vs{.id = id, .colour = colour, .lines = SplitAtGaps(vt, v)};
    Decimate(&vs.lines, kMaxPointsPerLine);
    speed.series.push_back(std::move(vs));
    if (!e.empty()) {
      LineSeries es{.id = id, .colour = colour, .lines = SplitAtGaps(et, e), .width_px = 1};
      Decimate(&es.lines, kMaxPointsPerLine);
      Decimate(&band1.stretches, kMaxPointsPerLine);
      Decimate(&band2.stretches, kMaxPointsPerLine);
      speed_error.bands.push_back(std::move(band2));
      speed_error.bands.push_back(std::move(band1));
      speed_error.series.push_back(std::move(es));
      any_band = true;
    }
    if (!invalid.spans.empty() && truth) {
      speed_error.shadings.push_back(std::move(invalid));
      any_invalid = true;
    }

    // Position errors: the map pose where it is in the truth's frame, and the odom track as drawn.
    if (truth && (t.origin.has_value() == frame.has_value()) && (!frame || truth->has_geodetic)) {
      auto errors = [&](const std::vector<double>& ts, const std::vector<Point>& ps) {
        std::vector<double> tt;
        std::vector<Point> ee;
        for (size_t i = 0; i < ps.size(); ++i) {
          if (ts[i] < truth->rows.front().t_s || ts[i] > truth->rows.back().t_s) continue;
          const TruthRow r = TruthAt(truth->rows, ts[i]);
          tt.push_back(ts[i]);
          ee.push_back({ts[i] - t0, std::hypot(ps[i].x - r.x_m, ps[i].y - r.y_m)});
        }
        return SplitAtGaps(tt, ee);
      };
      LineSeries pe{.id = id, .colour = colour, .lines = errors(pose_t, pose), .width_px = 1.2};
      Decimate(&pe.lines, kMaxPointsPerLine);
      if (!pe.lines.empty()) position_error.series.push_back(std::move(pe));
      if (!odom.empty()) {
        LineSeries oe{.id = id + "-odom", .colour = colour, .lines = errors(odom_t, odom), .width_px = 1,
                      .dash = "5,3"};
        Decimate(&oe.lines, kMaxPointsPerLine);
        if (!oe.lines.empty()) position_error.series.push_back(std::move(oe));
      }
    }
    if (distance_m == 0.0) distance_m = PathLength(pose);
  }
  if (any_band) {
    // The y range: the errors' 99th percentile or the 2σ's 95th, the larger, so that a start-up
    // transient (σ 0.15 m/s while the filter settles) does not flatten the mm/s of the drive.
    auto quantile = [](std::vector<double> v, double q) {
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
      return v[k];
    };
    const double limit = 1.15 * std::max({quantile(abs_errors_mps, 0.99), quantile(two_sigma_mps, 0.95), 0.002});
    double largest = 0.0;
    for (double e : abs_errors_mps) largest = std::max(largest, e);
    for (double e : two_sigma_mps) largest = std::max(largest, e);
    if (largest > limit) {
      speed_error.y_limit = limit;
      speed_error.title += Format("; clipped at ±%.3f m/s", limit);
    }
    fig.legend.push_back({"band-1", "±1σ sent (SPEED_STD_MPS)", "#555555", Kind::kBox});
    fig.legend.push_back({"band-2", "±2σ sent", "#aaaaaa", Kind::kBox});
  }
  if (any_invalid) fig.legend.push_back({"invalid", "RIMODO_SPEED VALID=0", "#f4c7c3", Kind::kBox});
  if (fade.stretches > 1) {
    fig.legend.push_back({"fade", "path: fainter = earlier (" + std::to_string(fade.stretches) + " stretches of " +
                                      Format("%.0f", (t_last - t0) / fade.stretches) + " s)",
                          "#999999", Kind::kLine});
  }

  fig.panels.push_back(std::move(path));
  fig.panels.push_back(std::move(speed));
  fig.panels.push_back(std::move(speed_error));
  fig.panels.push_back(std::move(position_error));

  // --signal: one panel per unit, in the order first asked.
  std::vector<std::string> units;
  for (const SignalRequest& r : signals) {
    if (std::find(units.begin(), units.end(), r.signal->unit) == units.end()) units.push_back(r.signal->unit);
    if (r.value.empty()) spdlog::warn("plot --signal {}: no frame of {} in the logs", r.text, r.message->name);
  }
  for (size_t u = 0; u < units.size(); ++u) {
    Panel p{.id = "signal-" + std::to_string(u + 1),
            .x_label = "time since the start (s)",
            .y_label = units[u].empty() ? "value" : units[u],
            .height_px = 180};
    std::string names;
    for (size_t i = 0; i < signals.size(); ++i) {
      const SignalRequest& r = signals[i];
      if (r.signal->unit != units[u]) continue;
      const std::string id = "signal-" + r.text, colour = palette[(i + 3) % 8];
      std::vector<Point> v;
      for (size_t j = 0; j < r.value.size(); ++j) v.push_back({r.t_s[j] - t0, r.value[j]});
      LineSeries s{.id = id, .colour = colour, .lines = SplitAtGaps(r.t_s, v, kSignalGapS), .width_px = 1.2};
      Decimate(&s.lines, kMaxPointsPerLine);
      p.series.push_back(std::move(s));
      names += (names.empty() ? "" : ", ") + r.text;
      fig.legend.push_back({id, r.text, colour, Kind::kLine});
    }
    p.title = "(?) " + names + (units[u].empty() ? "" : " (" + units[u] + ")");
    fig.panels.push_back(std::move(p));
  }
  // Letters in the order drawn: a panel with nothing in it is left out.
  {
    char next = 'a';
    for (Panel& p : fig.panels) {
      if (p.empty()) continue;
      const size_t close = p.title.find(") ");
      if (p.title.rfind("(", 0) == 0 && close != std::string::npos) p.title = std::string("(") + next + p.title.substr(close);
      ++next;
    }
  }

  fig.title = options.title.empty() ? MakeTitle(DriveName(options), t_last - t0, distance_m, t0) : options.title;
  const bool has_path = !fig.panels.front().empty();
  fig.subtitle = has_path ? frame_text : "";
  const std::string svg = plot::RenderSvg(fig);
  std::string ext = options.output_svg.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".png") return plot::WritePng(svg, options.output_svg);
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
