#include "can/send_queue.h"

#include <algorithm>

namespace rimodo::can {

SendQueue::PushResult SendQueue::Push(const Frame& frame) {
  PushResult result = PushResult::kQueued;
  if (frames_.size() >= capacity_) {
    auto same = std::find_if(frames_.begin(), frames_.end(), [&](const Frame& q) {
      return q.id == frame.id && q.extended == frame.extended && q.error == frame.error;
    });
    if (same == frames_.end()) return PushResult::kDropped;
    // The new frame goes to the back, not into the old one's place: a later pending frame of the
    // same id must not be overtaken by it.
    frames_.erase(same);
    result = PushResult::kReplaced;
  }
  frames_.push_back(frame);
  return result;
}

}  // namespace rimodo::can
