#include "dbc/secoc.h"

#include <openssl/core_names.h>
#include <openssl/evp.h>
#include <openssl/params.h>

#include <cassert>
#include <cctype>

#include "dbc/codec.h"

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
  if (freshness_bits < 16 || freshness_bits > 64) {
    return MakeError(ErrorKind::kConfig, "security.freshness_bits must be 16..64, is " + std::to_string(freshness_bits));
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

SecOcSigner::SecOcSigner(Cmac cmac, SecOcLayout layout, uint64_t first_freshness)
    : cmac_(std::move(cmac)), layout_(layout), next_(first_freshness) {
  assert(layout_.Check().ok());
}

Expected<SecOcSigner::Signed> SecOcSigner::Sign(uint16_t data_id, std::span<const uint8_t> payload) {
  if (next_ == 0 || next_ > layout_.max_freshness()) {
    return MakeError("SecOC: the freshness counter has run out (" + std::to_string(layout_.freshness_bits) +
                     " bits): a new key is due");
  }
  Signed s;
  s.freshness = next_++;
  s.mac = SecOcMac(cmac_, layout_, data_id, payload, s.freshness);
  return s;
}

const char* ToString(SecOcVerdict verdict) {
  switch (verdict) {
    case SecOcVerdict::kAuthentic: return "authentic";
    case SecOcVerdict::kBadMac: return "bad MAC";
    case SecOcVerdict::kReplayed: return "replayed";
  }
  return "?";
}

SecOcVerifier::SecOcVerifier(Cmac cmac, SecOcLayout layout) : cmac_(std::move(cmac)), layout_(layout) {
  assert(layout_.Check().ok());
}

void SecOcVerifier::Restore(uint16_t data_id, uint64_t latest) {
  uint64_t& at = latest_[data_id];
  if (latest > at) at = latest;
}

SecOcVerdict SecOcVerifier::Check(uint16_t data_id, std::span<const uint8_t> payload, uint64_t freshness,
                                  uint64_t mac) {
  auto it = latest_.find(data_id);
  if (it != latest_.end() && freshness <= it->second) return SecOcVerdict::kReplayed;
  if (freshness == 0 || freshness > layout_.max_freshness()) return SecOcVerdict::kBadMac;  // never signed
  if (SecOcMac(cmac_, layout_, data_id, payload, freshness) != (mac & layout_.mac_mask())) return SecOcVerdict::kBadMac;
  return SecOcVerdict::kAuthentic;
}

void SecOcVerifier::Commit(uint16_t data_id, uint64_t freshness, SecOcVerdict verdict) {
  switch (verdict) {
    case SecOcVerdict::kAuthentic:
      latest_[data_id] = freshness;
      ++counters_.authentic;
      break;
    case SecOcVerdict::kBadMac: ++counters_.bad_mac; break;
    case SecOcVerdict::kReplayed: ++counters_.replayed; break;
  }
}

SecOcVerdict SecOcVerifier::Verify(uint16_t data_id, std::span<const uint8_t> payload, uint64_t freshness,
                                   uint64_t mac) {
  const SecOcVerdict verdict = Check(data_id, payload, freshness, mac);
  Commit(data_id, freshness, verdict);
  return verdict;
}

Expected<SecOcDirectory> SecOcDirectory::Build(const Database& db) {
  SecOcDirectory d;
  // The signal names of the authenticator messages (the DBC's; dbc/ is where names may live).
  constexpr const char* kPdu = "AUTH_PDU";
  constexpr const char* kFreshness = "FRESHNESS";
  constexpr const char* kMac = "MAC";
  for (const Message& m : db.messages()) {
    const auto secoc = m.IntAttribute("SecOC");
    if (!secoc || *secoc == 0) continue;
    auto fail = [&](const std::string& why) {
      return MakeError(ErrorKind::kConfig, "SecOC: message " + m.name + " " + why);
    };
    const auto data_id = m.IntAttribute("E2EDataID");
    if (!data_id || *data_id <= 0 || *data_id > 0xFFFF) return fail("has no E2EDataID to be authenticated under");
    const std::string auth_name = m.transmitter + "_AUTH";
    const Message* auth = db.FindMessage(auth_name);
    if (auth == nullptr) return fail("is authenticated but its transmitter has no " + auth_name + " message");
    const Signal* pdu = auth->FindSignal(kPdu);
    const Signal* freshness = auth->FindSignal(kFreshness);
    const Signal* mac = auth->FindSignal(kMac);
    if (pdu == nullptr || freshness == nullptr || mac == nullptr || pdu->length != 8) {
      return MakeError(ErrorKind::kConfig, "SecOC: " + auth_name + " needs an 8-bit AUTH_PDU, FRESHNESS and MAC");
    }
    SecOcLayout layout;
    layout.freshness_bits = static_cast<int>(freshness->length);
    layout.mac_bits = static_cast<int>(mac->length);
    if (Status s = layout.Check(); !s.ok()) return MakeError(ErrorKind::kConfig, "SecOC: " + auth_name + ": " + s.message());
    if (d.pdu_ == nullptr) {
      d.layout_ = layout;
      d.auth_length_ = auth->length;
      d.pdu_ = pdu;
      d.freshness_ = freshness;
      d.mac_ = mac;
    } else if (layout.freshness_bits != d.layout_.freshness_bits || layout.mac_bits != d.layout_.mac_bits ||
               pdu->start_bit != d.pdu_->start_bit || freshness->start_bit != d.freshness_->start_bit ||
               mac->start_bit != d.mac_->start_bit || auth->length != d.auth_length_) {
      return MakeError(ErrorKind::kConfig, "SecOC: " + auth_name + " has another layout than the first _AUTH message");
    }
    Entry e;
    e.message = &m;
    e.data_id = static_cast<uint16_t>(*data_id);
    e.auth = auth;
    e.pdu = static_cast<uint8_t>(m.id & 0xFF);
    const auto auth_key = std::make_pair(Key(auth->id, auth->is_extended), e.pdu);
    if (d.by_auth_.count(auth_key) > 0) {
      return fail("has the same AUTH_PDU (low id byte) as " + d.entries_[d.by_auth_[auth_key]].message->name);
    }
    d.by_data_[Key(m.id, m.is_extended)] = d.entries_.size();
    d.by_auth_[auth_key] = d.entries_.size();
    d.auth_messages_[Key(auth->id, auth->is_extended)] = auth;
    d.entries_.push_back(e);
  }
  return d;
}

const SecOcDirectory::Entry* SecOcDirectory::ForData(uint32_t id, bool extended) const {
  auto it = by_data_.find(Key(id, extended));
  return it == by_data_.end() ? nullptr : &entries_[it->second];
}

const SecOcDirectory::Entry* SecOcDirectory::ForAuth(uint32_t auth_id, bool extended, uint8_t pdu) const {
  auto it = by_auth_.find({Key(auth_id, extended), pdu});
  return it == by_auth_.end() ? nullptr : &entries_[it->second];
}

bool SecOcDirectory::IsAuth(uint32_t id, bool extended) const { return auth_messages_.count(Key(id, extended)) > 0; }

std::optional<SecOcDirectory::AuthFields> SecOcDirectory::ReadAuth(std::span<const uint8_t> payload) const {
  if (pdu_ == nullptr || payload.size() != auth_length_) return std::nullopt;
  AuthFields f;
  f.pdu = static_cast<uint8_t>(ExtractBits(payload, pdu_->start_bit, pdu_->length, pdu_->byte_order));
  f.freshness = ExtractBits(payload, freshness_->start_bit, freshness_->length, freshness_->byte_order);
  f.mac = ExtractBits(payload, mac_->start_bit, mac_->length, mac_->byte_order);
  return f;
}

std::vector<uint8_t> SecOcDirectory::WriteAuth(const Entry& entry, uint64_t freshness, uint64_t mac) const {
  std::vector<uint8_t> payload(auth_length_, 0);
  InsertBits(payload, pdu_->start_bit, pdu_->length, pdu_->byte_order, entry.pdu);
  InsertBits(payload, freshness_->start_bit, freshness_->length, freshness_->byte_order, freshness);
  InsertBits(payload, mac_->start_bit, mac_->length, mac_->byte_order, mac);
  return payload;
}

}  // namespace rimodo::dbc
