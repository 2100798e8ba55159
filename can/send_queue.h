// The bounded queue of frames waiting to be sent on one interface. When it is full, a newer frame
// supersedes the oldest pending frame of the same id (a newer speed makes an older one worthless);
// a frame whose id has nothing pending is refused. Frames of one id keep their order.
//
// A ring of `capacity` frames allocated once: pushing and popping never allocate (a std::deque
// allocated a block every few frames sent, on the daemon's hot path).
#pragma once

#include <cstddef>
#include <vector>

#include "can/frame.h"

namespace rimodo::can {

class SendQueue {
 public:
  enum class PushResult { kQueued, kReplaced, kDropped };

  explicit SendQueue(size_t capacity) : slots_(capacity) {}

  PushResult Push(const Frame& frame);
  bool empty() const { return size_ == 0; }
  size_t size() const { return size_; }
  size_t capacity() const { return slots_.size(); }
  const Frame& front() const { return at(0); }
  const Frame& at(size_t i) const { return slots_[Slot(i)]; }  // i < size(): the i-th to go out
  void pop_front() {
    head_ = Slot(1);
    --size_;
  }
  void clear() { head_ = size_ = 0; }

 private:
  size_t Slot(size_t i) const { return (head_ + i) % slots_.size(); }

  std::vector<Frame> slots_;
  size_t head_ = 0;  // the slot of the front
  size_t size_ = 0;
};

}  // namespace rimodo::can
