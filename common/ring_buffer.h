// A FIFO on one contiguous array that grows (doubling) only when full: once it has held its
// largest size, pushing and popping never allocate. For sliding windows on the frame path, where
// std::deque allocates and frees a block every few elements however steady the window is.
#pragma once

#include <cassert>
#include <cstddef>
#include <utility>
#include <vector>

namespace rimodo {

template <typename T>
class RingBuffer {
 public:
  RingBuffer() = default;
  explicit RingBuffer(size_t capacity) : slots_(capacity) {}

  bool empty() const { return size_ == 0; }
  size_t size() const { return size_; }
  size_t capacity() const { return slots_.size(); }
  // i < size(): 0 is the front (the oldest).
  const T& operator[](size_t i) const { return slots_[Slot(i)]; }
  T& operator[](size_t i) { return slots_[Slot(i)]; }
  const T& front() const { return (*this)[0]; }
  const T& back() const { return (*this)[size_ - 1]; }

  void push_back(const T& value) {
    if (size_ == slots_.size()) Grow();
    slots_[Slot(size_)] = value;
    ++size_;
  }
  void pop_front() {
    assert(size_ > 0);
    head_ = Slot(1);
    --size_;
  }
  void clear() { head_ = size_ = 0; }

 private:
  size_t Slot(size_t i) const { return head_ + i < slots_.size() ? head_ + i : head_ + i - slots_.size(); }
  void Grow() {
    std::vector<T> bigger(slots_.empty() ? 16 : 2 * slots_.size());
    for (size_t i = 0; i < size_; ++i) bigger[i] = std::move((*this)[i]);
    slots_.swap(bigger);
    head_ = 0;
  }

  std::vector<T> slots_;
  size_t head_ = 0;
  size_t size_ = 0;
};

}  // namespace rimodo
