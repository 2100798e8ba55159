#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "common/exit_code.h"
#include "dbc/database.h"
#include "service/node/databases.h"
#include "service/simulation/closed_loop.h"
#include "service/simulation/sim_commands.h"
#include "service/simulation/stream_fault_injector.h"
#include "service/node/config.h"
#include "sim/fault_injector.h"
#include "sim/recording.h"
#include "sim/scenario.h"
#include "sim/wid_import.h"

namespace rimodo::service {

int RunSim(const std::string& scenario_name, const std::filesystem::path& out_dir, uint64_t seed,
           const std::string& iface, double gyro_rate_hz, int accel_every, const std::vector<std::string>& fault_texts) {
  auto scenario = sim::FindScenario(scenario_name);
  if (!scenario) {
    spdlog::error("{}", scenario.error());
    return ExitCode(ErrorKind::kUsage);  // --scenario names none
  }
  std::vector<sim::FaultSpec> faults;
  for (const std::string& text : fault_texts) {
    auto spec = sim::ParseFaultSpec(text);
    if (!spec) {
      spdlog::error("sim: {}", spec.error());
      return ExitCode(spec.kind());
    }
    faults.push_back(*spec);
  }
  auto dbs = LoadDatabases(ServiceConfig{});  // the built-in DBCs
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(ErrorKind::kRuntime);  // the built-in DBCs: not the user's config
  }
  const dbc::Database* rimodo_dbc = &(*dbs)->rimodo;
  const dbc::Database* vehicle_dbc = &(*dbs)->vehicle;
  sim::RecordingOptions options;
  options.seed = seed;
  options.iface = iface;
  if (gyro_rate_hz > 0.0) options.sensors.gyro.rate_hz = gyro_rate_hz;
  options.sensors.gyro.accel_every = accel_every;
  // The scenario's and the sensors' options (what --gyro-rate-hz and --accel-every set).
  for (Status s : {scenario->Check(), options.sensors.Check()}) {
    if (!s.ok()) {
      spdlog::error("sim: {}", s.message());
      return ExitCode(ErrorKind::kUsage);
    }
  }
  auto summary = sim::WriteRecording(*scenario, options, *rimodo_dbc, *vehicle_dbc, out_dir);
  if (!summary) {
    spdlog::error("{}", summary.error());
    return ExitCode(summary.kind());
  }
  spdlog::info("sim {}: {} (seed {}): {:.1f} s, {:.1f} m, {} frames ({} gyro samples lost) -> {}/input.log, {}/truth.csv",
               scenario->name, scenario->description, seed, summary->duration_s, summary->distance_m, summary->frames,
               summary->gyro_samples_lost, out_dir.string(), out_dir.string());
  if (!faults.empty()) {
    // The log as the faulty car would have put it on the bus (the truth is what happened).
    auto injected = sim::InjectFaultsIntoLog(out_dir / "input.log", out_dir / "input.log", (*dbs)->catalog, faults, seed);
    if (!injected) {
      spdlog::error("sim: {}", injected.error());
      return ExitCode(injected.kind());
    }
    std::istringstream lines(injected->Summary());
    for (std::string line; std::getline(lines, line);) spdlog::info("sim --fault: {}", line);
  }
  return 0;
}

int RunSimFromWid(const std::filesystem::path& trial_dir, const std::filesystem::path& out_dir, uint64_t seed,
                  const std::string& iface) {
  auto dbs = LoadDatabases(ServiceConfig{});  // the built-in DBCs
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(ErrorKind::kRuntime);  // the built-in DBCs: not the user's config
  }
  const dbc::Database* rimodo_dbc = &(*dbs)->rimodo;
  const dbc::Database* vehicle_dbc = &(*dbs)->vehicle;
  sim::WidImportOptions options;
  options.seed = seed;
  options.iface = iface;
  auto summary = sim::ImportWid(trial_dir, options, *rimodo_dbc, *vehicle_dbc, out_dir);
  if (!summary) {
    spdlog::error("{}", summary.error());
    return ExitCode(summary.kind());
  }
  spdlog::info("sim --from-wid {} (seed {}): {:.1f} s, {:.1f} m (RTK), {} frames; {} wheel samples, {} left out "
               "(corrupt or lost); speedometer x{:.4f} {:.0f} ms late; {} GNSS fixes ({} multipath, {} outages) -> "
               "{}/input.log, truth.csv, rimodo.toml",
               trial_dir.string(), seed, summary->duration_s, summary->distance_m, summary->frames, summary->samples,
               summary->samples_left_out, summary->speedometer_scale, summary->speedometer_delay_s * 1e3,
               summary->fixes, summary->gnss_multipath_events, summary->gnss_outages, out_dir.string());
  return 0;
}

}  // namespace rimodo::service

namespace rimodo::service {

std::vector<std::string> LiveInjectCauses() {
  std::vector<std::string> causes = {"brake", "nan"};
  for (sim::FaultKind k : sim::AllFaultKinds()) {
    if (StreamFaultInjector::Supports(k)) causes.emplace_back(sim::ToString(k));
  }
  return causes;
}

std::vector<std::string> ClosedLoopInjectCauses() {
  std::vector<std::string> causes = LiveInjectCauses();
  causes.insert(causes.begin() + 1, {"stale", "crc"});
  return causes;
}

Expected<Injections> ParseInjections(const std::vector<std::string>& args, const std::vector<std::string>& allowed) {
  Injections out;
  std::string names;
  for (const std::string& a : allowed) names += (names.empty() ? "" : ", ") + a;
  for (const std::string& f : args) {
    const size_t at = f.find('@');
    const std::string cause = f.substr(0, std::min(at, f.find(':')));
    const bool known = std::find(allowed.begin(), allowed.end(), cause) != allowed.end();
    bool sensor = false;
    for (sim::FaultKind k : sim::AllFaultKinds()) sensor |= cause == sim::ToString(k) && StreamFaultInjector::Supports(k);
    if (sensor && known) {
      auto spec = sim::ParseFaultSpec(f);
      if (!spec) {  // its error quotes the text as --fault's
        const std::string why = spec.error();
        return MakeError(ErrorKind::kUsage, "--inject " + (why.rfind("--fault ", 0) == 0 ? why.substr(8) : why));
      }
      out.sensor_faults.push_back(*spec);
      continue;
    }
    char* end = nullptr;
    const double t = at == std::string::npos ? -1.0 : std::strtod(f.c_str() + at + 1, &end);
    double* slot = cause == "brake" ? &out.brake_s : cause == "stale" ? &out.stale_s : cause == "crc" ? &out.crc_s
                 : cause == "nan" ? &out.nan_s : nullptr;
    if (slot == nullptr || !known || at == std::string::npos || end == f.c_str() + at + 1 || *end != '\0' || !(t >= 0.0)) {
      return MakeError(ErrorKind::kUsage, "--inject " + f + ": expected CAUSE@SECONDS with CAUSE one of " + names);
    }
    *slot = t;
  }
  return out;
}

int RunSimClosedLoop(const ClosedLoopCliOptions& cli) {
  ServiceConfig config;
  if (!cli.config.empty()) {
    auto c = LoadConfig(cli.config);
    if (!c) {
      spdlog::error("{}", c.error());
      return ExitCode(c.kind());
    }
    config = *c;
  } else {
    config = SimulatedE2oConfig();
  }
  ClosedLoopOptions o;
  o.seed = cli.seed;
  o.set_speed_mps = cli.set_speed_mps;
  o.duration_s = cli.duration_s;
  o.track = cli.track_loop && cli.track.empty() ? "husky-loop" : cli.track;
  o.track_frame = cli.track_frame == "wgs84" ? ClosedLoopOptions::TrackFrame::kWgs84 : ClosedLoopOptions::TrackFrame::kStart;
  o.speed_source = cli.speed_source == "speedometer" ? ControlNodeOptions::SpeedSource::kSpeedometer
                                                     : ControlNodeOptions::SpeedSource::kRimodo;
  auto inj = ParseInjections(cli.inject, ClosedLoopInjectCauses());
  if (!inj) {
    spdlog::error("{}", inj.error());
    return ExitCode(inj.kind());
  }
  o.brake_at_s = inj->brake_s;
  o.stale_speed_at_s = inj->stale_s;
  o.bad_crc_at_s = inj->crc_s;
  o.nan_setpoint_at_s = inj->nan_s;
  o.sensor_faults = inj->sensor_faults;
  std::error_code ec;
  std::filesystem::create_directories(cli.out_dir, ec);
  if (ec) {
    spdlog::error("cannot create {}: {}", cli.out_dir.string(), ec.message());
    return ExitCode(ErrorKind::kRuntime);
  }
  o.bus_log = cli.out_dir / "bus.log";
  o.truth_csv = cli.out_dir / "truth.csv";
  ControlNodeOptions control;
  control.pose_frame = cli.pose_frame == "map" ? ControlNodeOptions::PoseFrame::kMap : ControlNodeOptions::PoseFrame::kOdom;
  auto r = RunClosedLoop(o, config, control);
  if (!r) {
    spdlog::error("{}", r.error());
    return ExitCode(r.kind());
  }
  std::string events;
  for (const ClosedLoopEvent& e : r->disengagements) {
    events += (events.empty() ? "" : ", ") + std::string(control::ToString(e.reason)) + " at " + fmt::format("{:.2f} s", e.t_s);
  }
  if (cli.json) {
    std::printf("{\"speed_rms_error_mps\": %.5f, \"speed_peak_error_mps\": %.5f, \"oscillation_amplitude_mps\": %.5f, "
                "\"oscillation_period_s\": %.3f, \"pedal_activity_pct_per_s\": %.3f, \"pedal_switches\": %llu, "
                "\"cross_track_rms_m\": %.4f, \"cross_track_max_m\": %.4f, \"pose_cross_track_rms_m\": %.4f, "
                "\"pose_cross_track_max_m\": %.4f, \"lateral_jerk_max_mps3\": %.3f, \"reanchor_jerk_max_mps3\": %.3f, "
                "\"reanchors\": %llu, \"distance_m\": %.2f, "
                "\"disengagements\": %zu, \"first_disengagement\": \"%s\", \"first_disengagement_s\": %.3f, "
                "\"stopped_after_s\": %.3f, \"engaged_at_end\": %s, \"final_speed_mps\": %.4f}\n",
                r->speed_rms_error_mps, r->speed_peak_error_mps, r->oscillation_amplitude_mps, r->oscillation_period_s,
                r->pedal_activity_pct_per_s, static_cast<unsigned long long>(r->pedal_switches), r->cross_track_rms_m,
                r->cross_track_max_m, r->pose_cross_track_rms_m, r->pose_cross_track_max_m, r->lateral_jerk_max_mps3,
                r->reanchor_jerk_max_mps3, static_cast<unsigned long long>(r->reanchors), r->distance_m,
                r->disengagements.size(),
                r->disengagements.empty() ? "none" : control::ToString(r->disengagements.front().reason),
                r->disengagements.empty() ? -1.0 : r->disengagements.front().t_s, r->stopped_after_s,
                r->engaged_at_end ? "true" : "false", r->final_speed_mps);
    return 0;
  }
  std::printf("rimodo sim --closed-loop (seed %llu, %s speed, set %.2f m/s, %.0f s%s): %llu frames -> %s\n",
              static_cast<unsigned long long>(cli.seed), cli.speed_source.c_str(), cli.set_speed_mps, cli.duration_s,
              o.track.empty() ? "" : (", " + o.track + " path (" + cli.track_frame + ") on the " + cli.pose_frame + " pose").c_str(),
              static_cast<unsigned long long>(r->frames), o.bus_log.string().c_str());
  std::printf("  speed error          RMS %.4f m/s, peak %.4f m/s (from 15 s after engaging)\n", r->speed_rms_error_mps,
              r->speed_peak_error_mps);
  if (r->oscillation_period_s > 0.0) {
    std::printf("  oscillation          amplitude %.4f m/s, period %.2f s\n", r->oscillation_amplitude_mps, r->oscillation_period_s);
  } else {
    std::printf("  oscillation          amplitude %.4f m/s, no limit cycle\n", r->oscillation_amplitude_mps);
  }
  std::printf("  pedals               %.1f %%/s of travel, %llu throttle/brake switches\n", r->pedal_activity_pct_per_s,
              static_cast<unsigned long long>(r->pedal_switches));
  if (!o.track.empty()) {
    std::printf("  cross-track          RMS %.3f m, max %.3f m (true position); RMS %.3f m, max %.3f m (rimodo's pose)\n",
                r->cross_track_rms_m, r->cross_track_max_m, r->pose_cross_track_rms_m, r->pose_cross_track_max_m);
    std::printf("  lateral jerk         max %.2f m/s^3; %.2f m/s^3 within 2 s of a re-anchoring (%llu)\n",
                r->lateral_jerk_max_mps3, r->reanchor_jerk_max_mps3, static_cast<unsigned long long>(r->reanchors));
  }
  std::printf("  distance             %.1f m; %s at the end (%.2f m/s)\n", r->distance_m,
              r->engaged_at_end ? "engaged" : "not engaged", r->final_speed_mps);
  std::printf("  disengagements       %s\n", events.empty() ? "none" : events.c_str());
  if (r->stopped_after_s >= 0.0) std::printf("  stopped              %.2f s after the fault\n", r->stopped_after_s);
  return 0;
}

}  // namespace rimodo::service
