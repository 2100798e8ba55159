// vcan tests of rimodo's SocketCAN channel, against can-utils. Run through tests/vcan/vcan-run,
// which provides vcan0 and vcan1 (natively or inside user-mode Linux).
#include <utility>  // before Boost 1.74's Asio in C++20

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "can/candump_log.h"
#include "can/socketcan_channel.h"

namespace rimodo::can {
namespace {

using namespace std::chrono_literals;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

ChannelOptions On(const char* iface) {
  ChannelOptions o;
  o.iface = iface;
  return o;
}

// Runs the io_context until `done` or the deadline.
template <typename Pred>
void RunUntil(boost::asio::io_context& io, Pred done, std::chrono::milliseconds deadline) {
  const auto end = std::chrono::steady_clock::now() + deadline;
  while (!done() && std::chrono::steady_clock::now() < end) {
    io.run_for(10ms);
    io.restart();
  }
}

TEST(SocketCanChannelOnVcan, AFrameItSendsIsSeenByCandump) {
  char tmpl[] = "/tmp/rimodo_vcan_candump_XXXXXX";
  const int fd = mkstemp(tmpl);
  ASSERT_GE(fd, 0);
  close(fd);
  const std::string out = tmpl;
  // candump exits after 2 frames (-n 2) or 5 s (-T 5000).
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    FILE* f = std::freopen(out.c_str(), "w", stdout);
    (void)f;
    execlp("candump", "candump", "-L", "-n", "2", "-T", "5000", "vcan0", static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(300ms);  // let candump bind
  boost::asio::io_context io;
  auto ch = SocketCanChannel::Open(io, On("vcan0"), nullptr);
  ASSERT_TRUE(ch) << ch.error();
  Frame classic, fd_frame;
  const uint8_t data[] = {0xDE, 0xAD, 0xBE, 0xEF};
  ASSERT_TRUE(MakeFrame(0x123, false, false, data, &classic));
  uint8_t fd_data[12] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  ASSERT_TRUE(MakeFrame(0x301, false, true, fd_data, &fd_frame));
  fd_frame.fd_flags = Frame::kFdBrs;
  (*ch)->Send(classic);
  (*ch)->Send(fd_frame);
  RunUntil(io, [&] { return (*ch)->counters().tx_frames == 2; }, 2000ms);
  EXPECT_EQ((*ch)->counters().tx_frames, 2u);
  int status = 0;
  waitpid(pid, &status, 0);
  const std::string dump = ReadFile(out);
  std::remove(out.c_str());
  EXPECT_NE(dump.find("vcan0 123#DEADBEEF"), std::string::npos) << dump;
  // Flags: 1 = BRS; kernels since 5.14 also report FDF (4), so candump shows 5 there.
  const bool fd_seen = dump.find("vcan0 301##1000102030405060708090A0B") != std::string::npos ||
                       dump.find("vcan0 301##5000102030405060708090A0B") != std::string::npos;
  EXPECT_TRUE(fd_seen) << dump;
}

TEST(SocketCanChannelOnVcan, AFrameFromCansendArrivesWithAKernelTimestamp) {
  boost::asio::io_context io;
  std::vector<TimedFrame> got;
  auto ch = SocketCanChannel::Open(io, On("vcan0"),
                                   [&](const TimedFrame& f) { got.push_back(f); });
  ASSERT_TRUE(ch) << ch.error();
  (*ch)->Start();
  const int64_t before = NowNs();
  ASSERT_EQ(std::system("cansend vcan0 1F334455#1122334455667788"), 0);
  ASSERT_EQ(std::system("cansend vcan0 124##3AABBCCDDEEFF001122334455"), 0);
  RunUntil(io, [&] { return got.size() >= 2; }, 2000ms);
  const int64_t after = NowNs();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(FormatCandumpLine(got[0]).substr(20), "vcan0 1F334455#1122334455667788");
  const Frame& fd = got[1].frame;
  EXPECT_TRUE(fd.fd && fd.brs() && fd.esi());
  EXPECT_EQ(fd.id, 0x124u);
  ASSERT_EQ(fd.len, 12);
  EXPECT_EQ(fd.data[0], 0xAA);
  EXPECT_EQ(fd.data[11], 0x55);
  for (const auto& f : got) {
    // The stamp is the kernel's (CLOCK_REALTIME at receive), so it lies between the two readings.
    EXPECT_GE(f.t_ns, before);
    EXPECT_LE(f.t_ns, after);
  }
  EXPECT_LT(got[0].t_ns, got[1].t_ns);
  EXPECT_EQ((*ch)->counters().rx_frames, 2u);
}

TEST(SocketCanChannelOnVcan, TheKernelFilterLetsOnlyTheAskedIdsThrough) {
  boost::asio::io_context io;
  std::vector<TimedFrame> got;
  ChannelOptions options = On("vcan1");
  options.accept_ids = {{0x110, false}, {0x1ABCDE, true}};
  auto ch = SocketCanChannel::Open(io, options, [&](const TimedFrame& f) { got.push_back(f); });
  ASSERT_TRUE(ch) << ch.error();
  (*ch)->Start();
  for (const char* frame : {"111#00", "110#01", "00000110#02", "001ABCDE#03", "110#R"}) {
    ASSERT_EQ(std::system((std::string("cansend vcan1 ") + frame).c_str()), 0) << frame;
  }
  RunUntil(io, [&] { return got.size() >= 2; }, 1000ms);
  io.run_for(100ms);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].frame.id, 0x110u);
  EXPECT_FALSE(got[0].frame.extended);
  EXPECT_EQ(got[1].frame.id, 0x1ABCDEu);
  EXPECT_TRUE(got[1].frame.extended);
}

// Runs a shell command; false if it failed (e.g. no CAP_NET_ADMIN on a native host).
bool Sh(const std::string& command) { return std::system(command.c_str()) == 0; }

TEST(SocketCanChannelOnVcan, TheLinkGoingDownAndUpIsReportedAndTrafficResumes) {
  boost::asio::io_context io;
  std::vector<TimedFrame> got;
  std::vector<LinkState> changes;
  ChannelOptions options = On("vcan1");
  options.link_check_ms = 20;
  auto ch = SocketCanChannel::Open(io, options, [&](const TimedFrame& f) { got.push_back(f); },
                                   [&](const std::string&, LinkState s, const std::string&) { changes.push_back(s); });
  ASSERT_TRUE(ch) << ch.error();
  (*ch)->Start();
  ASSERT_TRUE(Sh("cansend vcan1 101#01"));
  RunUntil(io, [&] { return got.size() >= 1; }, 1000ms);
  ASSERT_EQ(got.size(), 1u);
  if (!Sh("ip link set vcan1 down")) GTEST_SKIP() << "cannot set vcan1 down here (needs CAP_NET_ADMIN)";
  RunUntil(io, [&] { return (*ch)->link() == LinkState::kDown; }, 1000ms);
  EXPECT_EQ((*ch)->link(), LinkState::kDown);
  Frame f;
  const uint8_t one[] = {1};
  ASSERT_TRUE(MakeFrame(0x102, false, false, one, &f));
  (*ch)->Send(f);  // dropped and counted: stale by the time the link is back
  EXPECT_EQ((*ch)->counters().tx_dropped_link, 1u);
  ASSERT_TRUE(Sh("ip link set vcan1 up"));
  RunUntil(io, [&] { return (*ch)->link() == LinkState::kUp; }, 1000ms);
  ASSERT_EQ((*ch)->link(), LinkState::kUp);
  ASSERT_TRUE(Sh("cansend vcan1 101#02"));
  RunUntil(io, [&] { return got.size() >= 2; }, 1000ms);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[1].frame.data[0], 2);
  (*ch)->Send(f);
  RunUntil(io, [&] { return (*ch)->counters().tx_frames >= 1; }, 1000ms);
  EXPECT_EQ((*ch)->counters().tx_frames, 1u);
  EXPECT_EQ((*ch)->counters().link_down, 1u);
  EXPECT_EQ(changes, (std::vector<LinkState>{LinkState::kDown, LinkState::kUp}));
}

TEST(SocketCanChannelOnVcan, AnInterfaceDeletedAndCreatedAgainIsReopenedWithBackOff) {
  Sh("ip link del dev vcan7 2>/dev/null");
  if (!Sh("ip link add dev vcan7 type vcan && ip link set vcan7 up")) {
    GTEST_SKIP() << "cannot create vcan7 here (needs CAP_NET_ADMIN)";
  }
  boost::asio::io_context io;
  std::vector<TimedFrame> got;
  ChannelOptions options = On("vcan7");
  options.link_check_ms = 20;
  options.reopen_backoff_min_ms = 10;
  options.reopen_backoff_max_ms = 80;
  auto ch = SocketCanChannel::Open(io, options, [&](const TimedFrame& f) { got.push_back(f); });
  ASSERT_TRUE(ch) << ch.error();
  (*ch)->Start();
  ASSERT_TRUE(Sh("ip link del dev vcan7"));
  RunUntil(io, [&] { return (*ch)->link() == LinkState::kGone; }, 1000ms);
  ASSERT_EQ((*ch)->link(), LinkState::kGone);
  RunUntil(io, [&] { return (*ch)->counters().reopen_attempts >= 3; }, 2000ms);  // tries, and fails, meanwhile
  EXPECT_GE((*ch)->counters().reopen_attempts, 3u);
  EXPECT_EQ((*ch)->counters().reopens, 0u);
  ASSERT_TRUE(Sh("ip link add dev vcan7 type vcan && ip link set vcan7 up"));
  RunUntil(io, [&] { return (*ch)->link() == LinkState::kUp; }, 2000ms);
  ASSERT_EQ((*ch)->link(), LinkState::kUp);
  EXPECT_EQ((*ch)->counters().reopens, 1u);
  ASSERT_TRUE(Sh("cansend vcan7 7AB#CAFE"));
  RunUntil(io, [&] { return !got.empty(); }, 1000ms);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].frame.id, 0x7ABu);
  Sh("ip link del dev vcan7");
}

TEST(SocketCanChannelOnVcan, ErrorFramesArriveAsErrorFrames) {
  boost::asio::io_context io;
  std::vector<TimedFrame> got;
  ChannelOptions options = On("vcan1");
  options.accept_ids = {{0x110, false}};  // the data filter does not hide error frames
  auto ch = SocketCanChannel::Open(io, options, [&](const TimedFrame& f) { got.push_back(f); });
  ASSERT_TRUE(ch) << ch.error();
  (*ch)->Start();
  // What a controller's driver sends on bus-off (CAN_ERR_FLAG | CAN_ERR_BUSOFF), injected by cansend.
  ASSERT_TRUE(Sh("cansend vcan1 20000040#0000000000000000"));
  RunUntil(io, [&] { return !got.empty(); }, 1000ms);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].frame.error);
  EXPECT_EQ(got[0].frame.id, 0x40u);
  EXPECT_EQ((*ch)->counters().rx_error_frames, 1u);
}

TEST(SocketCanChannelOnVcan, OwnFramesAreNotReceivedBackButOthersSeeThem) {
  boost::asio::io_context io;
  std::vector<TimedFrame> mine, theirs;
  auto a = SocketCanChannel::Open(io, On("vcan0"), [&](const TimedFrame& f) { mine.push_back(f); });
  auto b = SocketCanChannel::Open(io, On("vcan0"), [&](const TimedFrame& f) { theirs.push_back(f); });
  ASSERT_TRUE(a && b);
  (*a)->Start();
  (*b)->Start();
  Frame f;
  const uint8_t two[] = {2};
  ASSERT_TRUE(MakeFrame(0x222, false, false, two, &f));
  (*a)->Send(f);
  RunUntil(io, [&] { return !theirs.empty(); }, 1000ms);
  io.run_for(50ms);
  EXPECT_EQ(theirs.size(), 1u);
  EXPECT_TRUE(mine.empty());
}

TEST(SocketCanChannelOnVcan, OpeningAMissingInterfaceSaysSo) {
  boost::asio::io_context io;
  auto ch = SocketCanChannel::Open(io, On("vcan9"), nullptr);
  ASSERT_FALSE(ch);
  EXPECT_NE(ch.error().find("vcan9"), std::string::npos) << ch.error();
}

}  // namespace
}  // namespace rimodo::can
