// The bounded queue of frames waiting to be sent on one interface. When it is full, a newer frame
// supersedes the oldest pending frame of the same id (a newer speed makes an older one worthless);
// a frame whose id has nothing pending is refused. Frames of one id keep their order.
#pragma once

#include <cstddef>
#include <deque>

#include "can/frame.h"

namespace rimodo::can {

class SendQueue {
 public:
  enum class PushResult { kQueued, kReplaced, kDropped };

  explicit SendQueue(size_t capacity) : capacity_(capacity) {}

  PushResult Push(const Frame& frame);
  bool empty() const { return frames_.empty(); }
  size_t size() const { return frames_.size(); }
  const Frame& front() const { return frames_.front(); }
  void pop_front() { frames_.pop_front(); }
  void clear() { frames_.clear(); }

 private:
  size_t capacity_;
  std::deque<Frame> frames_;
};

}  // namespace rimodo::can
