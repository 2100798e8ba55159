#include "can/message_codec.h"

#include <array>

namespace rimodo::can {

MessageCodec::MessageCodec(const dbc::Database& database) : database_(database) {}

Expected<Frame> MessageCodec::Encode(std::string_view message_name, const std::map<std::string, double>& values,
                                     const dbc::EncodeOptions& options) {
  const dbc::Message* m = database_.FindMessage(message_name);
  if (m == nullptr) return MakeError("message " + std::string(message_name) + " is not in the DBC");
  auto [it, inserted] = tx_.try_emplace(m);
  Tx& tx = it->second;
  if (inserted) {
    tx.plan.emplace(*m);
    tx.e2e = dbc::FindE2eLayout(*m);
  }
  auto payload = tx.plan->Encode(values, options);
  if (!payload) return MakeError(payload.error());
  if (tx.e2e) {
    dbc::E2eProtect(*tx.e2e, *payload, tx.counter);
    tx.counter = static_cast<uint8_t>((tx.counter + 1) & 0xF);
  }
  Frame f;
  const bool fd = m->is_fd || payload->size() > 8;
  if (!MakeFrame(m->id, m->is_extended, fd, *payload, &f)) {
    return MakeError("message " + m->name + ": id or length " + std::to_string(payload->size()) + " cannot be sent");
  }
  f.fd_flags = fd ? Frame::kFdBrs : 0;
  return f;
}

Expected<Frame> MessageCodec::Encode(const dbc::Message& m, std::span<const dbc::SignalValue> values,
                                     const dbc::EncodeOptions& options) {
  std::array<uint8_t, 64> buffer;
  if (m.length > buffer.size()) return MakeError("message " + m.name + ": " + std::to_string(m.length) + " bytes cannot be sent");
  auto [it, inserted] = tx_.try_emplace(&m);
  Tx& tx = it->second;
  if (inserted) {
    tx.plan.emplace(m);
    tx.e2e = dbc::FindE2eLayout(m);
  }
  if (Status s = tx.plan->EncodeInto(values, buffer, options); !s.ok()) return MakeError(s.message());
  const std::span<uint8_t> payload(buffer.data(), m.length);
  if (tx.e2e) {
    dbc::E2eProtect(*tx.e2e, payload, tx.counter);
    tx.counter = static_cast<uint8_t>((tx.counter + 1) & 0xF);
  }
  Frame f;
  const bool fd = m.is_fd || payload.size() > 8;
  if (!MakeFrame(m.id, m.is_extended, fd, payload, &f)) {
    return MakeError("message " + m.name + ": id or length " + std::to_string(payload.size()) + " cannot be sent");
  }
  f.fd_flags = fd ? Frame::kFdBrs : 0;
  return f;
}

Expected<DecodedFrame> MessageCodec::Decode(const Frame& frame) {
  if (frame.error || frame.remote) return MakeError("frame " + Describe(frame) + " carries no data");
  const dbc::Message* m = database_.FindMessage(frame.id, frame.extended);
  if (m == nullptr) return MakeError("frame " + Describe(frame) + ": id not in the DBC");
  DecodedFrame out;
  out.message = m;
  auto [it, inserted] = rx_.try_emplace(m);
  Rx& rx = it->second;
  if (inserted) {
    rx.plan.emplace(*m);
    rx.e2e = dbc::FindE2eLayout(*m);
  }
  out.result = rx.plan->Decode(frame.payload());
  if (!rx.e2e) return out;
  const dbc::E2eCheck check = dbc::E2eVerify(*rx.e2e, frame.payload());
  if (check == dbc::E2eCheck::kTooShort) {
    out.e2e = E2eResult::kTooShort;
    return out;
  }
  if (check == dbc::E2eCheck::kBadCrc) {
    out.e2e = E2eResult::kBadCrc;  // the counter of a corrupt frame is not trusted
    return out;
  }
  const int counter = static_cast<int>(dbc::ExtractBits(frame.payload(), rx.e2e->counter->start_bit,
                                                        rx.e2e->counter->length, rx.e2e->counter->byte_order));
  out.e2e = E2eResult::kOk;
  if (rx.last_counter >= 0) {
    out.counter_gap = (counter - rx.last_counter + 16) % 16;
    if (out.counter_gap != 1) out.e2e = E2eResult::kCounterJump;
  }
  rx.last_counter = counter;
  return out;
}

Status MessageCodec::DecodeInto(const Frame& frame, DecodedFrame* out) {
  if (frame.error || frame.remote) return MakeError("frame " + Describe(frame) + " carries no data");
  const dbc::Message* m = database_.FindMessage(frame.id, frame.extended);
  if (m == nullptr) return MakeError("frame " + Describe(frame) + ": id not in the DBC");
  out->message = m;
  out->e2e = E2eResult::kUnprotected;
  out->counter_gap = 1;
  auto [it, inserted] = rx_.try_emplace(m);
  Rx& rx = it->second;
  if (inserted) {
    rx.plan.emplace(*m);
    rx.e2e = dbc::FindE2eLayout(*m);
  }
  dbc::DecodeResult& r = out->result;
  dbc::DecodeFlags flags;
  r.signals.resize(rx.plan->signal_count());
  r.signals.resize(rx.plan->DecodeInto(frame.payload(), r.signals, &flags));
  r.truncated = flags.truncated;
  r.problems.clear();
  if (flags.unknown_multiplexor) r = rx.plan->Decode(frame.payload());  // the problem's text, as Decode gives it
  if (!rx.e2e) return Status::Ok();
  const dbc::E2eCheck check = dbc::E2eVerify(*rx.e2e, frame.payload());
  if (check == dbc::E2eCheck::kTooShort) {
    out->e2e = E2eResult::kTooShort;
    return Status::Ok();
  }
  if (check == dbc::E2eCheck::kBadCrc) {
    out->e2e = E2eResult::kBadCrc;  // the counter of a corrupt frame is not trusted
    return Status::Ok();
  }
  const int counter = static_cast<int>(dbc::ExtractBits(frame.payload(), rx.e2e->counter->start_bit,
                                                        rx.e2e->counter->length, rx.e2e->counter->byte_order));
  out->e2e = E2eResult::kOk;
  if (rx.last_counter >= 0) {
    out->counter_gap = (counter - rx.last_counter + 16) % 16;
    if (out->counter_gap != 1) out->e2e = E2eResult::kCounterJump;
  }
  rx.last_counter = counter;
  return Status::Ok();
}

}  // namespace rimodo::can
