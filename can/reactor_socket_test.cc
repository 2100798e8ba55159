// ReactorSocket on a Unix datagram socket pair (no CAN needed), with the reactor's epoll calls
// counted: this binary interposes epoll_ctl and epoll_wait (its own binary, so no other test gets
// the counting wrappers). The target of issue 20 is the system calls per received frame; what
// ReactorSocket adds or saves there is these calls and the reads.
#include <utility>  // before Boost 1.74's Asio in C++20

#include "can/reactor_socket.h"

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <cerrno>
#include <memory>
#include <vector>

namespace {

std::atomic<long> g_epoll_ctl{0};
std::atomic<long> g_epoll_wait{0};

}  // namespace

extern "C" int epoll_ctl(int epfd, int op, int fd, struct epoll_event* event) {
  using Fn = int (*)(int, int, int, struct epoll_event*);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "epoll_ctl"));
  ++g_epoll_ctl;
  return real(epfd, op, fd, event);
}

extern "C" int epoll_wait(int epfd, struct epoll_event* events, int maxevents, int timeout) {
  using Fn = int (*)(int, struct epoll_event*, int, int);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "epoll_wait"));
  ++g_epoll_wait;
  return real(epfd, events, maxevents, timeout);
}

namespace rimodo::can {
namespace {

using Read = ReactorSocket::Read;

// A datagram socket pair, both ends non-blocking: [0] is read through the reactor, [1] is the peer.
struct Pair {
  int fd[2] = {-1, -1};
  Pair() {
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, fd), 0);
  }
  ~Pair() {
    if (fd[1] >= 0) ::close(fd[1]);
  }
  void Send(int n = 1) const {
    for (int i = 0; i < n; ++i) {
      const char byte = static_cast<char>(i);
      ASSERT_EQ(::send(fd[1], &byte, 1, 0), 1);
    }
  }
};

// The reader of these tests: recvmmsg of up to kBatch datagrams, as SocketCanChannel does.
struct BatchReader {
  static constexpr int kBatch = 8;
  int fd = -1;
  int got = 0;
  long calls = 0;
  Read operator()() {
    char bytes[kBatch];
    struct iovec iovs[kBatch];
    struct mmsghdr msgs[kBatch] = {};
    for (int i = 0; i < kBatch; ++i) {
      iovs[i] = {&bytes[i], 1};
      msgs[i].msg_hdr.msg_iov = &iovs[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
    }
    ++calls;
    got = ::recvmmsg(fd, msgs, kBatch, MSG_DONTWAIT, nullptr);
    if (got < 0) return errno == EAGAIN ? Read::kWouldBlock : Read::kMore;
    return got < kBatch ? Read::kDrained : Read::kMore;
  }
};

// One datagram at a time, each handled before the next is sent: the loop's steady state at low load.
TEST(ReactorSocket, AFrameAtATimeCostsOneReadAndOneEpollWaitAndNoEpollCtl) {
  boost::asio::io_context io;
  Pair pair;
  BatchReader reader;
  reader.fd = pair.fd[0];
  std::vector<int> batches;
  ReactorSocket socket(io, [&] { return reader(); }, [&] {
    batches.push_back(reader.got);
    socket.StartRead();
  });
  ASSERT_FALSE(socket.Assign(pair.fd[0]));
  socket.StartRead();  // finds nothing yet: waits
  constexpr int kFrames = 200;
  const long ctl0 = g_epoll_ctl, wait0 = g_epoll_wait, reads0 = reader.calls;
  for (int i = 0; i < kFrames; ++i) {
    pair.Send();
    ASSERT_EQ(io.run_one(), 1u);
  }
  EXPECT_EQ(batches.size(), static_cast<size_t>(kFrames));
  for (int got : batches) EXPECT_EQ(got, 1);
  EXPECT_EQ(g_epoll_ctl - ctl0, 0);           // Asio's async_wait: one each (the test below)
  EXPECT_EQ(reader.calls - reads0, kFrames);  // the read that found the frame; none that says EAGAIN
  EXPECT_LE(g_epoll_wait - wait0, kFrames + 2);
  EXPECT_EQ(socket.reads_would_block(), 1u);  // the first, before any frame
}

// What ReactorSocket replaces, on the same loop: Asio 1.18's async_wait re-registers the descriptor
// each time. Also the proof that the counting wrappers see Asio's calls.
TEST(ReactorSocket, AsiosAsyncWaitCostsAnEpollCtlPerWait) {
  boost::asio::io_context io;
  Pair pair;
  BatchReader reader;
  reader.fd = pair.fd[0];
  boost::asio::posix::stream_descriptor descriptor(io, pair.fd[0]);
  std::function<void()> arm = [&] {
    descriptor.async_wait(boost::asio::posix::stream_descriptor::wait_read, [&](const boost::system::error_code& ec) {
      if (!ec && reader() != Read::kWouldBlock) arm();
    });
  };
  arm();
  constexpr int kFrames = 200;
  const long ctl0 = g_epoll_ctl;
  for (int i = 0; i < kFrames; ++i) {
    pair.Send();
    ASSERT_EQ(io.run_one(), 1u);
  }
  EXPECT_GE(g_epoll_ctl - ctl0, kFrames);
}

TEST(ReactorSocket, ABurstIsReadInFullBatchesWithOtherHandlersBetween) {
  boost::asio::io_context io;
  Pair pair;
  BatchReader reader;
  reader.fd = pair.fd[0];
  std::vector<int> events;  // > 0: a batch of that size; -1: the other handler
  ReactorSocket socket(io, [&] { return reader(); }, [&] {
    events.push_back(reader.got);
    if (events.size() == 1) boost::asio::post(io, [&] { events.push_back(-1); });
    socket.StartRead();
  });
  ASSERT_FALSE(socket.Assign(pair.fd[0]));
  pair.Send(20);
  socket.StartRead();  // speculative: reads the first 8 at once
  io.run_for(std::chrono::milliseconds(50));
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0], 8);
  EXPECT_EQ(events[1], -1);  // posted after the first batch: runs before the second
  EXPECT_EQ(events[2], 8);
  EXPECT_EQ(events[3], 4);
  EXPECT_EQ(reader.calls, 3);  // 8, 8, 4: the short one found the queue empty, no EAGAIN read
  // Later frames still wake it.
  pair.Send(3);
  io.restart();
  io.run_for(std::chrono::milliseconds(50));
  ASSERT_EQ(events.size(), 5u);
  EXPECT_EQ(events[4], 3);
}

TEST(ReactorSocket, CloseAbortsAnOutstandingReadWithoutCallingBackAndAssignStartsAgain) {
  boost::asio::io_context io;
  BatchReader reader;
  int completions = 0;
  ReactorSocket socket(io, [&] { return reader(); }, [&] { ++completions; });
  {
    Pair pair;
    reader.fd = pair.fd[0];
    ASSERT_FALSE(socket.Assign(pair.fd[0]));
    socket.StartRead();  // waiting
    pair.Send();         // ready, but Close comes first
    socket.Close();
    io.run_for(std::chrono::milliseconds(20));
    EXPECT_EQ(completions, 0);
    EXPECT_FALSE(socket.is_open());
  }
  {
    Pair pair;
    reader.fd = pair.fd[0];
    ASSERT_FALSE(socket.Assign(pair.fd[0]));
    EXPECT_TRUE(socket.Assign(pair.fd[1]));  // already open
    pair.Send();
    socket.StartRead();  // speculative: read now, completion posted; then closed before it runs
    socket.Close();
    io.restart();
    io.run_for(std::chrono::milliseconds(20));
    EXPECT_EQ(completions, 0);
  }
  Pair pair;
  reader.fd = pair.fd[0];
  ASSERT_FALSE(socket.Assign(pair.fd[0]));
  socket.StartRead();
  pair.Send();
  io.restart();
  io.run_for(std::chrono::milliseconds(50));
  EXPECT_EQ(completions, 1);
}

TEST(ReactorSocket, AnOpInFlightWhenEverythingIsDestroyedIsFreed) {
  // Under ASan/LSan: neither a leak nor a use after free (the op outlives its socket).
  auto io = std::make_unique<boost::asio::io_context>();
  Pair pair;
  BatchReader reader;
  reader.fd = pair.fd[0];
  auto socket = std::make_unique<ReactorSocket>(*io, [&] { return reader(); }, [] {});
  ASSERT_FALSE(socket->Assign(pair.fd[0]));
  pair.Send();
  socket->StartRead();  // performed: its completion is queued in the scheduler
  socket.reset();
  io.reset();
  SUCCEED();
}

TEST(ReactorSocket, AWriteWaitCompletesWhenThePeerMakesRoomAndNotAfterClose) {
  boost::asio::io_context io;
  Pair pair;
  ReactorSocket socket(io, [] { return Read::kWouldBlock; }, [] {});
  const int writer = pair.fd[1];  // the other way round: the reactor's end writes
  pair.fd[1] = -1;
  ASSERT_FALSE(socket.Assign(writer));
  const char byte = 0;
  int queued = 0;
  while (::send(writer, &byte, 1, 0) == 1) ++queued;
  ASSERT_EQ(errno, EAGAIN);
  ASSERT_GT(queued, 0);
  int woken = 0;
  socket.AsyncWaitWritable([&](const boost::system::error_code& ec) {
    EXPECT_FALSE(ec);
    ++woken;
  });
  io.run_for(std::chrono::milliseconds(20));
  EXPECT_EQ(woken, 0);  // still full
  char buf[1];
  for (int i = 0; i < queued; ++i) ASSERT_EQ(::recv(pair.fd[0], buf, 1, 0), 1);
  io.restart();
  io.run_for(std::chrono::milliseconds(50));
  EXPECT_EQ(woken, 1);
  while (::send(writer, &byte, 1, 0) == 1) {}
  socket.AsyncWaitWritable([&](const boost::system::error_code&) { ++woken; });
  socket.Close();
  io.restart();
  io.run_for(std::chrono::milliseconds(20));
  EXPECT_EQ(woken, 1);
  ::close(pair.fd[0]);
  pair.fd[0] = -1;
}

}  // namespace
}  // namespace rimodo::can
