#include "sim/dbw_car.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "dbc/e2e.h"

namespace rimodo::sim {
namespace {
constexpr double kEcuPeriod = 0.02;  // DBW_STATE, 50 Hz
constexpr double kHmiPeriod = 0.1;   // CRUISE_SETPOINT, 10 Hz
}  // namespace

DbwCar::DbwCar(const Scenario& car, const Options& options, const dbc::Database& rimodo_dbc,
               const dbc::Database& vehicle_dbc)
    : options_(options),
      plant_([&] {
        VehiclePlant::Options p = options.plant;
        p.track_m = car.track_m;
        return p;
      }(), options.x_m, options.y_m, options.yaw_rad),
      sensors_(car, [&] {
        SensorSuite::Options s;
        s.seed = options.seed;
        return s;
      }(), rimodo_dbc, vehicle_dbc),
      tx_(vehicle_dbc),
      rx_(vehicle_dbc) {
  if (const dbc::Message* m = vehicle_dbc.FindMessage("CRUISE_SETPOINT")) setpoint_e2e_ = dbc::FindE2eLayout(*m);
}

void DbwCar::OnFrame(const can::Frame& frame, double t_s) {
  auto d = rx_.Decode(frame);
  if (!d || d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) return;  // the ECU ignores those
  const dbc::DecodeResult& r = d->result;
  if (d->message->name == "DBW_LONG_CMD") {
    long_enable_ = r.Get("ENABLE").value_or(0.0) != 0.0;
    pedals_.throttle_pct = r.Get("THROTTLE_PCT").value_or(0.0);
    pedals_.brake_pct = r.Get("BRAKE_PCT").value_or(0.0);
  } else if (d->message->name == "DBW_STEER_CMD") {
    steer_enable_ = r.Get("ENABLE").value_or(0.0) != 0.0;
    steer_rad_ = r.Get("STEER_ANGLE_CMD_DEG").value_or(0.0) * M_PI / 180.0;
  } else {
    return;
  }
  plant_.Command(t_s, long_enable_, pedals_, steer_enable_, steer_rad_);
}

Status DbwCar::AdvanceTo(double t_s, const SensorSuite::Sink& sink) {
  plant_.AdvanceTo(t_s);
  batch_.clear();
  auto collect = [&](double ts, const Expected<can::Frame>& f) -> Status {
    if (!f) return MakeError(f.error());
    batch_.emplace_back(ts, *f);
    return Status::Ok();
  };
  if (Status s = sensors_.Advance(t_s, [&](double ts) -> const TruthState& { return plant_.At(ts); }, collect); !s.ok()) {
    return s;
  }
  const Options& o = options_;
  // The DBW ECU: engaged while enabled; the driver's pedals and steering.
  for (double t = (ecu_k_ + 1) * kEcuPeriod; t <= t_s; t = (++ecu_k_ + 1) * kEcuPeriod) {
    const bool brake = o.brake_at_s >= 0.0 && t >= o.brake_at_s && t < o.brake_at_s + 1.0;
    if (Status s = collect(t, tx_.Encode("DBW_STATE", {{"ENGAGED", long_enable_ ? 1.0 : 0.0},
                                                       {"BRAKE_PEDAL", brake ? 1.0 : 0.0}, {"ACCEL_PEDAL", 0.0},
                                                       {"STEER_OVERRIDE", 0.0}, {"FAULT", 0.0}, {"FAULT_CODE", 0.0},
                                                       {"STEER_ANGLE_DEG", plant_.steer_rad() * 180.0 / M_PI}},
                                           {dbc::RangePolicy::kClamp}));
        !s.ok()) {
      return s;
    }
  }
  // The driver's cruise set point; a NaN can only be put on the bus as float32 bytes.
  for (double t = (hmi_k_ + 1) * kHmiPeriod; t <= t_s; t = (++hmi_k_ + 1) * kHmiPeriod) {
    auto f = tx_.Encode("CRUISE_SETPOINT", {{"ENGAGE", t >= o.engage_at_s ? 1.0 : 0.0}, {"CANCEL", 0.0},
                                            {"SET_SPEED_MPS", o.set_speed_mps}});
    if (!f) return MakeError(f.error());
    if (o.nan_setpoint_at_s >= 0.0 && t >= o.nan_setpoint_at_s && setpoint_e2e_) {
      const float nan = std::numeric_limits<float>::quiet_NaN();
      std::memcpy(&f->data[2], &nan, sizeof(nan));  // SET_SPEED_MPS: float32, little-endian from bit 16
      dbc::E2eProtect(*setpoint_e2e_, std::span<uint8_t>(f->data.data(), f->len), f->data[1] & 0x0F);
    }
    if (Status s = collect(t, *f); !s.ok()) return s;
  }
  std::stable_sort(batch_.begin(), batch_.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [ts, f] : batch_) {
    if (Status s = sink(ts, f); !s.ok()) return s;
  }
  t_s_ = t_s;
  return Status::Ok();
}

}  // namespace rimodo::sim
