#include <Eigen/Geometry>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <climits>
#include <fstream>
#include <optional>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "estimator/dead_reckoning.h"
#include "service/tools/tool_commands.h"
#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/tools/truth.h"

namespace rimodo::service {

namespace {

// The recorded clock against the input's (canplayer restamps every frame with the time of play),
// from the whole input log: every input frame whose bytes occur once in it is looked for in the
// recorded log, and the offset (recorded - input) is the median over those found. So one lost or
// repeated frame cannot move it, and frames lost on the bus are counted.
struct ClockAlignment {
  int64_t offset_ns = 0;
  uint64_t input_frames = 0;    // frames in the input log
  uint64_t unique_frames = 0;   // of them, with bytes (id, payload) that occur once
  uint64_t found = 0;           // of those, found in the recording
  int64_t spread_ns = 0;        // median absolute deviation of the found frames' offsets
};

uint64_t FrameKey(const can::Frame& f) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto mix = [&](uint8_t b) { h = (h ^ b) * 1099511628211ull; };
  for (int i = 0; i < 4; ++i) mix(static_cast<uint8_t>(f.id >> (8 * i)));
  mix(static_cast<uint8_t>(f.extended | f.fd << 1 | f.remote << 2 | f.error << 3));
  mix(f.len);
  for (uint8_t i = 0; i < f.len; ++i) mix(f.data[i]);
  return h;
}

Expected<ClockAlignment> AlignClocks(const std::filesystem::path& input_log, const std::filesystem::path& recorded_log) {
  auto in = can::CandumpReader::Open(input_log);
  if (!in) return MakeError(in.kind(), in.error());
  std::vector<std::pair<uint64_t, int64_t>> keys;  // (key, t_ns)
  while (auto f = in->Next()) keys.emplace_back(FrameKey(f->frame), f->t_ns);
  if (in->failed()) return MakeError(in->status().kind(), in->status().message());
  if (keys.empty()) return MakeError(ErrorKind::kInput, input_log.string() + ": no frame");
  ClockAlignment out;
  out.input_frames = keys.size();
  std::sort(keys.begin(), keys.end());
  std::vector<std::pair<uint64_t, int64_t>> unique;
  for (size_t i = 0; i < keys.size();) {
    size_t j = i + 1;
    while (j < keys.size() && keys[j].first == keys[i].first) ++j;
    if (j == i + 1) unique.push_back(keys[i]);
    i = j;
  }
  keys.clear();
  keys.shrink_to_fit();
  out.unique_frames = unique.size();
  auto rec = can::CandumpReader::Open(recorded_log);
  if (!rec) return MakeError(rec.kind(), rec.error());
  std::vector<int64_t> offsets;
  while (auto f = rec->Next()) {
    const uint64_t key = FrameKey(f->frame);
    auto it = std::lower_bound(unique.begin(), unique.end(), std::pair<uint64_t, int64_t>{key, INT64_MIN});
    if (it != unique.end() && it->first == key) offsets.push_back(f->t_ns - it->second);
  }
  if (rec->failed()) return MakeError(rec->status().kind(), rec->status().message());
  if (offsets.empty()) {
    return MakeError(ErrorKind::kInput, "none of the " + std::to_string(out.unique_frames) + " distinct frames of " +
                                            input_log.string() + " is in " + recorded_log.string() +
                                            ": it was not recorded while that log played");
  }
  out.found = offsets.size();
  std::nth_element(offsets.begin(), offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2), offsets.end());
  out.offset_ns = offsets[offsets.size() / 2];
  for (int64_t& o : offsets) o = std::abs(o - out.offset_ns);
  std::nth_element(offsets.begin(), offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2), offsets.end());
  out.spread_ns = offsets[offsets.size() / 2];
  return out;
}

// RIMODO_ODOM against the truth: the odom frame starts where rimodo started, its x along the
// heading it started with, so it is scored as the issue states its drift: turned and moved onto the
// truth by the chord of its first align_m metres (the unobservable start heading taken out), then
// the final and the largest position error.
struct OdomScore {
  uint64_t frames = 0, valid = 0;
  double rmse_m = 0.0, final_m = 0.0, max_m = 0.0, align_deg = 0.0;
  bool aligned = false;
};
// track: the valid RIMODO_ODOM frames as (t on the truth's clock, p_odom), from the main pass.
OdomScore ScoreOdom(const std::vector<std::pair<double, Eigen::Vector2d>>& track, uint64_t frames,
                    const std::vector<TruthRow>& truth, double align_m) {
  OdomScore score;
  score.frames = frames;
  score.valid = track.size();
  if (track.empty()) return score;
  const StartChordAlignment alignment = AlignByStartChord(track, truth, align_m);
  score.aligned = alignment.aligned;
  if (!score.aligned) return score;
  score.align_deg = estimator::WrapAngle(alignment.angle_rad) * 180.0 / M_PI;
  double se = 0.0;
  for (const auto& [t, p] : track) {
    const TruthRow r = TruthAt(truth, t);
    const double e = (alignment.Apply(p) - Eigen::Vector2d(r.x_m, r.y_m)).norm();
    se += e * e;
    score.max_m = std::max(score.max_m, e);
    score.final_m = e;
  }
  score.rmse_m = std::sqrt(se / static_cast<double>(track.size()));
  return score;
}

}  // namespace

int RunEval(const EvalOptions& options) {
  ServiceConfig config;
  if (!options.config.empty()) {
    auto c = LoadConfig(options.config);
    if (!c) {
      spdlog::error("{}", c.error());
      return ExitCode(c.kind());
    }
    config = *c;
  }
  auto dbs = LoadDatabases(config);
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(dbs.kind());
  }
  auto truth_file = ReadTruth(options.truth_csv);
  if (!truth_file) {
    spdlog::error("{}", truth_file.error());
    return ExitCode(truth_file.kind());
  }
  // With a valid RIMODO_ORIGIN the pose is in rimodo's local frame (UTM about the origin), not in
  // the truth's ENU about the start: score it there.
  auto origin = ReadOutputOrigin(options.output_log, (*dbs)->catalog);
  if (!origin) {
    spdlog::error("{}", origin.error());
    return ExitCode(origin.kind());
  }
  std::string frame_text = "start point (no valid RIMODO_ORIGIN): the truth's x, y, yaw as written";
  std::string frame_json = "start";
  if (*origin) {
    const estimator::LocalFrame& frame = (*origin)->frame;
    if (Status s = ExpressInLocalFrame(frame, &*truth_file); !s.ok()) {
      spdlog::error("eval: {}", s.message());
      return ExitCode(s);
    }
    char text[160];
    std::snprintf(text, sizeof(text), "UTM %s about %.7f, %.7f (RIMODO_ORIGIN); the truth from its lat/lon",
                  frame.ZoneName().c_str(), frame.lat0_deg(), frame.lon0_deg());
    frame_text = text;
    std::snprintf(text, sizeof(text), "utm %s %.7f %.7f", frame.ZoneName().c_str(), frame.lat0_deg(), frame.lon0_deg());
    frame_json = text;
    if ((*origin)->other_values > 0) {
      spdlog::warn("eval: {} names {} other origins after the first; scoring in the first", options.output_log.string(),
                   (*origin)->other_values);
    }
  }
  const std::vector<TruthRow>* truth = &truth_file->rows;
  auto reader = can::CandumpReader::Open(options.output_log);
  if (!reader) {
    spdlog::error("{}", reader.error());
    return ExitCode(reader.kind());
  }
  int64_t offset_ns = 0;
  std::optional<ClockAlignment> clock;
  if (!options.input_log.empty()) {
    auto aligned_clock = AlignClocks(options.input_log, options.output_log);
    if (!aligned_clock) {
      spdlog::error("{}", aligned_clock.error());
      return ExitCode(aligned_clock.kind());
    }
    clock = *aligned_clock;
    offset_ns = clock->offset_ns;
    const double found_pct = 100.0 * static_cast<double>(clock->found) / static_cast<double>(clock->unique_frames);
    if (found_pct < 99.0) {
      spdlog::warn("eval --input: only {} of the {} distinct input frames ({:.1f} %) are in {}: frames lost on the bus, "
                   "or the recording started late or stopped early", clock->found, clock->unique_frames, found_pct,
                   options.output_log.string());
    }
  }
  can::MessageCodec codec((*dbs)->rimodo);
  const messages::Catalog& catalog = (*dbs)->catalog;
  const dbc::Message* speed_msg = catalog.message(messages::MessageId::kRimodoSpeed);
  const dbc::Message* pose_msg = catalog.message(messages::MessageId::kRimodoPose);
  const dbc::Message* odom_msg = catalog.message(messages::MessageId::kRimodoOdom);
  // RIMODO_POSE_STD: the std the last pose was sent with (it follows its RIMODO_POSE), to count
  // the valid poses whose error is beyond 3 sigma (an honest std has few) and for --errors-csv.
  const dbc::Message* pose_std_msg = catalog.message(messages::MessageId::kRimodoPoseStd);
  struct PoseError {
    double t = 0.0, ex = 0.0, ey = 0.0;
    bool pending = false;
  };
  PoseError pose_error;  // the last valid pose's, until its RIMODO_POSE_STD
  uint64_t pose_scored = 0, pose_beyond_3sigma = 0;
  std::FILE* errors_csv = nullptr;
  if (!options.errors_csv.empty()) {
    errors_csv = std::fopen(options.errors_csv.c_str(), "w");
    if (errors_csv == nullptr) {
      spdlog::error("eval --errors-csv: cannot write {}", options.errors_csv.string());
      return ExitCode(ErrorKind::kRuntime);
    }
    std::fprintf(errors_csv, "t_s,err_x_m,err_y_m,std_x_m,std_y_m\n");
  }
  struct CloseCsv {
    std::FILE*& f;
    ~CloseCsv() {
      if (f != nullptr) std::fclose(f);
    }
  } close_csv{errors_csv};
  std::vector<std::pair<double, Eigen::Vector2d>> odom_track;  // valid RIMODO_ODOM: (t, p_odom)
  uint64_t odom_frames = 0;
  // --align-start-m: p -> R(a) (p - p0) + q0, yaw + a, where p0, q0 are the track's and the truth's
  // first valid points and a turns the track's chord to the truth's over the first align_start_m.
  double align_a = 0.0;
  Eigen::Vector2d align_p0 = Eigen::Vector2d::Zero(), align_q0 = Eigen::Vector2d::Zero();
  bool aligned = false;
  if (options.align_start_m > 0.0 && !*origin) {
    auto pre = can::CandumpReader::Open(options.output_log);
    if (!pre) {
      spdlog::error("{}", pre.error());
      return ExitCode(pre.kind());
    }
    can::MessageCodec pre_codec((*dbs)->rimodo);
    std::optional<std::pair<Eigen::Vector2d, Eigen::Vector2d>> first;  // track, truth
    while (auto f = pre->Next()) {
      if (f->frame.id != pose_msg->id) continue;
      auto d = pre_codec.Decode(f->frame);
      if (!d) continue;
      const auto pose = catalog.Decode<messages::RimodoPose>(*d);
      if (!pose || !pose->valid) continue;
      const TruthRow tr = TruthAt(*truth, estimator::ToSeconds(f->t_ns - offset_ns));
      const Eigen::Vector2d p(pose->x_m, pose->y_m);
      const Eigen::Vector2d q(tr.x_m, tr.y_m);
      if (!first) first = std::pair{p, q};
      if ((q - first->second).norm() >= options.align_start_m && (p - first->first).norm() > 0.5 * options.align_start_m) {
        const Eigen::Vector2d dp = p - first->first, dq = q - first->second;
        align_a = std::atan2(dq.y(), dq.x()) - std::atan2(dp.y(), dp.x());
        align_p0 = first->first;
        align_q0 = first->second;
        aligned = true;
        break;
      }
    }
    if (!aligned) {
      spdlog::error("eval: {}: the track never moved {} m, nothing to align it by", options.output_log.string(),
                    options.align_start_m);
      return ExitCode(ErrorKind::kInput);
    }
    char text[160];
    std::snprintf(text, sizeof(text), "start point, turned by %.1f deg onto the truth by its first %.0f m (--align-start-m)",
                  align_a * 180.0 / M_PI, options.align_start_m);
    frame_text = text;
    frame_json = "start aligned";
  }
  const Eigen::Rotation2Dd align_r(align_a);
  const dbc::Message* status_msg = catalog.message(messages::MessageId::kRimodoStatus);
  const dbc::Message* wheels_msg = catalog.message(messages::MessageId::kRimodoWheels);
  // The wheels alone: RIMODO_WHEELS' bias-removed wheel speeds, their mean, before the fusion with
  // the speedometer (scored over the same time as the fused speed's valid frames).
  double wheels_se = 0.0;
  uint64_t wheels_n = 0;
  // What the output covers of the truth: its first and last frame of RIMODO_SPEED or RIMODO_POSE.
  std::optional<double> out_t0, out_t1;
  std::vector<double> speed_abs_err, speed_t, speed_est;
  double yaw_se = 0.0, max_pos_err = 0.0, bias_err_sum = 0.0;
  uint64_t bias_n = 0;
  uint64_t speed_frames = 0, speed_valid = 0, pose_frames = 0, pose_valid = 0, bad_e2e = 0;
  double speed_se = 0.0, pose_se = 0.0, dist_rimodo = 0.0;
  std::optional<TruthRow> last_pose;
  double first_t = 0.0, last_t = 0.0;
  // --window: the pose's error at the window's first valid frame and its largest in the window.
  const bool windowed = options.window_to_s > options.window_from_s;
  const double window_t0 = truth->front().t_s + options.window_from_s, window_t1 = truth->front().t_s + options.window_to_s;
  std::optional<double> window_start_err;
  Eigen::Vector2d window_start_e = Eigen::Vector2d::Zero();
  double window_max_err = 0.0, window_drift = 0.0, window_last_t = 0.0;
  while (auto f = reader->Next()) {
    const bool is_speed = f->frame.id == speed_msg->id;
    const bool is_pose = f->frame.id == pose_msg->id;
    const bool is_status = f->frame.id == status_msg->id;
    const bool is_odom = odom_msg && f->frame.id == odom_msg->id;
    const bool is_pose_std = pose_std_msg && f->frame.id == pose_std_msg->id;
    const bool is_wheels = wheels_msg && f->frame.id == wheels_msg->id;
    if (!is_speed && !is_pose && !is_status && !is_odom && !is_pose_std && !is_wheels) continue;
    auto d = codec.Decode(f->frame);
    if (!d) continue;
    if (d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) {
      ++bad_e2e;
      continue;
    }
    const double t = estimator::ToSeconds(f->t_ns - offset_ns);
    if (is_speed || is_pose) {
      if (!out_t0) out_t0 = t;
      out_t1 = t;
    }
    if (is_wheels) {
      if (const auto w = catalog.Decode<messages::RimodoWheels>(*d); w && speed_valid > 0) {
        const double e = 0.5 * (w->left_mps + w->right_mps) - TruthAt(*truth, t).speed_mps;
        wheels_se += e * e;
        ++wheels_n;
      }
      continue;
    }
    if (is_pose_std) {
      const auto ps = catalog.Decode<messages::RimodoPoseStd>(*d);
      if (ps && pose_error.pending) {
        ++pose_scored;
        if (std::abs(pose_error.ex) > 3.0 * ps->x_std_m || std::abs(pose_error.ey) > 3.0 * ps->y_std_m) ++pose_beyond_3sigma;
        if (errors_csv != nullptr) {
          std::fprintf(errors_csv, "%.3f,%.4f,%.4f,%.4f,%.4f\n", pose_error.t - truth->front().t_s, pose_error.ex,
                       pose_error.ey, ps->x_std_m, ps->y_std_m);
        }
      }
      pose_error.pending = false;
      continue;
    }
    if (is_odom) {
      ++odom_frames;
      if (const auto o = catalog.Decode<messages::RimodoOdom>(*d); o && o->valid) {
        odom_track.emplace_back(t, Eigen::Vector2d(o->x_m, o->y_m));
      }
      continue;
    }
    const TruthRow tr = TruthAt(*truth, t);
    if (is_status) {
      // Bias error against the simulator's true bias (pages 1 and 2), when the truth has it.
      const auto wheel = catalog.Decode<messages::RimodoStatusWheel>(*d);
      if (!wheel) continue;  // another page
      const double true_bias = wheel->side == messages::Side::kLeft ? tr.bias_l : tr.bias_r;
      if (!std::isnan(true_bias)) {
        bias_err_sum += std::abs(wheel->gyro_bias_radps - true_bias);
        ++bias_n;
      }
      continue;
    }
    if (is_speed) {
      ++speed_frames;
      const auto speed = catalog.Decode<messages::RimodoSpeed>(*d);
      if (!speed || !speed->valid) continue;
      ++speed_valid;
      const double v = speed->speed_mps;
      const double e = v - tr.speed_mps;
      speed_se += e * e;
      speed_abs_err.push_back(std::abs(e));
      speed_t.push_back(t);
      speed_est.push_back(v);
    } else {
      ++pose_frames;
      const auto pose = catalog.Decode<messages::RimodoPose>(*d);
      if (!pose || !pose->valid) continue;
      ++pose_valid;
      TruthRow p;
      p.t_s = t;
      p.x_m = pose->x_m;
      p.y_m = pose->y_m;
      p.yaw_rad = pose->yaw_rad;
      if (aligned) {
        const Eigen::Vector2d q = align_r * (Eigen::Vector2d(p.x_m, p.y_m) - align_p0) + align_q0;
        p.x_m = q.x();
        p.y_m = q.y();
        p.yaw_rad = estimator::WrapAngle(p.yaw_rad + align_a);
      }
      pose_se += std::pow(p.x_m - tr.x_m, 2) + std::pow(p.y_m - tr.y_m, 2);
      pose_error = PoseError{t, p.x_m - tr.x_m, p.y_m - tr.y_m, true};
      max_pos_err = std::max(max_pos_err, std::hypot(p.x_m - tr.x_m, p.y_m - tr.y_m));
      if (windowed && t >= window_t0 && t <= window_t1) {
        const Eigen::Vector2d ev(p.x_m - tr.x_m, p.y_m - tr.y_m);
        if (!window_start_err) {
          window_start_err = ev.norm();
          window_start_e = ev;
        }
        window_max_err = std::max(window_max_err, ev.norm());
        window_drift = std::max(window_drift, (ev - window_start_e).norm());  // how far it moved off
        window_last_t = t;
      }
      yaw_se += std::pow(estimator::WrapAngle(p.yaw_rad - tr.yaw_rad), 2);
      if (last_pose) dist_rimodo += std::hypot(p.x_m - last_pose->x_m, p.y_m - last_pose->y_m);
      else first_t = t;
      last_pose = p;
      last_t = t;
    }
  }
  if (reader->failed()) {
    spdlog::error("{}", reader->status().message());
    return ExitCode(reader->status());
  }
  // The distance the truth drove while the output covered it (the %s are of it), and how much of the
  // truth that is: a log of half the drive is scored over its half, and said so.
  double dist_truth = 0.0;
  const double truth_t0 = truth->front().t_s, truth_t1 = truth->back().t_s;
  const double cover_t0 = std::max(truth_t0, out_t0.value_or(truth_t0)), cover_t1 = std::min(truth_t1, out_t1.value_or(truth_t1));
  for (size_t i = 1; i < truth->size(); ++i) {
    if ((*truth)[i - 1].t_s < cover_t0 || (*truth)[i].t_s > cover_t1) continue;
    dist_truth += std::hypot((*truth)[i].x_m - (*truth)[i - 1].x_m, (*truth)[i].y_m - (*truth)[i - 1].y_m);
  }
  const double coverage = truth_t1 > truth_t0 ? std::max(0.0, cover_t1 - cover_t0) / (truth_t1 - truth_t0) : 1.0;
  if (coverage < 0.98) {
    spdlog::warn("eval: {} covers {:.1f}-{:.1f} s of the truth's {:.1f} s ({:.0f} %): every figure is over that part only",
                 options.output_log.string(), cover_t0 - truth_t0, cover_t1 - truth_t0, truth_t1 - truth_t0,
                 100.0 * coverage);
  }
  // The distance the truth drove in the window.
  double window_dist = 0.0;
  for (size_t i = 1; windowed && i < truth->size(); ++i) {
    const TruthRow& a = (*truth)[i - 1];
    const TruthRow& b = (*truth)[i];
    if (a.t_s >= window_t0 && b.t_s <= window_t1) window_dist += std::hypot(b.x_m - a.x_m, b.y_m - a.y_m);
  }
  if (windowed && !window_start_err) {
    spdlog::error("eval --window {}:{}: {} has no valid RIMODO_POSE in it", options.window_from_s, options.window_to_s,
                  options.output_log.string());
    return ExitCode(ErrorKind::kInput);
  }
  if (speed_valid == 0 || pose_valid == 0) {
    spdlog::error("eval: {} has no valid RIMODO_SPEED ({} frames) or RIMODO_POSE ({} frames)",
                  options.output_log.string(), speed_frames, pose_frames);
    return ExitCode(ErrorKind::kInput);
  }
  const TruthRow end = TruthAt(*truth, last_t);
  const double final_err = std::hypot(last_pose->x_m - end.x_m, last_pose->y_m - end.y_m);
  std::vector<double> sorted = speed_abs_err;
  std::sort(sorted.begin(), sorted.end());
  const double p95 = sorted[static_cast<size_t>(0.95 * static_cast<double>(sorted.size() - 1))];
  // Speed lag: the delay of the truth (0..500 ms, 10 ms steps) that best matches the output.
  double best = 1e18, lag_s = 0.0;
  for (int k = 0; k <= 50; ++k) {
    double se = 0.0;
    for (size_t i = 0; i < speed_t.size(); ++i) se += std::pow(speed_est[i] - TruthAt(*truth, speed_t[i] - 0.01 * k).speed_mps, 2);
    if (se < best) {
      best = se;
      lag_s = 0.01 * k;
    }
  }
  const OdomScore odom_score =
      ScoreOdom(odom_track, odom_frames, *truth, options.align_start_m > 0.0 ? options.align_start_m : 20.0);
  const OdomScore* odom = &odom_score;
  auto pct = [&](double m) { return dist_truth > 0 ? 100.0 * m / dist_truth : 0.0; };
  // --gnss: the receiver's fixes against the truth, in the pose's frame.
  std::optional<std::pair<double, size_t>> gnss_rmse;  // RMSE, fixes
  if (!options.gnss_log.empty()) {
    if (!*origin) {
      spdlog::error("eval --gnss: {} has no valid RIMODO_ORIGIN to express the fixes in", options.output_log.string());
      return ExitCode(ErrorKind::kInput);
    }
    auto fixes = ReadGnssFixes(options.gnss_log, (*dbs)->catalog);
    if (!fixes) {
      spdlog::error("eval --gnss: {}", fixes.error());
      return ExitCode(fixes.kind());
    }
    double se = 0.0;
    size_t n = 0;
    for (const GnssFixRecord& f : *fixes) {
      if (f.t_s < truth->front().t_s || f.t_s > truth->back().t_s) continue;
      auto p = (*origin)->frame.ToLocal(f.lat_deg, f.lon_deg);
      if (!p) continue;
      const TruthRow tr = TruthAt(*truth, f.t_s);
      se += std::pow(p->x() - tr.x_m, 2) + std::pow(p->y() - tr.y_m, 2);
      ++n;
    }
    if (n > 0) gnss_rmse = std::pair{std::sqrt(se / static_cast<double>(n)), n};
  }
  // --speedometer: the car's own speedometer readings against the truth (what a controller without
  // rimodo would act on), over the part the output covers.
  std::optional<std::pair<double, size_t>> speedometer_rmse;  // RMSE, readings
  if (!options.speedometer_log.empty()) {
    auto readings = ReadSpeedometer(options.speedometer_log, catalog);
    if (!readings) {
      spdlog::error("eval --speedometer: {}", readings.error());
      return ExitCode(readings.kind());
    }
    double se = 0.0;
    size_t n = 0;
    for (const SpeedometerRecord& r : *readings) {
      if (r.t_s < cover_t0 || r.t_s > cover_t1) continue;
      se += std::pow(r.speed_mps - TruthAt(*truth, r.t_s).speed_mps, 2);
      ++n;
    }
    if (n > 0) speedometer_rmse = std::pair{std::sqrt(se / static_cast<double>(n)), n};
  }
  const double speed_rmse = std::sqrt(speed_se / static_cast<double>(speed_valid));
  const std::optional<double> wheels_rmse =
      wheels_n > 0 ? std::optional<double>(std::sqrt(wheels_se / static_cast<double>(wheels_n))) : std::nullopt;
  if (options.json) {
    using Json = nlohmann::ordered_json;
    auto optional = [](const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); };
    Json j;
    j["speed_rmse_mps"] = speed_rmse;
    j["speed_p95_mps"] = p95;
    j["speed_lag_s"] = lag_s;
    j["yaw_rmse_rad"] = std::sqrt(yaw_se / static_cast<double>(pose_valid));
    j["position_rmse_m"] = std::sqrt(pose_se / static_cast<double>(pose_valid));
    j["dr_final_error_pct"] = pct(final_err);
    j["dr_max_error_pct"] = pct(max_pos_err);
    j["distance_m"] = dist_truth;
    j["coverage"] = coverage;
    j["bias_error_radps"] = optional(bias_n ? std::optional<double>(bias_err_sum / static_cast<double>(bias_n)) : std::nullopt);
    j["speed_frames"] = speed_frames;
    j["speed_valid"] = speed_valid;
    j["pose_valid"] = pose_valid;
    j["wheels_speed_rmse_mps"] = optional(wheels_rmse);
    j["speedometer_speed_rmse_mps"] = optional(speedometer_rmse ? std::optional<double>(speedometer_rmse->first) : std::nullopt);
    j["gnss_rmse_m"] = optional(gnss_rmse ? std::optional<double>(gnss_rmse->first) : std::nullopt);
    j["frame"] = frame_json;
    j["odom_valid"] = odom->valid;
    j["odom_final_error_pct"] = optional(odom->aligned ? std::optional<double>(pct(odom->final_m)) : std::nullopt);
    j["odom_max_error_pct"] = optional(odom->aligned ? std::optional<double>(pct(odom->max_m)) : std::nullopt);
    j["odom_rmse_m"] = optional(odom->aligned ? std::optional<double>(odom->rmse_m) : std::nullopt);
    j["pose_std_scored"] = pose_scored;
    j["pose_beyond_3sigma"] = pose_beyond_3sigma;
    if (clock) {
      j["clock_offset_s"] = static_cast<double>(clock->offset_ns) * 1e-9;
      j["input_frames_found"] = clock->found;
      j["input_frames_distinct"] = clock->unique_frames;
    }
    if (windowed) {
      j["window_from_s"] = options.window_from_s;
      j["window_to_s"] = options.window_to_s;
      j["window_start_error_m"] = *window_start_err;
      j["window_max_error_m"] = window_max_err;
      j["window_drift_m"] = window_drift;
      j["window_distance_m"] = window_dist;
      j["window_drift_pct"] = window_dist > 0 ? 100.0 * window_drift / window_dist : 0.0;
    }
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("rimodo eval: %s against %s\n", options.output_log.string().c_str(), options.truth_csv.string().c_str());
  std::printf("  frame                %s\n", frame_text.c_str());
  std::printf("  distance driven      %8.1f m (truth), %.1f m (rimodo pose)\n", dist_truth, dist_rimodo);
  std::printf("  speed RMSE           %8.4f m/s over %llu valid RIMODO_SPEED frames (%llu in all)\n",
              std::sqrt(speed_se / static_cast<double>(speed_valid)), static_cast<unsigned long long>(speed_valid),
              static_cast<unsigned long long>(speed_frames));
  std::printf("  position RMSE        %8.3f m over %llu valid RIMODO_POSE frames (%.1f s)\n",
              std::sqrt(pose_se / static_cast<double>(pose_valid)), static_cast<unsigned long long>(pose_valid),
              last_t - first_t);
  std::printf("  final position error %8.3f m (%.2f %% of the distance)\n", final_err,
              dist_truth > 0 ? 100.0 * final_err / dist_truth : 0.0);
  std::printf("  final yaw error      %8.4f rad\n", std::abs(estimator::WrapAngle(last_pose->yaw_rad - end.yaw_rad)));
  std::printf("  speed p95 error      %8.4f m/s, lag %.2f s; yaw RMSE %.4f rad; max position error %.2f %% of distance\n",
              p95, lag_s, std::sqrt(yaw_se / static_cast<double>(pose_valid)),
              dist_truth > 0 ? 100.0 * max_pos_err / dist_truth : 0.0);
  if (wheels_rmse) {
    // Not "speed RMSE": scripts take rimodo's from the line that says so.
    std::printf("  wheels alone         %8.4f m/s RMS speed error (RIMODO_WHEELS' mean, before the speedometer fusion)\n",
                *wheels_rmse);
  }
  if (speedometer_rmse) {
    std::printf("  speedometer alone    %8.4f m/s RMS speed error over %zu readings (the car's own, %s)\n", speedometer_rmse->first,
                speedometer_rmse->second, options.speedometer_log.string().c_str());
  }
  if (clock) {
    std::printf("  clock                %+.6f s recorded - input, from %llu of %llu distinct input frames found (spread %.0f us)\n",
                static_cast<double>(clock->offset_ns) * 1e-9, static_cast<unsigned long long>(clock->found),
                static_cast<unsigned long long>(clock->unique_frames), static_cast<double>(clock->spread_ns) * 1e-3);
  }
  if (coverage < 0.98) {
    std::printf("  coverage             %8.0f %% of the truth's time: the figures are over that part only\n", 100.0 * coverage);
  }
  if (gnss_rmse) {
    std::printf("  GNSS alone RMSE      %8.3f m over %zu fixes (the receiver's fixes, %s)\n", gnss_rmse->first,
                gnss_rmse->second, options.gnss_log.string().c_str());
  }
  if (odom->aligned) {
    std::printf("  odom drift           %8.3f m final (%.2f %% of the distance), max %.3f m (%.2f %%), RMSE %.3f m over %llu "
                "valid RIMODO_ODOM frames (turned %.1f deg by its first %.0f m)\n",
                odom->final_m, pct(odom->final_m), odom->max_m, pct(odom->max_m), odom->rmse_m,
                static_cast<unsigned long long>(odom->valid), odom->align_deg,
                options.align_start_m > 0.0 ? options.align_start_m : 20.0);
  } else if (odom->frames > 0) {
    std::printf("  odom drift           not scored: %llu valid RIMODO_ODOM frames never moved far enough to align\n",
                static_cast<unsigned long long>(odom->valid));
  }
  if (pose_scored > 0) {
    std::printf("  pose beyond 3 sigma  %llu of %llu valid RIMODO_POSE frames (x or y error over 3 RIMODO_POSE_STD)\n",
                static_cast<unsigned long long>(pose_beyond_3sigma), static_cast<unsigned long long>(pose_scored));
  }
  if (windowed) {
    std::printf("  window %.1f-%.1f s   error %.3f m at its start, max %.3f m in it; drift (the error's largest change "
                "from its start) %.3f m = %.2f %% of the %.1f m driven (poses to %.1f s)\n",
                options.window_from_s, options.window_to_s, *window_start_err, window_max_err, window_drift,
                window_dist > 0 ? 100.0 * window_drift / window_dist : 0.0, window_dist, window_last_t - truth->front().t_s);
  }
  if (bias_n) std::printf("  gyro bias error      %8.5f rad/s (mean over RIMODO_STATUS pages 1-2)\n", bias_err_sum / static_cast<double>(bias_n));
  if (bad_e2e > 0) std::printf("  frames with bad CRC  %llu (ignored)\n", static_cast<unsigned long long>(bad_e2e));
  return 0;
}

}  // namespace rimodo::service
