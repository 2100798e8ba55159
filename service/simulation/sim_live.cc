// `rimodo sim --live --iface IF`: the simulated drive-by-wire car (sim/dbw_car.h) on a real bus in
// real time: its sensors' frames, its DBW ECU's DBW_STATE and the driver's CRUISE_SETPOINT go out
// as the simulated time reaches them (5 ms steps on the steady clock), and it obeys the
// DBW_LONG_CMD / DBW_STEER_CMD frames it receives. At the end it prints what the car did against
// the truth, one JSON object, for the three-process vcan test (simulator, rimodo run, rimodo control).
// Its sensors can be made faulty (--inject swap-wheels@15, gyro-zero:left@15: stream_fault_injector.h).
// It runs in the daemons' shell (service/daemon/daemon_shell.h): one channel, the 5 ms tick, SIGINT/SIGTERM.
#include <chrono>
#include <cmath>
#include <cstdio>

#include <spdlog/spdlog.h>

#include "common/exit_code.h"
#include "service/daemon/daemon_shell.h"
#include "service/node/databases.h"
#include "service/simulation/sim_commands.h"
#include "service/simulation/stream_fault_injector.h"
#include "sim/dbw_car.h"
#include "sim/scenario.h"

namespace rimodo::service {

int RunSimLive(const SimLiveOptions& o) {
  auto dbs = LoadDatabases(ServiceConfig{}, {.require_dbw = true});  // the built-in DBCs
  if (!dbs) {
    spdlog::error("{}", dbs.error());
    return ExitCode(dbs);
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
  // The sensors' faults, on the car's clock (START after engaging).
  std::vector<sim::FaultSpec> sensor_faults = o.sensor_faults;
  for (sim::FaultSpec& f : sensor_faults) f.start_s += o.standstill_s;
  auto injector = StreamFaultInjector::Create((*dbs)->catalog, std::move(sensor_faults));
  if (!injector) {
    spdlog::error("{}", injector.error());
    return ExitCode(injector.kind());
  }

  DaemonShellOptions so;
  so.receive_on = {o.iface};
  so.output_interface = o.iface;
  so.channel.send_queue_capacity = 4096;
  for (messages::MessageId id : {messages::MessageId::kDbwLongCmd, messages::MessageId::kDbwSteerCmd}) {
    const dbc::Message* m = (*dbs)->catalog.message(id);
    so.channel.accept_ids.emplace_back(m->id, m->is_extended);
  }
  so.link_down_note = "the car's frames on it are dropped";
  so.stats_period = std::chrono::nanoseconds(0);  // the JSON at the end says what happened
  DaemonShell shell(std::move(so));
  if (Status s = shell.Open(); !s.ok()) {
    spdlog::error("{}", s.message());
    return ExitCode(s);
  }
  // The simulated time: the steady clock since the shell started (its 5 ms ticks count from there).
  auto sim_now = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - shell.started()).count(); };
  // What the car did, from the commands' point of view and the truth's.
  double released_at = -1.0, last_engaged_at = -1.0, stopped_at = -1.0, se = 0.0, peak = 0.0;
  uint64_t n = 0, commands = 0, sent = 0;
  const double t_end = o.standstill_s + o.duration_s;
  double first_fault = 1e18;
  for (double at : {o.brake_at_s, o.nan_setpoint_at_s, o.fault_at_s}) {
    if (at >= 0.0) first_fault = std::min(first_fault, o.standstill_s + at);
  }
  for (const sim::FaultSpec& f : o.sensor_faults) first_fault = std::min(first_fault, o.standstill_s + f.start_s);
  double max_speed_after_fault = 0.0, after_se = 0.0;
  uint64_t after_n = 0;
  DaemonShellHooks hooks;
  hooks.on_frame = [&](const can::TimedFrame& f) {
    const bool before = dbw.commanded();
    dbw.OnFrame(f.frame, sim_now());
    ++commands;
    if (before && !dbw.commanded()) released_at = sim_now() - o.standstill_s;
    if (dbw.commanded()) last_engaged_at = sim_now() - o.standstill_s;
  };
  hooks.tick_period = std::chrono::microseconds(5000);
  hooks.tick_cadence = DaemonShellHooks::Cadence::kFixedRate;
  hooks.on_tick = [&] {
    const double t = std::min(sim_now(), t_end);
    Status s = dbw.AdvanceTo(t, [&](double ts, const Expected<can::Frame>& f) -> Status {
      if (!f) return MakeError(f.error());
      shell.Send(injector->Apply(ts, *f));
      ++sent;
      return Status::Ok();
    });
    if (!s.ok()) return shell.Stop(std::move(s));
    const sim::TruthState& st = dbw.plant().state();
    if (t >= o.standstill_s + 15.0 && t < first_fault) {
      const double e = st.speed_mps - o.set_speed_mps;
      se += e * e;
      peak = std::max(peak, std::abs(e));
      ++n;
    }
    if (stopped_at < 0.0 && t >= first_fault && st.speed_mps <= 0.0) stopped_at = t - first_fault;
    if (t >= first_fault) max_speed_after_fault = std::max(max_speed_after_fault, st.speed_mps);
    if (t >= first_fault + 2.0 && dbw.commanded()) {  // the exclusion's transient past, while commanded
      const double e = st.speed_mps - o.set_speed_mps;
      after_se += e * e;
      ++after_n;
    }
    if (t >= t_end) shell.Stop();
  };
  spdlog::info("rimodo sim --live on {}: the e2o at set speed {:.2f} m/s, engaging at {:.1f} s, for {:.0f} s", o.iface,
               o.set_speed_mps, o.standstill_s, o.duration_s);
  if (Status failure = shell.Run(std::move(hooks)); !failure.ok()) {
    spdlog::error("{}", failure.message());
    return ExitCode(failure);
  }
  const sim::TruthState& st = dbw.plant().state();
  std::printf("{\"frames_sent\": %llu, \"commands_received\": %llu, \"distance_m\": %.2f, \"final_speed_mps\": %.4f, "
              "\"speed_rms_error_mps\": %.5f, \"speed_peak_error_mps\": %.5f, \"commanded_at_end\": %s, "
              "\"released_at_s\": %.3f, \"last_commanded_at_s\": %.3f, \"stopped_after_fault_s\": %.3f, "
              "\"max_speed_after_fault_mps\": %.4f, \"speed_rms_error_after_fault_mps\": %.5f, "
              "\"sensor_frames_changed\": %llu}\n",
              static_cast<unsigned long long>(sent), static_cast<unsigned long long>(commands), st.distance_m,
              st.speed_mps, n ? std::sqrt(se / static_cast<double>(n)) : -1.0, peak, dbw.commanded() ? "true" : "false",
              released_at, last_engaged_at, stopped_at, max_speed_after_fault,
              after_n ? std::sqrt(after_se / static_cast<double>(after_n)) : -1.0,
              static_cast<unsigned long long>(injector->frames_changed()));
  return 0;
}

}  // namespace rimodo::service
