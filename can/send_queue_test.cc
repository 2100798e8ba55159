#include "can/send_queue.h"

#include <gtest/gtest.h>

namespace rimodo::can {
namespace {

Frame F(uint32_t id, uint8_t value, bool extended = false) {
  Frame f;
  f.id = id;
  f.extended = extended;
  f.len = 1;
  f.data[0] = value;
  return f;
}

std::vector<std::pair<uint32_t, int>> Drain(SendQueue& q) {
  std::vector<std::pair<uint32_t, int>> out;
  while (!q.empty()) {
    out.emplace_back(q.front().id, q.front().data[0]);
    q.pop_front();
  }
  return out;
}

TEST(SendQueue, QueuesInOrderBelowItsCapacity) {
  SendQueue q(3);
  EXPECT_EQ(q.Push(F(0x300, 1)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.Push(F(0x301, 2)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(q.Push(F(0x300, 3)), SendQueue::PushResult::kQueued);
  EXPECT_EQ(Drain(q), (std::vector<std::pair<uint32_t, int>>{{0x300, 1}, {0x301, 2}, {0x300, 3}}));
}

TEST(SendQueue, WhenFullANewerFrameSupersedesTheOldestOfItsIdAndKeepsTheIdsOrder) {
  SendQueue q(3);
  q.Push(F(0x300, 1));
  q.Push(F(0x301, 2));
  q.Push(F(0x300, 3));
  EXPECT_EQ(q.Push(F(0x300, 4)), SendQueue::PushResult::kReplaced);
  EXPECT_EQ(q.size(), 3u);
  // 0x300's 1 is gone; 3 is still sent before 4.
  EXPECT_EQ(Drain(q), (std::vector<std::pair<uint32_t, int>>{{0x301, 2}, {0x300, 3}, {0x300, 4}}));
}

TEST(SendQueue, WhenFullAFrameWithNothingOfItsIdPendingIsDropped) {
  SendQueue q(2);
  q.Push(F(0x300, 1));
  q.Push(F(0x301, 2));
  EXPECT_EQ(q.Push(F(0x302, 3)), SendQueue::PushResult::kDropped);
  // The same number as an extended id is another id.
  EXPECT_EQ(q.Push(F(0x300, 4, true)), SendQueue::PushResult::kDropped);
  EXPECT_EQ(Drain(q), (std::vector<std::pair<uint32_t, int>>{{0x300, 1}, {0x301, 2}}));
}

TEST(SendQueue, KeepsItsRulesWhenTheRingHasWrappedAround) {
  // The ring's front is past its middle slot: order, replacement and refusal are the same.
  SendQueue q(4);
  for (int i = 0; i < 3; ++i) q.Push(F(0x3FF, 0));
  for (int i = 0; i < 3; ++i) q.pop_front();
  q.Push(F(0x300, 1));
  q.Push(F(0x301, 2));
  q.Push(F(0x300, 3));
  q.Push(F(0x302, 4));
  EXPECT_EQ(q.Push(F(0x300, 5)), SendQueue::PushResult::kReplaced);
  EXPECT_EQ(q.Push(F(0x303, 6)), SendQueue::PushResult::kDropped);
  EXPECT_EQ(q.size(), q.capacity());
  EXPECT_EQ(q.at(3).data[0], 5);
  EXPECT_EQ(Drain(q), (std::vector<std::pair<uint32_t, int>>{{0x301, 2}, {0x300, 3}, {0x302, 4}, {0x300, 5}}));
  q.Push(F(0x304, 7));
  q.clear();
  EXPECT_TRUE(q.empty());
}

}  // namespace
}  // namespace rimodo::can
