// security.freshness_file: SecOC's freshness counters across restarts (dbc/secoc.h), so that a
// restarted sender is not refused as a replay and a restarted receiver still refuses a recording.
//
//   # rimodo SecOC freshness
//   tx 1310721          the signer's next freshness is at least this: a reservation, written
//                       before the values below it are used (a crash loses at most the block)
//   rx 768 52113        the last freshness accepted per data ID
//
// Written whole to FILE.tmp (mode 0600) and renamed: a crash leaves the old file or the new one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>

#include "common/expected.h"

namespace rimodo::service {

struct FreshnessState {
  uint64_t tx_next = 1;
  std::map<uint16_t, uint64_t> rx_latest;
};

// A missing file is the state of a first start; a malformed one is an error naming file:line.
Expected<FreshnessState> ReadFreshnessFile(const std::filesystem::path& path);
Status WriteFreshnessFile(const std::filesystem::path& path, const FreshnessState& state);

// The signer's reservations: Start() reserves [next, next + block) and writes the end before any
// of it is used; Keep() writes a new reservation once half the block is used, and the receiver's
// accepted values with it.
class FreshnessKeeper {
 public:
  static constexpr uint64_t kBlock = 1u << 16;

  explicit FreshnessKeeper(std::filesystem::path path) : path_(std::move(path)) {}
  // The state to start from (tx_next: where the signer starts).
  Expected<FreshnessState> Start();
  // Called every few seconds and at the stop with the signer's next value and what was accepted.
  Status Keep(uint64_t tx_next, const std::map<uint16_t, uint64_t>& rx_latest, bool stopping);

 private:
  std::filesystem::path path_;
  uint64_t reserved_until_ = 1;
};

}  // namespace rimodo::service
