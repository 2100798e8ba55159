#include "service/tools/truth.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>

#include <Eigen/Geometry>

#include "can/candump_log.h"
#include "can/message_codec.h"

namespace rimodo::service {

namespace {

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  for (;;) {
    const size_t comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

// A finite number filling the whole field (surrounding blanks allowed).
bool ParseNumber(std::string_view field, double* out) {
  while (!field.empty() && (field.front() == ' ' || field.front() == '\t')) field.remove_prefix(1);
  while (!field.empty() && (field.back() == ' ' || field.back() == '\t')) field.remove_suffix(1);
  if (field.empty()) return false;
  const std::string s(field);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

int ColumnIndex(const std::vector<std::string_view>& header, std::string_view name) {
  const auto it = std::find(header.begin(), header.end(), name);
  return it == header.end() ? -1 : static_cast<int>(it - header.begin());
}

}  // namespace

Expected<Truth> ReadTruth(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return MakeError("cannot read " + path.string());
  Expected<Truth> truth = ParseTruth(in, path.string());
  if (truth) truth->path = path;
  return truth;
}

Expected<Truth> ParseTruth(std::istream& in, const std::string& name) {
  const std::string where = name + ":";
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.rfind("t_s,x_m,y_m,yaw_rad,speed_mps", 0) != 0) {
    return MakeError(ErrorKind::kInput, where + "1: not a truth.csv header (expected t_s,x_m,y_m,yaw_rad,speed_mps,...)");
  }
  const std::string header_text = line;
  const std::vector<std::string_view> header = SplitCommas(header_text);
  const int bias_l = ColumnIndex(header, "bias_l_radps"), bias_r = ColumnIndex(header, "bias_r_radps");
  const int lat = ColumnIndex(header, "lat_deg"), lon = ColumnIndex(header, "lon_deg");
  Truth truth;
  truth.path = name;
  truth.has_geodetic = lat >= 0 && lon >= 0;
  std::vector<double> v(header.size());
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string_view> fields = SplitCommas(line);
    if (fields.size() != header.size()) {
      return MakeError(ErrorKind::kInput, where + std::to_string(n) + ": " + std::to_string(fields.size()) +
                                              " columns, the header has " + std::to_string(header.size()));
    }
    for (size_t i = 0; i < fields.size(); ++i) {
      if (!ParseNumber(fields[i], &v[i])) {
        return MakeError(ErrorKind::kInput, where + std::to_string(n) + ": " + std::string(header[i]) +
                                                " is not a finite number: '" + std::string(fields[i]) + "'");
      }
    }
    TruthRow r;
    r.t_s = v[0];
    r.x_m = v[1];
    r.y_m = v[2];
    r.yaw_rad = v[3];
    r.speed_mps = v[4];
    if (bias_l >= 0 && bias_r >= 0) {
      r.bias_l = v[bias_l];
      r.bias_r = v[bias_r];
    }
    if (truth.has_geodetic) {
      r.lat_deg = v[lat];
      r.lon_deg = v[lon];
      if (std::abs(r.lat_deg) > 90.0 || std::abs(r.lon_deg) > 540.0) {
        return MakeError(ErrorKind::kInput, where + std::to_string(n) + ": lat_deg, lon_deg out of range");
      }
    }
    r.line = n;
    if (!truth.rows.empty() && r.t_s <= truth.rows.back().t_s) {
      return MakeError(ErrorKind::kInput,
                       where + std::to_string(n) + ": t_s " + std::string(fields[0]) + " is not after the row before's");
    }
    truth.rows.push_back(r);
  }
  if (in.bad()) return MakeError("read error on " + name);
  if (truth.rows.size() < 2) return MakeError(ErrorKind::kInput, where + " fewer than two rows");
  return truth;
}

TruthRow TruthAt(const std::vector<TruthRow>& rows, double t_s) {
  auto it = std::lower_bound(rows.begin(), rows.end(), t_s, [](const TruthRow& r, double t) { return r.t_s < t; });
  if (it == rows.begin()) return rows.front();
  if (it == rows.end()) return rows.back();
  const TruthRow& b = *it;
  const TruthRow& a = *(it - 1);
  const double u = (t_s - a.t_s) / (b.t_s - a.t_s);
  TruthRow r = a;
  r.t_s = t_s;
  r.x_m = a.x_m + u * (b.x_m - a.x_m);
  r.y_m = a.y_m + u * (b.y_m - a.y_m);
  r.yaw_rad = a.yaw_rad + u * std::remainder(b.yaw_rad - a.yaw_rad, 2.0 * M_PI);
  r.speed_mps = a.speed_mps + u * (b.speed_mps - a.speed_mps);
  return r;
}

Status ExpressInLocalFrame(const estimator::LocalFrame& frame, Truth* truth) {
  if (!truth->has_geodetic) {
    return MakeError(ErrorKind::kInput,
                     truth->path.string() + " has no lat_deg,lon_deg columns, needed to put the truth in the output's " +
                     "frame (RIMODO_ORIGIN: UTM " + frame.ZoneName() + " about " + std::to_string(frame.lat0_deg()) +
                     ", " + std::to_string(frame.lon0_deg()) + "); write it again with this rimodo's sim");
  }
  for (TruthRow& r : truth->rows) {
    auto p = frame.ToLocal(r.lat_deg, r.lon_deg);
    if (!p) return MakeError(ErrorKind::kInput, truth->path.string() + ":" + std::to_string(r.line) + ": " + p.error());
    auto gamma = frame.ConvergenceRad(r.lat_deg, r.lon_deg);
    if (!gamma) {
      return MakeError(ErrorKind::kInput, truth->path.string() + ":" + std::to_string(r.line) + ": " + gamma.error());
    }
    r.x_m = p->x();
    r.y_m = p->y();
    r.yaw_rad = std::remainder(r.yaw_rad + *gamma, 2.0 * M_PI);
    if (r.yaw_rad <= -M_PI) r.yaw_rad += 2.0 * M_PI;
  }
  return Status::Ok();
}

Expected<std::optional<OutputOrigin>> ReadOutputOrigin(const std::filesystem::path& log,
                                                       const messages::Catalog& catalog) {
  const dbc::Message* origin_msg = catalog.message(messages::MessageId::kRimodoOrigin);
  if (origin_msg == nullptr) return MakeError(ErrorKind::kConfig, "the rimodo DBC has no message RIMODO_ORIGIN");
  auto reader = can::CandumpReader::Open(log);
  if (!reader) return MakeError(reader.kind(), reader.error());
  can::MessageCodec codec(catalog.database(messages::Bus::kRimodo));
  std::optional<OutputOrigin> out;
  double lat0 = 0.0, lon0 = 0.0;
  while (auto f = reader->Next()) {
    if (f->frame.id != origin_msg->id || f->frame.extended != origin_msg->is_extended) continue;
    auto d = codec.Decode(f->frame);
    if (!d || d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) continue;
    const auto origin = catalog.Decode<messages::RimodoOrigin>(*d);
    if (!origin || !origin->valid) continue;
    const double lat = origin->lat_deg, lon = origin->lon_deg;
    if (out) {
      out->other_values += lat != lat0 || lon != lon0;
      continue;
    }
    auto frame = estimator::LocalFrame::At(lat, lon);
    if (!frame) {
      return MakeError(ErrorKind::kInput,
                       log.string() + ": RIMODO_ORIGIN at " + can::Describe(f->frame) + ": " + frame.error());
    }
    lat0 = lat;
    lon0 = lon;
    out = OutputOrigin{std::move(frame).value(), f->t_ns, 0};
  }
  if (reader->failed()) return MakeError(reader->status().kind(), reader->status().message());
  return out;
}

namespace {

// Every intact frame (its CRC good, long enough) of one message in a log, decoded to its
// messages-layer type T: fn(frame, value).
template <typename T, typename Fn>
Status ForEachMessage(const std::filesystem::path& log, const messages::Catalog& catalog, const dbc::Message& msg,
                      messages::Bus bus, Fn&& fn) {
  auto reader = can::CandumpReader::Open(log);
  if (!reader) return MakeError(reader.kind(), reader.error());
  can::MessageCodec codec(catalog.database(bus));
  while (auto f = reader->Next()) {
    if (f->frame.id != msg.id || f->frame.extended != msg.is_extended) continue;
    auto d = codec.Decode(f->frame);
    if (!d || d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) continue;
    if (const auto v = catalog.Decode<T>(*d)) fn(*f, *v);
  }
  if (reader->failed()) return MakeError(reader->status().kind(), reader->status().message());
  return Status::Ok();
}

}  // namespace

Expected<std::vector<GnssFixRecord>> ReadGnssFixes(const std::filesystem::path& log, const messages::Catalog& catalog,
                                                   bool require_fix) {
  const dbc::Message* fix_msg = catalog.message(messages::MessageId::kGnssFix);
  if (fix_msg == nullptr) return MakeError(ErrorKind::kConfig, "the DBC has no GNSS_FIX");
  std::vector<GnssFixRecord> fixes;
  const Status s = ForEachMessage<messages::GnssFix>(log, catalog, *fix_msg, messages::Bus::kRimodo,
                                                     [&](const can::TimedFrame& f, const messages::GnssFix& fix) {
                                                       fixes.push_back({static_cast<double>(f.t_ns) * 1e-9, fix.lat_deg, fix.lon_deg});
                                                     });
  if (!s.ok()) return MakeError(s.kind(), s.message());
  if (fixes.empty() && require_fix) return MakeError(ErrorKind::kInput, log.string() + ": no GNSS_FIX frame");
  return fixes;
}

Expected<std::vector<SpeedometerRecord>> ReadSpeedometer(const std::filesystem::path& log, const messages::Catalog& catalog,
                                                         bool require) {
  const dbc::Message* msg = catalog.message(messages::MessageId::kSpeedometer);
  if (msg == nullptr) {
    if (!require) return std::vector<SpeedometerRecord>{};
    return MakeError(ErrorKind::kConfig, "the vehicle DBC has no speedometer message");
  }
  std::vector<SpeedometerRecord> out;
  const Status s = ForEachMessage<messages::Speedometer>(log, catalog, *msg, messages::Bus::kVehicle,
                                                         [&](const can::TimedFrame& f, const messages::Speedometer& v) {
                                                           out.push_back({static_cast<double>(f.t_ns) * 1e-9, v.speed_kph / 3.6});
                                                         });
  if (!s.ok()) return MakeError(s.kind(), s.message());
  if (out.empty() && require) return MakeError(ErrorKind::kInput, log.string() + ": no speedometer frame (" + msg->name + ")");
  return out;
}

Eigen::Vector2d StartChordAlignment::Apply(const Eigen::Vector2d& p) const {
  return Eigen::Rotation2Dd(angle_rad) * (p - p0) + q0;
}

StartChordAlignment AlignByStartChord(const std::vector<std::pair<double, Eigen::Vector2d>>& track,
                                      const std::vector<TruthRow>& truth, double align_m) {
  StartChordAlignment a;
  if (track.empty() || truth.empty()) return a;
  auto truth_xy = [&](double t) {
    const TruthRow r = TruthAt(truth, t);
    return Eigen::Vector2d(r.x_m, r.y_m);
  };
  a.p0 = track.front().second;
  a.q0 = truth_xy(track.front().first);
  for (const auto& [t, p] : track) {
    const Eigen::Vector2d q = truth_xy(t);
    if ((q - a.q0).norm() >= align_m && (p - a.p0).norm() > 0.5 * align_m) {
      a.angle_rad = std::atan2((q - a.q0).y(), (q - a.q0).x()) - std::atan2((p - a.p0).y(), (p - a.p0).x());
      a.aligned = true;
      break;
    }
  }
  return a;
}

}  // namespace rimodo::service
