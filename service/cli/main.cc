// rimodo-full: every subcommand of rimodo (wheel-rim IMU odometry; see README.md). The rimodo front
// end (front_main.cc) runs the DBC commands itself and execs this binary for everything else.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <vector>
#include <spdlog/spdlog.h>

#include "common/exit_code.h"
#include "service/daemon/logging.h"
#include "service/cli/daemon_cli.h"
#include "service/cli/dbc_cli.h"
#include "service/cli/parse_command_line.h"
#include "service/monitor/monitor.h"
#include "service/simulation/sim_commands.h"
#include "service/tools/tool_commands.h"

int main(int argc, char** argv) {
  rimodo::service::InstallLogger();  // the journal, with priorities, under systemd; else stderr

  CLI::App app{"rimodo: wheel-rim IMU odometry. Bias-free, filtered wheel speeds merged with the car's speedometer,\n"
               "dead-reckoned pose, published on CAN."};
  app.set_version_flag("--version", std::string("rimodo ") + RIMODO_VERSION);
  app.require_subcommand(1);

  rimodo::service::DaemonCli daemons(app);
  std::string config;

  std::string out_log;
  rimodo::service::ReplayOptions replay_options;
  std::vector<std::string> replay_inputs;
  auto* replay = app.add_subcommand("replay", "Run the daemon's pipeline on candump logs, deterministically");
  replay->add_option("--config,-c", config, "Config file (TOML)")->required()->check(CLI::ExistingFile);
  replay->add_option("input", replay_inputs, "Input candump log(s) (plain, gzip or zstd)")->required()->check(CLI::ExistingFile);
  replay->add_option("-o,--output", out_log,
                     "Output candump -L log of what rimodo would have published; with many inputs, a folder")
      ->required();
  replay->add_flag("--batch", replay_options.batch,
                   "Localise with the whole log at once (batch factor graph); RIMODO_POSE is then the smoothed path");
  replay->add_flag("--strict", replay_options.strict,
                   "Exit 3 when the start-up check finds the config does not fit the data (swapped wheels, an "
                   "axle_sign, another car's radius)");
  replay->add_flag("--skip-bad-lines", replay_options.skip_bad_lines,
                   "Skip (and count) malformed frame lines instead of failing at the first one");
  replay->add_option("--jobs,-j", replay_options.jobs, "With many inputs: replays at once")->capture_default_str();
  replay->add_option("--summary-json", replay_options.summary_json,
                     "Write counters, calibrations and the time share of each state as JSON (many inputs: any value "
                     "writes FOLDER/NAME.summary.json)");
  replay->add_option("--track", replay_options.track,
                     "Write the published track: FILE.tum (TUM, for evo) or CSV (many inputs: FOLDER/NAME with its extension)");
  replay->add_option("--track-frame", replay_options.track_frame, "The track's frame: map (RIMODO_POSE) or odom (RIMODO_ODOM)")
      ->capture_default_str();
  replay->add_option("--progress", replay_options.progress, "Progress on stderr: auto (when a terminal), always, never")
      ->capture_default_str();

  rimodo::service::InjectOptions inject_options;
  std::string inject_config, inject_in, inject_out;
  auto* inject = app.add_subcommand("inject", "Inject faults into a candump -L log of the inputs (sim/fault_injector.h: "
                                              "KIND[:TARGET]@START[:DURATION][=MAGNITUDE])");
  inject->add_option("--fault,-f", inject_options.faults,
                     "A fault, e.g. gyro-zero:left@20:10, swap-wheels@20, speedo-scale@20:10=5 (repeatable)")
      ->required()->allow_extra_args(false);
  inject->add_option("--seed", inject_options.seed, "Random seed of the noise and random payloads")->capture_default_str();
  inject->add_option("--config,-c", inject_config, "Config file naming the DBCs (default: built-in)")->check(CLI::ExistingFile);
  inject->add_option("input", inject_in, "Input candump -L log")->required()->check(CLI::ExistingFile);
  inject->add_option("-o,--output", inject_out, "Output candump -L log with the faults")->required();

  std::string scenario = "husky-loop", out_dir, iface = "can0";
  uint64_t seed = 1;
  double gyro_rate_hz = 0.0;
  int accel_every = 1;
  auto* sim = app.add_subcommand("sim", "Simulate a drive: DIR/input.log (candump -L) and DIR/truth.csv");
  sim->add_option("--scenario,-s", scenario,
                  "Scenario: husky-loop, husky-short, husky-straight, e2o-urban, standstill, reverse-parking, "
                  "long-cruise, hour-drive")->capture_default_str();
  std::string from_wid;
  sim->add_option("--from-wid", from_wid,
                  "A WID trial folder (wheels.csv, gnss.csv, truth.csv) instead of a scenario: its real wheel "
                  "IMUs, a synthesised speedometer and consumer GNSS, the RTK reference as truth, and rimodo.toml")
      ->check(CLI::ExistingDirectory);
  sim->add_option("--gyro-rate-hz", gyro_rate_hz, "Wheel gyro frame rate, 100..1000 (default: the sensor model's 200)");
  sim->add_option("--accel-every", accel_every, "One wheel accelerometer frame per this many gyro frames")
      ->capture_default_str();
  sim->add_option("-o,--output", out_dir, "Output directory (all but --live)");
  sim->add_option("--seed", seed, "Random seed (same seed, same bytes)")->capture_default_str();
  sim->add_option("--iface", iface, "Interface name written in the log")->capture_default_str();
  std::vector<std::string> sim_faults;
  sim->add_option("--fault", sim_faults, "A fault injected into DIR/input.log as `rimodo inject` does (repeatable; "
                  "truth.csv stays the truth)")->allow_extra_args(false);
  bool closed_loop = false;
  rimodo::service::ClosedLoopCliOptions cl;
  sim->add_flag("--closed-loop", closed_loop,
                "The car obeys rimodo control's commands: plant, sensors, rimodo and the controllers in one process "
                "on simulated time; prints the control figures, writes DIR/bus.log");
  sim->add_option("--config", cl.config, "rimodo's config for --closed-loop (default: the simulated e2o's)")
      ->check(CLI::ExistingFile);
  sim->add_option("--set-speed", cl.set_speed_mps, "--closed-loop: cruise set speed, m/s")->capture_default_str();
  sim->add_option("--duration", cl.duration_s, "--closed-loop: seconds of driving after the standstill")
      ->capture_default_str();
  sim->add_option("--speed-source", cl.speed_source, "--closed-loop: what the cruise control reads: rimodo or speedometer")
      ->check(CLI::IsMember({"rimodo", "speedometer"}))->capture_default_str();
  sim->add_flag("--track-loop", cl.track_loop, "--closed-loop: follow the husky-style loop (--track husky-loop)");
  sim->add_option("--track", cl.track, "--closed-loop: follow this scenario's path (husky-loop, e2o-urban, ...)");
  sim->add_option("--track-frame", cl.track_frame,
                  "--closed-loop: the path is given relative to the car's start pose (start) or in WGS84 (wgs84)")
      ->check(CLI::IsMember({"start", "wgs84"}))->capture_default_str();
  sim->add_option("--pose-frame", cl.pose_frame,
                  "--closed-loop: the pose the controller steers on: RIMODO_ODOM (odom) or RIMODO_POSE (map)")
      ->check(CLI::IsMember({"odom", "map"}))->capture_default_str();
  sim->add_option("--inject", cl.inject, "--closed-loop, --live: a fault CAUSE@SECONDS after engaging: brake, stale, crc, "
                  "nan (not --live), or a sensor fault KIND[:TARGET]@START[:DURATION] of swap-wheels, axle-sign, "
                  "gyro-zero, gyro-stuck");
  sim->add_flag("--json", cl.json, "--closed-loop: print one JSON object");
  bool live = false;
  double fault_at = -1.0;
  sim->add_flag("--live", live,
                "The DBW car on the bus --iface in real time (sensors, DBW_STATE, CRUISE_SETPOINT out; DBW commands "
                "in); prints what it did as JSON at the end (--set-speed, --duration, --inject brake@/nan@/sensor faults)");
  sim->add_option("--fault-at", fault_at, "--live: a fault injected from outside at this time after engaging (the "
                  "speed is scored before it)");

  rimodo::service::EvalOptions eval_options;
  std::string truth, eval_config, eval_log;
  auto* eval = app.add_subcommand("eval", "Compare what rimodo published (a candump -L log) with truth.csv");
  eval->add_option("--truth,-t", truth, "truth.csv from rimodo sim")->required()->check(CLI::ExistingFile);
  eval->add_option("--config,-c", eval_config, "Config file naming the DBC (default: built-in)")->check(CLI::ExistingFile);
  std::string eval_input;
  eval->add_option("--input,-i", eval_input, "The input log played into the bus, to align its clock with the truth's")
      ->check(CLI::ExistingFile);
  eval->add_flag("--json", eval_options.json, "Print one JSON object of metrics");
  eval->add_option("--align-start-m", eval_options.align_start_m,
                   "For a pose in its start frame (no RIMODO_ORIGIN: dead reckoning without a compass), first turn "
                   "and move it onto the truth by the chord of its first this many metres")
      ->check(CLI::PositiveNumber);
  std::string eval_gnss, eval_speedometer;
  eval->add_option("--speedometer", eval_speedometer,
                   "An input log whose speedometer readings are scored too (the car's speedometer alone)")
      ->check(CLI::ExistingFile);
  eval->add_option("--gnss", eval_gnss, "An input log whose GNSS_FIX fixes are scored too (the receiver alone)")
      ->check(CLI::ExistingFile);
  std::string eval_window;
  eval->add_option("--window", eval_window,
                   "FROM:TO, seconds after the truth's first row: also score the pose's error growth over this window "
                   "(a GNSS outage): at its start, its largest, and its drift (largest change from the start) as % of the distance driven in it");
  std::string eval_errors_csv;
  eval->add_option("--errors-csv", eval_errors_csv,
                   "Write each valid RIMODO_POSE's error and the RIMODO_POSE_STD sent with it as CSV");
  eval->add_option("log", eval_log, "candump -L log with rimodo's output")->required()->check(CLI::ExistingFile);

  rimodo::service::PlotOptions plot_options;
  std::string plot_truth, plot_gnss, plot_out, plot_config;
  std::vector<std::string> plot_logs, plot_dbcs;
  auto* plot = app.add_subcommand(
      "plot", "Plot truth, GNSS fixes, the speedometer and rimodo's pose, odom, speed and their errors, as SVG or PNG");
  plot->add_option("--config,-c", plot_config, "rimodo config: its DBCs and [vehicle] speedometer (default: built-in)")
      ->check(CLI::ExistingFile);
  plot->add_option("--truth,-t", plot_truth, "truth.csv from rimodo sim")->check(CLI::ExistingFile);
  plot->add_option("--input,--gnss,-g", plot_gnss,
                   "the input log (candump -L): its GNSS_FIX fixes and the speedometer's steps")
      ->check(CLI::ExistingFile);
  plot->add_option("--track", plot_options.tracks, "LABEL=OUT.log: rimodo's output (repeatable)")->allow_extra_args(false);
  plot->add_option("--signal", plot_options.signals,
                   "MSG.SIG: a signal against time, one panel per unit (repeatable), e.g. RIMODO_STATUS.SPEEDO_SCALE")
      ->allow_extra_args(false);
  plot->add_option("--log", plot_logs, "candump -L log the --signal values are read from (repeatable; default: the "
                                       "--track logs and the --input log)")
      ->allow_extra_args(false)->check(CLI::ExistingFile);
  plot->add_option("--dbc", plot_dbcs, "DBC the --signal names are looked up in (repeatable; default: the config's)")
      ->allow_extra_args(false)->check(CLI::ExistingFile);
  plot->add_option("--align-start-m", plot_options.align_start_m,
                   "the odom track is put on the truth by the chord of its first metres, as eval scores it")
      ->capture_default_str();
  plot->add_option("-o,--output", plot_out, "file to write: .svg, or .png (rendered with librsvg)")->required();
  plot->add_option("--title", plot_options.title, "Title (default: from the data: drive, duration, distance, date)");

  rimodo::service::DbcCli dbc_tools(app);  // decode, dbc check, encode: as the rimodo front end has them

  rimodo::service::MonitorOptions monitor_options;
  auto* monitor = app.add_subcommand("monitor", "A live terminal view of a CAN bus or a candump -L log played at its "
                                                "pace: rate, age, E2E, SecOC and values per message, rimodo's health");
  monitor->add_option("--iface,-i", monitor_options.iface, "SocketCAN interface to listen on (live)");
  monitor->add_option("--log,-l", monitor_options.log, "candump -L log to play at real speed")->check(CLI::ExistingFile);
  monitor->add_option("--speed", monitor_options.speed, "--log: playback speed factor")->capture_default_str();
  monitor->add_option("--dbc", monitor_options.dbcs, "DBC file (repeatable; the first that knows an id decodes it; "
                      "default: the config's, else the built-in ones)")->allow_extra_args(false)->check(CLI::ExistingFile);
  monitor->add_option("--config,-c", monitor_options.config, "Config file: its DBCs (after --dbc), [health] and "
                      "[security] key")->check(CLI::ExistingFile);
  monitor->add_option("--key", monitor_options.key, "SecOC key: demo (the simulator's), none, or a file of 32 hex "
                      "digits (default: the config's [security] key_file)");
  monitor->add_option("--rate-window", monitor_options.rate_window_s, "Seconds of frames a rate is counted over")
      ->capture_default_str();
  monitor->add_option("--snapshot-after", monitor_options.snapshot_after_s,
                      "No terminal: print the screen as text after this many seconds of input (a log is read as "
                      "fast as it can be), or at the end of the log, and exit");
  monitor->add_flag("--once", monitor_options.once, "--log: print the screen as text at the end of the log and exit");
  monitor->add_option("--width", monitor_options.width, "Width of --once/--snapshot-after's text")->capture_default_str();
  monitor->add_flag("--print-last-screen", monitor_options.print_last_screen,
                    "After quitting, print the last screen as text (it stays in the scrollback)");

  if (auto rc = rimodo::service::ParseCommandLine(app, argc, argv)) return *rc;

  if (*monitor) return rimodo::service::RunMonitor(monitor_options);
  if (auto rc = dbc_tools.Dispatch()) return *rc;

  if (auto rc = daemons.Dispatch()) return *rc;
  if (*inject) {
    inject_options.config = inject_config;
    inject_options.input = inject_in;
    inject_options.output = inject_out;
    return rimodo::service::RunInject(inject_options);
  }
  if (*sim && !sim_faults.empty() && (live || closed_loop || !from_wid.empty())) {
    std::fprintf(stderr, "sim: --fault goes with --scenario only (--closed-loop and --live have --inject)\n");
    return rimodo::ExitCode(rimodo::ErrorKind::kUsage);
  }
  if (*replay) {
    replay_options.config = config;
    replay_options.output = out_log;
    for (const std::string& in : replay_inputs) replay_options.inputs.emplace_back(in);
    return rimodo::service::RunReplay(replay_options);
  }
  if (*sim && live) {
    rimodo::service::SimLiveOptions lo;
    lo.iface = iface;
    lo.seed = seed;
    lo.set_speed_mps = cl.set_speed_mps;
    lo.duration_s = cl.duration_s;
    lo.fault_at_s = fault_at;
    auto inj = rimodo::service::ParseInjections(cl.inject, rimodo::service::LiveInjectCauses());
    if (!inj) {
      std::fprintf(stderr, "%s\n", inj.error().c_str());
      return rimodo::ExitCode(inj.kind());
    }
    lo.brake_at_s = inj->brake_s;
    lo.nan_setpoint_at_s = inj->nan_s;
    lo.sensor_faults = inj->sensor_faults;
    return rimodo::service::RunSimLive(lo);
  }
  if (*sim && out_dir.empty()) {
    std::fprintf(stderr, "sim: -o,--output DIR is required\n");
    return rimodo::ExitCode(rimodo::ErrorKind::kUsage);
  }
  if (*sim && closed_loop) {
    cl.out_dir = out_dir;
    cl.seed = seed;
    return rimodo::service::RunSimClosedLoop(cl);
  }
  if (*sim && !from_wid.empty()) return rimodo::service::RunSimFromWid(from_wid, out_dir, seed, iface);
  if (*sim) return rimodo::service::RunSim(scenario, out_dir, seed, iface, gyro_rate_hz, accel_every, sim_faults);
  if (*eval) {
    eval_options.truth_csv = truth;
    eval_options.config = eval_config;
    eval_options.output_log = eval_log;
    eval_options.input_log = eval_input;
    eval_options.gnss_log = eval_gnss;
    eval_options.speedometer_log = eval_speedometer;
    eval_options.errors_csv = eval_errors_csv;
    if (!eval_window.empty()) {
      double from = 0.0, to = 0.0;
      char colon = 0;
      std::istringstream w(eval_window);
      if (!(w >> from >> colon >> to) || colon != ':' || !(w >> std::ws).eof() || !(to > from)) {
        spdlog::error("eval --window: '{}' is not FROM:TO with TO > FROM (seconds)", eval_window);
        return rimodo::ExitCode(rimodo::ErrorKind::kUsage);
      }
      eval_options.window_from_s = from;
      eval_options.window_to_s = to;
    }
    return rimodo::service::RunEval(eval_options);
  }
  if (*plot) {
    plot_options.truth_csv = plot_truth;
    plot_options.gnss_log = plot_gnss;
    plot_options.config = plot_config;
    plot_options.signal_logs.assign(plot_logs.begin(), plot_logs.end());
    plot_options.signal_dbcs.assign(plot_dbcs.begin(), plot_dbcs.end());
    plot_options.output_svg = plot_out;
    return rimodo::service::RunPlot(plot_options);
  }
  return rimodo::ExitCode(rimodo::ErrorKind::kUsage);  // not reached: CLI11 requires a subcommand
}
