#include "can/frame.h"

#include <algorithm>
#include <cstdio>

namespace rimodo::can {

namespace {
bool IsValidFdLength(uint32_t len) {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}
}  // namespace

bool Frame::operator==(const Frame& other) const {
  return id == other.id && extended == other.extended && fd == other.fd && fd_flags == other.fd_flags &&
         remote == other.remote && error == other.error && len == other.len && raw_dlc == other.raw_dlc &&
         std::equal(data.begin(), data.begin() + len, other.data.begin());
}

bool MakeFrame(uint32_t id, bool extended, bool fd, std::span<const uint8_t> payload, Frame* out) {
  if (id > (extended ? 0x1FFFFFFFu : 0x7FFu)) return false;
  if (fd ? !IsValidFdLength(static_cast<uint32_t>(payload.size())) : payload.size() > 8) return false;
  *out = Frame{};
  out->id = id;
  out->extended = extended;
  out->fd = fd;
  out->len = static_cast<uint8_t>(payload.size());
  std::copy(payload.begin(), payload.end(), out->data.begin());
  return true;
}

std::string Describe(const Frame& frame) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), frame.extended ? "%08X" : "%03X", frame.id);
  std::string s = buf;
  s += frame.fd ? "##" : "#";
  if (frame.fd) {
    s += "0123456789ABCDEF"[frame.fd_flags & 0xF];
  }
  if (frame.remote) {
    s += 'R';
    return s;
  }
  for (uint8_t i = 0; i < frame.len; ++i) {
    std::snprintf(buf, sizeof(buf), "%02X", frame.data[i]);
    s += buf;
  }
  return s;
}

}  // namespace rimodo::can
