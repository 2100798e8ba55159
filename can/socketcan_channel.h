// An asynchronous SocketCAN raw channel on Boost.Asio: receive with kernel timestamps, send through a
// bounded queue that never blocks the event loop, and ride out interface faults (down/up, deleted
// and created again) without a restart.
#pragma once

#include <utility>  // must precede Boost 1.74's Asio in C++20

#include <linux/can.h>
#include <sys/socket.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "can/frame.h"
#include "can/reactor_socket.h"
#include "can/send_queue.h"
#include "common/expected.h"

namespace rimodo::can {

struct ChannelOptions {
  std::string iface = "can0";
  size_t send_queue_capacity = 256;     // frames pending per interface
  int receive_buffer_bytes = 1 << 20;   // SO_RCVBUF, sized for bursts
  bool enable_fd = true;                // CAN_RAW_FD_FRAMES
  // Kernel filter (CAN_RAW_FILTER): the (id, extended) pairs to receive; empty = every frame.
  // Error frames are always received (CAN_RAW_ERR_FILTER).
  std::vector<std::pair<uint32_t, bool>> accept_ids;
  // Stamp frames with the controller's clock when the driver gives one (SO_TIMESTAMPING raw
  // hardware stamp). Off by default: that clock is the controller's, not CLOCK_REALTIME, and the
  // daemon's output schedule runs on CLOCK_REALTIME. The software stamp is used otherwise.
  bool hardware_timestamps = false;
  // How often the link's state is polled (SIOCGIFFLAGS / SIOCGIFINDEX), and the back-off between
  // attempts to reopen an interface that went away.
  int link_check_ms = 200;
  int reopen_backoff_min_ms = 100;
  int reopen_backoff_max_ms = 5000;

  Status Check() const;
};

enum class LinkState { kUp = 0, kDown = 1, kGone = 2 };  // kGone: no such interface, reopening
const char* ToString(LinkState state);

struct ChannelCounters {
  uint64_t rx_frames = 0;
  uint64_t rx_error_frames = 0;       // error frames among rx_frames (CAN_ERR_FLAG)
  uint64_t rx_kernel_dropped = 0;     // from SO_RXQ_OVFL: frames the kernel dropped for a full buffer
  uint64_t rx_errors = 0;             // recvmsg failures other than the link's state
  uint64_t rx_bad_frames = 0;         // truncated or unknown-size reads
  uint64_t rx_hw_timestamps = 0;      // frames stamped by the controller (hardware_timestamps)
  uint64_t rx_no_timestamp = 0;       // frames without a kernel stamp (stamped on reading instead)
  uint64_t tx_frames = 0;
  uint64_t tx_replaced = 0;           // queue full: an older pending frame of the same id was superseded
  uint64_t tx_dropped_queue_full = 0; // queue full and no older frame of that id to replace
  uint64_t tx_dropped_link = 0;       // sent or pending while the link was down or gone
  uint64_t tx_errors = 0;             // write failures other than "try again" and the link's state
  uint64_t tx_retries = 0;            // ENOBUFS / EAGAIN waits
  uint64_t tx_calls = 0;              // sendmmsg calls (tx_frames / tx_calls: the frames per call)
  uint64_t rx_calls = 0;              // recvmmsg calls that returned frames
  uint64_t rx_empty_calls = 0;        // recvmmsg calls that found nothing (EAGAIN: an edge with no frame left)
  uint64_t link_down = 0;             // times the link went down (or away)
  uint64_t reopen_attempts = 0;
  uint64_t reopens = 0;               // the interface came back and was opened again
  uint64_t tx_dropped() const { return tx_dropped_queue_full + tx_dropped_link + tx_errors; }
};

class SocketCanChannel {
 public:
  using Handler = std::function<void(const TimedFrame&)>;
  // Called on every change of the link's state, with the reason.
  using LinkHandler = std::function<void(const std::string& iface, LinkState state, const std::string& why)>;
  // Called after the frames of one receive call (recvmmsg, up to 32) were handed to Handler: where
  // the outputs they made due are released together (DaemonShell).
  using BatchHandler = std::function<void()>;

  // Opens and binds a raw CAN socket on options.iface. Fails with the reason (no such interface,
  // no CAN support in the kernel, ...): at start-up a missing interface is a configuration error.
  static Expected<std::unique_ptr<SocketCanChannel>> Open(boost::asio::io_context& io, const ChannelOptions& options,
                                                          Handler on_frame, LinkHandler on_link = nullptr);
  ~SocketCanChannel();
  SocketCanChannel(const SocketCanChannel&) = delete;
  SocketCanChannel& operator=(const SocketCanChannel&) = delete;

  // Starts the asynchronous receive loop and the link monitor; handlers run on the io_context's
  // thread. A channel that is not started still sends and still watches its link.
  void Start();
  // Queues a frame for sending; never blocks. Dropped (and counted) while the link is not up.
  // Not held, it goes out now; held (Hold), with the others at Release.
  void Send(const Frame& frame);
  // Hold() ... Release(): the frames sent in between go out together at Release, in one sendmmsg
  // (per 32 frames) instead of a write each: the outputs due after a batch of received frames.
  // The queue's rules are the same (bounded, the newest of an id replaces its oldest pending one
  // when full, ENOBUFS waits and retries). Holding twice is holding; Release without Hold sends
  // what is pending.
  void Hold() { held_ = true; }
  void Release();
  void Close();

  // Set before Start(); none by default.
  void set_batch_handler(BatchHandler on_batch) { on_batch_ = std::move(on_batch); }

  const ChannelCounters& counters() const { return counters_; }
  const std::string& iface() const { return options_.iface; }
  size_t pending() const { return queue_.size(); }
  LinkState link() const { return link_; }

 private:
  SocketCanChannel(boost::asio::io_context& io, ChannelOptions options, Handler on_frame, LinkHandler on_link, int fd,
                   int ifindex);
  void ArmReceive();
  // The receive: one recvmmsg into rx_ (in the reactor), then its frames to the handlers.
  ReactorSocket::Read ReadBatch();
  void HandleBatch();
  // One received frame to the handler; false if the handler closed or reopened the channel.
  bool Deliver(const struct canfd_frame& raw, unsigned n, struct msghdr& msg);
  void TrySend();
  void WaitAndRetrySend(bool use_timer);
  void ArmLinkCheck(int delay_ms);
  void CheckLink();
  void SetLink(LinkState state, const std::string& why);
  void CloseSocket();
  void FlushQueue();

  ChannelOptions options_;
  Handler on_frame_;
  LinkHandler on_link_;
  BatchHandler on_batch_;
  TimedFrame received_;  // the frame handed to on_frame_ (iface set once: no copy per frame)
  struct ReceiveBatch;
  std::unique_ptr<ReceiveBatch> rx_;  // what ReadBatch read, until HandleBatch hands it on
  ReactorSocket socket_;
  boost::asio::steady_timer retry_timer_;
  boost::asio::steady_timer link_timer_;
  SendQueue queue_;
  int ifindex_ = 0;
  uint64_t generation_ = 0;  // bumped on every reopen: handlers of the old socket do nothing
  bool receiving_ = false;
  bool send_waiting_ = false;
  bool held_ = false;
  bool closed_ = false;
  LinkState link_ = LinkState::kUp;
  int backoff_ms_ = 0;
  uint32_t last_overflow_count_ = 0;
  ChannelCounters counters_;
};

}  // namespace rimodo::can
