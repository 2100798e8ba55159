#include <spdlog/spdlog.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "estimator/dead_reckoning.h"
#include "service/tools/tool_commands.h"
#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/node/pipeline.h"
#include "service/tools/replay_summary.h"
#include "service/tools/track_writer.h"

namespace rimodo::service {

namespace {

// The batch path at t: the smoothed nodes interpolated linearly (the yaw along the shorter way).
std::optional<Eigen::Vector3d> BatchPoseAt(const estimator::PoseGraph& g, can::TimeNs t_ns, size_t* hint) {
  if (g.empty() || t_ns < g.node(0).t_ns) return std::nullopt;
  size_t& i = *hint;
  while (i + 1 < g.size() && g.node(i + 1).t_ns <= t_ns) ++i;
  const auto& a = g.node(i);
  if (i + 1 >= g.size()) return Eigen::Vector3d(a.pose[0], a.pose[1], estimator::WrapAngle(a.pose[2]));
  const auto& b = g.node(i + 1);
  const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return Eigen::Vector3d(a.pose[0] + f * (b.pose[0] - a.pose[0]), a.pose[1] + f * (b.pose[1] - a.pose[1]),
                         estimator::WrapAngle(a.pose[2] + f * estimator::WrapAngle(b.pose[2] - a.pose[2])));
}

}  // namespace

namespace {

// Progress on stderr: "\rreplay: 1.23 M frames, 35 % of the log, 410 k frames/s", at most twice a
// second (the wall clock here is the user's, never the pipeline's).
class Progress {
 public:
  explicit Progress(bool on) : on_(on), start_(std::chrono::steady_clock::now()), last_(start_) {}
  void Tick(uint64_t frames, double fraction) {
    if (!on_ || (frames & 0xFFF) != 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(500)) return;
    last_ = now;
    const double s = std::chrono::duration<double>(now - start_).count();
    std::fprintf(stderr, "\rreplay: %.2f M frames, %3.0f %% of the log, %.0f k frames/s   ", 1e-6 * static_cast<double>(frames),
                 100.0 * fraction, 1e-3 * static_cast<double>(frames) / std::max(s, 1e-9));
    std::fflush(stderr);
    shown_ = true;
  }
  void Done() {
    if (shown_) std::fprintf(stderr, "\n");
  }

 private:
  bool on_, shown_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

int ReplayOne(const ReplayOptions& options, const std::filesystem::path& in_log, const std::filesystem::path& out_log,
              const std::filesystem::path& summary_json, const std::filesystem::path& track_path, bool progress_on);

}  // namespace

int RunReplay(const ReplayOptions& options) {
  if (options.inputs.empty()) {
    spdlog::error("replay: no input log");
    return ExitCode(ErrorKind::kUsage);
  }
  const bool progress = options.progress == "always" || (options.progress == "auto" && ::isatty(STDERR_FILENO) == 1);
  if (options.progress != "auto" && options.progress != "always" && options.progress != "never") {
    spdlog::error("replay --progress '{}' is not auto, always or never", options.progress);
    return ExitCode(ErrorKind::kUsage);
  }
  if (auto f = ParseTrackFrame(options.track_frame); !f) {
    spdlog::error("replay: {}", f.error());
    return ExitCode(f.kind());
  }
  if (options.inputs.size() == 1) {
    return ReplayOne(options, options.inputs[0], options.output, options.summary_json, options.track, progress);
  }
  // Many logs: -o is a folder; each log is its own process (a crash or a hang of one is its own,
  // and the pipelines share nothing), at most `jobs` at once.
  if (options.jobs < 1) {
    spdlog::error("replay --jobs {}: give at least 1", options.jobs);
    return ExitCode(ErrorKind::kUsage);
  }
  std::error_code ec;
  std::filesystem::create_directories(options.output, ec);
  if (ec || !std::filesystem::is_directory(options.output)) {
    spdlog::error("replay: with {} input logs -o must be a folder; cannot make '{}'", options.inputs.size(),
                  options.output.string());
    return ExitCode(ErrorKind::kUsage);
  }
  std::map<std::string, std::filesystem::path> names;  // two inputs named alike would write one output
  for (const auto& in : options.inputs) {
    std::string name = in.filename().string();
    for (const char* ext : {".gz", ".zst", ".log"}) {
      if (name.size() > std::strlen(ext) && name.ends_with(ext)) name.resize(name.size() - std::strlen(ext));
    }
    if (!names.emplace(name, in).second) {
      spdlog::error("replay: '{}' and '{}' would both write {}/{}.log: rename one", names[name].string(), in.string(),
                    options.output.string(), name);
      return ExitCode(ErrorKind::kUsage);
    }
  }
  std::fflush(nullptr);
  int worst = kExitSuccess;
  std::map<pid_t, std::string> running;
  auto reap = [&](bool block) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, block ? 0 : WNOHANG);
    if (pid <= 0) return false;
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    spdlog::info("replay: {} -> {}/{}.log: {}", names[running[pid]].string(), options.output.string(), running[pid],
                 rc == 0 ? "done" : "exit " + std::to_string(rc));
    worst = std::max(worst, rc);
    running.erase(pid);
    return true;
  };
  for (const auto& [name, in] : names) {
    while (static_cast<int>(running.size()) >= options.jobs) reap(true);
    const pid_t pid = ::fork();
    if (pid < 0) {
      spdlog::error("replay: fork: {}", std::strerror(errno));
      worst = std::max(worst, ExitCode(ErrorKind::kRuntime));
      break;
    }
    if (pid == 0) {
      spdlog::set_level(spdlog::level::warn);  // the children's info lines would interleave
      const std::filesystem::path base = options.output / name;
      const std::string track_ext = options.track.empty() ? "" : options.track.extension().string();
      const int rc = ReplayOne(options, in, base.string() + ".log",
                               options.summary_json.empty() ? std::filesystem::path() : std::filesystem::path(base.string() + ".summary.json"),
                               options.track.empty() ? std::filesystem::path()
                                                     : std::filesystem::path(base.string() + (track_ext.empty() ? ".csv" : track_ext)),
                               false);
      std::fflush(nullptr);
      ::_exit(rc);
    }
    running[pid] = name;
  }
  while (!running.empty()) reap(true);
  return worst;
}

namespace {

int ReplayOne(const ReplayOptions& options, const std::filesystem::path& in_log, const std::filesystem::path& out_log,
              const std::filesystem::path& summary_json, const std::filesystem::path& track_path, bool progress_on) {
  const std::filesystem::path& config_path = options.config;
  const bool batch = options.batch, skip_bad_lines = options.skip_bad_lines, strict = options.strict;
  auto config = LoadConfig(config_path);
  if (!config) {
    spdlog::error("{}", config.error());
    return ExitCode(config.kind());
  }
  auto dbs = LoadDatabases(*config);
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(dbs.kind());
  }
  auto reader = can::CandumpReader::Open(in_log, {.skip_bad_lines = skip_bad_lines});
  if (!reader) {
    spdlog::error("{}", reader.error());
    return ExitCode(reader.kind());
  }
  // The output written over its own input would lose the log (it was truncated to 0 bytes).
  if (std::error_code ec; std::filesystem::exists(out_log, ec) && std::filesystem::equivalent(in_log, out_log, ec)) {
    spdlog::error("replay: the output '{}' is the input log; give another -o", out_log.string());
    return ExitCode(ErrorKind::kUsage);
  }
  auto writer = can::CandumpWriter::Create(out_log);
  if (!writer) {
    spdlog::error("{}", writer.error());
    return ExitCode(writer.kind());
  }
  if (batch) {
    // The whole log at once: no window, no solve on the way; one solve at the end.
    config->estimator.localization.graph.window_s = 0.0;
    config->estimator.localization.solve_inline = false;
    config->estimator.radius_scale_from_gnss = false;
  }
  auto created = Pipeline::Create(*config, (*dbs)->rimodo, (*dbs)->vehicle);
  if (!created) {
    spdlog::error("{}", created.error());
    return 2;
  }
  Pipeline& pipeline = **created;
  ReplaySummary summary(pipeline);
  std::unique_ptr<TrackWriter> track;
  if (!track_path.empty()) {
    auto t = TrackWriter::Create(track_path, ParseTrackFrame(options.track_frame).value(), pipeline);
    if (!t) {
      spdlog::error("replay --track: {}", t.error());
      return ExitCode(t.kind());
    }
    track = std::move(t).value();
  }
  // Every output frame goes through here: the log, the summary's time shares, the track.
  auto write = [&](const can::TimedFrame& f) {
    writer->Write(f);
    summary.Observe(f);
    if (track) track->Observe(f);
  };
  Progress progress(progress_on);
  uint64_t frames_read = 0;
  std::vector<can::TimedFrame> out, held;  // batch: the output waits for the solve
  can::TimeNs last_ns = 0;
  uint64_t out_of_order = 0;
  while (auto frame = reader->Next()) {
    if (frame->t_ns < last_ns) ++out_of_order;  // fed as it comes; the schedule does not go back
    last_ns = std::max(last_ns, frame->t_ns);
    out.clear();
    pipeline.Process(*frame, &out);
    if (batch) held.insert(held.end(), out.begin(), out.end());
    else for (const auto& f : out) write(f);
    progress.Tick(++frames_read, reader->progress());
  }
  progress.Done();
  if (reader->failed()) {
    // Not closed: the writer removes its .partial, and no output that looks complete is left.
    spdlog::error("{}{}", reader->status().message(), skip_bad_lines ? "" : " (--skip-bad-lines skips malformed lines)");
    return ExitCode(reader->status());
  }
  out.clear();
  // The log's end: the newest frame the pipeline took (not one it dropped as from the far future).
  pipeline.AdvanceTo(pipeline.newest_ns().value_or(last_ns), &out);
  if (batch) held.insert(held.end(), out.begin(), out.end());
  else for (const auto& f : out) write(f);
  if (batch) {
    // The localizer queued every node and factor (no inline solve): one solver takes them all.
    estimator::LocalizerSolver solver(pipeline.SolverOptions());
    if (auto work = pipeline.TakeSolverWork()) pipeline.ApplySolution(solver.Solve(*work));
    const estimator::PoseGraph& g = solver.graph();
    spdlog::info("batch: {} nodes solved at once; wheel scale {:.4f}", g.size(), g.scale());
    // RIMODO_POSE again, from the smoothed path (RIMODO_POSE_STD stays the causal one).
    can::MessageCodec codec(pipeline.rimodo_dbc());
    const dbc::Message* pose_msg = pipeline.catalog().message(messages::MessageId::kRimodoPose);
    size_t hint = 0;
    for (auto& f : held) {
      if (pose_msg != nullptr && f.frame.id == pose_msg->id) {
        if (auto p = BatchPoseAt(g, f.t_ns, &hint)) {
          if (auto e = pipeline.catalog().Encode(messages::RimodoPose{p->x(), p->y(), p->z(), true}, codec)) f.frame = *e;
        } else {
          // Before the first fix: no smoothed pose (re-encoded, so the COUNTER sequence stays whole).
          if (auto e = pipeline.catalog().Encode(messages::RimodoPose{}, codec)) f.frame = *e;
        }
      }
      write(f);
    }
  }
  if (Status s = writer->Close(); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }
  if (track) {
    if (Status s = track->Close(); !s.ok()) {
      spdlog::error("replay --track: {}", s.message());
      return ExitCode(s);
    }
    spdlog::info("replay --track: {} rows ({} frame) -> {}", track->rows(), options.track_frame, track_path.string());
  }
  const auto& c = pipeline.counters();
  int rc = kExitSuccess;
  if (reader->bad_lines() > 0) {
    spdlog::warn("{} malformed log lines skipped (last: {})", reader->bad_lines(), reader->last_error());
  }
  if (reader->truncated_last_line()) spdlog::warn("{}", reader->last_error());
  if (reader->skipped_lines() > 0) {
    spdlog::info("{}: {} lines that are not frames skipped", in_log.string(), reader->skipped_lines());
  }
  spdlog::info("replay: {} frames in, {} used, {} out; dropped: {} bad CRC, {} too short, {} too long, {} unknown id, "
               "{} missing signals, {} from the far future, {} repeated COUNTER, {} wrong COUNTER sequence, {} in a new sequence not yet confirmed; "
               "{} counter jumps, "
               "{} from other interfaces, {} out of order, {} clock steps; not VALID with a std beyond its field: {} "
               "RIMODO_POSE, {} RIMODO_ODOM",
               c.frames_in, c.frames_used, c.frames_out, c.bad_crc, c.too_short, c.too_long, c.unknown_id, c.missing_signals,
               c.future_frames, c.repeated, c.wrong_sequence, c.syncing, c.counter_jumps, c.other_interface, out_of_order,
               c.clock_steps, c.pose_std_beyond_field, c.odom_std_beyond_field);
  if (config->security_key) {
    spdlog::info("SecOC: {} authenticator frames out; in ({}): {} frames dropped unauthenticated, {} authenticators that "
                 "fit no frame, {} replayed",
                 c.auth_frames_out, config->security_require ? "required" : "not checked", c.unauthenticated, c.bad_mac,
                 c.replayed_auth);
  }
  if (config->estimator.localization_enabled) {
    const estimator::LocalizerCounters l = pipeline.estimator().localizer().counters();
    const auto cal = pipeline.estimator().localizer().calibration();
    spdlog::info("localizer: {} fixes, {} used, {} gated ({} taken again), {} while aligning the heading, {} late, "
                 "{} bad, {} courses; {} nodes ({} without a fix), {} odometry gaps ({} steps not believed), {} solves, "
                 "{} solver failures; wheel scale {:.4f} +- {:.4f}",
                 l.fixes, l.fixes_used, l.fixes_gated, l.fixes_reacquired, l.fixes_aligning, l.fixes_late, l.fixes_bad,
                 l.courses_used,
                 l.nodes, l.odometry_nodes, l.odometry_gaps, l.skipped_steps, l.solves, l.solver_failures, cal.scale, cal.scale_std);
  }
  if (config->estimator.radius_scale_from_gnss_speed) {
    const estimator::GnssSpeedScale& g = pipeline.estimator().gnss_speed_scale();
    spdlog::info("gnss speed: {} used, {} left out (slow, accelerating, turning), {} rejected; radius scale {:.4f} +- {:.4f}",
                 g.updates(), g.skipped(), g.rejected(), g.scale(), g.scale_std());
  }
  if (const estimator::YawRateSensor& y = pipeline.estimator().yaw_rate_sensor(); y.samples() > 0) {
    spdlog::info("yaw-rate sensor: {} samples; bias {:.5f} +- {:.5f} rad/s, learnt from {} standstill samples and {} GNSS "
                 "courses ({} refused); checked {} times against the wheels, {} faults ({} by the headings), {} "
                 "recoveries{}; the wheels' radius ratio {:+.5f} +- {:.5f} ({} updates)", y.samples(),
                 y.bias_radps(), y.bias_std_radps(), y.bias_updates(), y.courses_used(), y.courses_refused(),
                 pipeline.estimator().yaw_rate_check().checks(), pipeline.estimator().yaw_rate_check().faults(),
                 pipeline.estimator().yaw_rate_check().heading_faults(), pipeline.estimator().yaw_rate_check().recoveries(),
                 pipeline.estimator().yaw_rate_check().faulted() ? " (faulted now)" : "",
                 pipeline.estimator().wheel_ratio().ratio_error(), pipeline.estimator().wheel_ratio().ratio_error_std(),
                 pipeline.estimator().wheel_ratio().updates());
  }
  {
    const estimator::SpeedIntegrity& ig = pipeline.estimator().integrity();
    const auto& n = ig.counters();
    spdlog::info("integrity: {} exclusions ({} wheel steps, {} frozen gyros, {} against their accelerometer, {} sign faults, {} times no agreement), "
                 "{} restarts; the DBW command compared {} times, outvoted {} times; now: {}; start-up check {}",
                 n.exclusions, n.wheel_steps, n.frozen, n.gravity, n.sign_faults, n.no_agreement, pipeline.estimator().restarts(),
                 n.command_checks, n.command_outvoted,
                 estimator::ToString(ig.fault()), ig.startup_verified() ? "passed" : "not passed");
    if (!ig.configuration_error().empty()) {
      spdlog::error("configuration check: {}", ig.configuration_error());
      if (strict) rc = ExitCode(ErrorKind::kConfig);
    }
  }
  if (rc == kExitSuccess && c.frames_in > 0 && c.other_interface == c.frames_in) {
    spdlog::error("no frame of {} came from the configured interfaces (can.interfaces)", in_log.string());
    rc = ExitCode(ErrorKind::kInput);
  }
  if (!summary_json.empty()) {
    nlohmann::ordered_json j = summary.ToJson(in_log, out_log, config_path, rc);
    j["input_lines"] = {{"read", reader->lines_read()}, {"not_frames", reader->skipped_lines()}, {"malformed", reader->bad_lines()},
                        {"cut_last_line", reader->truncated_last_line()}, {"out_of_order", out_of_order}};
    std::ofstream f(summary_json, std::ios::trunc);
    f << j.dump(2) << "\n";
    f.flush();
    if (!f) {
      spdlog::error("replay --summary-json: cannot write '{}'", summary_json.string());
      return ExitCode(ErrorKind::kRuntime);
    }
  }
  return rc;
}

}  // namespace

}  // namespace rimodo::service
