// Authenticated frames after AUTOSAR SecOC (Specification of Secure Onboard Communication,
// AUTOSAR CP R22-11): a truncated AES-128-CMAC (RFC 4493, OpenSSL's libcrypto) over the
// message's data ID, its payload and a freshness value, so that a frame is believed because
// it carries a MAC only the key's holders can make, not because its CRC fits (anyone can
// compute a CRC: issue 18).
//
//   authenticator = CMAC(key, data_id_hi data_id_lo || payload || freshness (8 bytes, big endian))
//   on the bus:     the freshness's low `freshness_bits` and the authenticator's leading `mac_bits`
//
// The receiver rebuilds the full freshness from its low bits and the last one it accepted
// (SecOC's "FreshnessValue construction"), accepts it only if it is newer (a replayed frame is
// refused) and at most `max_freshness_jump` ahead, and only then compares the MAC.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "common/expected.h"

namespace rimodo::dbc {

using SecOcKey = std::array<uint8_t, 16>;  // AES-128

// 32 hex digits (whitespace and a trailing newline allowed, as a key file holds it).
Expected<SecOcKey> ParseSecOcKey(std::string_view hex);

// AES-128-CMAC with one key, set up once: each Compute costs one EVP_MAC_init without a new key.
class Cmac {
 public:
  static Expected<Cmac> Create(const SecOcKey& key);
  Cmac(Cmac&&) noexcept;
  Cmac& operator=(Cmac&&) noexcept;
  ~Cmac();

  // The 16-byte CMAC of the concatenation of `parts`.
  std::array<uint8_t, 16> Compute(std::initializer_list<std::span<const uint8_t>> parts);

 private:
  struct State;
  explicit Cmac(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

struct SecOcLayout {
  int freshness_bits = 32;  // of the freshness value sent with each frame (8..64)
  int mac_bits = 24;        // of the authenticator sent (AUTOSAR's minimum for CAN: 24)

  Status Check() const;
};

// The authenticator's leading `layout.mac_bits`, as an unsigned number (MSB first).
uint64_t SecOcMac(Cmac& cmac, const SecOcLayout& layout, uint16_t data_id, std::span<const uint8_t> payload,
                  uint64_t freshness);

// The full freshness from its sent low bits: the smallest value above `latest` whose low bits are
// `received` (the next wrap if they are not above latest's own). Never below latest + 1.
uint64_t RebuildFreshness(uint64_t latest, uint64_t received, int freshness_bits);

// Signs for one sender: a freshness value per data ID, counting up by one per frame.
class SecOcSigner {
 public:
  struct Signed {
    uint64_t freshness = 0;      // the full value (the frame carries its low bits)
    uint64_t freshness_low = 0;  // what goes in the frame
    uint64_t mac = 0;
  };
  SecOcSigner(Cmac cmac, SecOcLayout layout, uint64_t first_freshness = 1);

  Signed Sign(uint16_t data_id, std::span<const uint8_t> payload);
  // The next freshness any data ID will use at least (what a restart must start above: persisted
  // by the caller, see service/node/freshness_store.h).
  uint64_t next_freshness() const { return next_; }

 private:
  Cmac cmac_;
  SecOcLayout layout_;
  uint64_t next_;  // one counter for every data ID: simpler to persist, still strictly increasing per ID
};

enum class SecOcVerdict {
  kAuthentic,
  kBadMac,       // forged, or another key
  kReplayed,     // freshness not above the last accepted one of this data ID (after rebuilding)
  kTooFarAhead,  // more than max_freshness_jump ahead: not rebuilt with confidence
};
const char* ToString(SecOcVerdict verdict);

class SecOcVerifier {
 public:
  struct Options {
    SecOcLayout layout;
    // How far ahead of the last accepted freshness a frame may be. Frames lost on the way make
    // gaps; a sender that restarted jumps ahead by its persistence block. Must be below
    // 2^freshness_bits so that the low bits rebuild one value only.
    uint64_t max_freshness_jump = 1u << 20;

    Status Check() const;
  };
  struct Counters {
    uint64_t authentic = 0, bad_mac = 0, replayed = 0, too_far_ahead = 0;
  };

  SecOcVerifier(Cmac cmac, Options options);

  // Verifies one frame's authenticator. On kAuthentic the data ID's freshness moves to the
  // frame's; on anything else nothing changes (a forged frame cannot move it).
  SecOcVerdict Verify(uint16_t data_id, std::span<const uint8_t> payload, uint64_t freshness_low, uint64_t mac);

  // The last accepted freshness per data ID, to persist, and to start from after a restart (a
  // frame recorded before the restart is then still a replay).
  const std::map<uint16_t, uint64_t>& latest() const { return latest_; }
  void Restore(uint16_t data_id, uint64_t latest);
  const Counters& counters() const { return counters_; }

 private:
  Cmac cmac_;
  Options options_;
  std::map<uint16_t, uint64_t> latest_;
  Counters counters_;
};

}  // namespace rimodo::dbc
