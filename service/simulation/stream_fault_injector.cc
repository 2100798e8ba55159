#include "service/simulation/stream_fault_injector.h"

#include <cmath>
#include <span>
#include <string>

#include "dbc/codec.h"
#include "dbc/database.h"

namespace rimodo::service {
namespace {

using messages::MessageId;

bool IsLeft(MessageId id) { return id == MessageId::kWheelGyroL || id == MessageId::kWheelAccelL; }
bool IsRight(MessageId id) { return id == MessageId::kWheelGyroR || id == MessageId::kWheelAccelR; }
bool IsGyro(MessageId id) { return id == MessageId::kWheelGyroL || id == MessageId::kWheelGyroR; }
bool IsAccel(MessageId id) { return id == MessageId::kWheelAccelL || id == MessageId::kWheelAccelR; }

bool Hits(sim::FaultTarget target, MessageId id) {
  switch (target) {
    case sim::FaultTarget::kLeft: return IsLeft(id);
    case sim::FaultTarget::kRight: return IsRight(id);
    case sim::FaultTarget::kWheels: return IsLeft(id) || IsRight(id);
    default: return false;  // Create refused the other targets' kinds
  }
}

messages::Side Other(messages::Side s) { return s == messages::Side::kLeft ? messages::Side::kRight : messages::Side::kLeft; }

}  // namespace

bool StreamFaultInjector::Supports(sim::FaultKind kind) {
  return kind == sim::FaultKind::kSwapWheels || kind == sim::FaultKind::kAxleSign || kind == sim::FaultKind::kGyroZero ||
         kind == sim::FaultKind::kGyroStuck;
}

Expected<StreamFaultInjector> StreamFaultInjector::Create(const messages::Catalog& catalog,
                                                          std::vector<sim::FaultSpec> faults) {
  for (const sim::FaultSpec& f : faults) {
    if (!Supports(f.kind)) {
      return MakeError(ErrorKind::kUsage, "fault " + f.ToString() +
                                              ": not one a car in the loop can inject frame by frame (swap-wheels, "
                                              "axle-sign, gyro-zero, gyro-stuck)");
    }
  }
  return StreamFaultInjector(catalog, std::move(faults));
}

StreamFaultInjector::StreamFaultInjector(const messages::Catalog& catalog, std::vector<sim::FaultSpec> faults)
    : catalog_(&catalog), faults_(std::move(faults)) {
  codecs_.reserve(2);
  codecs_.emplace_back(catalog.database(messages::Bus::kRimodo));
  codecs_.emplace_back(catalog.database(messages::Bus::kVehicle));
}

std::optional<MessageId> StreamFaultInjector::Identify(const can::Frame& f) const {
  if (f.error || f.remote) return std::nullopt;
  if (auto id = catalog_->Identify(messages::Bus::kRimodo, f.id, f.extended)) return id;
  return catalog_->Identify(messages::Bus::kVehicle, f.id, f.extended);
}

const std::optional<dbc::E2eLayout>& StreamFaultInjector::Layout(MessageId id) {
  auto [it, inserted] = layouts_.try_emplace(id);
  if (inserted && catalog_->message(id) != nullptr) it->second = dbc::FindE2eLayout(*catalog_->message(id));
  return it->second;
}

std::optional<int> StreamFaultInjector::Counter(MessageId id, const can::Frame& f) {
  const std::optional<dbc::E2eLayout>& layout = Layout(id);
  if (!layout || dbc::E2eVerify(*layout, f.payload()) != dbc::E2eCheck::kOk) return std::nullopt;
  return static_cast<int>(
      dbc::ExtractBits(f.payload(), layout->counter->start_bit, layout->counter->length, layout->counter->byte_order));
}

can::MessageCodec& StreamFaultInjector::Codec(MessageId id) {
  return codecs_[catalog_->bus(id) == messages::Bus::kVehicle ? 1 : 0];
}

template <typename T, typename F>
bool StreamFaultInjector::Modify(MessageId id, can::Frame* f, F&& change) {
  auto decoded = Codec(id).Decode(*f);
  if (!decoded || decoded->e2e == can::E2eResult::kBadCrc || decoded->e2e == can::E2eResult::kTooShort) return false;
  auto typed = catalog_->Decode<T>(*decoded);
  if (!typed) return false;
  T m = *typed;
  change(m);
  auto encoded = catalog_->Encode(m, Codec(id));
  if (!encoded) return false;
  f->id = encoded->id;
  f->extended = encoded->extended;
  f->len = encoded->len;
  f->data = encoded->data;
  return true;
}

can::Frame StreamFaultInjector::Apply(double t_s, const can::Frame& frame) {
  can::Frame f = frame;
  std::optional<MessageId> id = Identify(f);
  if (!id) return f;
  // The COUNTER step of the frame's own stream (a lost sample: 2).
  int gap = 1;
  if (auto c = Counter(*id, f)) {
    auto [it, inserted] = source_counter_.try_emplace({f.id, f.extended}, *c);
    if (!inserted) {
      gap = (*c - it->second + 16) % 16;
      it->second = *c;
    }
  }
  bool changed = false;
  for (size_t i = 0; i < faults_.size(); ++i) {
    const sim::FaultSpec& spec = faults_[i];
    if (!(t_s >= spec.start_s && t_s < spec.start_s + spec.duration_s) || !Hits(spec.target, *id)) continue;
    bool did = false;
    switch (spec.kind) {
      case sim::FaultKind::kSwapWheels:
        if (IsGyro(*id)) {
          did = Modify<messages::WheelGyro>(*id, &f, [](messages::WheelGyro& g) { g.side = Other(g.side); });
        } else if (IsAccel(*id)) {
          did = Modify<messages::WheelAccel>(*id, &f, [](messages::WheelAccel& a) { a.side = Other(a.side); });
        }
        break;
      case sim::FaultKind::kAxleSign:
        if (IsGyro(*id)) {
          did = Modify<messages::WheelGyro>(*id, &f, [](messages::WheelGyro& g) {
            g.gyro_y_radps = -g.gyro_y_radps;
            g.gyro_z_radps = -g.gyro_z_radps;
          });
        } else if (IsAccel(*id)) {
          did = Modify<messages::WheelAccel>(*id, &f, [](messages::WheelAccel& a) {
            a.acc_y_mps2 = -a.acc_y_mps2;
            a.acc_z_mps2 = -a.acc_z_mps2;
          });
        }
        break;
      case sim::FaultKind::kGyroZero:
        if (IsGyro(*id)) {
          did = Modify<messages::WheelGyro>(*id, &f, [](messages::WheelGyro& g) {
            g.gyro_x_radps = g.gyro_y_radps = g.gyro_z_radps = 0.0;
            g.saturated = false;
          });
        }
        break;
      case sim::FaultKind::kGyroStuck:
        if (IsGyro(*id)) {
          did = Modify<messages::WheelGyro>(*id, &f, [&](messages::WheelGyro& g) {
            const messages::WheelGyro& held = held_.try_emplace({i, *id}, g).first->second;
            g.gyro_x_radps = held.gyro_x_radps;
            g.gyro_y_radps = held.gyro_y_radps;
            g.gyro_z_radps = held.gyro_z_radps;
            g.saturated = held.saturated;
          });
        }
        break;
      default:
        break;  // Create refused the rest
    }
    if (did) {
      changed = true;
      id = Identify(f);
      if (!id) return f;  // cannot happen: the schema's own message
    }
  }
  if (changed) ++changed_;
  // The outgoing message's sequence: renumbered from its first changed frame on.
  Out& out = out_[{f.id, f.extended}];
  if (changed) out.renumber = true;
  const std::optional<dbc::E2eLayout>& layout = Layout(*id);
  if (layout && f.len >= layout->length) {
    if (out.renumber && out.counter >= 0 && (changed || Counter(*id, f))) {
      const int c = (out.counter + gap) & 0xF;
      dbc::E2eProtect(*layout, std::span<uint8_t>(f.data.data(), f.len), static_cast<uint8_t>(c));
      if (!changed) ++renumbered_;
    }
    if (auto c = Counter(*id, f)) out.counter = *c;
  }
  return f;
}

}  // namespace rimodo::service
