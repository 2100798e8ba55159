#include "can/secoc_gate.h"

#include <cassert>

namespace rimodo::can {

SecOcFrameSigner::SecOcFrameSigner(const dbc::SecOcDirectory& directory, dbc::Cmac cmac, uint64_t first_freshness)
    : directory_(directory), signer_(std::move(cmac), directory.layout(), first_freshness) {}

Expected<std::optional<Frame>> SecOcFrameSigner::AuthFor(const Frame& frame) {
  if (frame.error || frame.remote) return std::optional<Frame>();
  const dbc::SecOcDirectory::Entry* entry = directory_.ForData(frame.id, frame.extended);
  if (entry == nullptr) return std::optional<Frame>();
  auto signed_ = signer_.Sign(entry->data_id, frame.payload());
  if (!signed_) return MakeError(signed_.error());
  const std::vector<uint8_t> payload = directory_.WriteAuth(*entry, signed_->freshness, signed_->mac);
  Frame auth;
  [[maybe_unused]] const bool ok = MakeFrame(entry->auth->id, entry->auth->is_extended, entry->auth->is_fd, payload, &auth);
  assert(ok);
  return std::optional<Frame>(auth);
}

SecOcGate::SecOcGate(const dbc::SecOcDirectory& directory, dbc::Cmac cmac, Options options)
    : directory_(directory), verifier_(std::move(cmac), directory.layout()), options_(options) {
  assert(options_.held_per_message > 0);
}

SecOcGate::Route SecOcGate::Offer(const TimedFrame& tf, std::vector<TimedFrame>* released) {
  const Frame& f = tf.frame;
  if (f.error || f.remote) return Route::kNotAuthenticated;
  if (const dbc::SecOcDirectory::Entry* entry = directory_.ForData(f.id, f.extended)) {
    std::deque<TimedFrame>& held = held_[entry];
    if (held.size() == options_.held_per_message) {
      held.pop_front();
      ++counters_.unauthenticated;
    }
    held.push_back(tf);
    ++counters_.held;
    return Route::kHeld;
  }
  if (!directory_.IsAuth(f.id, f.extended)) return Route::kNotAuthenticated;
  const auto fields = directory_.ReadAuth(f.payload());
  const dbc::SecOcDirectory::Entry* entry = fields ? directory_.ForAuth(f.id, f.extended, fields->pdu) : nullptr;
  if (entry == nullptr) {
    ++counters_.bad_auth_frame;
    return Route::kAuthFrame;
  }
  std::deque<TimedFrame>& held = held_[entry];
  // The oldest held frame that it authenticates; the ones before it never got theirs.
  for (size_t k = 0; k < held.size(); ++k) {
    const dbc::SecOcVerdict verdict = verifier_.Check(entry->data_id, held[k].frame.payload(), fields->freshness, fields->mac);
    if (verdict == dbc::SecOcVerdict::kReplayed) {
      verifier_.Commit(entry->data_id, fields->freshness, verdict);
      ++counters_.replayed;
      return Route::kAuthFrame;
    }
    if (verdict == dbc::SecOcVerdict::kAuthentic) {
      verifier_.Commit(entry->data_id, fields->freshness, verdict);
      counters_.unauthenticated += k;
      released->push_back(std::move(held[k]));
      held.erase(held.begin(), held.begin() + static_cast<std::ptrdiff_t>(k) + 1);
      ++counters_.authentic;
      return Route::kAuthFrame;
    }
  }
  verifier_.Commit(entry->data_id, fields->freshness, dbc::SecOcVerdict::kBadMac);
  ++counters_.bad_mac;
  return Route::kAuthFrame;
}

}  // namespace rimodo::can
