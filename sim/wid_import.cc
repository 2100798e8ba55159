#include "sim/wid_import.h"

#include <GeographicLib/LocalCartesian.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <vector>

#include "can/candump_log.h"
#include "sim/frame_log.h"
#include "sim/sensor_frames.h"
#include "can/message_codec.h"

namespace rimodo::sim {

namespace {

// A numeric CSV with a header; "nan" is a number (WID marks lost samples so).
struct Csv {
  std::map<std::string, size_t> column;
  std::vector<std::vector<double>> rows;
  std::filesystem::path path;

  Expected<size_t> Col(const std::string& name) const {
    auto it = column.find(name);
    if (it == column.end()) return MakeError(path.string() + ": no column '" + name + "'");
    return it->second;
  }
};

Expected<Csv> ReadCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return MakeError("cannot open " + path.string());
  Csv csv;
  csv.path = path;
  std::string line;
  if (!std::getline(in, line)) return MakeError(path.string() + ":1: empty file, a header was expected");
  {
    std::stringstream ss(line);
    std::string name;
    for (size_t i = 0; std::getline(ss, name, ','); ++i) {
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      csv.column[name] = i;
    }
  }
  const size_t n = csv.column.size();
  for (size_t line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty() || line == "\r") continue;
    std::vector<double> row;
    row.reserve(n);
    const char* p = line.c_str();
    while (true) {
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(p, &end);
      if (end == p || errno == ERANGE) {
        return MakeError(path.string() + ":" + std::to_string(line_no) + ": column " + std::to_string(row.size() + 1) +
                         " is not a number");
      }
      row.push_back(v);
      p = end;
      if (*p == ',') {
        ++p;
        continue;
      }
      if (*p != '\0' && *p != '\r') {
        return MakeError(path.string() + ":" + std::to_string(line_no) + ": unexpected '" + std::string(1, *p) + "'");
      }
      break;
    }
    if (row.size() != n) {
      return MakeError(path.string() + ":" + std::to_string(line_no) + ": " + std::to_string(row.size()) +
                       " columns, the header has " + std::to_string(n));
    }
    csv.rows.push_back(std::move(row));
  }
  if (csv.rows.empty()) return MakeError(path.string() + ": no rows");
  return csv;
}

// Linear interpolation of column c of time-sorted rows (time in column 0), clamped at the ends.
double Interpolate(const std::vector<std::vector<double>>& rows, size_t tc, size_t c, double t) {
  auto it = std::lower_bound(rows.begin(), rows.end(), t, [&](const std::vector<double>& r, double v) { return r[tc] < v; });
  if (it == rows.begin()) return rows.front()[c];
  if (it == rows.end()) return rows.back()[c];
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double f = (t - a[tc]) / (b[tc] - a[tc]);
  return a[c] + f * (b[c] - a[c]);
}

}  // namespace

Expected<WidImportSummary> ImportWid(const std::filesystem::path& trial_dir, const WidImportOptions& options,
                                     const dbc::Database& rimodo_dbc, const dbc::Database& vehicle_dbc,
                                     const std::filesystem::path& out_dir) {
  auto wheels = ReadCsv(trial_dir / "wheels.csv");
  if (!wheels) return MakeError(wheels.error());
  auto gnss = ReadCsv(trial_dir / "gnss.csv");
  if (!gnss) return MakeError(gnss.error());
  auto ref = ReadCsv(trial_dir / "truth.csv");
  if (!ref) return MakeError(ref.error());

  // Columns, by name.
  std::map<std::string, size_t> w;
  for (const char* name : {"t_s", "rl_gx_radps", "rl_gy_radps", "rl_gz_radps", "rl_ax_mps2", "rl_ay_mps2", "rl_az_mps2",
                           "rl_flag", "rr_gx_radps", "rr_gy_radps", "rr_gz_radps", "rr_ax_mps2", "rr_ay_mps2",
                           "rr_az_mps2", "rr_flag"}) {
    auto c = wheels->Col(name);
    if (!c) return MakeError(c.error());
    w[name] = *c;
  }
  std::map<std::string, size_t> g, r;
  for (const char* name : {"t_s", "lat_deg", "lon_deg"}) {
    auto c = gnss->Col(name);
    if (!c) return MakeError(c.error());
    g[name] = *c;
  }
  for (const char* name : {"t_s", "x_east_m", "y_north_m", "speed_mps", "yaw_rad", "path_m"}) {
    auto c = ref->Col(name);
    if (!c) return MakeError(c.error());
    r[name] = *c;
  }
  if (gnss->rows.size() != ref->rows.size()) {
    return MakeError(trial_dir.string() + ": gnss.csv and truth.csv must have a row per fix each (" +
                     std::to_string(gnss->rows.size()) + " vs " + std::to_string(ref->rows.size()) + ")");
  }

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return MakeError("cannot create " + out_dir.string() + ": " + ec.message());

  SensorFrames frames(rimodo_dbc, vehicle_dbc, options.speedometer_message, options.speedometer_signal);
  if (!frames.status().ok()) return MakeError(frames.status().message());
  FrameLog log(options.epoch_s);
  // Signed as the wheel gateway would (SecOC, the demo key): rimodo checks it with [security].
  if (Status s = log.SignWith(rimodo_dbc, dbc::kDemoSecOcKey); !s.ok()) return MakeError(s.message());
  auto stamp = [&](double t) { return log.Stamp(t); };
  auto push = [&](double t, const Expected<can::Frame>& f) { return log.Push(t, f); };

  WidImportSummary summary;
  const double t_end = std::min(wheels->rows.back()[w["t_s"]], ref->rows.back()[r["t_s"]]);
  summary.duration_s = t_end;
  summary.distance_m = ref->rows.back()[r["path_m"]];

  // The rear wheels' hub sensors at their sample instants; corrupt and lost samples left out.
  // Each side's columns, looked up once: gyro x/y/z, accel x/y/z, flag.
  struct SideColumns {
    size_t v[6];
    size_t flag;
  };
  SideColumns cols[2];
  const char* prefix[2] = {"rl_", "rr_"};
  const char* value_names[6] = {"gx_radps", "gy_radps", "gz_radps", "ax_mps2", "ay_mps2", "az_mps2"};
  for (int side = 0; side < 2; ++side) {
    for (int c = 0; c < 6; ++c) cols[side].v[c] = w[std::string(prefix[side]) + value_names[c]];
    cols[side].flag = w[std::string(prefix[side]) + "flag"];
  }
  const messages::Side sides[2] = {messages::Side::kLeft, messages::Side::kRight};
  const size_t t_col = w["t_s"];
  for (size_t k = 0; k < wheels->rows.size(); ++k) {
    const auto& row = wheels->rows[k];
    const double t = row[t_col];
    if (t < 0.0) continue;
    ++summary.samples;
    for (int side = 0; side < 2; ++side) {
      const SideColumns& sc = cols[side];
      double v[6];
      bool finite = true;
      for (int c = 0; c < 6; ++c) finite = std::isfinite(v[c] = row[sc.v[c]]) && finite;
      if (row[sc.flag] != 0.0 || !finite) {
        ++summary.samples_left_out;
        continue;
      }
      const int counter = static_cast<int>(k % 8);
      Status s = push(t, frames.Gyro({sides[side], v[0], v[1], v[2], counter, false}));
      if (!s.ok()) return MakeError(s.message());
      s = push(t + 50e-6, frames.Accel({sides[side], v[3], v[4], v[5], counter}));
      if (!s.ok()) return MakeError(s.message());
    }
  }

  // The chassis sensor (body.csv, z up) as the car's ESC yaw-rate sensor on the vehicle CAN: its
  // z rate as the ESC would send it, at 50 Hz, each frame the newest good sample
  // yaw_rate_latency_s old, quantised by the DBC (0.01 deg/s). Its bias is the sensor's own
  // (about 0.0045 rad/s): nothing is added. Older trials without body.csv have none.
  const bool have_body = std::filesystem::exists(trial_dir / "body.csv");
  if (have_body) {
    auto body = ReadCsv(trial_dir / "body.csv");
    if (!body) return MakeError(body.error());
    auto tc = body->Col("t_s"), gz = body->Col("gz_radps"), fl = body->Col("flag");
    if (!tc) return MakeError(tc.error());
    if (!gz) return MakeError(gz.error());
    if (!fl) return MakeError(fl.error());
    size_t next = 0;
    std::optional<double> newest;
    for (uint32_t k = 0;; ++k) {
      const double t = 0.007 + k * 0.02;
      if (t > t_end) break;
      for (; next < body->rows.size() && body->rows[next][*tc] <= t - options.yaw_rate_latency_s; ++next) {
        const auto& row = body->rows[next];
        if (row[*fl] == 0.0 && std::isfinite(row[*gz])) newest = row[*gz];
      }
      if (!newest) continue;
      Status s = push(t, frames.YawRate(*newest * 180.0 / M_PI));
      if (!s.ok()) return MakeError(s.message());
      ++summary.yaw_rate_frames;
    }
  }

  // The speedometer the car does not have in the dataset: the RTK speed, delayed, scaled high and
  // truncated, at 50 Hz (the simulator's SpeedometerModel, with a +1..+3 % scale).
  {
    std::mt19937_64 rng(StreamSeed(options.seed, 40));
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const SpeedometerModel& m = options.speedometer;
    const double scale = m.scale_min + (m.scale_max - m.scale_min) * uni(rng);
    const double delay = m.delay_min_s + (m.delay_max_s - m.delay_min_s) * uni(rng);
    summary.speedometer_scale = scale;
    summary.speedometer_delay_s = delay;
    for (uint32_t k = 0;; ++k) {
      const double t = 0.003 + k / m.rate_hz;
      if (t > t_end) break;
      const double v = Interpolate(ref->rows, r["t_s"], r["speed_mps"], t - delay);
      Status s = push(t, frames.Speedometer(SpeedometerKph(m, v, scale)));
      if (!s.ok()) return MakeError(s.message());
    }
  }

  // A consumer receiver: each RTK fix plus the simulator's GNSS error, GNSS_STATUS after it, then
  // the Doppler velocity (GNSS_VEL) from the reference's speed and heading plus white noise.
  {
    const auto& first = gnss->rows.front();
    GeographicLib::LocalCartesian local(first[g["lat_deg"]], first[g["lon_deg"]], 0.0);
    GnssErrorProcess error(options.gnss, options.seed);
    GnssVelocityNoise velocity(options.gnss, options.seed);
    double prev_t = first[g["t_s"]] - 1.0 / options.gnss.rate_hz;
    for (const auto& row : gnss->rows) {
      const double t = row[g["t_s"]];
      if (t > t_end) break;
      const auto e = error.Step(t, std::max(t - prev_t, 1e-3));
      prev_t = t;
      if (!e) continue;
      double x, y, z, lat, lon, h;
      local.Forward(row[g["lat_deg"]], row[g["lon_deg"]], 0.0, x, y, z);
      local.Reverse(x + e->east_m, y + e->north_m, 0.0, lat, lon, h);
      std::optional<std::pair<double, double>> speed_course;
      if (options.gnss.velocity) {
        // The Doppler velocity from the reference's speed and heading at the fix.
        speed_course = velocity.Step(Interpolate(ref->rows, r["t_s"], r["speed_mps"], t),
                                     Interpolate(ref->rows, r["t_s"], r["yaw_rad"], t));
      }
      if (Status s = frames.GnssEpoch(t, lat, lon, options.gnss, *e, speed_course, push); !s.ok()) {
        return MakeError(s.message());
      }
      ++summary.fixes;
    }
    summary.gnss_multipath_events = error.multipath_events();
    summary.gnss_outages = error.outages();
  }

  if (Status s = log.Write(out_dir / "input.log", options.iface); !s.ok()) return MakeError(s.message());
  summary.frames = log.size();

  // The reference in the simulator's truth format: ENU from the first fix, and the RTK lat/lon so
  // that rimodo eval can put it in rimodo's own frame.
  {
    std::ofstream csv(out_dir / "truth.csv", std::ios::trunc);
    if (!csv) return MakeError("cannot create " + (out_dir / "truth.csv").string());
    csv << "t_s,x_m,y_m,yaw_rad,speed_mps,lat_deg,lon_deg\n";
    char line[200];
    for (size_t i = 0; i < ref->rows.size(); ++i) {
      const auto& rr = ref->rows[i];
      const double t = rr[r["t_s"]];
      if (t < 0.0 || t > t_end) continue;
      const int64_t ns = stamp(t);
      std::snprintf(line, sizeof(line), "%lld.%06lld,%.4f,%.4f,%.5f,%.4f,%.9f,%.9f\n",
                    static_cast<long long>(ns / 1'000'000'000LL), static_cast<long long>((ns % 1'000'000'000LL) / 1000),
                    rr[r["x_east_m"]], rr[r["y_north_m"]], rr[r["yaw_rad"]], rr[r["speed_mps"]],
                    gnss->rows[i][g["lat_deg"]], gnss->rows[i][g["lon_deg"]]);
      csv << line;
    }
    csv.flush();
    if (!csv) return MakeError("write error on " + (out_dir / "truth.csv").string());
  }

  // The car's config: its specification, never the radii meta.json fitted against the reference.
  {
    std::ofstream toml(out_dir / "rimodo.toml", std::ios::trunc);
    if (!toml) return MakeError("cannot create " + (out_dir / "rimodo.toml").string());
    toml << "# rimodo for WID's Skoda Roomster, written by `rimodo sim --from-wid` (seed " << options.seed << ").\n"
         << "# The tyre's nominal radius and a nominal rear track: rimodo finds the rolling radius itself.\n"
         << "[can]\ninterfaces = [\"" << options.iface << "\"]\noutput_interface = \"" << options.iface << "\"\n\n"
         << "[vehicle]\ntrack_m = " << options.nominal_track_m << "\n\n"
         << "# The hub sensors' spin axis is z, out of the car on both sides: forward is +z left, -z right.\n"
         << "[wheels.left]\nradius_m = " << options.nominal_radius_m << "\naxle_sign = 1\n\n"
         << "[wheels.right]\nradius_m = " << options.nominal_radius_m << "\naxle_sign = -1\n\n"
         << "# Xsens DOT at 120 Hz.\n[sensor]\ngyro_rate_hz = 120.0\n\n"
         << (have_body ? "# No compass in the dataset: the heading from the car's yaw-rate sensor (body.csv as YAW_RATE).\n"
                       "[heading]\nsource = \"yaw_rate\"\n\n"
                     : "# No compass in the dataset: the heading from the rear wheels' difference (eq. 16). The wheel\n"
                       "# gyros' x/y yaw rate is worse on these hub sensors (their tilt leaks the spin into x/y).\n"
                       "[heading]\nsource = \"wheels\"\n\n")
         << "[localization]\nuse_compass = false\n";
    toml.flush();
    if (!toml) return MakeError("write error on " + (out_dir / "rimodo.toml").string());
  }
  return summary;
}

}  // namespace rimodo::sim
