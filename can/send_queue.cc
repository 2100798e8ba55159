#include "can/send_queue.h"

namespace rimodo::can {

SendQueue::PushResult SendQueue::Push(const Frame& frame) {
  if (slots_.empty()) return PushResult::kDropped;
  PushResult result = PushResult::kQueued;
  if (size_ >= slots_.size()) {
    size_t same = 0;
    while (same < size_) {
      const Frame& q = at(same);
      if (q.id == frame.id && q.extended == frame.extended && q.error == frame.error) break;
      ++same;
    }
    if (same == size_) return PushResult::kDropped;
    // The new frame goes to the back, not into the old one's place: a later pending frame of the
    // same id must not be overtaken by it. The frames behind the old one close the gap.
    for (size_t i = same; i + 1 < size_; ++i) slots_[Slot(i)] = slots_[Slot(i + 1)];
    --size_;
    result = PushResult::kReplaced;
  }
  slots_[Slot(size_)] = frame;
  ++size_;
  return result;
}

}  // namespace rimodo::can
