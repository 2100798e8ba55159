#include "can/socketcan_channel.h"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <linux/net_tstamp.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>

namespace rimodo::can {

namespace {

std::string Errno(const char* what, const std::string& iface, int err = errno) {
  return std::string(what) + " on " + iface + ": " + std::strerror(err);
}

// SCM_TIMESTAMPING's payload: [0] software, [1] unused, [2] raw hardware (linux/errqueue.h).
struct ScmTimestamping {
  struct timespec ts[3];
};

TimeNs ToNs(const struct timespec& ts) { return static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec; }

TimeNs RealtimeNowNs() {
  struct timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return ToNs(ts);
}

// Everything about the socket but the Asio side: created, configured, bound. Returns the fd.
Expected<int> OpenSocket(const ChannelOptions& options, int* ifindex) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (errno == EAFNOSUPPORT) {
      return MakeError("this kernel has no CAN support (socket(AF_CAN) failed: " + std::string(std::strerror(errno)) +
                       "); load the can and can-raw modules, or run under tests/vcan/vcan-run");
    }
    return MakeError(Errno("socket(AF_CAN)", options.iface));
  }
  auto fail = [&](const char* what) -> Expected<int> {
    std::string msg = Errno(what, options.iface);
    ::close(fd);
    return MakeError(msg);
  };
  struct ifreq ifr{};
  std::strncpy(ifr.ifr_name, options.iface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) return fail("no such CAN interface (SIOCGIFINDEX)");
  *ifindex = ifr.ifr_ifindex;
  const int one = 1;
  const int zero = 0;
  if (options.enable_fd && ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof(one)) < 0) {
    return fail("setsockopt(CAN_RAW_FD_FRAMES)");
  }
  // Our own frames are not received back (the default, said explicitly); other sockets on this
  // host (candump) still see them, because local loopback stays on.
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &zero, sizeof(zero)) < 0) {
    return fail("setsockopt(CAN_RAW_RECV_OWN_MSGS)");
  }
  if (!options.accept_ids.empty()) {
    std::vector<can_filter> filters;
    for (const auto& [id, extended] : options.accept_ids) {
      // Match the id exactly, and the frame format: standard vs extended, data vs remote.
      filters.push_back(extended ? can_filter{id | CAN_EFF_FLAG, CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG}
                                 : can_filter{id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
    }
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                     static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
      return fail("setsockopt(CAN_RAW_FILTER)");
    }
  }
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) < 0) {
    return fail("setsockopt(CAN_RAW_ERR_FILTER)");
  }
  // Kernel receive stamps in the control data of each recvmsg: SO_TIMESTAMPING (software, and the
  // controller's raw hardware stamp where the driver gives one); SO_TIMESTAMPNS if the kernel
  // refuses it.
  const int ts_flags = SOF_TIMESTAMPING_RX_SOFTWARE | SOF_TIMESTAMPING_SOFTWARE |
                       (options.hardware_timestamps ? SOF_TIMESTAMPING_RX_HARDWARE | SOF_TIMESTAMPING_RAW_HARDWARE : 0);
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPING, &ts_flags, sizeof(ts_flags)) < 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one)) < 0) {
    return fail("setsockopt(SO_TIMESTAMPING and SO_TIMESTAMPNS)");
  }
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) < 0) return fail("setsockopt(SO_RXQ_OVFL)");
  const int rcvbuf = options.receive_buffer_bytes;
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf)) < 0) return fail("setsockopt(SO_RCVBUF)");
  struct sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) < 0) return fail("bind");
  return fd;
}

}  // namespace

const char* ToString(LinkState state) {
  switch (state) {
    case LinkState::kUp: return "up";
    case LinkState::kDown: return "down";
    case LinkState::kGone: return "gone";
  }
  return "?";
}

Status ChannelOptions::Check() const {
  // Named by the config keys that set the fields ([can] in deploy/rimodo.toml).
  if (iface.empty() || iface.size() >= IFNAMSIZ) {
    return MakeError("can.interfaces: '" + iface + "' must be 1.." + std::to_string(IFNAMSIZ - 1) + " characters");
  }
  if (send_queue_capacity == 0) return MakeError("can.send_queue_capacity: must be at least 1");
  if (receive_buffer_bytes < 4096) return MakeError("can.receive_buffer_bytes: must be at least 4096");
  if (link_check_ms < 1) return MakeError("can.link_check_ms: must be at least 1");
  if (reopen_backoff_min_ms < 1) return MakeError("ChannelOptions::reopen_backoff_min_ms (not a config key): must be at least 1");
  if (reopen_backoff_max_ms < reopen_backoff_min_ms) {
    return MakeError("can.reopen_backoff_max_ms: must be >= ChannelOptions::reopen_backoff_min_ms (" +
                     std::to_string(reopen_backoff_min_ms) + ")");
  }
  return Status::Ok();
}

Expected<std::unique_ptr<SocketCanChannel>> SocketCanChannel::Open(boost::asio::io_context& io,
                                                                   const ChannelOptions& options, Handler on_frame,
                                                                   LinkHandler on_link) {
  if (Status s = options.Check(); !s.ok()) return MakeError(s.message());
  int ifindex = 0;
  auto fd = OpenSocket(options, &ifindex);
  if (!fd) return MakeError(fd.error());
  std::unique_ptr<SocketCanChannel> channel(
      new SocketCanChannel(io, options, std::move(on_frame), std::move(on_link), *fd, ifindex));
  if (!channel->socket_.is_open()) return MakeError("the event loop refused the socket of " + options.iface);
  return channel;
}

SocketCanChannel::SocketCanChannel(boost::asio::io_context& io, ChannelOptions options, Handler on_frame,
                                   LinkHandler on_link, int fd, int ifindex)
    : options_(std::move(options)),
      on_frame_(std::move(on_frame)),
      on_link_(std::move(on_link)),
      rx_(std::make_unique<ReceiveBatch>()),
      socket_(io, [this] { return ReadBatch(); }, [this] { HandleBatch(); }),
      retry_timer_(io),
      link_timer_(io),
      queue_(options_.send_queue_capacity),
      ifindex_(ifindex) {
  received_.iface = options_.iface;
  if (socket_.Assign(fd)) {
    ::close(fd);  // the event loop refused it: Open fails
    return;
  }
  CheckLink();  // an interface that exists but is down starts as down
  ArmLinkCheck(options_.link_check_ms);
}

SocketCanChannel::~SocketCanChannel() { Close(); }

void SocketCanChannel::Close() {
  if (closed_) return;
  closed_ = true;
  retry_timer_.cancel();
  link_timer_.cancel();
  CloseSocket();
}

void SocketCanChannel::CloseSocket() {
  ++generation_;
  socket_.Close();  // what was outstanding on it never completes
  send_waiting_ = false;
}

void SocketCanChannel::Start() {
  receiving_ = true;
  ArmReceive();
}

// Up to kBatch frames a recvmmsg, each with its kernel stamp and the overflow counter in its control
// data. Read inside the reactor (ReactorSocket), handed on in HandleBatch.
struct SocketCanChannel::ReceiveBatch {
  static constexpr int kBatch = 32;
  static constexpr size_t kControl = CMSG_SPACE(sizeof(ScmTimestamping)) + CMSG_SPACE(sizeof(uint32_t)) + 64;
  struct canfd_frame raws[kBatch];
  struct iovec iovs[kBatch];
  alignas(struct cmsghdr) char controls[kBatch][kControl];
  struct mmsghdr msgs[kBatch];
  int got = 0;  // recvmmsg's result
  int err = 0;  // its errno when it failed
};

void SocketCanChannel::ArmReceive() {
  if (closed_ || !receiving_ || !socket_.is_open()) return;
  socket_.StartRead();
}

ReactorSocket::Read SocketCanChannel::ReadBatch() {
  // A call that returns fewer than kBatch found the queue empty: the socket then waits for the
  // next frame's edge with no further call (not a second recvmmsg that says EAGAIN, not an
  // epoll_ctl). A full batch is handled, then the next is read at once.
  ReceiveBatch& b = *rx_;
  for (int i = 0; i < ReceiveBatch::kBatch; ++i) {
    b.iovs[i] = {&b.raws[i], sizeof(b.raws[i])};
    b.msgs[i] = {};
    b.msgs[i].msg_hdr.msg_iov = &b.iovs[i];
    b.msgs[i].msg_hdr.msg_iovlen = 1;
    b.msgs[i].msg_hdr.msg_control = b.controls[i];
    b.msgs[i].msg_hdr.msg_controllen = ReceiveBatch::kControl;
  }
  b.got = ::recvmmsg(socket_.native_handle(), b.msgs, ReceiveBatch::kBatch, MSG_DONTWAIT, nullptr);
  if (b.got < 0) {
    b.err = errno;
    if (b.err == EAGAIN || b.err == EWOULDBLOCK) {
      ++counters_.rx_empty_calls;
      return ReactorSocket::Read::kWouldBlock;
    }
    return ReactorSocket::Read::kMore;  // an error (or EINTR): handled, then read again at once
  }
  return b.got < ReceiveBatch::kBatch ? ReactorSocket::Read::kDrained : ReactorSocket::Read::kMore;
}

void SocketCanChannel::HandleBatch() {
  if (closed_) return;
  ReceiveBatch& b = *rx_;
  if (b.got < 0) {
    if (b.err == ENETDOWN) {
      SetLink(LinkState::kDown, "recvmsg: network is down");
    } else if (b.err == ENODEV) {
      SetLink(LinkState::kGone, "recvmsg: the interface was deleted");
    } else if (b.err != EINTR) {
      ++counters_.rx_errors;
    }
    ArmReceive();  // the socket's pending error is consumed (unless it was closed: gone)
    return;
  }
  ++counters_.rx_calls;
  const uint64_t gen = generation_;
  bool open = true;
  for (int i = 0; i < b.got && open; ++i) open = Deliver(b.raws[i], b.msgs[i].msg_len, b.msgs[i].msg_hdr);
  // The outputs these frames made due go out now, together (even if a handler closed or
  // reopened this channel: they are the output channel's).
  if (on_batch_) on_batch_();
  if (gen == generation_) ArmReceive();  // a reopened socket was armed by its reopening
}

bool SocketCanChannel::Deliver(const struct canfd_frame& raw, unsigned n, struct msghdr& msg) {
  if (n != CAN_MTU && n != CANFD_MTU) {
    ++counters_.rx_bad_frames;
    return true;
  }
  TimedFrame& tf = received_;
  bool stamped = false;
  for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPING) {
      ScmTimestamping ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      if (options_.hardware_timestamps && (ts.ts[2].tv_sec != 0 || ts.ts[2].tv_nsec != 0)) {
        tf.t_ns = ToNs(ts.ts[2]);
        ++counters_.rx_hw_timestamps;
        stamped = true;
      } else if (ts.ts[0].tv_sec != 0 || ts.ts[0].tv_nsec != 0) {
        tf.t_ns = ToNs(ts.ts[0]);
        stamped = true;
      }
    } else if (c->cmsg_type == SCM_TIMESTAMPNS) {
      struct timespec ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      tf.t_ns = ToNs(ts);
      stamped = true;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      uint32_t dropped;
      std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
      counters_.rx_kernel_dropped += dropped - last_overflow_count_;  // the kernel's counter is cumulative
      last_overflow_count_ = dropped;
    }
  }
  if (!stamped) {
    tf.t_ns = RealtimeNowNs();
    ++counters_.rx_no_timestamp;
  }
  Frame& f = tf.frame;
  f = Frame{};
  f.error = raw.can_id & CAN_ERR_FLAG;
  f.extended = !f.error && (raw.can_id & CAN_EFF_FLAG);
  f.remote = raw.can_id & CAN_RTR_FLAG;
  f.id = raw.can_id & (f.extended || f.error ? CAN_EFF_MASK : CAN_SFF_MASK);
  f.fd = n == CANFD_MTU;
  if (f.fd) f.fd_flags = raw.flags & 0x0F;  // BRS, ESI, FDF (Linux >= 5.14)
  f.len = std::min<uint8_t>(raw.len, f.fd ? 64 : 8);
  if (!f.fd) {
    const auto* classic = reinterpret_cast<const struct can_frame*>(&raw);
    if (classic->len == 8 && classic->len8_dlc > 8) f.raw_dlc = classic->len8_dlc;
  }
  std::copy(raw.data, raw.data + f.len, f.data.begin());
  ++counters_.rx_frames;
  if (f.error) ++counters_.rx_error_frames;
  const uint64_t gen = generation_;
  if (on_frame_) on_frame_(tf);
  return gen == generation_ && !closed_;
}

void SocketCanChannel::Send(const Frame& frame) {
  if (closed_) return;
  if (link_ != LinkState::kUp) {
    // A frame held through an outage would be stale when the link is back: drop it, counted.
    ++counters_.tx_dropped_link;
    return;
  }
  switch (queue_.Push(frame)) {
    case SendQueue::PushResult::kQueued: break;
    case SendQueue::PushResult::kReplaced: ++counters_.tx_replaced; break;
    case SendQueue::PushResult::kDropped: ++counters_.tx_dropped_queue_full; return;
  }
  if (!send_waiting_ && !held_) TrySend();
}

void SocketCanChannel::Release() {
  held_ = false;
  if (!send_waiting_) TrySend();
}

void SocketCanChannel::FlushQueue() {
  counters_.tx_dropped_link += queue_.size();
  queue_.clear();
}

void SocketCanChannel::TrySend() {
  // Up to kBatch frames from the queue's front a call (sendmmsg): the kernel takes them in order
  // and says how many it took; the first it refused is sent again in the next call, which then
  // returns its error (ENOBUFS: wait and retry; a frame the interface cannot take: counted, dropped).
  constexpr size_t kBatch = 32;
  struct canfd_frame raws[kBatch];
  struct iovec iovs[kBatch];
  struct mmsghdr msgs[kBatch];
  while (!queue_.empty() && !closed_ && link_ == LinkState::kUp) {
    const size_t n = std::min(kBatch, queue_.size());
    for (size_t i = 0; i < n; ++i) {
      const Frame& f = queue_.at(i);
      struct canfd_frame& raw = raws[i];
      raw = {};
      raw.can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0u) | (f.remote ? CAN_RTR_FLAG : 0u) | (f.error ? CAN_ERR_FLAG : 0u);
      raw.len = f.len;
      std::copy(f.data.begin(), f.data.begin() + f.len, raw.data);
      size_t size = CAN_MTU;
      if (f.fd) {
        raw.flags = f.fd_flags;
        size = CANFD_MTU;
      } else if (f.raw_dlc > 8 && f.len == 8) {
        reinterpret_cast<struct can_frame*>(&raw)->len8_dlc = f.raw_dlc;
      }
      iovs[i] = {&raw, size};
      msgs[i] = {};
      msgs[i].msg_hdr.msg_iov = &iovs[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
    }
    const int sent = ::sendmmsg(socket_.native_handle(), msgs, static_cast<unsigned>(n), MSG_DONTWAIT);
    ++counters_.tx_calls;
    if (sent > 0) {
      for (int i = 0; i < sent; ++i) {
        // A raw CAN socket takes a frame whole or not at all; a short count is a lost frame.
        if (msgs[i].msg_len == iovs[i].iov_len) ++counters_.tx_frames;
        else ++counters_.tx_errors;
        queue_.pop_front();
      }
      continue;
    }
    const int err = sent < 0 ? errno : EIO;
    if (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS) {
      // ENOBUFS (device queue full) is not signalled through writability on every driver: poll by timer.
      ++counters_.tx_retries;
      WaitAndRetrySend(err == ENOBUFS);
      return;
    }
    if (err == ENETDOWN) {
      SetLink(LinkState::kDown, "write: network is down");
      return;
    }
    if (err == ENODEV || err == ENXIO) {
      SetLink(LinkState::kGone, "write: the interface was deleted");
      return;
    }
    ++counters_.tx_errors;  // FD frame on a classic interface, ...: this frame is lost
    queue_.pop_front();
  }
}

void SocketCanChannel::WaitAndRetrySend(bool use_timer) {
  send_waiting_ = true;
  const uint64_t gen = generation_;
  auto resume = [this, gen](const boost::system::error_code& ec) {
    if (gen != generation_) return;
    send_waiting_ = false;
    if (ec || closed_) return;
    TrySend();
  };
  if (use_timer) {
    retry_timer_.expires_after(std::chrono::milliseconds(1));
    retry_timer_.async_wait(resume);
  } else {
    socket_.AsyncWaitWritable(resume);
  }
}

void SocketCanChannel::SetLink(LinkState state, const std::string& why) {
  if (state == link_) return;
  const LinkState before = link_;
  link_ = state;
  if (before == LinkState::kUp) {
    ++counters_.link_down;
    FlushQueue();
  }
  if (state == LinkState::kGone) {
    // The socket is unbound now (the kernel dropped its binding): close it; CheckLink reopens.
    CloseSocket();
    backoff_ms_ = options_.reopen_backoff_min_ms;
    ArmLinkCheck(backoff_ms_);
  }
  if (on_link_) on_link_(options_.iface, state, why);
  if (state == LinkState::kUp && !queue_.empty() && !send_waiting_) TrySend();
}

void SocketCanChannel::ArmLinkCheck(int delay_ms) {
  if (closed_) return;
  link_timer_.expires_after(std::chrono::milliseconds(delay_ms));
  link_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || closed_) return;
    CheckLink();
    ArmLinkCheck(link_ == LinkState::kGone ? backoff_ms_ : options_.link_check_ms);
  });
}

void SocketCanChannel::CheckLink() {
  if (closed_) return;
  if (link_ == LinkState::kGone) {
    ++counters_.reopen_attempts;
    int ifindex = 0;
    auto fd = OpenSocket(options_, &ifindex);
    if (!fd) {
      backoff_ms_ = std::min(2 * backoff_ms_, options_.reopen_backoff_max_ms);
      return;
    }
    if (socket_.is_open()) CloseSocket();
    if (const boost::system::error_code ec = socket_.Assign(*fd)) {
      ::close(*fd);
      backoff_ms_ = std::min(2 * backoff_ms_, options_.reopen_backoff_max_ms);
      return;
    }
    ++counters_.reopens;
    ifindex_ = ifindex;
    last_overflow_count_ = 0;  // a new socket counts from zero
    ArmReceive();  // link_ stays kGone until the flags below place it
  }
  // Same name, same index, and up? An interface deleted and created again between two checks has
  // a new index, and our socket is bound to the old one.
  struct ifreq ifr{};
  std::strncpy(ifr.ifr_name, options_.iface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(socket_.native_handle(), SIOCGIFINDEX, &ifr) < 0 || ifr.ifr_ifindex != ifindex_) {
    SetLink(LinkState::kGone, "the interface was deleted");
    return;
  }
  if (::ioctl(socket_.native_handle(), SIOCGIFFLAGS, &ifr) < 0) {
    SetLink(LinkState::kGone, Errno("SIOCGIFFLAGS", options_.iface));
    return;
  }
  const bool admin_up = ifr.ifr_flags & IFF_UP;
  const bool running = ifr.ifr_flags & IFF_RUNNING;  // a CAN controller in bus-off has no carrier
  const std::string again = link_ == LinkState::kGone ? "reopened; " : "";
  if (admin_up && running) SetLink(LinkState::kUp, again + "the interface is up");
  else SetLink(LinkState::kDown, again + (admin_up ? "the interface has no carrier (bus-off?)" : "the interface is down"));
}

}  // namespace rimodo::can
