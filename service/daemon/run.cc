// `rimodo run --config FILE`: the estimator's daemon on SocketCAN (daemon_shell.h) until SIGINT/SIGTERM.
// Frames go through the Pipeline as they come, and the outputs they make due go out with them; a
// timer sends the outputs no input frame came to carry. With solver_thread the localizer's solver
// runs on its own thread (solver_worker.h).
#include <chrono>
#include <memory>
#include <optional>

#include <spdlog/spdlog.h>

#include "common/exit_code.h"
#include "service/daemon/daemon_commands.h"
#include "service/daemon/daemon_shell.h"
#include "service/daemon/freshness_store.h"
#include "service/daemon/realtime.h"
#include "service/daemon/solver_worker.h"
#include "service/node/config.h"
#include "service/node/databases.h"
#include "service/node/pipeline.h"

namespace rimodo::service {

namespace {

// The kernel stamps received frames with CLOCK_REALTIME; the schedule runs on the same clock.
can::TimeNs RealtimeNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

IoStatus SumIoStatus(const DaemonShell::Channels& channels) {
  IoStatus io;
  for (const auto& [name, ch] : channels) {
    const auto& k = ch->counters();
    io.link_down |= ch->link() != can::LinkState::kUp;
    io.link_outages += k.link_down;
    io.kernel_dropped += k.rx_kernel_dropped;
    io.tx_dropped += k.tx_dropped();
  }
  return io;
}

void LogCounters(const Pipeline& p, const DaemonShell& shell) {
  const auto& c = p.counters();
  spdlog::info("frames in {} used {} out {}; dropped: bad CRC {}, too short {}, too long {}, unknown id {}, "
               "missing signals {}, from the far future {}, repeated COUNTER {}, wrong COUNTER sequence {}, new sequence not yet confirmed {}; "
               "counter jumps {}, "
               "error frames {}, clock steps {}; not VALID with a std beyond its field: RIMODO_POSE {}, RIMODO_ODOM {}",
               c.frames_in, c.frames_used, c.frames_out, c.bad_crc, c.too_short, c.too_long, c.unknown_id,
               c.missing_signals, c.future_frames, c.repeated, c.wrong_sequence, c.syncing, c.counter_jumps, c.error_frames,
               c.clock_steps, c.pose_std_beyond_field, c.odom_std_beyond_field);
  if (c.auth_frames_out + c.unauthenticated + c.bad_mac + c.replayed_auth > 0) {
    spdlog::info("SecOC: {} authenticator frames out; in: {} frames dropped unauthenticated, {} authenticators that fit "
                 "no frame, {} replayed",
                 c.auth_frames_out, c.unauthenticated, c.bad_mac, c.replayed_auth);
  }
  shell.LogChannelCounters();
  for (const auto& [name, bus] : p.bus()) {
    const auto& e = bus.counters();
    spdlog::info("{} bus: {}; error frames {}: bus-off {}, passive {}, warning {}, restarted {}, lost arbitration {}, "
                 "controller overflow {}, protocol {}, no ack {}",
                 name, can::ToString(bus.state()), e.error_frames, e.bus_off, e.error_passive, e.error_warning,
                 e.restarted, e.lost_arbitration, e.controller_overflow, e.protocol_violation, e.no_ack);
  }
}

}  // namespace

int RunDaemon(const std::filesystem::path& config_path) {
  auto config = LoadConfig(config_path);
  if (!config) {
    spdlog::error("{}", config.error());
    return ExitCode(config);
  }
  spdlog::set_level(spdlog::level::from_str(config->log_level));
  if (config->security_key_file == "demo") spdlog::warn("security.key_file = \"demo\": the public demo key authenticates nothing in a car");
  auto dbs = LoadDatabases(*config);
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(dbs);
  }
  // The fixed-lag smoother runs off the I/O path: the pipeline queues nodes and factors, the
  // worker's thread solves them; between solves the pose is the last solution composed with dead
  // reckoning. The worker is joined when the shell stops, and on every other way out (its destructor).
  const bool solver_thread = config->solver_thread && config->estimator.localization_enabled;
  if (solver_thread) config->estimator.localization.solve_inline = false;
  auto created = Pipeline::Create(*config, (*dbs)->rimodo, (*dbs)->vehicle);
  if (!created) {
    spdlog::error("{}", created.error());
    return ExitCode(created);
  }
  Pipeline& pipeline = **created;
  // SecOC's freshness across restarts: the signer starts above what the last run reserved, the
  // gate refuses what it accepted before.
  std::optional<FreshnessKeeper> freshness;
  if (config->security_key && !config->security_freshness_file.empty()) {
    freshness.emplace(config->security_freshness_file);
    auto state = freshness->Start();
    if (!state) {
      spdlog::error("{}", state.error());
      return ExitCode(state);
    }
    pipeline.StartSecOcFreshnessAt(state->tx_next);
    pipeline.RestoreSecOcAccepted(state->rx_latest);
    spdlog::info("SecOC: freshness from {}: signing from {}, {} data IDs accepted before", config->security_freshness_file,
                 pipeline.secoc_next_freshness(), state->rx_latest.size());
  }
  auto keep_freshness = [&](bool stopping) {
    if (!freshness) return;
    if (Status s = freshness->Keep(pipeline.secoc_next_freshness(), pipeline.secoc_accepted(), stopping); !s.ok()) {
      spdlog::error("{}", s.message());
    }
  };
  std::optional<SolverWorker> solver;
  if (solver_thread) solver.emplace(pipeline.SolverOptions());

  // Under the unit's real-time policy: a bound on the CPU the loop may take without blocking.
  if (auto capped = CapRealtimeCpu(); !capped) {
    spdlog::warn("{}", capped.error());
  } else if (!capped->empty()) {
    spdlog::info("real-time: {}", *capped);
  }
  DaemonShellOptions options;
  options.receive_on = config->interfaces;
  options.output_interface = config->output_interface;
  options.channel.send_queue_capacity = config->send_queue_capacity;
  options.channel.receive_buffer_bytes = config->receive_buffer_bytes;
  options.channel.accept_ids = pipeline.InputIds();
  options.channel.hardware_timestamps = config->hardware_timestamps;
  options.channel.link_check_ms = config->link_check_ms;
  options.channel.reopen_backoff_max_ms = config->reopen_backoff_max_ms;
  options.link_down_note = "outputs on it are dropped";
  DaemonShell shell(std::move(options));
  if (Status s = shell.Open(); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }

  DaemonShellHooks hooks;
  std::vector<can::TimedFrame> due;
  // One step of the pipeline: a received frame (Process: the outputs that came due go out with the
  // frame that made them due, and include it), or, from the timer, none (AdvanceTo now_ns). The
  // solver's newest solutions are taken before it, the work it queued is handed over after it.
  auto step = [&](const can::TimedFrame* frame, can::TimeNs now_ns) {
    if (solver) {
      for (const estimator::LocalizerSolution& s : solver->TakeSolutions()) pipeline.ApplySolution(s);
    }
    due.clear();
    pipeline.SetIoStatus(SumIoStatus(shell.channels()));
    if (frame != nullptr) {
      pipeline.Process(*frame, &due);
      // READY=1 (Type=notify) once a frame was good enough to use: not while the inputs never come.
      if (!shell.notifier().ready() && pipeline.counters().frames_used > 0) {
        shell.NotifyReady("running: first input used at " + std::to_string(frame->t_ns / 1000000) + " ms; " +
                          std::to_string(pipeline.counters().frames_in) + " frames in");
      }
    } else {
      pipeline.AdvanceTo(now_ns, &due);
    }
    for (const auto& f : due) shell.Send(f.frame);
    if (solver) {
      if (auto work = pipeline.TakeSolverWork()) solver->Submit(std::move(*work));
    }
  };
  hooks.on_frame = [&](const can::TimedFrame& f) { step(&f, f.t_ns); };
  // Half the output delay: an output no frame carried goes out at most 1.5 delays late.
  hooks.tick_period = std::chrono::microseconds(static_cast<int64_t>(config->max_output_delay_ms * 500.0));
  hooks.tick_cadence = DaemonShellHooks::Cadence::kAfterDelay;
  const can::TimeNs max_output_delay_ns = static_cast<can::TimeNs>(config->max_output_delay_ms * 1e6);
  // Outputs no input frame came to carry (the inputs paused or stopped) go out this late.
  hooks.on_tick = [&] { step(nullptr, RealtimeNowNs() - max_output_delay_ns); };
  hooks.on_stats = [&] {
    keep_freshness(false);
    LogCounters(pipeline, shell);
    const auto& c = pipeline.counters();
    if (shell.notifier().ready()) {
      shell.NotifyStatus("frames in " + std::to_string(c.frames_in) + " used " + std::to_string(c.frames_used) +
                         " out " + std::to_string(c.frames_out) + "; bus " + can::ToString(pipeline.WorstBusState()));
    } else {
      shell.NotifyStatus("waiting for a good input frame: " + std::to_string(c.frames_in) + " in, none used");
    }
  };
  hooks.on_stop = [&] {
    if (solver) solver->Stop();
    keep_freshness(true);
  };

  std::string names;
  for (const auto& i : config->interfaces) names += (names.empty() ? "" : ", ") + i;
  spdlog::info("rimodo {} running: reading {}, publishing on {}", RIMODO_VERSION, names, config->output_interface);
  if (Status s = shell.Run(std::move(hooks)); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }
  if (solver) solver->Stop();
  LogCounters(pipeline, shell);
  return 0;
}

}  // namespace rimodo::service
