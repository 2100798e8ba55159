// A CAN or CAN FD frame as rimodo handles it, and a frame with its receive time and interface.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>

namespace rimodo::can {

struct Frame {
  uint32_t id = 0;          // 11 or 29 bits, no flag bits
  bool extended = false;    // 29-bit identifier
  bool fd = false;          // CAN FD frame
  // CAN FD flags as the kernel's canfd_frame.flags and candump's "##{flags}" digit (0..F):
  // kFdBrs bit rate switch, kFdEsi error state indicator, kFdFdf FD frame (Linux >= 5.14 sets it);
  // the fourth bit has no kernel meaning but is kept, so that a log round-trips exactly.
  uint8_t fd_flags = 0;
  bool remote = false;      // classic remote transmission request
  bool error = false;       // error frame (id holds the CAN_ERR_* class bits)
  uint8_t len = 0;          // payload bytes: 0..8 classic, 0..64 FD (valid FD lengths only)
  uint8_t raw_dlc = 0;      // classic only: DLC 9..15 as sent ("_{dlc}" in candump), 0 if len is the DLC
  std::array<uint8_t, 64> data{};

  static constexpr uint8_t kFdBrs = 0x01;
  static constexpr uint8_t kFdEsi = 0x02;
  static constexpr uint8_t kFdFdf = 0x04;

  bool brs() const { return fd_flags & kFdBrs; }
  bool esi() const { return fd_flags & kFdEsi; }
  std::span<const uint8_t> payload() const { return {data.data(), len}; }
  bool operator==(const Frame& other) const;
};

// Nanoseconds since the Unix epoch: the kernel receive timestamp live, the log's timestamp in replay.
using TimeNs = int64_t;

struct TimedFrame {
  TimeNs t_ns = 0;
  std::string iface;
  Frame frame;
};

// Builds a frame; fails (returns false) if id or length is not valid for the kind of frame.
bool MakeFrame(uint32_t id, bool extended, bool fd, std::span<const uint8_t> payload, Frame* out);

// "123#DEADBEEF" style description for error messages and logs.
std::string Describe(const Frame& frame);

}  // namespace rimodo::can
