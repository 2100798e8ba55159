#include "can/reactor_socket.h"

#include <unistd.h>

#include <boost/asio/error.hpp>
#include <boost/asio/version.hpp>

// The reactor's detail API this file uses (epoll_reactor::register_descriptor, start_op with
// allow_speculative, deregister_descriptor, cleanup_descriptor_data; reactor_op's perform and
// complete functions, its done_and_exhausted) as it is in Asio 1.18.0, Boost 1.74 (Debian 12):
// later versions changed start_op's signature. Check epoll_reactor.ipp before allowing another.
#if BOOST_ASIO_VERSION != 101800
#error "can/reactor_socket.cc is written against Boost.Asio 1.18.0 (Boost 1.74)'s reactor internals"
#endif
#if !defined(BOOST_ASIO_HAS_EPOLL)
#error "can/reactor_socket.cc needs Asio's epoll reactor (Linux)"
#endif

namespace rimodo::can {

namespace detail = boost::asio::detail;

// A read (the owner's Reader) or a wait for writability, as the reactor runs them: performed when
// the descriptor is flagged ready (or, for a read, at once when started), then completed through
// the scheduler. One of each is allocated per descriptor and started again and again.
class ReactorSocket::Op : public detail::reactor_op {
 public:
  Op(ReactorSocket* owner, bool read)
      : detail::reactor_op(boost::system::error_code(), &Op::DoPerform, &Op::DoComplete), owner(owner), read(read) {}

  ReactorSocket* owner;  // null once orphaned: its descriptor closed while it was in flight
  const bool read;
  bool in_flight = false;

 private:
  static status DoPerform(detail::reactor_op* base) {
    Op* op = static_cast<Op*>(base);
    // A write wait is done when the reactor says writable (or an error): the handler tries.
    if (!op->read || op->owner == nullptr) return done;
    ReactorSocket& s = *op->owner;
    ++s.reads_;
    switch (s.reader_()) {
      case Read::kWouldBlock: ++s.reads_would_block_; return not_done;
      case Read::kMore: return done;
      // Asio then marks the descriptor as not worth a speculative read until its next edge: the
      // next StartRead queues the op and makes no system call.
      case Read::kDrained: return done_and_exhausted;
    }
    return done;
  }

  static void DoComplete(void* owner, detail::operation* base, const boost::system::error_code&, std::size_t) {
    Op* op = static_cast<Op*>(base);
    op->in_flight = false;
    if (op->owner == nullptr) {  // aborted by Close (or the socket is gone): nobody to tell
      delete op;
      return;
    }
    if (owner == nullptr) return;  // the io_context is being destroyed: run nothing
    ReactorSocket::Completed(op, op->read);
  }
};

ReactorSocket::ReactorSocket(boost::asio::io_context& io, Reader reader, OnRead on_read)
    : reactor_(boost::asio::use_service<detail::reactor>(static_cast<boost::asio::execution_context&>(io))),
      reader_(std::move(reader)),
      on_read_(std::move(on_read)) {
  reactor_.init_task();  // as Asio's descriptor service does: the scheduler runs the reactor
}

ReactorSocket::~ReactorSocket() { Close(); }

boost::system::error_code ReactorSocket::Assign(int fd) {
  if (fd_ >= 0) return boost::asio::error::already_open;
  if (const int err = reactor_.register_descriptor(fd, data_)) {
    reactor_.cleanup_descriptor_data(data_);
    return boost::system::error_code(err, boost::system::system_category());
  }
  fd_ = fd;
  return {};
}

void ReactorSocket::StartRead() {
  if (fd_ < 0) return;
  if (read_op_ == nullptr) read_op_ = new Op(this, true);
  if (read_op_->in_flight) return;
  read_op_->in_flight = true;
  read_op_->ec_ = boost::system::error_code();
  // Speculative: the read is tried now unless the last one drained the queue and no edge came
  // since; if it finds nothing, the op waits for the next edge. No epoll_ctl either way.
  reactor_.start_op(detail::reactor::read_op, fd_, data_, read_op_, in_completion_, /*allow_speculative=*/true);
}

void ReactorSocket::AsyncWaitWritable(WriteHandler handler) {
  write_handler_ = std::move(handler);
  if (write_op_ == nullptr) write_op_ = new Op(this, false);
  if (write_op_->in_flight) return;
  write_op_->in_flight = true;
  write_op_->ec_ = boost::system::error_code();
  // Not speculative (the send just said EAGAIN): the reactor adds EPOLLOUT to the registration.
  // Closed: it completes at once with bad_descriptor.
  reactor_.start_op(detail::reactor::write_op, fd_, data_, write_op_, in_completion_, /*allow_speculative=*/false);
}

void ReactorSocket::Completed(Op* op, bool read) {
  ReactorSocket& s = *op->owner;
  s.in_completion_ = true;
  if (read) {
    s.on_read_();  // may start the next read, or close (op is deleted or orphaned then)
  } else {
    const boost::system::error_code ec = op->ec_;
    WriteHandler handler = std::move(s.write_handler_);
    s.write_handler_ = nullptr;
    if (handler) handler(ec);
  }
  s.in_completion_ = false;
}

void ReactorSocket::Close() {
  if (fd_ >= 0) {
    // The ops queued on the descriptor are aborted and handed to the scheduler; a closing
    // descriptor leaves the epoll set by itself (no EPOLL_CTL_DEL).
    reactor_.deregister_descriptor(fd_, data_, /*closing=*/true);
    ::close(fd_);
    reactor_.cleanup_descriptor_data(data_);
    fd_ = -1;
  }
  for (Op** op : {&read_op_, &write_op_}) {
    if (*op == nullptr) continue;
    if ((*op)->in_flight) (*op)->owner = nullptr;  // it deletes itself when the scheduler is done with it
    else delete *op;
    *op = nullptr;
  }
  write_handler_ = nullptr;
}

}  // namespace rimodo::can
