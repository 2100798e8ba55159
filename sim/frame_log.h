// The frames of a simulated (or imported) drive, collected sensor by sensor and written as one
// time-sorted candump -L log; frames with the same stamp keep the order they were pushed in, so
// the log is the same byte for byte from the same inputs.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <memory>
#include <optional>

#include "can/frame.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "dbc/secoc.h"

namespace rimodo::sim {

class FrameLog {
 public:
  explicit FrameLog(int64_t epoch_s) : epoch_ns_(epoch_s * 1'000'000'000LL) {}

  // The log's clock at t_s seconds into the drive.
  int64_t Stamp(double t_s) const { return epoch_ns_ + static_cast<int64_t>(std::llround(t_s * 1e9)); }
  // Adds a frame at t_s; an encoding error is passed on.
  Status Push(double t_s, const Expected<can::Frame>& frame);
  // Writes each frame of a message the DBC authenticates (SecOC) followed by its authenticator
  // frame, signed with `key` in the log's time order, as the wheel gateway would send it.
  Status SignWith(const dbc::Database& rimodo_dbc, const dbc::SecOcKey& key);
  // Sorts and writes the log, every frame on `iface`.
  Status Write(const std::filesystem::path& path, const std::string& iface);
  size_t size() const { return events_.size(); }

 private:
  struct Event {
    int64_t t_ns;
    int order;  // tie-break: keeps the log's order deterministic
    can::Frame frame;
  };
  int64_t epoch_ns_;
  std::vector<Event> events_;
  std::unique_ptr<dbc::SecOcDirectory> secoc_;
  std::optional<dbc::SecOcKey> key_;
};

}  // namespace rimodo::sim
