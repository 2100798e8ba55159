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
  auto catalog = messages::Catalog::Bind(rimodo_dbc, vehicle_dbc, {.require_dbw = true});
  if (!catalog) {
    catalog_status_ = MakeError(catalog.error());
    return;
  }
  catalog_ = std::move(catalog).value();
  setpoint_e2e_ = dbc::FindE2eLayout(*catalog_.message(messages::MessageId::kCruiseSetpoint));
}

void DbwCar::OnFrame(const can::Frame& frame, double t_s) {
  auto d = rx_.Decode(frame);
  if (!d || d->e2e == can::E2eResult::kBadCrc || d->e2e == can::E2eResult::kTooShort) return;  // the ECU ignores those
  if (auto l = catalog_.Decode<messages::DbwLongCmd>(*d)) {
    long_enable_ = l->enable;
    pedals_.throttle_pct = l->throttle_pct;
    pedals_.brake_pct = l->brake_pct;
  } else if (auto st = catalog_.Decode<messages::DbwSteerCmd>(*d)) {
    steer_enable_ = st->enable;
    steer_rad_ = st->steer_angle_cmd_deg * M_PI / 180.0;
  } else {
    return;
  }
  plant_.Command(t_s, long_enable_, pedals_, steer_enable_, steer_rad_);
}

Status DbwCar::AdvanceTo(double t_s, const SensorSuite::Sink& sink) {
  if (!catalog_status_.ok()) return catalog_status_;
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
    messages::DbwState state;
    state.engaged = long_enable_;
    state.brake_pedal = brake;
    state.steer_angle_deg = plant_.steer_rad() * 180.0 / M_PI;
    if (Status s = collect(t, catalog_.Encode(state, tx_));
        !s.ok()) {
      return s;
    }
  }
  // The driver's cruise set point; a NaN can only be put on the bus as float32 bytes.
  for (double t = (hmi_k_ + 1) * kHmiPeriod; t <= t_s; t = (++hmi_k_ + 1) * kHmiPeriod) {
    auto f = catalog_.Encode(messages::CruiseSetpoint{t >= o.engage_at_s, false, o.set_speed_mps}, tx_,
                             {dbc::RangePolicy::kError});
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
