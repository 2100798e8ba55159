#include "dbc/secoc.h"

#include <openssl/core_names.h>
#include <openssl/evp.h>
#include <openssl/params.h>

#include <cassert>
#include <cctype>

namespace rimodo::dbc {

Expected<SecOcKey> ParseSecOcKey(std::string_view hex) {
  SecOcKey key{};
  int digits = 0;
  for (char c : hex) {
    if (std::isspace(static_cast<unsigned char>(c))) continue;
    int v = -1;
    if (c >= '0' && c <= '9') v = c - '0';
    else if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
    if (v < 0) return MakeError(ErrorKind::kConfig, "a SecOC key is 32 hex digits; found '" + std::string(1, c) + "'");
    if (digits >= 32) return MakeError(ErrorKind::kConfig, "a SecOC key is 32 hex digits (AES-128); found more");
    key[static_cast<size_t>(digits / 2)] = static_cast<uint8_t>(key[static_cast<size_t>(digits / 2)] << 4 | v);
    ++digits;
  }
  if (digits != 32) {
    return MakeError(ErrorKind::kConfig, "a SecOC key is 32 hex digits (AES-128); found " + std::to_string(digits));
  }
  return key;
}

struct Cmac::State {
  EVP_MAC* mac = nullptr;
  EVP_MAC_CTX* ctx = nullptr;
  ~State() {
    EVP_MAC_CTX_free(ctx);
    EVP_MAC_free(mac);
  }
};

Cmac::Cmac(std::unique_ptr<State> state) : state_(std::move(state)) {}
Cmac::Cmac(Cmac&&) noexcept = default;
Cmac& Cmac::operator=(Cmac&&) noexcept = default;
Cmac::~Cmac() = default;

Expected<Cmac> Cmac::Create(const SecOcKey& key) {
  auto state = std::make_unique<State>();
  state->mac = EVP_MAC_fetch(nullptr, "CMAC", nullptr);
  if (state->mac == nullptr) return MakeError("OpenSSL has no CMAC");
  state->ctx = EVP_MAC_CTX_new(state->mac);
  if (state->ctx == nullptr) return MakeError("OpenSSL: EVP_MAC_CTX_new failed");
  char cipher[] = "AES-128-CBC";
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string(OSSL_MAC_PARAM_CIPHER, cipher, 0),
                               OSSL_PARAM_construct_end()};
  if (EVP_MAC_init(state->ctx, key.data(), key.size(), params) != 1) return MakeError("OpenSSL: CMAC init failed");
  return Cmac(std::move(state));
}

std::array<uint8_t, 16> Cmac::Compute(std::initializer_list<std::span<const uint8_t>> parts) {
  std::array<uint8_t, 16> out{};
  // A null key restarts the CMAC with the key it has (no new key schedule).
  [[maybe_unused]] int ok = EVP_MAC_init(state_->ctx, nullptr, 0, nullptr);
  assert(ok == 1);
  for (const auto& part : parts) {
    if (!part.empty()) {
      ok = EVP_MAC_update(state_->ctx, part.data(), part.size());
      assert(ok == 1);
    }
  }
  size_t length = 0;
  ok = EVP_MAC_final(state_->ctx, out.data(), &length, out.size());
  assert(ok == 1 && length == out.size());
  return out;
}

Status SecOcLayout::Check() const {
  if (freshness_bits < 8 || freshness_bits > 64) {
    return MakeError(ErrorKind::kConfig, "security.freshness_bits must be 8..64, is " + std::to_string(freshness_bits));
  }
  if (mac_bits < 24 || mac_bits > 64) {
    return MakeError(ErrorKind::kConfig,
                     "security.mac_bits must be 24..64 (AUTOSAR's minimum for CAN is 24), is " + std::to_string(mac_bits));
  }
  return Status::Ok();
}

uint64_t SecOcMac(Cmac& cmac, const SecOcLayout& layout, uint16_t data_id, std::span<const uint8_t> payload,
                  uint64_t freshness) {
  const uint8_t id[2] = {static_cast<uint8_t>(data_id >> 8), static_cast<uint8_t>(data_id)};
  uint8_t fv[8];
  for (int k = 0; k < 8; ++k) fv[k] = static_cast<uint8_t>(freshness >> (56 - 8 * k));
  const std::array<uint8_t, 16> full = cmac.Compute({std::span<const uint8_t>(id), payload, std::span<const uint8_t>(fv)});
  uint64_t leading = 0;
  for (int k = 0; k < 8; ++k) leading = leading << 8 | full[static_cast<size_t>(k)];
  return leading >> (64 - layout.mac_bits);
}

uint64_t RebuildFreshness(uint64_t latest, uint64_t received, int freshness_bits) {
  if (freshness_bits >= 64) return received;
  const uint64_t span = uint64_t{1} << freshness_bits;
  const uint64_t mask = span - 1;
  uint64_t candidate = (latest & ~mask) | (received & mask);
  if (candidate <= latest) candidate += span;  // the low bits wrapped since
  return candidate;
}

SecOcSigner::SecOcSigner(Cmac cmac, SecOcLayout layout, uint64_t first_freshness)
    : cmac_(std::move(cmac)), layout_(layout), next_(first_freshness) {
  assert(layout_.Check().ok());
}

SecOcSigner::Signed SecOcSigner::Sign(uint16_t data_id, std::span<const uint8_t> payload) {
  Signed s;
  s.freshness = next_++;
  s.freshness_low = layout_.freshness_bits >= 64 ? s.freshness : s.freshness & ((uint64_t{1} << layout_.freshness_bits) - 1);
  s.mac = SecOcMac(cmac_, layout_, data_id, payload, s.freshness);
  return s;
}

const char* ToString(SecOcVerdict verdict) {
  switch (verdict) {
    case SecOcVerdict::kAuthentic: return "authentic";
    case SecOcVerdict::kBadMac: return "bad MAC";
    case SecOcVerdict::kReplayed: return "replayed";
    case SecOcVerdict::kTooFarAhead: return "freshness too far ahead";
  }
  return "?";
}

Status SecOcVerifier::Options::Check() const {
  if (Status s = layout.Check(); !s.ok()) return s;
  if (max_freshness_jump == 0 ||
      (layout.freshness_bits < 64 && max_freshness_jump >= (uint64_t{1} << layout.freshness_bits))) {
    return MakeError(ErrorKind::kConfig, "security.max_freshness_jump must be 1..2^freshness_bits - 1, is " +
                                             std::to_string(max_freshness_jump));
  }
  return Status::Ok();
}

SecOcVerifier::SecOcVerifier(Cmac cmac, Options options) : cmac_(std::move(cmac)), options_(options) {
  assert(options_.Check().ok());
}

void SecOcVerifier::Restore(uint16_t data_id, uint64_t latest) {
  uint64_t& at = latest_[data_id];
  if (latest > at) at = latest;
}

SecOcVerdict SecOcVerifier::Verify(uint16_t data_id, std::span<const uint8_t> payload, uint64_t freshness_low,
                                   uint64_t mac) {
  auto it = latest_.find(data_id);
  const uint64_t latest = it == latest_.end() ? 0 : it->second;
  const int bits = options_.layout.freshness_bits;
  uint64_t freshness = RebuildFreshness(latest, freshness_low, bits);
  if (bits >= 64 && freshness <= latest) {
    ++counters_.replayed;
    return SecOcVerdict::kReplayed;
  }
  // With truncated freshness a replayed frame rebuilds to a value one wrap ahead: "too far ahead"
  // as long as max_freshness_jump is below the wrap, so it is refused either way. Say which.
  if (freshness - latest > options_.max_freshness_jump) {
    const bool replay = bits < 64 && freshness - (uint64_t{1} << bits) <= latest &&
                        latest - (freshness - (uint64_t{1} << bits)) < options_.max_freshness_jump;
    if (replay) {
      ++counters_.replayed;
      return SecOcVerdict::kReplayed;
    }
    ++counters_.too_far_ahead;
    return SecOcVerdict::kTooFarAhead;
  }
  const int mac_bits = options_.layout.mac_bits;
  const uint64_t mac_mask = mac_bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << mac_bits) - 1;
  if (SecOcMac(cmac_, options_.layout, data_id, payload, freshness) != (mac & mac_mask)) {
    ++counters_.bad_mac;
    return SecOcVerdict::kBadMac;
  }
  latest_[data_id] = freshness;
  ++counters_.authentic;
  return SecOcVerdict::kAuthentic;
}

}  // namespace rimodo::dbc
