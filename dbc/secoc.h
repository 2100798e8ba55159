// Authenticated frames after AUTOSAR SecOC (Specification of Secure Onboard Communication,
// AUTOSAR CP R22-11): a truncated AES-128-CMAC (RFC 4493, OpenSSL's libcrypto) over the
// message's data ID, its payload and a freshness value, so that a frame is believed because
// it carries a MAC only the key's holders can make, not because its CRC fits (anyone can
// compute a CRC: issue 18).
//
//   authenticator = CMAC(key, data_id_hi data_id_lo || payload || freshness (8 bytes, big endian))
//   on the bus:     the freshness (`freshness_bits`, the whole counter) and the authenticator's
//                   leading `mac_bits`
//
// The freshness goes on the bus whole (32 bits: 16 days of a 3 kHz sender, and it survives
// restarts), so the receiver needs no synchronisation message: it accepts a frame only if its
// freshness is above the last one it accepted for that data ID (a replayed frame is refused), and
// only then compares the MAC. A signer whose counter runs out refuses to sign: a new key is due.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <utility>
#include <vector>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "common/expected.h"
#include "dbc/database.h"

namespace rimodo::dbc {

using SecOcKey = std::array<uint8_t, 16>;  // AES-128

// The demo key the simulator and the WID importer sign with, so that `make demo` and the benches
// run with authentication on. It is in this public source: it authenticates nothing in a car
// (rimodo warns when a config uses it: security.key_file = "demo").
inline constexpr SecOcKey kDemoSecOcKey = {0x72, 0x69, 0x6d, 0x6f, 0x64, 0x6f, 0x2d, 0x64,
                                           0x65, 0x6d, 0x6f, 0x2d, 0x6b, 0x65, 0x79, 0x21};  // "rimodo-demo-key!"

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
  int freshness_bits = 32;  // the freshness counter, sent whole (16..64)
  int mac_bits = 24;        // of the authenticator sent (AUTOSAR's minimum for CAN: 24)

  Status Check() const;
  uint64_t max_freshness() const { return freshness_bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << freshness_bits) - 1; }
  uint64_t mac_mask() const { return mac_bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << mac_bits) - 1; }
};

// The authenticator's leading `layout.mac_bits`, as an unsigned number (MSB first).
uint64_t SecOcMac(Cmac& cmac, const SecOcLayout& layout, uint16_t data_id, std::span<const uint8_t> payload,
                  uint64_t freshness);

// Signs for one sender: a freshness value per data ID, counting up by one per frame.
class SecOcSigner {
 public:
  struct Signed {
    uint64_t freshness = 0;
    uint64_t mac = 0;
  };
  SecOcSigner(Cmac cmac, SecOcLayout layout, uint64_t first_freshness = 1);

  // Fails once the counter has run out (layout.max_freshness()).
  Expected<Signed> Sign(uint16_t data_id, std::span<const uint8_t> payload);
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
  kReplayed,     // freshness not above the last accepted one of this data ID
};
const char* ToString(SecOcVerdict verdict);

class SecOcVerifier {
 public:
  struct Counters {
    uint64_t authentic = 0, bad_mac = 0, replayed = 0;
  };

  SecOcVerifier(Cmac cmac, SecOcLayout layout);

  // Checks one frame's authenticator without accepting it (no counter moves).
  SecOcVerdict Check(uint16_t data_id, std::span<const uint8_t> payload, uint64_t freshness, uint64_t mac);
  // Check, then on kAuthentic the data ID's freshness moves to the frame's; on anything else
  // nothing changes (a forged frame cannot move it). Counted.
  SecOcVerdict Verify(uint16_t data_id, std::span<const uint8_t> payload, uint64_t freshness, uint64_t mac);
  // Counts a verdict reached by Check() and, if authentic, accepts its freshness.
  void Commit(uint16_t data_id, uint64_t freshness, SecOcVerdict verdict);

  // The last accepted freshness per data ID, to persist, and to start from after a restart (a
  // frame recorded before the restart is then still a replay).
  const std::map<uint16_t, uint64_t>& latest() const { return latest_; }
  void Restore(uint16_t data_id, uint64_t latest);
  const Counters& counters() const { return counters_; }

 private:
  Cmac cmac_;
  SecOcLayout layout_;
  std::map<uint16_t, uint64_t> latest_;
  Counters counters_;
};

// The SecOC part of a DBC: which messages are authenticated (message attribute "SecOC" = 1), with
// the data ID they are authenticated under (their "E2EDataID") and the message that carries their
// authenticator: their transmitter's "<NODE>_AUTH", with signals AUTH_PDU (the low byte of the
// authenticated frame's id), FRESHNESS and MAC (whose widths are the layout).
class SecOcDirectory {
 public:
  struct Entry {
    const Message* message = nullptr;  // the authenticated message
    uint16_t data_id = 0;
    const Message* auth = nullptr;     // its authenticator message
    uint8_t pdu = 0;                   // AUTH_PDU for it
  };
  struct AuthFields {
    uint8_t pdu = 0;
    uint64_t freshness = 0;
    uint64_t mac = 0;
  };

  // Fails (kConfig, naming the message) if an authenticated message has no E2EDataID, no
  // authenticator message, or shares its AUTH_PDU with another; or if the authenticator messages'
  // signals are missing or of different widths. A DBC without "SecOC" gives an empty directory.
  static Expected<SecOcDirectory> Build(const Database& db);

  bool empty() const { return entries_.empty(); }
  const SecOcLayout& layout() const { return layout_; }
  const std::vector<Entry>& entries() const { return entries_; }
  // The entry of an authenticated message's frame, or null.
  const Entry* ForData(uint32_t id, bool extended) const;
  // The entry an authenticator frame (its id, its AUTH_PDU) is for, or null.
  const Entry* ForAuth(uint32_t auth_id, bool extended, uint8_t pdu) const;
  // True if (id, extended) is an authenticator message.
  bool IsAuth(uint32_t id, bool extended) const;

  // An authenticator frame's fields (its payload must be the auth message's length: else nullopt).
  std::optional<AuthFields> ReadAuth(std::span<const uint8_t> payload) const;
  // The authenticator frame's payload for `entry` (the auth message's length).
  std::vector<uint8_t> WriteAuth(const Entry& entry, uint64_t freshness, uint64_t mac) const;

 private:
  static uint64_t Key(uint32_t id, bool extended) { return (uint64_t{extended} << 32) | id; }
  SecOcLayout layout_;
  uint32_t auth_length_ = 8;
  const Signal* pdu_ = nullptr;  // of the first auth message (all have the same layout)
  const Signal* freshness_ = nullptr;
  const Signal* mac_ = nullptr;
  std::vector<Entry> entries_;
  std::map<uint64_t, size_t> by_data_;
  std::map<std::pair<uint64_t, uint8_t>, size_t> by_auth_;
  std::map<uint64_t, const Message*> auth_messages_;
};

}  // namespace rimodo::dbc
