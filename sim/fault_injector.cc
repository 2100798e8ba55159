#include "sim/fault_injector.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdlib>
#include <map>
#include <optional>
#include <random>
#include <unordered_map>

#include "can/candump_log.h"
#include "can/message_codec.h"
#include "dbc/codec.h"
#include "dbc/e2e.h"

namespace rimodo::sim {

namespace {

using messages::MessageId;

struct KindInfo {
  FaultKind kind;
  const char* name;
  FaultTarget default_target;
  double default_magnitude;  // NaN: none
  bool one_shot;
};

// The table of the header, in its order.
constexpr std::array<KindInfo, 23> kKinds{{
    {FaultKind::kSwapWheels, "swap-wheels", FaultTarget::kWheels, NAN, false},
    {FaultKind::kAxleSign, "axle-sign", FaultTarget::kLeft, NAN, false},
    {FaultKind::kGyroZero, "gyro-zero", FaultTarget::kLeft, NAN, false},
    {FaultKind::kGyroStuck, "gyro-stuck", FaultTarget::kLeft, NAN, false},
    {FaultKind::kGyroNoise, "gyro-noise", FaultTarget::kLeft, 2.0, false},
    {FaultKind::kGyroDrift, "gyro-drift", FaultTarget::kLeft, 0.02, false},
    {FaultKind::kWheelSlip, "wheel-slip", FaultTarget::kLeft, 1.3, false},
    {FaultKind::kSpeedoZero, "speedo-zero", FaultTarget::kSpeedometer, NAN, false},
    {FaultKind::kSpeedoStuck, "speedo-stuck", FaultTarget::kSpeedometer, NAN, false},
    {FaultKind::kSpeedoScale, "speedo-scale", FaultTarget::kSpeedometer, 10.0, false},
    {FaultKind::kGnssJump, "gnss-jump", FaultTarget::kGnss, 50.0, false},
    {FaultKind::kCompassStuck, "compass-stuck", FaultTarget::kCompass, NAN, false},
    {FaultKind::kYawRateStuck, "yaw-rate-stuck", FaultTarget::kYawRate, NAN, false},
    {FaultKind::kYawRateDrift, "yaw-rate-drift", FaultTarget::kYawRate, 0.1, false},
    {FaultKind::kForgedPayload, "forged-payload", FaultTarget::kInputs, NAN, false},
    {FaultKind::kCounterJump, "counter-jump", FaultTarget::kInputs, 4.0, false},
    {FaultKind::kDuplicate, "duplicate", FaultTarget::kInputs, NAN, false},
    {FaultKind::kRandomPayload, "random-payload", FaultTarget::kInputs, NAN, false},
    {FaultKind::kBadCrc, "bad-crc", FaultTarget::kInputs, NAN, false},
    {FaultKind::kSilence, "silence", FaultTarget::kInputs, NAN, false},
    {FaultKind::kGnssOutage, "gnss-outage", FaultTarget::kGnss, NAN, false},
    {FaultKind::kFutureStamp, "future-stamp", FaultTarget::kInputs, 1000.0, true},
    {FaultKind::kClockStep, "clock-step", FaultTarget::kInputs, 1000.0, true},
}};

const KindInfo& Info(FaultKind kind) {
  for (const KindInfo& k : kKinds) {
    if (k.kind == kind) return k;
  }
  assert(false && "every kind has a row");
  return kKinds[0];
}

constexpr std::array<std::pair<FaultTarget, const char*>, 8> kTargets{{
    {FaultTarget::kLeft, "left"},
    {FaultTarget::kRight, "right"},
    {FaultTarget::kWheels, "wheels"},
    {FaultTarget::kSpeedometer, "speedo"},
    {FaultTarget::kGnss, "gnss"},
    {FaultTarget::kCompass, "compass"},
    {FaultTarget::kYawRate, "yaw-rate"},
    {FaultTarget::kInputs, "inputs"},
}};

// The targets a kind can hit.
std::vector<FaultTarget> AllowedTargets(FaultKind kind) {
  switch (kind) {
    case FaultKind::kSwapWheels:
      return {FaultTarget::kWheels};
    case FaultKind::kAxleSign:
      return {FaultTarget::kLeft, FaultTarget::kRight};
    case FaultKind::kGyroZero:
    case FaultKind::kGyroStuck:
    case FaultKind::kGyroNoise:
    case FaultKind::kGyroDrift:
    case FaultKind::kWheelSlip:
      return {FaultTarget::kLeft, FaultTarget::kRight, FaultTarget::kWheels};
    case FaultKind::kSpeedoZero:
    case FaultKind::kSpeedoStuck:
    case FaultKind::kSpeedoScale:
      return {FaultTarget::kSpeedometer};
    case FaultKind::kGnssJump:
    case FaultKind::kGnssOutage:
      return {FaultTarget::kGnss};
    case FaultKind::kCompassStuck:
      return {FaultTarget::kCompass};
    case FaultKind::kYawRateStuck:
    case FaultKind::kYawRateDrift:
      return {FaultTarget::kYawRate};
    case FaultKind::kClockStep:
      return {FaultTarget::kInputs};
    default:
      return {FaultTarget::kLeft,  FaultTarget::kRight,   FaultTarget::kWheels, FaultTarget::kSpeedometer,
              FaultTarget::kGnss, FaultTarget::kCompass, FaultTarget::kYawRate, FaultTarget::kInputs};
  }
}

// Why a magnitude is out of range for the kind, or "" if it is fine.
std::string MagnitudeProblem(FaultKind kind, double m) {
  if (!std::isfinite(m)) return "must be a finite number";
  switch (kind) {
    case FaultKind::kGyroNoise:
      return m > 0.0 ? "" : "the noise's std (rad/s) must be > 0";
    case FaultKind::kWheelSlip:
      return m > 0.0 ? "" : "the spin's factor must be > 0";
    case FaultKind::kSpeedoScale:
      return m > -100.0 ? "" : "the error in % must be > -100";
    case FaultKind::kGnssJump:
      return m > 0.0 && m <= 1e6 ? "" : "the jump (m) must be > 0 and at most 1e6";
    case FaultKind::kCounterJump:
      return m >= 1.0 && m <= 14.0 && m == std::floor(m) ? "" : "the skip must be a whole number 1..14 (15 would be a repeat)";
    case FaultKind::kFutureStamp:
      return m > 0.0 ? "" : "the offset (s) must be > 0";
    case FaultKind::kClockStep:
      return m != 0.0 ? "" : "the step (s) must not be 0";
    default:
      return "";
  }
}

// Parses a whole number text as a double (the whole text: "10", "2.5", "1e3").
std::optional<double> ParseNumber(std::string_view text) {
  if (text.empty()) return std::nullopt;
  const std::string s(text);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string TargetNames(const std::vector<FaultTarget>& targets) {
  std::string out;
  for (FaultTarget t : targets) out += (out.empty() ? "" : ", ") + std::string(ToString(t));
  return out;
}

std::string FormatSeconds(double s) {
  char b[32];
  std::snprintf(b, sizeof(b), "%g", s);
  return b;
}

// ---- The injection ----------------------------------------------------------------------------------

// How a frame's COUNTER is set when the sequences are made whole (Renumber below).
enum class Seq {
  kKeep,      // as it came (renumbered only if its message's sequence is being renumbered)
  kResign,    // re-encoded: gets the sequence's next COUNTER and its CRC
  kRepeat,    // a copy: the COUNTER of the frame before it, re-signed
  kExplicit,  // the fault chose its bytes (a jump, a corrupt CRC, random bytes): left exactly so
};

struct Item {
  can::TimeNs rx_ns;  // when it was on the bus: the output's order
  can::TimedFrame f;
  std::optional<MessageId> id;  // the schema's message, if the frame is one
  int source_gap = 1;           // COUNTER step from the previous frame of its source stream
  int source_counter = -1;      // its COUNTER in the input (-1: unprotected or a bad CRC)
  Seq seq = Seq::kKeep;
};

bool IsWheelMessage(MessageId id, bool left) {
  return left ? (id == MessageId::kWheelGyroL || id == MessageId::kWheelAccelL)
              : (id == MessageId::kWheelGyroR || id == MessageId::kWheelAccelR);
}

bool Hits(FaultTarget target, MessageId id) {
  switch (target) {
    case FaultTarget::kLeft:
      return IsWheelMessage(id, true);
    case FaultTarget::kRight:
      return IsWheelMessage(id, false);
    case FaultTarget::kWheels:
      return IsWheelMessage(id, true) || IsWheelMessage(id, false);
    case FaultTarget::kSpeedometer:
      return id == MessageId::kSpeedometer;
    case FaultTarget::kGnss:
      return id == MessageId::kGnssFix || id == MessageId::kGnssStatus || id == MessageId::kGnssVel;
    case FaultTarget::kCompass:
      return id == MessageId::kInsHeading;
    case FaultTarget::kYawRate:
      return id == MessageId::kYawRate;
    case FaultTarget::kInputs:
      return Hits(FaultTarget::kWheels, id) || Hits(FaultTarget::kSpeedometer, id) || Hits(FaultTarget::kGnss, id) ||
             Hits(FaultTarget::kCompass, id) || Hits(FaultTarget::kYawRate, id);
  }
  return false;
}

bool IsGyro(MessageId id) { return id == MessageId::kWheelGyroL || id == MessageId::kWheelGyroR; }
bool IsAccel(MessageId id) { return id == MessageId::kWheelAccelL || id == MessageId::kWheelAccelR; }

class Injector {
 public:
  Injector(const messages::Catalog& catalog, uint64_t seed)
      : catalog_(catalog),
        rx_{can::MessageCodec(catalog.database(messages::Bus::kRimodo)),
            can::MessageCodec(catalog.database(messages::Bus::kVehicle))},
        tx_{can::MessageCodec(catalog.database(messages::Bus::kRimodo)),
            can::MessageCodec(catalog.database(messages::Bus::kVehicle))},
        seed_(seed) {}

  std::vector<Item> Load(const std::vector<can::TimedFrame>& log) {
    std::vector<Item> items;
    items.reserve(log.size());
    std::map<std::pair<uint32_t, bool>, int> last_counter;
    for (const can::TimedFrame& f : log) {
      Item it{f.t_ns, f, Identify(f.frame), 1, -1, Seq::kKeep};
      if (it.id) {
        if (auto c = VerifiedCounter(*it.id, f.frame)) {
          it.source_counter = *c;
          auto [pos, inserted] = last_counter.try_emplace({f.frame.id, f.frame.extended}, *c);
          if (!inserted) {
            it.source_gap = (*c - pos->second + 16) % 16;
            pos->second = *c;
          }
        }
      }
      items.push_back(std::move(it));
    }
    return items;
  }

  Status Apply(const FaultSpec& spec, size_t index, can::TimeNs t0_ns, can::TimeNs t_last_ns, std::vector<Item>* items,
               FaultEffect* effect) {
    const double magnitude = std::isnan(spec.magnitude) ? DefaultMagnitude(spec.kind) : spec.magnitude;
    const can::TimeNs start_ns = t0_ns + static_cast<can::TimeNs>(std::llround(spec.start_s * 1e9));
    if (start_ns > t_last_ns) {
      return MakeError(ErrorKind::kUsage, "--fault " + spec.ToString() + ": starts after the log's end (" +
                                              FormatSeconds(static_cast<double>(t_last_ns - t0_ns) * 1e-9) + " s)");
    }
    const bool to_end = !std::isfinite(spec.duration_s);
    const can::TimeNs end_ns = to_end ? std::numeric_limits<can::TimeNs>::max()
                                      : start_ns + static_cast<can::TimeNs>(std::llround(spec.duration_s * 1e9));
    effect->spec = spec.ToString();
    rng_.seed(seed_ * 0x9E3779B97F4A7C15ULL + 0xD1B54A32D192ED03ULL * (index + 1));
    auto touched = [&](const Item& it) {
      const double t = static_cast<double>(it.rx_ns - t0_ns) * 1e-9;
      if (std::isnan(effect->first_s)) effect->first_s = t;
      effect->last_s = t;
    };
    auto in_window = [&](const Item& it) { return it.rx_ns >= start_ns && it.rx_ns < end_ns; };
    // The values at onset, per message (the stuck kinds).
    std::map<MessageId, messages::WheelGyro> held_gyro;
    std::map<MessageId, messages::Speedometer> held_speedo;
    std::map<MessageId, messages::InsHeading> held_heading;
    std::map<MessageId, messages::YawRate> held_yaw_rate;
    const double bearing = std::uniform_real_distribution<double>(0.0, 2.0 * M_PI)(rng_);
    std::map<std::pair<uint32_t, bool>, int> jumps;  // counter-jump: frames jumped so far per message
    bool one_shot_done = false;

    std::vector<Item> out;
    out.reserve(items->size() + (spec.kind == FaultKind::kDuplicate ? items->size() : 0));
    for (Item& it : *items) {
      // The clock step moves every stamp from onset on, whatever the frame.
      if (spec.kind == FaultKind::kClockStep) {
        if (it.rx_ns >= start_ns) {
          it.f.t_ns += static_cast<can::TimeNs>(std::llround(magnitude * 1e9));
          ++effect->frames_restamped;
          touched(it);
        }
        out.push_back(std::move(it));
        continue;
      }
      if (!it.id || !in_window(it) || !Hits(spec.target, *it.id)) {
        out.push_back(std::move(it));
        continue;
      }
      const MessageId id = *it.id;
      bool changed = false, drop = false;
      switch (spec.kind) {
        case FaultKind::kSwapWheels: {
          if (IsGyro(id)) {
            changed = Modify<messages::WheelGyro>(&it, [](messages::WheelGyro& g) { g.side = Other(g.side); });
          } else if (IsAccel(id)) {
            changed = Modify<messages::WheelAccel>(&it, [](messages::WheelAccel& a) { a.side = Other(a.side); });
          }
          break;
        }
        case FaultKind::kAxleSign: {
          if (IsGyro(id)) {
            changed = Modify<messages::WheelGyro>(&it, [](messages::WheelGyro& g) {
              g.gyro_y_radps = -g.gyro_y_radps;
              g.gyro_z_radps = -g.gyro_z_radps;
            });
          } else if (IsAccel(id)) {
            changed = Modify<messages::WheelAccel>(&it, [](messages::WheelAccel& a) {
              a.acc_y_mps2 = -a.acc_y_mps2;
              a.acc_z_mps2 = -a.acc_z_mps2;
            });
          }
          break;
        }
        case FaultKind::kGyroZero:
        case FaultKind::kGyroStuck:
        case FaultKind::kGyroNoise:
        case FaultKind::kGyroDrift:
        case FaultKind::kWheelSlip: {
          if (!IsGyro(id)) break;
          const double since_s = static_cast<double>(it.rx_ns - start_ns) * 1e-9;
          changed = Modify<messages::WheelGyro>(&it, [&](messages::WheelGyro& g) {
            switch (spec.kind) {
              case FaultKind::kGyroZero:
                g.gyro_x_radps = g.gyro_y_radps = g.gyro_z_radps = 0.0;
                g.saturated = false;
                break;
              case FaultKind::kGyroStuck: {
                const messages::WheelGyro& held = held_gyro.try_emplace(id, g).first->second;
                g.gyro_x_radps = held.gyro_x_radps;
                g.gyro_y_radps = held.gyro_y_radps;
                g.gyro_z_radps = held.gyro_z_radps;
                g.saturated = held.saturated;
                break;
              }
              case FaultKind::kGyroNoise: {
                std::normal_distribution<double> n(0.0, magnitude);
                g.gyro_x_radps += n(rng_);
                g.gyro_y_radps += n(rng_);
                g.gyro_z_radps += n(rng_);
                break;
              }
              case FaultKind::kGyroDrift:
                g.gyro_z_radps += magnitude * since_s;
                break;
              default:  // wheel-slip
                g.gyro_z_radps *= magnitude;
                break;
            }
          });
          break;
        }
        case FaultKind::kSpeedoZero:
        case FaultKind::kSpeedoStuck:
        case FaultKind::kSpeedoScale:
          changed = Modify<messages::Speedometer>(&it, [&](messages::Speedometer& s) {
            if (spec.kind == FaultKind::kSpeedoZero) {
              s.speed_kph = 0.0;
            } else if (spec.kind == FaultKind::kSpeedoStuck) {
              s.speed_kph = held_speedo.try_emplace(id, s).first->second.speed_kph;
            } else {
              s.speed_kph = std::floor(s.speed_kph * (1.0 + 0.01 * magnitude) + 1e-9);  // the car's whole km/h
            }
          });
          break;
        case FaultKind::kGnssJump:
          if (id != MessageId::kGnssFix) break;
          changed = Modify<messages::GnssFix>(&it, [&](messages::GnssFix& fix) {
            constexpr double kEarthRadiusM = 6'371'000.0;
            const double north = magnitude * std::cos(bearing), east = magnitude * std::sin(bearing);
            fix.lat_deg += north / kEarthRadiusM * 180.0 / M_PI;
            fix.lon_deg += east / (kEarthRadiusM * std::cos(fix.lat_deg * M_PI / 180.0)) * 180.0 / M_PI;
          });
          break;
        case FaultKind::kCompassStuck:
          changed = Modify<messages::InsHeading>(&it, [&](messages::InsHeading& h) {
            h = held_heading.try_emplace(id, h).first->second;
          });
          break;
        case FaultKind::kYawRateStuck:
        case FaultKind::kYawRateDrift:
          changed = Modify<messages::YawRate>(&it, [&](messages::YawRate& y) {
            if (spec.kind == FaultKind::kYawRateStuck) {
              y = held_yaw_rate.try_emplace(id, y).first->second;
            } else {
              y.value += magnitude * static_cast<double>(it.rx_ns - start_ns) * 1e-9;
            }
          });
          break;
        case FaultKind::kForgedPayload:
          changed = Forge(&it);
          break;
        case FaultKind::kCounterJump: {
          const auto layout = Layout(id);
          if (!layout || it.f.frame.len < layout->length) break;
          const auto c = VerifiedCounter(id, it.f.frame);
          if (!c) break;
          const int k = ++jumps[{it.f.frame.id, it.f.frame.extended}];
          dbc::E2eProtect(*layout, std::span<uint8_t>(it.f.frame.data.data(), it.f.frame.len),
                          static_cast<uint8_t>((*c + k * static_cast<int>(magnitude)) & 0xF));
          it.seq = Seq::kExplicit;
          changed = true;
          break;
        }
        case FaultKind::kDuplicate: {
          Item copy = it;
          copy.seq = Seq::kRepeat;
          copy.source_gap = 0;
          touched(it);
          out.push_back(std::move(it));
          out.push_back(std::move(copy));
          ++effect->frames_added;
          continue;
        }
        case FaultKind::kRandomPayload: {
          std::uniform_int_distribution<int> byte(0, 255);
          for (size_t i = 0; i < it.f.frame.len; ++i) it.f.frame.data[i] = static_cast<uint8_t>(byte(rng_));
          it.seq = Seq::kExplicit;
          changed = true;
          break;
        }
        case FaultKind::kBadCrc: {
          const auto layout = Layout(id);
          if (!layout || it.f.frame.len < layout->length) break;
          const uint32_t crc_byte = layout->crc->start_bit / 8;
          it.f.frame.data[crc_byte] ^= static_cast<uint8_t>(std::uniform_int_distribution<int>(1, 255)(rng_));
          it.seq = Seq::kExplicit;
          changed = true;
          break;
        }
        case FaultKind::kSilence:
        case FaultKind::kGnssOutage:
          drop = true;
          break;
        case FaultKind::kFutureStamp:
          if (one_shot_done) break;
          one_shot_done = true;
          it.f.t_ns += static_cast<can::TimeNs>(std::llround(magnitude * 1e9));
          ++effect->frames_restamped;
          touched(it);
          break;
        case FaultKind::kClockStep:
          break;  // handled above
      }
      if (drop) {
        ++effect->frames_dropped;
        touched(it);
        continue;
      }
      if (changed) {
        ++effect->frames_changed;
        touched(it);
      }
      out.push_back(std::move(it));
    }
    *items = std::move(out);
    return Status::Ok();
  }

  // Makes every re-encoded message's COUNTER sequence whole (see the header); returns how many
  // untouched frames were renumbered.
  uint64_t Renumber(std::vector<Item>* items) {
    struct State {
      bool renumber = false;
      int prev = -1;
    };
    std::map<std::pair<uint32_t, bool>, State> states;
    uint64_t renumbered = 0;
    for (Item& it : *items) {
      if (!it.id) continue;
      const auto layout = Layout(*it.id);
      if (!layout || it.f.frame.len < layout->length) continue;
      State& st = states[{it.f.frame.id, it.f.frame.extended}];
      const std::span<uint8_t> payload(it.f.frame.data.data(), it.f.frame.len);
      if (it.seq == Seq::kResign) st.renumber = true;
      if (it.seq == Seq::kRepeat || (st.renumber && it.seq != Seq::kExplicit)) {
        const int own = static_cast<int>(dbc::ExtractBits(payload, layout->counter->start_bit, layout->counter->length,
                                                          layout->counter->byte_order));
        const int first = it.source_counter >= 0 ? it.source_counter : own;
        const int c = st.prev < 0 ? first : (st.prev + (it.seq == Seq::kRepeat ? 0 : it.source_gap)) & 0xF;
        dbc::E2eProtect(*layout, payload, static_cast<uint8_t>(c));
        st.prev = c;
        if (it.seq == Seq::kKeep) ++renumbered;
      } else if (auto c = VerifiedCounter(*it.id, it.f.frame)) {
        st.prev = *c;  // a frame with a bad CRC says nothing of the sequence
      }
    }
    return renumbered;
  }

 private:
  static messages::Side Other(messages::Side s) {
    return s == messages::Side::kLeft ? messages::Side::kRight : messages::Side::kLeft;
  }

  std::optional<MessageId> Identify(const can::Frame& f) const {
    if (f.error || f.remote) return std::nullopt;
    if (auto id = catalog_.Identify(messages::Bus::kRimodo, f.id, f.extended)) return id;
    return catalog_.Identify(messages::Bus::kVehicle, f.id, f.extended);
  }

  const std::optional<dbc::E2eLayout>& Layout(MessageId id) {
    auto [it, inserted] = layouts_.try_emplace(id);
    if (inserted && catalog_.message(id) != nullptr) it->second = dbc::FindE2eLayout(*catalog_.message(id));
    return it->second;
  }

  // The frame's COUNTER if its CRC is right.
  std::optional<int> VerifiedCounter(MessageId id, const can::Frame& f) {
    const auto& layout = Layout(id);
    if (!layout) return std::nullopt;
    if (dbc::E2eVerify(*layout, f.payload()) != dbc::E2eCheck::kOk) return std::nullopt;
    return static_cast<int>(
        dbc::ExtractBits(f.payload(), layout->counter->start_bit, layout->counter->length, layout->counter->byte_order));
  }

  can::MessageCodec& Rx(MessageId id) { return rx_[catalog_.bus(id) == messages::Bus::kVehicle ? 1 : 0]; }
  can::MessageCodec& Tx(MessageId id) { return tx_[catalog_.bus(id) == messages::Bus::kVehicle ? 1 : 0]; }

  // Puts an encoded frame's bytes (and identifier) into the item, keeping its FD flags.
  static void Take(const can::Frame& encoded, Item* it) {
    it->f.frame.id = encoded.id;
    it->f.frame.extended = encoded.extended;
    it->f.frame.len = encoded.len;
    it->f.frame.data = encoded.data;
    it->seq = Seq::kResign;
  }

  // Decodes the item as T, lets `change` alter it, re-encodes it (the message may change: the
  // wheels' side). False if the frame does not decode (it is left as it was).
  template <typename T, typename F>
  bool Modify(Item* it, F&& change) {
    auto decoded = Rx(*it->id).Decode(it->f.frame);
    if (!decoded || decoded->e2e == can::E2eResult::kBadCrc || decoded->e2e == can::E2eResult::kTooShort) return false;
    auto typed = catalog_.Decode<T>(*decoded);
    if (!typed) return false;
    T m = *typed;
    change(m);
    auto encoded = catalog_.Encode(m, Tx(*it->id));
    if (!encoded) return false;
    Take(*encoded, it);
    it->id = Identify(it->f.frame);
    return true;
  }

  // forged-payload: every signal but CRC and COUNTER at random within its range (or its raw range).
  bool Forge(Item* it) {
    const dbc::Message* m = catalog_.message(*it->id);
    if (m == nullptr) return false;
    const std::optional<dbc::E2eLayout>& layout = Layout(*it->id);  // its CRC and COUNTER are the codec's
    std::map<std::string, double> values;
    for (const dbc::Signal& s : m->signals) {
      if (layout && (&s == layout->crc || &s == layout->counter)) continue;
      if (s.mux_role != dbc::MuxRole::kPlain) continue;
      double lo = s.minimum, hi = s.maximum;
      if (!s.has_range()) {
        const double span = std::ldexp(1.0, static_cast<int>(std::min<uint32_t>(s.length, 52)));
        lo = s.is_signed ? -0.5 * span : 0.0;
        hi = lo + span - 1.0;
        lo = lo * s.factor + s.offset;
        hi = hi * s.factor + s.offset;
        if (lo > hi) std::swap(lo, hi);
      }
      values[s.name] = std::uniform_real_distribution<double>(lo, hi)(rng_);
    }
    auto encoded = Tx(*it->id).Encode(m->name, values, {dbc::RangePolicy::kClamp});
    if (!encoded) return false;
    Take(*encoded, it);
    return true;
  }

  const messages::Catalog& catalog_;
  std::array<can::MessageCodec, 2> rx_;  // by bus: rimodo, vehicle
  std::array<can::MessageCodec, 2> tx_;
  uint64_t seed_;
  std::mt19937_64 rng_;
  std::map<MessageId, std::optional<dbc::E2eLayout>> layouts_;
};

}  // namespace

const char* ToString(FaultKind kind) { return Info(kind).name; }

const char* ToString(FaultTarget target) {
  for (const auto& [t, name] : kTargets) {
    if (t == target) return name;
  }
  return "?";
}

std::vector<FaultKind> AllFaultKinds() {
  std::vector<FaultKind> out;
  for (const KindInfo& k : kKinds) out.push_back(k.kind);
  return out;
}

bool IsOneShot(FaultKind kind) { return Info(kind).one_shot; }
FaultTarget DefaultTarget(FaultKind kind) { return Info(kind).default_target; }
double DefaultMagnitude(FaultKind kind) { return Info(kind).default_magnitude; }

std::string FaultSpec::ToString() const {
  std::string s = std::string(sim::ToString(kind)) + ":" + sim::ToString(target) + "@" + FormatSeconds(start_s);
  if (std::isfinite(duration_s)) s += ":" + FormatSeconds(duration_s);
  const double m = std::isnan(magnitude) ? DefaultMagnitude(kind) : magnitude;
  if (!std::isnan(m)) s += "=" + FormatSeconds(m);
  return s;
}

Expected<FaultSpec> ParseFaultSpec(std::string_view text) {
  const std::string quoted = "--fault " + std::string(text) + ": ";
  auto usage = [&](const std::string& why) -> Error { return MakeError(ErrorKind::kUsage, quoted + why); };
  const size_t at = text.find('@');
  if (at == std::string_view::npos) return usage("expected KIND[:TARGET]@START[:DURATION][=MAGNITUDE]");
  std::string_view head = text.substr(0, at), tail = text.substr(at + 1);
  // KIND[:TARGET]
  const size_t colon = head.find(':');
  const std::string_view kind_text = head.substr(0, colon);
  const KindInfo* info = nullptr;
  for (const KindInfo& k : kKinds) {
    if (kind_text == k.name) info = &k;
  }
  if (info == nullptr) {
    std::string names;
    for (const KindInfo& k : kKinds) names += (names.empty() ? "" : ", ") + std::string(k.name);
    return usage("unknown fault kind '" + std::string(kind_text) + "' (known: " + names + ")");
  }
  FaultSpec spec;
  spec.kind = info->kind;
  spec.target = info->default_target;
  const std::vector<FaultTarget> allowed = AllowedTargets(info->kind);
  if (colon != std::string_view::npos) {
    const std::string_view target_text = head.substr(colon + 1);
    std::optional<FaultTarget> target;
    for (const auto& [t, name] : kTargets) {
      if (target_text == name) target = t;
    }
    if (!target) {
      std::string names;
      for (const auto& [t, name] : kTargets) names += (names.empty() ? "" : ", ") + std::string(name);
      return usage("unknown target '" + std::string(target_text) + "' (known: " + names + ")");
    }
    if (std::find(allowed.begin(), allowed.end(), *target) == allowed.end()) {
      return usage(std::string(info->name) + " cannot hit '" + std::string(target_text) + "' (it can: " +
                   TargetNames(allowed) + ")");
    }
    spec.target = *target;
  }
  // START[:DURATION][=MAGNITUDE]
  const size_t eq = tail.find('=');
  const std::string_view times = tail.substr(0, eq);
  if (eq != std::string_view::npos) {
    const std::string_view m_text = tail.substr(eq + 1);
    if (std::isnan(info->default_magnitude)) return usage(std::string(info->name) + " takes no =MAGNITUDE");
    const auto m = ParseNumber(m_text);
    if (!m) return usage("MAGNITUDE '" + std::string(m_text) + "' is not a number");
    if (std::string why = MagnitudeProblem(info->kind, *m); !why.empty()) {
      return usage("MAGNITUDE " + std::string(m_text) + ": " + why);
    }
    spec.magnitude = *m;
  }
  const size_t colon2 = times.find(':');
  const std::string_view start_text = times.substr(0, colon2);
  const auto start = ParseNumber(start_text);
  if (!start || *start < 0.0) return usage("START '" + std::string(start_text) + "' must be a number of seconds >= 0");
  spec.start_s = *start;
  if (colon2 != std::string_view::npos) {
    const std::string_view d_text = times.substr(colon2 + 1);
    if (info->one_shot) return usage(std::string(info->name) + " happens once: it takes no :DURATION");
    const auto d = ParseNumber(d_text);
    if (!d || !(*d > 0.0)) return usage("DURATION '" + std::string(d_text) + "' must be a number of seconds > 0");
    spec.duration_s = *d;
  }
  return spec;
}

std::string InjectionResult::Summary() const {
  std::string out;
  char line[512];
  for (const FaultEffect& e : effects) {
    std::snprintf(line, sizeof(line), "%s: %llu frames changed, %llu dropped, %llu added, %llu restamped", e.spec.c_str(),
                  static_cast<unsigned long long>(e.frames_changed), static_cast<unsigned long long>(e.frames_dropped),
                  static_cast<unsigned long long>(e.frames_added), static_cast<unsigned long long>(e.frames_restamped));
    out += line;
    if (!std::isnan(e.first_s)) {
      std::snprintf(line, sizeof(line), " (%.3f s to %.3f s)", e.first_s, e.last_s);
      out += line;
    }
    out += "\n";
  }
  std::snprintf(line, sizeof(line), "%llu later frames renumbered to keep their COUNTER sequence; %zu frames out",
                static_cast<unsigned long long>(frames_renumbered), frames.size());
  return out + line;
}

Expected<InjectionResult> InjectFaults(const std::vector<can::TimedFrame>& log, const messages::Catalog& catalog,
                                       const std::vector<FaultSpec>& faults, uint64_t seed) {
  InjectionResult result;
  if (log.empty()) {
    if (!faults.empty()) return MakeError(ErrorKind::kUsage, "--fault " + faults.front().ToString() + ": the log is empty");
    return result;
  }
  Injector injector(catalog, seed);
  std::vector<Item> items = injector.Load(log);
  const can::TimeNs t0_ns = log.front().t_ns;
  can::TimeNs t_last_ns = t0_ns;
  for (const can::TimedFrame& f : log) t_last_ns = std::max(t_last_ns, f.t_ns);
  for (size_t i = 0; i < faults.size(); ++i) {
    FaultEffect effect;
    if (Status s = injector.Apply(faults[i], i, t0_ns, t_last_ns, &items, &effect); !s.ok()) return Error{s.message(), s.kind()};
    result.effects.push_back(effect);
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.rx_ns < b.rx_ns; });
  result.frames_renumbered = injector.Renumber(&items);
  result.frames.reserve(items.size());
  result.received_ns.reserve(items.size());
  for (Item& it : items) {
    result.frames.push_back(std::move(it.f));
    result.received_ns.push_back(it.rx_ns);
  }
  return result;
}

Expected<InjectionResult> InjectFaultsIntoLog(const std::filesystem::path& in, const std::filesystem::path& out,
                                              const messages::Catalog& catalog, const std::vector<FaultSpec>& faults,
                                              uint64_t seed) {
  std::vector<can::TimedFrame> log;
  {
    auto reader = can::CandumpReader::Open(in);
    if (!reader) return MakeError(reader.kind(), reader.error());
    while (auto f = reader->Next()) log.push_back(std::move(*f));
    if (reader->failed()) return MakeError(ErrorKind::kInput, reader->status().message());
  }
  auto result = InjectFaults(log, catalog, faults, seed);
  if (!result) return result;
  auto writer = can::CandumpWriter::Create(out);
  if (!writer) return MakeError(writer.kind(), writer.error());
  for (const can::TimedFrame& f : result->frames) writer->Write(f);
  if (Status s = writer->Close(); !s.ok()) return MakeError(s.kind(), s.message());
  return result;
}

}  // namespace rimodo::sim
