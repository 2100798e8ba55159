#include "can/socketcan_channel.h"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace rimodo::can {

namespace {
std::string Errno(const char* what, const std::string& iface) {
  return std::string(what) + " on " + iface + ": " + std::strerror(errno);
}
}  // namespace

Status ChannelOptions::Check() const {
  if (iface.empty() || iface.size() >= IFNAMSIZ) return MakeError("can.iface: must be 1.." + std::to_string(IFNAMSIZ - 1) + " characters");
  if (send_queue_capacity == 0) return MakeError("send_queue_capacity: must be at least 1");
  if (receive_buffer_bytes < 4096) return MakeError("receive_buffer_bytes: must be at least 4096");
  return Status::Ok();
}

Expected<std::unique_ptr<SocketCanChannel>> SocketCanChannel::Open(boost::asio::io_context& io,
                                                                   const ChannelOptions& options, Handler on_frame) {
  if (Status s = options.Check(); !s.ok()) return MakeError(s.message());
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (errno == EAFNOSUPPORT) {
      return MakeError("this kernel has no CAN support (socket(AF_CAN) failed: " + std::string(std::strerror(errno)) +
                       "); load the can and can-raw modules, or run under tests/vcan/vcan-run");
    }
    return MakeError(Errno("socket(AF_CAN)", options.iface));
  }
  auto fail = [&](const char* what) -> Expected<std::unique_ptr<SocketCanChannel>> {
    std::string msg = Errno(what, options.iface);
    ::close(fd);
    return MakeError(msg);
  };
  struct ifreq ifr{};
  std::strncpy(ifr.ifr_name, options.iface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) return fail("no such CAN interface (SIOCGIFINDEX)");
  const int one = 1;
  if (options.enable_fd && ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof(one)) < 0) {
    return fail("setsockopt(CAN_RAW_FD_FRAMES)");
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
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof(one)) < 0) return fail("setsockopt(SO_TIMESTAMPNS)");
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof(one)) < 0) return fail("setsockopt(SO_RXQ_OVFL)");
  const int rcvbuf = options.receive_buffer_bytes;
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf)) < 0) return fail("setsockopt(SO_RCVBUF)");
  struct sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) < 0) return fail("bind");
  return std::unique_ptr<SocketCanChannel>(new SocketCanChannel(io, options, std::move(on_frame), fd));
}

SocketCanChannel::SocketCanChannel(boost::asio::io_context& io, ChannelOptions options, Handler on_frame, int fd)
    : options_(std::move(options)), on_frame_(std::move(on_frame)), socket_(io, fd), retry_timer_(io) {}

SocketCanChannel::~SocketCanChannel() { Close(); }

void SocketCanChannel::Close() {
  if (closed_) return;
  closed_ = true;
  boost::system::error_code ignored;
  retry_timer_.cancel();
  socket_.cancel(ignored);
  socket_.close(ignored);
}

void SocketCanChannel::Start() { ArmReceive(); }

void SocketCanChannel::ArmReceive() {
  if (closed_) return;
  socket_.async_wait(boost::asio::posix::stream_descriptor::wait_read, [this](const boost::system::error_code& ec) {
    if (ec || closed_) return;  // operation_aborted on Close()
    DrainReceive();
    ArmReceive();
  });
}

void SocketCanChannel::DrainReceive() {
  // Read everything queued; each read carries its kernel timestamp and the overflow counter.
  for (int budget = 0; budget < 1024; ++budget) {
    struct canfd_frame raw{};
    struct iovec iov{&raw, sizeof(raw)};
    alignas(struct cmsghdr) char control[CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t)) + 64];
    struct msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(socket_.native_handle(), &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
      ++counters_.rx_errors;  // e.g. ENETDOWN while the link is down; the loop re-arms
      return;
    }
    if (n != CAN_MTU && n != CANFD_MTU) {
      ++counters_.rx_bad_frames;
      continue;
    }
    TimedFrame tf;
    tf.iface = options_.iface;
    for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS) {
        struct timespec ts;
        std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
        tf.t_ns = static_cast<TimeNs>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        uint32_t dropped;
        std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
        counters_.rx_kernel_dropped += dropped - last_overflow_count_;  // the kernel's counter is cumulative
        last_overflow_count_ = dropped;
      }
    }
    Frame& f = tf.frame;
    f.error = raw.can_id & CAN_ERR_FLAG;
    f.extended = !f.error && (raw.can_id & CAN_EFF_FLAG);
    f.remote = raw.can_id & CAN_RTR_FLAG;
    f.id = raw.can_id & (f.extended || f.error ? CAN_EFF_MASK : CAN_SFF_MASK);
    f.fd = n == CANFD_MTU;
    if (f.fd) {
      f.fd_flags = raw.flags & 0x0F;  // BRS, ESI, FDF (Linux >= 5.14)
    }
    f.len = std::min<uint8_t>(raw.len, f.fd ? 64 : 8);
    if (!f.fd) {
      const auto* classic = reinterpret_cast<const struct can_frame*>(&raw);
      if (classic->len == 8 && classic->len8_dlc > 8) f.raw_dlc = classic->len8_dlc;
    }
    std::copy(raw.data, raw.data + f.len, f.data.begin());
    ++counters_.rx_frames;
    if (on_frame_) on_frame_(tf);
  }
}

void SocketCanChannel::Send(const Frame& frame) {
  if (closed_) return;
  if (queue_.size() >= options_.send_queue_capacity) {
    // A newer frame of an id supersedes the oldest pending one of the same id.
    auto same = std::find_if(queue_.begin(), queue_.end(), [&](const Frame& q) {
      return q.id == frame.id && q.extended == frame.extended;
    });
    if (same == queue_.end()) {
      ++counters_.tx_dropped_queue_full;
      return;
    }
    queue_.erase(same);
    ++counters_.tx_replaced;
  }
  queue_.push_back(frame);
  if (!send_waiting_) TrySend();
}

void SocketCanChannel::TrySend() {
  while (!queue_.empty() && !closed_) {
    const Frame& f = queue_.front();
    struct canfd_frame raw{};
    raw.can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0u) | (f.remote ? CAN_RTR_FLAG : 0u);
    raw.len = f.len;
    std::copy(f.data.begin(), f.data.begin() + f.len, raw.data);
    size_t size = CAN_MTU;
    if (f.fd) {
      raw.flags = f.fd_flags;
      size = CANFD_MTU;
    } else if (f.raw_dlc > 8 && f.len == 8) {
      reinterpret_cast<struct can_frame*>(&raw)->len8_dlc = f.raw_dlc;
    }
    const ssize_t n = ::write(socket_.native_handle(), &raw, size);
    if (n == static_cast<ssize_t>(size)) {
      ++counters_.tx_frames;
      queue_.pop_front();
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      // ENOBUFS (device queue full) is not signalled through writability on every driver: poll by timer.
      ++counters_.tx_retries;
      WaitAndRetrySend(errno == ENOBUFS);
      return;
    }
    ++counters_.tx_errors;  // interface down, FD frame on a classic interface, ...: this frame is lost
    queue_.pop_front();
  }
}

void SocketCanChannel::WaitAndRetrySend(bool use_timer) {
  send_waiting_ = true;
  auto resume = [this](const boost::system::error_code& ec) {
    send_waiting_ = false;
    if (ec || closed_) return;
    TrySend();
  };
  if (use_timer) {
    retry_timer_.expires_after(std::chrono::milliseconds(1));
    retry_timer_.async_wait(resume);
  } else {
    socket_.async_wait(boost::asio::posix::stream_descriptor::wait_write, resume);
  }
}

}  // namespace rimodo::can
