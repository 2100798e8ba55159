// truth.csv as `rimodo sim` writes it (sim/recording.h), read for `rimodo eval` and `rimodo plot`,
// and the frame a recorded output log's pose is in (RIMODO_ORIGIN).
//
// The truth's x_m, y_m, yaw_rad are ENU about the scenario's origin, which is also where the drive
// starts, i.e. the frame of a pose published without a valid RIMODO_ORIGIN. With a valid one the
// pose is in estimator::LocalFrame about the origin's (LAT_DEG, LON_DEG); ExpressInLocalFrame puts
// the truth there from its lat_deg, lon_deg columns.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "estimator/local_frame.h"

namespace rimodo::service {

struct TruthRow {
  double t_s = 0.0, x_m = 0.0, y_m = 0.0, yaw_rad = 0.0, speed_mps = 0.0;
  double bias_l = NAN, bias_r = NAN;    // bias_l_radps, bias_r_radps, when the file has them
  double lat_deg = NAN, lon_deg = NAN;  // when the file has them
  int line = 0;                         // in the file, for error messages
};

struct Truth {
  std::filesystem::path path;
  std::vector<TruthRow> rows;  // t_s strictly increasing, at least two
  bool has_geodetic = false;   // the lat_deg, lon_deg columns
};

// Reads truth.csv: a header starting t_s,x_m,y_m,yaw_rad,speed_mps, then one row of finite numbers
// per line, as many as the header has columns. Errors name file:line.
Expected<Truth> ReadTruth(const std::filesystem::path& path);
// The same from a stream; `name` stands for the file in errors.
Expected<Truth> ParseTruth(std::istream& in, const std::string& name);

// The truth linearly interpolated at t_s (clamped to the ends); bias and lat/lon from the row before.
TruthRow TruthAt(const std::vector<TruthRow>& rows, double t_s);

// Re-expresses x, y and yaw in `frame`: x, y = frame.ToLocal(lat, lon), yaw += the meridian
// convergence there (wrapped to (-pi, pi]). Fails, naming the file, if the truth has no lat/lon.
Status ExpressInLocalFrame(const estimator::LocalFrame& frame, Truth* truth);

// The first valid RIMODO_ORIGIN of a candump -L log, decoded with `rimodo_dbc`.
struct OutputOrigin {
  estimator::LocalFrame frame;
  int64_t first_t_ns = 0;     // when it was first valid
  uint64_t other_values = 0;  // later valid frames naming another origin (not expected: rimodo anchors once)
};
// nullopt if the log has none with VALID=1. Fails if the log cannot be read, has a malformed frame
// line ("file:line: why", ErrorKind::kInput) or the origin is not a valid position.
Expected<std::optional<OutputOrigin>> ReadOutputOrigin(const std::filesystem::path& log,
                                                       const messages::Catalog& catalog);

// The GNSS_FIX positions of a candump -L log (an input log), in order; frames with a bad CRC are
// left out. Fails if the log cannot be read, has a malformed line (ErrorKind::kInput) or, when
// require_fix, holds no fix (a plot of a drive without GNSS takes none).
struct GnssFixRecord {
  double t_s, lat_deg, lon_deg;
};
Expected<std::vector<GnssFixRecord>> ReadGnssFixes(const std::filesystem::path& log, const messages::Catalog& catalog,
                                                   bool require_fix = true);

// The odom frame (RIMODO_ODOM) starts where rimodo started, its x along the heading it started
// with: unobservable without a compass. It is put onto the truth as eval scores its drift: turned
// about the track's first point by the chord of its first align_m metres and moved onto the truth
// there, p -> R(angle) (p - p0) + q0. `track` is (t on the truth's clock, p_odom), in order.
struct StartChordAlignment {
  bool aligned = false;  // false: the track never moved align_m (and the truth with it)
  double angle_rad = 0.0;
  Eigen::Vector2d p0 = Eigen::Vector2d::Zero(), q0 = Eigen::Vector2d::Zero();
  Eigen::Vector2d Apply(const Eigen::Vector2d& p) const;
};
StartChordAlignment AlignByStartChord(const std::vector<std::pair<double, Eigen::Vector2d>>& track,
                                      const std::vector<TruthRow>& truth, double align_m);

// The car's speedometer readings of an input log (the config's [vehicle] speedometer message and
// signal, through the catalog), in m/s as read: what a controller without rimodo would act on.
// Fails as ReadGnssFixes does, and if `require` when there is no reading (eval scores them; a
// plot draws what there is).
struct SpeedometerRecord {
  double t_s, speed_mps;
};
Expected<std::vector<SpeedometerRecord>> ReadSpeedometer(const std::filesystem::path& log, const messages::Catalog& catalog,
                                                         bool require = true);

}  // namespace rimodo::service
