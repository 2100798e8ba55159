// `rimodo sim --live --iface IF`: the simulated drive-by-wire car (sim/dbw_car.h) on a real bus in
// real time: its sensors' frames, its DBW ECU's DBW_STATE and the driver's CRUISE_SETPOINT go out
// as the simulated time reaches them (5 ms steps on the steady clock), and it obeys the
// DBW_LONG_CMD / DBW_STEER_CMD frames it receives. At the end it prints what the car did against
// the truth, one JSON object, for the three-process vcan test (simulator, rimodo run, rimodo control).
#include <utility>  // before Boost 1.74's Asio in C++20

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "can/socketcan_channel.h"
#include "service/node/databases.h"
#include "service/simulation/sim_commands.h"
#include "sim/dbw_car.h"
#include "sim/scenario.h"

namespace rimodo::service {

int RunSimLive(const SimLiveOptions& o) {
  auto dbs = LoadDatabases(ServiceConfig{}, {.require_dbw = true});  // the built-in DBCs
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return 1;
  }
  const dbc::Database* rdb = &(*dbs)->rimodo;
  const dbc::Database* vdb = &(*dbs)->vehicle;
  const sim::Scenario car = *sim::FindScenario("e2o-urban");
  sim::DbwCar::Options co;
  co.seed = o.seed;
  co.set_speed_mps = o.set_speed_mps;
  co.engage_at_s = o.standstill_s;
  co.brake_at_s = o.brake_at_s >= 0.0 ? o.standstill_s + o.brake_at_s : -1.0;
  co.nan_setpoint_at_s = o.nan_setpoint_at_s >= 0.0 ? o.standstill_s + o.nan_setpoint_at_s : -1.0;
  sim::DbwCar dbw(car, co, *rdb, *vdb);

  boost::asio::io_context io;
  can::ChannelOptions opts;
  opts.iface = o.iface;
  opts.send_queue_capacity = 4096;
  for (messages::MessageId id : {messages::MessageId::kDbwLongCmd, messages::MessageId::kDbwSteerCmd}) {
    const dbc::Message* m = (*dbs)->catalog.message(id);
    opts.accept_ids.emplace_back(m->id, m->is_extended);
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto sim_now = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  // What the car did, from the commands' point of view and the truth's.
  double released_at = -1.0, last_engaged_at = -1.0, stopped_at = -1.0, se = 0.0, peak = 0.0;
  uint64_t n = 0, commands = 0, sent = 0;
  auto channel = can::SocketCanChannel::Open(
      io, opts,
      [&](const can::TimedFrame& f) {
        const bool before = dbw.commanded();
        dbw.OnFrame(f.frame, sim_now());
        ++commands;
        if (before && !dbw.commanded()) released_at = sim_now() - o.standstill_s;
        if (dbw.commanded()) last_engaged_at = sim_now() - o.standstill_s;
      },
      [](const std::string& name, can::LinkState state, const std::string& why) {
        spdlog::warn("{}: link {} ({})", name, can::ToString(state), why);
      });
  if (!channel) {
    spdlog::error("{}", channel.error());
    return 1;
  }
  (*channel)->Start();
  const double t_end = o.standstill_s + o.duration_s;
  double first_fault = 1e18;
  for (double at : {o.brake_at_s, o.nan_setpoint_at_s, o.fault_at_s}) {
    if (at >= 0.0) first_fault = std::min(first_fault, o.standstill_s + at);
  }
  boost::asio::steady_timer tick(io);
  int k = 0;
  Status failure = Status::Ok();
  std::function<void()> arm = [&]() {
    tick.expires_at(t0 + std::chrono::microseconds(5000 * (++k)));
    tick.async_wait([&](const boost::system::error_code& ec) {
      if (ec) return;
      const double t = std::min(sim_now(), t_end);
      Status s = dbw.AdvanceTo(t, [&](double, const Expected<can::Frame>& f) -> Status {
        if (!f) return MakeError(f.error());
        (*channel)->Send(*f);
        ++sent;
        return Status::Ok();
      });
      if (!s.ok()) {
        failure = s;
        io.stop();
        return;
      }
      const sim::TruthState& st = dbw.plant().state();
      if (t >= o.standstill_s + 15.0 && t < first_fault) {
        const double e = st.speed_mps - o.set_speed_mps;
        se += e * e;
        peak = std::max(peak, std::abs(e));
        ++n;
      }
      if (stopped_at < 0.0 && t >= first_fault && st.speed_mps <= 0.0) stopped_at = t - first_fault;
      if (t >= t_end) {
        (*channel)->Close();
        io.stop();
        return;
      }
      arm();
    });
  };
  arm();
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (ec) return;
    io.stop();
  });
  spdlog::info("rimodo sim --live on {}: the e2o at set speed {:.2f} m/s, engaging at {:.1f} s, for {:.0f} s", o.iface,
               o.set_speed_mps, o.standstill_s, o.duration_s);
  io.run();
  if (!failure.ok()) {
    spdlog::error("{}", failure.message());
    return 1;
  }
  const sim::TruthState& st = dbw.plant().state();
  std::printf("{\"frames_sent\": %llu, \"commands_received\": %llu, \"distance_m\": %.2f, \"final_speed_mps\": %.4f, "
              "\"speed_rms_error_mps\": %.5f, \"speed_peak_error_mps\": %.5f, \"commanded_at_end\": %s, "
              "\"released_at_s\": %.3f, \"last_commanded_at_s\": %.3f, \"stopped_after_fault_s\": %.3f}\n",
              static_cast<unsigned long long>(sent), static_cast<unsigned long long>(commands), st.distance_m,
              st.speed_mps, n ? std::sqrt(se / static_cast<double>(n)) : -1.0, peak, dbw.commanded() ? "true" : "false",
              released_at, last_engaged_at, stopped_at);
  return 0;
}

}  // namespace rimodo::service
