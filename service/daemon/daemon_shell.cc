#include "service/daemon/daemon_shell.h"

#include <algorithm>
#include <cassert>
#include <csignal>
#include <set>

#include <spdlog/spdlog.h>

namespace rimodo::service {

DaemonShell::DaemonShell(DaemonShellOptions options)
    : options_(std::move(options)), tick_(io_), stats_(io_), watchdog_(io_) {}

DaemonShell::~DaemonShell() = default;

void DaemonShell::OnLink(const std::string& name, can::LinkState state, const std::string& why) const {
  if (state == can::LinkState::kUp) spdlog::info("{}: link up ({}); receiving and sending again", name, why);
  else if (state == can::LinkState::kDown) spdlog::warn("{}: link down ({}); {}", name, why, options_.link_down_note);
  else spdlog::warn("{}: interface gone ({}); reopening with back-off", name, why);
}

Status DaemonShell::Open() {
  assert(!opened_ && "DaemonShell::Open() twice");
  std::set<std::string> ifaces(options_.receive_on.begin(), options_.receive_on.end());
  if (!options_.output_interface.empty()) ifaces.insert(options_.output_interface);
  for (const std::string& iface : ifaces) {
    can::ChannelOptions co = options_.channel;
    co.iface = iface;
    // The outputs a batch of received frames makes due are held, and go out together once the
    // batch is handled (one sendmmsg, not a write each).
    auto channel = can::SocketCanChannel::Open(
        io_, co,
        [this](const can::TimedFrame& f) {
          if (output_ != nullptr) output_->Hold();
          if (hooks_.on_frame) hooks_.on_frame(f);
        },
        [this](const std::string& name, can::LinkState state, const std::string& why) { OnLink(name, state, why); });
    if (!channel) return MakeError(channel.error());
    (*channel)->set_batch_handler([this] {
      if (output_ != nullptr) output_->Release();
    });
    channels_[iface] = std::move(channel).value();
  }
  if (!options_.output_interface.empty()) output_ = channels_.at(options_.output_interface).get();
  for (auto& [name, ch] : channels_) {
    if (std::find(options_.receive_on.begin(), options_.receive_on.end(), name) != options_.receive_on.end()) {
      ch->Start();
    }
  }
  opened_ = true;
  return Status::Ok();
}

void DaemonShell::ArmTick() {
  if (hooks_.tick_cadence == DaemonShellHooks::Cadence::kFixedRate) {
    tick_.expires_at(started_ + hooks_.tick_period * (++ticks_));
  } else {
    tick_.expires_after(hooks_.tick_period);
  }
  tick_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || stopped_) return;
    if (output_ != nullptr) output_->Hold();  // what the tick makes due goes out in one call
    hooks_.on_tick();
    if (output_ != nullptr) output_->Release();
    if (!stopped_) ArmTick();
  });
}

void DaemonShell::ArmStats() {
  stats_.expires_after(options_.stats_period);
  stats_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || stopped_) return;
    if (hooks_.on_stats) hooks_.on_stats();
    ArmStats();
  });
}

Status DaemonShell::Run(DaemonShellHooks hooks) {
  assert(opened_ && "DaemonShell::Run() before a successful Open()");
  hooks_ = std::move(hooks);
  started_ = std::chrono::steady_clock::now();
  if (hooks_.tick_period.count() > 0 && hooks_.on_tick) ArmTick();
  if (options_.stats_period.count() > 0) ArmStats();
  if (notifier_.watchdog_period().count() > 0) {
    notifier_.Watchdog();
    ArmWatchdog();
  }
  // SIGINT and SIGTERM stop it. SIGHUP, SIGUSR1 and SIGPIPE killed it silently, and systemd takes
  // SIGHUP's and SIGPIPE's end for a clean exit, so Restart=on-failure did not bring it back (issue
  // 18): SIGHUP is logged and ignored (the logs are stderr's, nothing to re-open), SIGUSR1 logs the
  // counters now, SIGPIPE is counted and ignored (a write to a closed pipe fails with EPIPE instead).
  signals_.emplace(io_);
  for (int signo : {SIGINT, SIGTERM, SIGHUP, SIGUSR1, SIGPIPE}) signals_->add(signo);
  ArmSignals();
  if (!stopped_) io_.run();
  return failure_;
}

// WATCHDOG=1 from the loop itself: a loop stuck in a handler stops it, and systemd restarts the
// daemon. Inputs that stop do not (a parked car's bus may be silent); that is the health's job.
void DaemonShell::ArmWatchdog() {
  watchdog_.expires_after(notifier_.watchdog_period());
  watchdog_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || stopped_) return;
    notifier_.Watchdog();
    ArmWatchdog();
  });
}

void DaemonShell::ArmSignals() {
  signals_->async_wait([this](const boost::system::error_code& ec, int signo) {
    if (ec || stopped_) return;
    if (signo == SIGINT || signo == SIGTERM) {
      spdlog::info("signal {}: stopping", signo);
      Stop();
      return;
    }
    ++ignored_signals_;
    if (signo == SIGUSR1) {
      spdlog::info("signal {} (SIGUSR1): the counters now", signo);
      if (hooks_.on_stats) hooks_.on_stats();
    } else {
      spdlog::warn("signal {} ({}): ignored", signo, signo == SIGHUP ? "SIGHUP: nothing to re-open, the logs are stderr's or the journal's" : "SIGPIPE");
    }
    ArmSignals();
  });
}

void DaemonShell::Stop(Status why) {
  if (stopped_) return;
  stopped_ = true;
  failure_ = std::move(why);
  tick_.cancel();
  stats_.cancel();
  watchdog_.cancel();
  notifier_.Stopping(failure_.ok() ? "stopping" : "stopping: " + failure_.message());
  if (signals_) signals_->cancel();
  if (hooks_.on_stop) hooks_.on_stop();
  for (auto& [name, ch] : channels_) ch->Close();
  io_.stop();
}

void DaemonShell::Send(const can::Frame& frame) {
  assert(output_ != nullptr && "DaemonShell::Send without an output interface");
  output_->Send(frame);
}

void DaemonShell::LogChannelCounters() const {
  for (const auto& [name, ch] : channels_) {
    const auto& k = ch->counters();
    spdlog::info("{} ({}): rx {} (kernel dropped {}, error frames {}, errors {}), tx {} (replaced {}, dropped: "
                 "queue full {}, link down {}, errors {}; retries {}); outages {}, reopened {}; calls: recvmmsg {} "
                 "(and {} that found nothing), sendmmsg {}",
                 name, can::ToString(ch->link()), k.rx_frames, k.rx_kernel_dropped, k.rx_error_frames, k.rx_errors,
                 k.tx_frames, k.tx_replaced, k.tx_dropped_queue_full, k.tx_dropped_link, k.tx_errors, k.tx_retries,
                 k.link_down, k.reopens, k.rx_calls, k.rx_empty_calls, k.tx_calls);
  }
}

}  // namespace rimodo::service
