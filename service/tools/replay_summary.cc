#include "service/tools/replay_summary.h"

#include <cmath>

#include "can/messages/message_catalog.h"

namespace rimodo::service {

ReplaySummary::ReplaySummary(const Pipeline& pipeline)
    : pipeline_(pipeline),
      codec_(pipeline.rimodo_dbc()),
      status_(pipeline.catalog().message(messages::MessageId::kRimodoStatus)),
      speed_(pipeline.catalog().message(messages::MessageId::kRimodoSpeed)) {}

void ReplaySummary::Observe(const can::TimedFrame& out) {
  const dbc::Message* m = nullptr;
  if (status_ != nullptr && out.frame.id == status_->id) m = status_;
  if (speed_ != nullptr && out.frame.id == speed_->id) m = speed_;
  if (m == nullptr) return;
  auto d = codec_.Decode(out.frame);
  if (!d) return;
  for (const dbc::DecodedSignal& s : d->result.signals) {
    const bool enumerated = !s.signal->value_descriptions.empty();
    if (!enumerated && s.signal->length != 1) continue;
    if (s.signal->mux_role == dbc::MuxRole::kMultiplexor) continue;  // the page itself
    auto choice = s.signal->value_descriptions.find(s.raw);
    const std::string label =
        choice != s.signal->value_descriptions.end() ? choice->second : std::to_string(s.raw);
    ++counts_[m->name + "." + s.signal->name][label];
  }
}

nlohmann::ordered_json ReplaySummary::ToJson(const std::filesystem::path& input, const std::filesystem::path& output,
                                             const std::filesystem::path& config, int exit_code) const {
  using Json = nlohmann::ordered_json;
  Json j;
  j["version"] = RIMODO_VERSION;
  j["input"] = input.string();
  j["output"] = output.string();
  j["config"] = config.string();
  j["exit_code"] = exit_code;
  const PipelineCounters& c = pipeline_.counters();
  j["frames"] = {{"in", c.frames_in}, {"used", c.frames_used}, {"out", c.frames_out}, {"dropped", c.dropped()}};
  j["counters"] = {{"unknown_id", c.unknown_id},
                   {"other_interface", c.other_interface},
                   {"bad_crc", c.bad_crc},
                   {"counter_jumps", c.counter_jumps},
                   {"repeated", c.repeated},
                   {"wrong_sequence", c.wrong_sequence},
                   {"syncing", c.syncing},
                   {"too_short", c.too_short},
                   {"too_long", c.too_long},
                   {"decode_problems", c.decode_problems},
                   {"missing_signals", c.missing_signals},
                   {"error_frames", c.error_frames},
                   {"not_needed", c.not_needed},
                   {"encode_errors", c.encode_errors},
                   {"schedule_skips", c.schedule_skips},
                   {"future_frames", c.future_frames},
                   {"clock_steps", c.clock_steps},
                   {"pose_std_beyond_field", c.pose_std_beyond_field},
                   {"odom_std_beyond_field", c.odom_std_beyond_field},
                   {"unauthenticated", c.unauthenticated},
                   {"bad_mac", c.bad_mac},
                   {"replayed_auth", c.replayed_auth},
                   {"auth_frames_out", c.auth_frames_out}};
  const estimator::OdometryEstimator& e = pipeline_.estimator();
  auto finite = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json cal;
  for (const auto& [wheel, name] : {std::pair{estimator::Wheel::kLeft, "left"}, std::pair{estimator::Wheel::kRight, "right"}}) {
    const auto w = e.Calibration(wheel);
    cal[name] = {{"gyro_bias_z_radps", finite(w.gyro_bias_z_radps)}, {"radius_m", finite(w.radius_m)}};
  }
  const estimator::SpeedCalibration s = e.SpeedCalibrationState();
  cal["speedometer"] = {{"scale", finite(s.speedometer_scale)},
                        {"scale_std", finite(s.speedometer_scale_std)},
                        {"delay_s", finite(s.speedometer_delay_s)}};
  cal["wheel_ratio_error"] = finite(e.wheel_ratio().ratio_error());
  if (e.yaw_rate_sensor().samples() > 0) {
    cal["yaw_rate_sensor"] = {{"bias_radps", finite(e.yaw_rate_sensor().bias_radps())},
                              {"bias_std_radps", finite(e.yaw_rate_sensor().bias_std_radps())}};
  }
  const auto loc = e.localizer().calibration();
  cal["localizer_wheel_scale"] = {{"scale", finite(loc.scale)}, {"scale_std", finite(loc.scale_std)}};
  cal["gnss_speed_radius_scale"] = {{"scale", finite(e.gnss_speed_scale().scale())},
                                    {"scale_std", finite(e.gnss_speed_scale().scale_std())}};
  j["calibration"] = std::move(cal);
  // Each signal's values as shares of its frames (the messages are periodic: shares of the time).
  Json shares = Json::object();
  for (const auto& [signal, values] : counts_) {
    uint64_t total = 0;
    for (const auto& [label, n] : values) total += n;
    Json one = Json::object();
    for (const auto& [label, n] : values) one[label] = static_cast<double>(n) / static_cast<double>(total);
    shares[signal] = std::move(one);
  }
  j["time_share"] = std::move(shares);
  return j;
}

}  // namespace rimodo::service
