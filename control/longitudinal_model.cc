#include "control/longitudinal_model.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace rimodo::control {
namespace {
constexpr double kG = 9.81;

double Interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (at <= x.front()) return y.front();
  if (at >= x.back()) return y.back();
  const size_t k = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), at) - x.begin());
  const double f = (at - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + f * (y[k] - y[k - 1]);
}
}  // namespace

double PedalMap::Force(double p) const { return Interpolate(pct, force_n, p); }
double PedalMap::Pedal(double f) const { return Interpolate(force_n, pct, f); }

Status PedalMap::Check(const char* pct_key, const char* force_key) const {
  const std::string p(pct_key), f(force_key);
  if (pct.size() < 2) return MakeError(p + ": needs at least 2 entries");
  if (force_n.size() != pct.size()) return MakeError(f + ": needs one force per entry of " + p);
  if (pct.front() != 0.0) return MakeError(p + ": must start at 0 %");
  for (size_t i = 0; i < pct.size(); ++i) {
    if (!(pct[i] >= 0.0 && pct[i] <= 100.0)) return MakeError(p + ": must be 0..100 %");
    if (!std::isfinite(force_n[i])) return MakeError(f + ": must be finite");
    if (i > 0 && !(pct[i] > pct[i - 1])) {
      return MakeError(p + ": must be strictly increasing (entry " + std::to_string(i) + ")");
    }
    if (i > 0 && !(force_n[i] > force_n[i - 1])) {
      return MakeError(f + ": must be strictly increasing (entry " + std::to_string(i) + ")");
    }
  }
  return Status::Ok();
}

Status LongitudinalModel::Options::Check() const {
  for (auto [v, name] : {std::pair{mass_kg, "longitudinal.mass_kg"}, {cda_m2, "longitudinal.cda_m2"},
                         {air_density_kgpm3, "LongitudinalModel::Options::air_density_kgpm3 (not a config key)"},
                         {motor_power_w, "longitudinal.motor_power_w"}, {regen_fade_mps, "longitudinal.regen_fade_mps"}}) {
    if (!(v > 0.0) || !std::isfinite(v)) return MakeError(std::string(name) + ": must be > 0, got " + std::to_string(v));
  }
  if (!(rolling_coefficient >= 0.0) || !std::isfinite(rolling_coefficient)) {
    return MakeError("longitudinal.rolling_coefficient: must be >= 0, got " + std::to_string(rolling_coefficient));
  }
  if (Status s = throttle.Check("longitudinal.throttle_pct", "longitudinal.throttle_force_n"); !s.ok()) return s;
  if (!(throttle.force_n.back() > 0.0)) return MakeError("longitudinal.throttle_force_n: its last force must be > 0");
  if (Status s = brake.Check("longitudinal.brake_pct", "longitudinal.brake_force_n"); !s.ok()) return s;
  if (brake.force_n.front() != 0.0) return MakeError("longitudinal.brake_force_n: must start at 0 N (at 0 %)");
  return Status::Ok();
}

LongitudinalModel::LongitudinalModel(const Options& options) : options_(options) {}

double LongitudinalModel::ResistanceN(double v) const {
  const Options& o = options_;
  const double sgn = v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0);
  return 0.5 * o.air_density_kgpm3 * o.cda_m2 * v * std::abs(v) + o.rolling_coefficient * o.mass_kg * kG * sgn;
}

// Above 0: the map's force, capped by the power (F v <= P); below: regeneration, fading at low speed.
double LongitudinalModel::DriveForceN(double throttle_pct, double v) const {
  const double f = options_.throttle.Force(throttle_pct);
  if (f >= 0.0) return std::min(f, options_.motor_power_w / std::max(std::abs(v), 0.1));
  return f * std::min(1.0, std::abs(v) / options_.regen_fade_mps);
}

double LongitudinalModel::Acceleration(const Pedals& p, double v, double slope_rad) const {
  const Options& o = options_;
  const double brake = o.brake.Force(p.brake_pct);
  double f = DriveForceN(p.throttle_pct, v) - ResistanceN(v) - o.mass_kg * kG * std::sin(slope_rad);
  // Friction brakes oppose motion; at standstill they hold up to their force.
  if (v > 0.0) f -= brake;
  else if (v < 0.0) f += brake;
  else f = std::copysign(std::max(0.0, std::abs(f) - brake), f);
  return f / o.mass_kg;
}

// m a = F_drive(throttle, v) - R(v) - F_brake: the throttle while its force reaches, the brake on
// top of the full regeneration beyond.
Pedals LongitudinalModel::PedalsFor(double accel_mps2, double v) const {
  const Options& o = options_;
  Pedals out;
  const double need = o.mass_kg * accel_mps2 + ResistanceN(v);
  const double regen_max = DriveForceN(0.0, v);  // <= 0
  if (need >= regen_max) {
    if (need >= 0.0) {
      // Where the power caps the force, no pedal gives more than the cap: ask for the map's force
      // at the cap (100 % if the map ends there).
      const double cap = o.motor_power_w / std::max(std::abs(v), 0.1);
      out.throttle_pct = need >= cap ? o.throttle.pct.back() : o.throttle.Pedal(need);
    } else {
      const double fade = std::min(1.0, std::abs(v) / o.regen_fade_mps);
      out.throttle_pct = o.throttle.Pedal(need / fade);
    }
  } else {
    out.throttle_pct = 0.0;
    out.brake_pct = o.brake.Pedal(regen_max - need);
  }
  return out;
}

}  // namespace rimodo::control
