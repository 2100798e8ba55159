#include <utility>  // before Boost 1.74's Asio in C++20

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <map>
#include <memory>
#include <set>
#include <thread>

#include <spdlog/spdlog.h>

#include "can/socketcan_channel.h"
#include "service/daemon/daemon_commands.h"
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


using Channels = std::map<std::string, std::unique_ptr<can::SocketCanChannel>>;

IoStatus SumIoStatus(const Channels& channels) {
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

void LogCounters(const Pipeline& p, const Channels& channels) {
  const auto& c = p.counters();
  spdlog::info("frames in {} used {} out {}; dropped: bad CRC {}, too short {}, too long {}, unknown id {}, "
               "missing signals {}; counter jumps {}, error frames {}",
               c.frames_in, c.frames_used, c.frames_out, c.bad_crc, c.too_short, c.too_long, c.unknown_id,
               c.missing_signals, c.counter_jumps, c.error_frames);
  for (const auto& [name, ch] : channels) {
    const auto& k = ch->counters();
    spdlog::info("{} ({}): rx {} (kernel dropped {}, error frames {}, errors {}), tx {} (replaced {}, dropped: "
                 "queue full {}, link down {}, errors {}; retries {}); outages {}, reopened {}",
                 name, can::ToString(ch->link()), k.rx_frames, k.rx_kernel_dropped, k.rx_error_frames, k.rx_errors,
                 k.tx_frames, k.tx_replaced, k.tx_dropped_queue_full, k.tx_dropped_link, k.tx_errors, k.tx_retries,
                 k.link_down, k.reopens);
  }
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
    return 2;
  }
  spdlog::set_level(spdlog::level::from_str(config->log_level));
  auto dbs = LoadDatabases(*config);
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return 2;
  }
  boost::asio::io_context io;
  // The fixed-lag smoother runs off the I/O path: the pipeline queues nodes and factors, this thread
  // solves and publishes; between solves the pose is the last solution composed with dead reckoning.
  const bool solver_thread = config->solver_thread && config->estimator.localization_enabled;
  if (solver_thread) config->estimator.localization.solve_inline = false;
  auto created = Pipeline::Create(*config, (*dbs)->rimodo, (*dbs)->vehicle);
  if (!created) {
    spdlog::error("{}", created.error());
    return 2;
  }
  Pipeline& pipeline = **created;
  std::atomic<bool> solver_stop{false};
  std::thread solver;
  std::mutex solver_mutex;
  std::condition_variable solver_wake;
  bool solver_work = false;
  if (solver_thread) {
    estimator::Localizer& loc = pipeline.mutable_estimator().mutable_localizer();
    loc.SetWorkNotifier([&] {
      {
        std::lock_guard<std::mutex> lock(solver_mutex);
        solver_work = true;
      }
      solver_wake.notify_one();
    });
    // Sleeps until the front end queues a node (no polling: a wake-up costs a syscall or two).
    solver = std::thread([&] {
      while (!solver_stop.load()) {
        {
          std::unique_lock<std::mutex> lock(solver_mutex);
          solver_wake.wait(lock, [&] { return solver_work || solver_stop.load(); });
          solver_work = false;
        }
        while (loc.RunSolver()) {
        }
      }
    });
  }
  Channels channels;
  can::SocketCanChannel* output = nullptr;
  std::vector<can::TimedFrame> due;

  // One step of the pipeline: a received frame (Process: the outputs that came due go out with the
  // frame that made them due, and include it), or, from the timer, none (AdvanceTo now_ns).
  auto step = [&](const can::TimedFrame* frame, can::TimeNs now_ns) {
    due.clear();
    pipeline.SetIoStatus(SumIoStatus(channels));
    if (frame != nullptr) pipeline.Process(*frame, &due);
    else pipeline.AdvanceTo(now_ns, &due);
    for (const auto& f : due) output->Send(f.frame);
  };

  std::set<std::string> ifaces(config->interfaces.begin(), config->interfaces.end());
  ifaces.insert(config->output_interface);
  for (const std::string& iface : ifaces) {
    can::ChannelOptions options;
    options.iface = iface;
    options.send_queue_capacity = config->send_queue_capacity;
    options.receive_buffer_bytes = config->receive_buffer_bytes;
    options.accept_ids = pipeline.InputIds();
    options.hardware_timestamps = config->hardware_timestamps;
    options.link_check_ms = config->link_check_ms;
    options.reopen_backoff_max_ms = config->reopen_backoff_max_ms;
    auto on_link = [](const std::string& name, can::LinkState state, const std::string& why) {
      if (state == can::LinkState::kUp) spdlog::info("{}: link up ({}); receiving and sending again", name, why);
      else if (state == can::LinkState::kDown) spdlog::warn("{}: link down ({}); outputs on it are dropped", name, why);
      else spdlog::warn("{}: interface gone ({}); reopening with back-off", name, why);
    };
    auto channel = can::SocketCanChannel::Open(
        io, options,
        [&](const can::TimedFrame& f) { step(&f, f.t_ns); },
        on_link);
    if (!channel) {
      spdlog::error("{}", channel.error());
      return 1;
    }
    channels[iface] = std::move(channel).value();
  }
  output = channels.at(config->output_interface).get();
  for (auto& [name, ch] : channels) {
    if (std::find(config->interfaces.begin(), config->interfaces.end(), name) != config->interfaces.end()) ch->Start();
  }

  const can::TimeNs max_output_delay_ns = static_cast<can::TimeNs>(config->max_output_delay_ms * 1e6);
  boost::asio::steady_timer tick(io);
  std::function<void()> arm_tick = [&]() {
    // Half the output delay: an output no frame carried goes out at most 1.5 delays late.
    tick.expires_after(std::chrono::microseconds(static_cast<int64_t>(config->max_output_delay_ms * 500.0)));
    tick.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      // Outputs no input frame came to carry (the inputs paused or stopped) go out this late.
      step(nullptr, RealtimeNowNs() - max_output_delay_ns);
      arm_tick();
    });
  };
  arm_tick();

  boost::asio::steady_timer stats(io);
  std::function<void()> arm_stats = [&]() {
    stats.expires_after(std::chrono::seconds(10));
    stats.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      LogCounters(pipeline, channels);
      arm_stats();
    });
  };
  arm_stats();

  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int signo) {
    if (ec) return;
    spdlog::info("signal {}: stopping", signo);
    tick.cancel();
    stats.cancel();
    for (auto& [name, ch] : channels) ch->Close();
    io.stop();
  });

  std::string names;
  for (const auto& i : config->interfaces) names += (names.empty() ? "" : ", ") + i;
  spdlog::info("rimodo {} running: reading {}, publishing on {}", RIMODO_VERSION, names, config->output_interface);
  io.run();
  {
    std::lock_guard<std::mutex> lock(solver_mutex);
    solver_stop = true;
  }
  solver_wake.notify_one();
  if (solver.joinable()) solver.join();
  LogCounters(pipeline, channels);
  return 0;
}

}  // namespace rimodo::service
