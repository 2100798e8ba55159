#include "common/ring_buffer.h"

#include <gtest/gtest.h>

#include <deque>
#include <random>

namespace rimodo {
namespace {

TEST(RingBuffer, IsAFifoThatGrowsKeepingItsOrder) {
  RingBuffer<int> q;
  EXPECT_TRUE(q.empty());
  for (int i = 0; i < 40; ++i) q.push_back(i);  // past the first capacity twice
  EXPECT_EQ(q.size(), 40u);
  EXPECT_EQ(q.front(), 0);
  EXPECT_EQ(q.back(), 39);
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(q[0], i);
    q.pop_front();
  }
  EXPECT_TRUE(q.empty());
}

TEST(RingBuffer, BehavesAsADequeUnderRandomPushesAndPopsAcrossItsWrapAndGrowth) {
  RingBuffer<int> q;
  std::deque<int> ref;
  std::mt19937 rng(7);
  for (int step = 0; step < 20000; ++step) {
    if (ref.empty() || rng() % 3 != 0) {
      q.push_back(step);
      ref.push_back(step);
    } else {
      q.pop_front();
      ref.pop_front();
    }
    ASSERT_EQ(q.size(), ref.size());
    if (!ref.empty()) {
      ASSERT_EQ(q.front(), ref.front());
      ASSERT_EQ(q.back(), ref.back());
      ASSERT_EQ(q[ref.size() / 2], ref[ref.size() / 2]);
    }
  }
}

TEST(RingBuffer, KeepsItsCapacityWhenItsSizeIsSteady) {
  RingBuffer<int> q;
  for (int i = 0; i < 100; ++i) q.push_back(i);
  const size_t capacity = q.capacity();
  for (int i = 0; i < 100000; ++i) {  // a sliding window: one in, one out
    q.push_back(i);
    q.pop_front();
  }
  EXPECT_EQ(q.capacity(), capacity);
  q.clear();
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(q.capacity(), capacity);
}

}  // namespace
}  // namespace rimodo
