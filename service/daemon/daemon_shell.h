// The daemon shell on SocketCAN, once for rimodo run, rimodo control and sim --live: an Asio
// io_context, a channel per interface (each opened once, kernel filters on the ids the daemon
// reads, receiving on the input interfaces only), the link's state in the log, a periodic tick,
// the counters every 10 s, and SIGINT/SIGTERM for a clean stop. The daemon brings what it does
// with a frame and on a tick (hooks); everything runs on the thread that calls Run().
//
//   DaemonShell shell(options);
//   if (Status s = shell.Open(); !s.ok()) ...;   // a missing interface is a start-up error
//   spdlog::info("... running");
//   Status s = shell.Run(hooks);                  // until a signal or Stop(); hooks may use `shell`
#pragma once

#include <utility>  // before Boost 1.74's Asio in C++20

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "can/frame.h"
#include "can/socketcan_channel.h"
#include "common/expected.h"
#include "service/daemon/systemd_notifier.h"

namespace rimodo::service {

struct DaemonShellOptions {
  // The interfaces received on; the output interface is opened too (it may be one of them).
  std::vector<std::string> receive_on;
  std::string output_interface;  // empty: the daemon sends nothing
  // For every channel (iface is set per interface): queue, buffers, kernel filter (accept_ids), link checks.
  can::ChannelOptions channel;
  // What the log says a link that went down means for the daemon.
  std::string link_down_note = "outputs on it are dropped";
  // The counters (Hooks::on_stats) this often; zero: never.
  std::chrono::nanoseconds stats_period = std::chrono::seconds(10);
};

struct DaemonShellHooks {
  enum class Cadence {
    kFixedRate,   // at start + k period, not drifting with the handlers' own time
    kAfterDelay,  // a period after the previous tick's handler
  };
  // A received frame (on any channel that receives).
  std::function<void(const can::TimedFrame&)> on_frame;
  // The periodic tick (none if the period is zero or there is no handler).
  std::chrono::nanoseconds tick_period{0};
  Cadence tick_cadence = Cadence::kFixedRate;
  std::function<void()> on_tick;
  // Every stats_period: the daemon's counters (DaemonShell::LogChannelCounters logs the channels').
  std::function<void()> on_stats;
  // Once, when the shell stops (a signal, Stop()), before the channels close.
  std::function<void()> on_stop;
};

class DaemonShell {
 public:
  using Channels = std::map<std::string, std::unique_ptr<can::SocketCanChannel>>;

  explicit DaemonShell(DaemonShellOptions options);
  ~DaemonShell();
  DaemonShell(const DaemonShell&) = delete;
  DaemonShell& operator=(const DaemonShell&) = delete;

  // Opens every interface once (the input interfaces and the output one) and starts receiving on
  // the inputs. A channel that cannot be opened fails it, with the reason.
  Status Open();
  // Arms the tick, the counters and the signals, and runs the event loop with `hooks` until a
  // signal or Stop(). Returns the failure given to Stop(), or Ok. Call once, after a successful Open().
  Status Run(DaemonShellHooks hooks);
  // Stops the loop (from a hook, or a signal): cancels the timers, calls on_stop, closes the
  // channels. A failure is what Run() returns. Only the first call counts.
  void Stop(Status why = Status::Ok());

  // Sends on the output interface (queued, never blocks; dropped while its link is down).
  void Send(const can::Frame& frame);
  const Channels& channels() const { return channels_; }
  // Each channel's counters, one log line each (the 10 s counters of every daemon).
  void LogChannelCounters() const;
  // The instant Run() started (the fixed-rate tick counts from it).
  std::chrono::steady_clock::time_point started() const { return started_; }
  // SIGHUP, SIGUSR1 and SIGPIPE taken and not stopped by (Run()).
  uint64_t ignored_signals() const { return ignored_signals_; }
  boost::asio::io_context& io() { return io_; }

  // systemd (systemd_notifier.h). The shell sends WATCHDOG=1 from its loop while it runs (if the
  // unit has WatchdogSec) and STOPPING=1 on Stop(); the daemon says when it is ready (READY=1 after
  // its first good input: no READY while the inputs never come) and what its status is.
  void NotifyReady(std::string_view status) { notifier_.Ready(status); }
  void NotifyStatus(std::string_view status) { notifier_.Status(status); }
  const SystemdNotifier& notifier() const { return notifier_; }

 private:
  void OnLink(const std::string& name, can::LinkState state, const std::string& why) const;
  void ArmTick();
  void ArmStats();
  void ArmSignals();
  void ArmWatchdog();

  DaemonShellOptions options_;
  DaemonShellHooks hooks_;
  boost::asio::io_context io_;
  Channels channels_;
  can::SocketCanChannel* output_ = nullptr;
  bool opened_ = false;
  bool stopped_ = false;
  Status failure_;
  boost::asio::steady_timer tick_;
  boost::asio::steady_timer stats_;
  boost::asio::steady_timer watchdog_;
  SystemdNotifier notifier_;
  std::optional<boost::asio::signal_set> signals_;
  uint64_t ignored_signals_ = 0;
  std::chrono::steady_clock::time_point started_;
  int64_t ticks_ = 0;
};

}  // namespace rimodo::service
