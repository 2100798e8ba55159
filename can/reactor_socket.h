// A non-blocking socket on an io_context's reactor whose reads cost no system call to wait for.
//
// Boost 1.74's Asio registers a descriptor with epoll once (edge-triggered), but its async_wait
// re-registers it (epoll_ctl EPOLL_CTL_MOD) on every call: a wait is not speculative, so Asio cannot
// know whether an edge went by while nothing waited. Its own reads avoid that: a read is tried at
// once (speculatively), and one that found the queue empty waits for the next edge with no call.
// Asio's reads are read()/recv(), without the kernel's receive stamps; so this class gives the
// reactor the caller's own read (recvmmsg with control data) as the operation, on that path:
//
//   per wake-up: epoll_wait, the read that drains the queue (a short batch), nothing else;
//   a full batch: the completion runs, and the next read is tried at once (through the scheduler,
//   so other handlers get their turn between batches).
//
// This uses Asio's detail API (epoll_reactor::start_op, reactor_op) and is pinned to the version it
// was checked against (reactor_socket.cc). Single-threaded use: one thread runs the io_context.
#pragma once

#include <utility>  // must precede Boost 1.74's Asio in C++20

#include <boost/asio/io_context.hpp>  // before the reactor: it completes the scheduler's type
#include <boost/asio/detail/reactor.hpp>
#include <boost/system/error_code.hpp>
#include <functional>

namespace rimodo::can {

class ReactorSocket {
 public:
  // What a read found; the reader keeps what it read (and its errno) for the completion.
  enum class Read {
    kWouldBlock,  // nothing queued (EAGAIN): wait for the next edge; the completion does not run
    kMore,        // a full batch (or an error, or EINTR): the completion runs, then the next read is tried at once
    kDrained,     // fewer than a batch: the queue was found empty; the completion runs, the next read waits
  };
  // The non-blocking read. Runs inside the reactor (or inside StartRead): it must not run handlers
  // or use this socket; it only reads into the caller's buffers.
  using Reader = std::function<Read()>;
  // What was read, on the io_context's thread (not for kWouldBlock). It may call StartRead (for
  // the next read) or Close.
  using OnRead = std::function<void()>;
  using WriteHandler = std::function<void(const boost::system::error_code&)>;

  ReactorSocket(boost::asio::io_context& io, Reader reader, OnRead on_read);
  ~ReactorSocket();
  ReactorSocket(const ReactorSocket&) = delete;
  ReactorSocket& operator=(const ReactorSocket&) = delete;

  // Takes a non-blocking descriptor (closed by Close) and registers it with the reactor (one
  // epoll_ctl). Fails if one is open or the reactor refuses it.
  boost::system::error_code Assign(int fd);
  bool is_open() const { return fd_ >= 0; }
  int native_handle() const { return fd_; }

  // One read outstanding at most: a call while one is outstanding does nothing.
  void StartRead();
  // Waits until the socket may be written (EPOLLOUT, added to the registration the first time).
  // One wait at a time; rare (a send that said EAGAIN), so it may allocate.
  void AsyncWaitWritable(WriteHandler handler);
  // Aborts what is outstanding (its completion never runs: no OnRead, no WriteHandler) and closes
  // the descriptor. Assign may follow.
  void Close();

  // The reads the reactor or StartRead performed, and how many found nothing (EAGAIN).
  uint64_t reads() const { return reads_; }
  uint64_t reads_would_block() const { return reads_would_block_; }

 private:
  class Op;
  static void Completed(Op* op, bool read);

  boost::asio::detail::reactor& reactor_;
  boost::asio::detail::reactor::per_descriptor_data data_ = nullptr;
  int fd_ = -1;
  Reader reader_;
  OnRead on_read_;
  WriteHandler write_handler_;
  Op* read_op_ = nullptr;   // allocated once per descriptor; orphaned (it deletes itself) if still
  Op* write_op_ = nullptr;  // in flight when the descriptor closes
  bool in_completion_ = false;
  uint64_t reads_ = 0;
  uint64_t reads_would_block_ = 0;
};

}  // namespace rimodo::can
