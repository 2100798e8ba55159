// `rimodo control --config FILE`: the controllers as their own daemon on CAN (in a car they run on
// another ECU than the estimator). The same daemon shell as `rimodo run` (daemon_shell.h): the
// config's [can] interfaces, kernel filters on the ids it reads, its commands on the output
// interface, counters every 10 s, SIGINT/SIGTERM stop it. Frames go to ControlNode as they come; a
// 50 Hz tick runs the loop on the receive clock (CLOCK_REALTIME, as the kernel stamps frames) and
// sends DBW_LONG_CMD / DBW_STEER_CMD.
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include <spdlog/spdlog.h>

#include "common/exit_code.h"
#include "service/daemon/daemon_commands.h"
#include "service/daemon/daemon_shell.h"
#include "service/daemon/freshness_store.h"
#include "service/daemon/realtime.h"
#include "service/node/config.h"
#include "service/node/control_node.h"
#include "service/node/databases.h"

namespace rimodo::service {

namespace {
can::TimeNs RealtimeNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}
}  // namespace

// control.path_csv: "x_m,y_m" rows in rimodo's local frame, or "lat_deg,lon_deg" rows in WGS84 (the
// node turns them into the frame RIMODO_ORIGIN names). Relative paths are beside the config.
struct ControlPathFile {
  std::optional<control::Path> local;
  std::optional<std::vector<Eigen::Vector2d>> geodetic;
};
Expected<ControlPathFile> LoadControlPath(const ServiceConfig& config) {
  ControlPathFile out;
  if (config.control_path_csv.empty()) return out;
  std::filesystem::path p = config.control_path_csv;
  if (p.is_relative() && !config.source.empty()) p = config.source.parent_path() / p;
  std::ifstream in(p);
  if (!in) return MakeError("control.path_csv: cannot read " + p.string());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  if (text.find("lat_deg,lon_deg") != std::string::npos && text.find("x_m,y_m") == std::string::npos) {
    auto rows = control::Path::ParseCsvRows(text, p.string(), "lat_deg,lon_deg");
    if (!rows) return MakeError(rows.error());
    if (rows->size() < 2) return MakeError(p.string() + ": needs at least two waypoints");
    for (const Eigen::Vector2d& ll : *rows) {
      if (std::abs(ll.x()) > 90.0 || std::abs(ll.y()) > 180.0) return MakeError(p.string() + ": a latitude or longitude is out of range");
    }
    out.geodetic = std::move(*rows);
    return out;
  }
  auto path = control::Path::ParseCsv(text, p.string());
  if (!path) return MakeError(path.error());
  out.local = std::move(*path);
  return out;
}

int RunControlDaemon(const std::filesystem::path& config_path) {
  auto config = LoadConfig(config_path);
  if (!config) {
    spdlog::error("{}", config.error());
    return ExitCode(config);
  }
  spdlog::set_level(spdlog::level::from_str(config->log_level));
  auto dbs = LoadDatabases(*config, {.require_dbw = true});
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(dbs);
  }
  auto path = LoadControlPath(*config);
  if (!path) {
    spdlog::error("{}", path.error());
    return ExitCode(path);
  }
  ControlNodeOptions options;
  options.loop = config->control;
  options.loop.steering = path->local.has_value() || path->geodetic.has_value();
  options.speed_source = config->control_speed_source == "speedometer" ? ControlNodeOptions::SpeedSource::kSpeedometer
                                                                        : ControlNodeOptions::SpeedSource::kRimodo;
  options.speedometer_message = config->speedometer_message;
  options.speedometer_signal = config->speedometer_signal;
  options.rate_hz = config->control_rate_hz;
  options.health = config->HealthOptions();  // the [health] rules rimodo run uses
  options.pose_frame = config->control_pose_frame == "map" ? ControlNodeOptions::PoseFrame::kMap
                                                           : ControlNodeOptions::PoseFrame::kOdom;
  options.anchor = config->control_anchor;
  options.secoc_key = config->security_key;
  options.secoc_require = config->security_require;
  if (config->security_key_file == "demo") spdlog::warn("security.key_file = \"demo\": the public demo key authenticates nothing in a car");
  auto created = ControlNode::Create(options, (*dbs)->rimodo, (*dbs)->vehicle, std::move(path->local),
                                     config->control_path_frame == "start" ? PathFrame::kStart : PathFrame::kMap);
  if (!created) {
    spdlog::error("{}", created.error());
    return ExitCode(created);
  }
  ControlNode& node = **created;
  std::optional<FreshnessKeeper> freshness;  // the accepted SecOC freshness across restarts
  if (config->security_key && config->security_require && !config->security_freshness_file.empty()) {
    freshness.emplace(config->security_freshness_file);
    auto state = freshness->Start();
    if (!state) {
      spdlog::error("{}", state.error());
      return ExitCode(state);
    }
    node.RestoreSecOcAccepted(state->rx_latest);
  }
  auto keep_freshness = [&](bool stopping) {
    if (!freshness) return;
    if (Status s = freshness->Keep(1, node.secoc_accepted(), stopping); !s.ok()) spdlog::error("{}", s.message());
  };
  if (path->geodetic) node.SetGeodeticPath(std::move(*path->geodetic));

  // Under the unit's real-time policy: a bound on the CPU the loop may take without blocking.
  if (auto capped = CapRealtimeCpu(); !capped) {
    spdlog::warn("{}", capped.error());
  } else if (!capped->empty()) {
    spdlog::info("real-time: {}", *capped);
  }
  DaemonShellOptions so;
  so.receive_on = config->interfaces;
  so.output_interface = config->output_interface;
  so.channel.send_queue_capacity = config->send_queue_capacity;
  so.channel.receive_buffer_bytes = config->receive_buffer_bytes;
  so.channel.accept_ids = node.InputIds();
  so.channel.link_check_ms = config->link_check_ms;
  so.channel.reopen_backoff_max_ms = config->reopen_backoff_max_ms;
  so.link_down_note = "the commands on it are dropped";
  DaemonShell shell(std::move(so));
  if (Status s = shell.Open(); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }

  DaemonShellHooks hooks;
  hooks.on_frame = [&](const can::TimedFrame& f) {
    node.OnFrame(f);
    // READY=1 (Type=notify) once a frame of rimodo's or the car's was used: not while none comes.
    if (!shell.notifier().ready() && node.counters().frames_used > 0) {
      shell.NotifyReady("running: first input used; " + std::to_string(node.counters().frames_in) + " frames in");
    }
  };
  std::vector<can::TimedFrame> cmds;
  bool was_engaged = false, was_ramping = false;
  control::Disengagement was_limited = control::Disengagement::kNone;
  // The loop at a fixed cadence, not drifting with the handler's own time.
  hooks.tick_period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / config->control_rate_hz));
  hooks.tick_cadence = DaemonShellHooks::Cadence::kFixedRate;
  hooks.on_tick = [&] {
    cmds.clear();
    const control::ControlOutputs& out = node.Step(RealtimeNowNs(), &cmds);
    for (const auto& f : cmds) shell.Send(f.frame);
    if (out.engaged && !was_engaged) spdlog::info("control: engaged");
    if (out.ramping && !was_ramping) spdlog::warn("control: ramping down: {}", control::ToString(out.ramp_reason));
    if (out.engaged && out.limited != was_limited) {
      if (out.limited != control::Disengagement::kNone) spdlog::warn("control: limited: {}", control::ToString(out.limited));
      else spdlog::info("control: no longer limited");
    }
    was_ramping = out.ramping;
    was_limited = out.engaged ? out.limited : control::Disengagement::kNone;
    if (out.disengaged != control::Disengagement::kNone) {
      spdlog::warn("control: disengaged: {}", control::ToString(out.disengaged));
    }
    was_engaged = out.engaged;
  };
  hooks.on_stats = [&] {
    keep_freshness(false);
    const ControlNodeCounters& c = node.counters();
    spdlog::info("control: frames in {} used {} bad E2E {} unprotected {} repeated {} counter jumps {} new sequence {} lost {}; "
                 "commands out {}; engagements {}, rejected set points {}",
                 c.frames_in, c.frames_used, c.bad_e2e, c.unprotected, c.repeated, c.counter_jumps, c.syncing, c.frames_lost,
                 c.commands_out, node.loop().engagements(), node.loop().rejected_setpoints());
    if (c.unauthenticated + c.bad_mac + c.replayed_auth > 0) {
      spdlog::warn("control: SecOC: {} frames dropped unauthenticated, {} authenticators that fit no frame, {} replayed",
                   c.unauthenticated, c.bad_mac, c.replayed_auth);
    }
    shell.NotifyStatus(shell.notifier().ready()
                           ? (std::string(was_engaged ? "engaged" : "not engaged") + "; frames in " +
                              std::to_string(c.frames_in) + " used " + std::to_string(c.frames_used) + "; commands out " +
                              std::to_string(c.commands_out))
                           : "waiting for a good input frame: " + std::to_string(c.frames_in) + " in, none used");
  };
  hooks.on_stop = [&] { keep_freshness(true); };
  spdlog::info("rimodo control {} running: {} speed, set speed {:.2f} m/s, {} (on the {} pose); commands on {}",
               RIMODO_VERSION, config->control_speed_source, config->control.set_speed_mps,
               options.loop.steering ? "following " + config->control_path_csv +
                                           (node.has_path() ? "" : " once RIMODO_ORIGIN names rimodo's frame")
                                     : std::string("no path (no steering)"),
               config->control_pose_frame, config->output_interface);
  if (Status s = shell.Run(std::move(hooks)); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }
  return 0;
}

}  // namespace rimodo::service
