#include "service/daemon/daemon_shell.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "service/daemon/daemon_commands.h"
#include "service/daemon/logging.h"

namespace rimodo::service {
namespace {

using std::chrono::milliseconds;
using std::chrono::steady_clock;

DaemonShellOptions NoInterfaces() {
  DaemonShellOptions o;
  o.stats_period = milliseconds(0);
  return o;
}

TEST(DaemonShell, TicksAtAFixedRateUntilSigintStopsItCleanly) {
  DaemonShell shell(NoInterfaces());
  ASSERT_TRUE(shell.Open().ok());
  EXPECT_TRUE(shell.channels().empty());
  std::vector<steady_clock::time_point> ticks;
  int stops = 0;
  size_t ticks_at_stop = 0;
  DaemonShellHooks hooks;
  hooks.tick_period = milliseconds(2);
  hooks.tick_cadence = DaemonShellHooks::Cadence::kFixedRate;
  hooks.on_tick = [&] {
    ticks.push_back(steady_clock::now());
    if (ticks.size() == 5) std::raise(SIGINT);  // caught by the shell's signal set, not the default handler
  };
  hooks.on_stop = [&] {
    ++stops;
    ticks_at_stop = ticks.size();
  };
  const Status s = shell.Run(std::move(hooks));
  EXPECT_TRUE(s.ok()) << s.message();
  // The signal is handled on the loop: on a loaded machine a tick that was already due may come
  // between raise() and the handler (seen in CI), but none comes after the stop.
  EXPECT_GE(ticks_at_stop, 5u);
  EXPECT_LE(ticks_at_stop, 7u);
  EXPECT_EQ(ticks.size(), ticks_at_stop);
  EXPECT_EQ(stops, 1);
  for (size_t k = 0; k < ticks.size(); ++k) {
    EXPECT_GE(ticks[k], shell.started() + milliseconds(2) * static_cast<int>(k + 1));  // start + k period
  }
}

TEST(DaemonShell, LivesThroughSighupSigusr1AndSigpipeAndStopsOnSigterm) {
  // They killed the daemon silently, and systemd counted SIGHUP's and SIGPIPE's end as clean.
  DaemonShell shell(NoInterfaces());
  ASSERT_TRUE(shell.Open().ok());
  int ticks = 0, stats = 0;
  DaemonShellHooks hooks;
  hooks.tick_period = milliseconds(2);
  hooks.on_stats = [&] { ++stats; };
  hooks.on_tick = [&] {
    ++ticks;
    if (ticks == 3) std::raise(SIGHUP);
    if (ticks == 6) std::raise(SIGPIPE);
    if (ticks == 9) std::raise(SIGUSR1);
    if (ticks == 12) std::raise(SIGTERM);
  };
  const Status s = shell.Run(std::move(hooks));
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_GE(ticks, 12);
  EXPECT_EQ(shell.ignored_signals(), 3u);
  EXPECT_EQ(stats, 1) << "SIGUSR1 logs the counters";
}

TEST(DaemonShell, ReturnsTheFailureAHookStoppedItWith) {
  DaemonShell shell(NoInterfaces());
  ASSERT_TRUE(shell.Open().ok());
  int ticks = 0, stops = 0;
  DaemonShellHooks hooks;
  hooks.tick_period = milliseconds(1);
  hooks.tick_cadence = DaemonShellHooks::Cadence::kAfterDelay;
  hooks.on_tick = [&] {
    if (++ticks == 3) {
      shell.Stop(MakeError("the car fell off the bus"));
      shell.Stop(MakeError("a second stop"));  // only the first counts
    }
  };
  hooks.on_stop = [&] { ++stops; };
  const Status s = shell.Run(std::move(hooks));
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "the car fell off the bus");
  EXPECT_EQ(ticks, 3);
  EXPECT_EQ(stops, 1);
}

TEST(DaemonShell, LogsItsCountersOnTheStatsPeriod) {
  DaemonShellOptions o = NoInterfaces();
  o.stats_period = milliseconds(3);
  DaemonShell shell(std::move(o));
  ASSERT_TRUE(shell.Open().ok());
  int stats = 0;
  DaemonShellHooks hooks;
  hooks.on_stats = [&] {
    if (++stats == 2) shell.Stop();
  };
  EXPECT_TRUE(shell.Run(std::move(hooks)).ok());
  EXPECT_EQ(stats, 2);
}

TEST(DaemonShell, FailsToOpenAnInterfaceItCannotHaveAndNamesTheReason) {
  DaemonShellOptions o = NoInterfaces();
  o.receive_on = {"an-interface-name-too-long"};
  o.output_interface = "an-interface-name-too-long";
  DaemonShell shell(std::move(o));
  const Status s = shell.Open();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("can.interfaces"), std::string::npos) << s.message();
}

// systemd's side of sd_notify(3): a datagram socket at NOTIFY_SOCKET, each message stamped as it
// arrives. WATCHDOG_USEC and WATCHDOG_PID are set as systemd sets them for the unit's main process.
class NotifySocket {
 public:
  explicit NotifySocket(std::chrono::microseconds watchdog) {
    path_ = std::filesystem::temp_directory_path() /
            ("rimodo-notify-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    std::filesystem::remove(path_);
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path_.c_str());
    bound_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
    timeval tv{0, 20000};  // recv wakes up every 20 ms to see whether to stop
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    ::setenv("NOTIFY_SOCKET", path_.c_str(), 1);
    if (watchdog.count() > 0) {
      ::setenv("WATCHDOG_USEC", std::to_string(watchdog.count()).c_str(), 1);
      ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
    }
    reader_ = std::thread([this] {
      char buf[4096];
      while (!stop_) {
        const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
        if (n <= 0) continue;
        std::lock_guard<std::mutex> lock(mu_);
        messages_.emplace_back(steady_clock::now(), std::string(buf, static_cast<size_t>(n)));
      }
    });
  }
  ~NotifySocket() {
    stop_ = true;
    reader_.join();
    ::close(fd_);
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::unsetenv("WATCHDOG_PID");
    std::filesystem::remove(path_);
  }
  bool bound() const { return bound_; }
  // The messages so far, after the reader had `settle` to take the last ones.
  std::vector<std::pair<steady_clock::time_point, std::string>> Messages(milliseconds settle = milliseconds(100)) {
    std::this_thread::sleep_for(settle);
    std::lock_guard<std::mutex> lock(mu_);
    return messages_;
  }

 private:
  static inline int counter_ = 0;
  std::filesystem::path path_;
  int fd_ = -1;
  bool bound_ = false;
  std::atomic<bool> stop_{false};
  std::thread reader_;
  std::mutex mu_;
  std::vector<std::pair<steady_clock::time_point, std::string>> messages_;
};

TEST(DaemonShell, TellsSystemdItIsReadyOnceThenPingsTheWatchdogFromItsLoopAtHalfItsTimeout) {
  NotifySocket systemd(std::chrono::milliseconds(100));
  ASSERT_TRUE(systemd.bound());
  DaemonShell shell(NoInterfaces());
  ASSERT_TRUE(shell.notifier().enabled());
  EXPECT_EQ(shell.notifier().watchdog_period(), milliseconds(50));
  ASSERT_TRUE(shell.Open().ok());
  steady_clock::time_point ready_at;
  int ticks = 0;
  DaemonShellHooks hooks;
  hooks.tick_period = milliseconds(10);
  hooks.on_tick = [&] {
    ++ticks;
    if (ticks == 20) {  // the daemon's first good input
      ready_at = steady_clock::now();
      shell.NotifyReady("running: first input used");
    }
    if (ticks == 25) shell.NotifyReady("a second call only updates the status");
    if (ticks == 60) shell.Stop();
  };
  const auto start = steady_clock::now();
  ASSERT_TRUE(shell.Run(std::move(hooks)).ok());
  const auto end = steady_clock::now();
  const auto messages = systemd.Messages();

  int ready = 0, stopping = 0;
  std::vector<steady_clock::time_point> pings;
  for (const auto& [at, text] : messages) {
    if (text.rfind("READY=1\nSTATUS=running: first input used", 0) == 0) {
      ++ready;
      EXPECT_GE(at, ready_at);
    }
    EXPECT_EQ(text.find("READY=1", 1), std::string::npos) << text;
    if (text == "WATCHDOG=1") pings.push_back(at);
    if (text.rfind("STOPPING=1", 0) == 0) ++stopping;
  }
  EXPECT_EQ(ready, 1);
  EXPECT_EQ(stopping, 1);
  EXPECT_EQ(messages.back().second, "STOPPING=1\nSTATUS=stopping");
  ASSERT_GE(pings.size(), 2u);
  // A ping at the start and one every 50 ms: never a gap of the whole 100 ms timeout.
  const double seconds = std::chrono::duration<double>(end - start).count();
  EXPECT_GE(pings.size(), static_cast<size_t>(seconds / 0.05 * 0.6)) << seconds << " s";
  EXPECT_LE(pings.size(), static_cast<size_t>(seconds / 0.05) + 2) << seconds << " s";
  EXPECT_LT(pings.front() - start, milliseconds(100));
  for (size_t k = 1; k < pings.size(); ++k) EXPECT_LT(pings[k] - pings[k - 1], milliseconds(100)) << k;
}

TEST(DaemonShell, SaysNoReadyWhileItsInputsNeverCome) {
  NotifySocket systemd(std::chrono::milliseconds(40));
  ASSERT_TRUE(systemd.bound());
  DaemonShell shell(NoInterfaces());
  ASSERT_TRUE(shell.Open().ok());
  int ticks = 0;
  DaemonShellHooks hooks;
  hooks.tick_period = milliseconds(5);
  hooks.on_tick = [&] {
    if (++ticks == 30) shell.Stop();
  };
  ASSERT_TRUE(shell.Run(std::move(hooks)).ok());
  int pings = 0;
  for (const auto& [at, text] : systemd.Messages()) {
    EXPECT_EQ(text.find("READY=1"), std::string::npos) << text;
    pings += text == "WATCHDOG=1";
  }
  EXPECT_GE(pings, 1) << "the loop runs: the watchdog is fed, ready or not";
  EXPECT_FALSE(shell.notifier().ready());
}

TEST(DaemonShell, WithoutNotifySocketSendsNothingAndHasNoWatchdog) {
  ::unsetenv("NOTIFY_SOCKET");
  ::setenv("WATCHDOG_USEC", "100000", 1);
  DaemonShell shell(NoInterfaces());
  EXPECT_FALSE(shell.notifier().enabled());
  EXPECT_EQ(shell.notifier().watchdog_period().count(), 0);
  shell.NotifyReady("nobody listens");
  EXPECT_EQ(shell.notifier().sent(), 0u);
  ::unsetenv("WATCHDOG_USEC");
}

TEST(Logging, TakesStderrForTheJournalOnlyWhenJournalStreamNamesItsDeviceAndInode) {
  ::unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(StderrIsTheJournal());
  struct stat st {};
  ASSERT_EQ(fstat(STDERR_FILENO, &st), 0);
  const std::string mine = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  ::setenv("JOURNAL_STREAM", mine.c_str(), 1);
  EXPECT_TRUE(StderrIsTheJournal());
  ::setenv("JOURNAL_STREAM", (std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino + 1)).c_str(), 1);
  EXPECT_FALSE(StderrIsTheJournal()) << "a child whose stderr was redirected keeps the variable";
  ::setenv("JOURNAL_STREAM", "garbage", 1);
  EXPECT_FALSE(StderrIsTheJournal());
  ::unsetenv("JOURNAL_STREAM");
}

// Before the shell, a failed channel open returned with the solver thread still running
// (std::terminate: "terminate called without an active exception").
TEST(RunDaemon, JoinsItsSolverThreadWhenAnInterfaceCannotBeOpened) {
  const auto dir = std::filesystem::temp_directory_path() / ("rimodo-daemon-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto config = dir / "rimodo.toml";
  std::ofstream(config) << "[can]\ninterfaces = [\"rmdnosuch0\"]\noutput_interface = \"rmdnosuch0\"\n"
                           "[localization]\nsolver_thread = true\n";
  EXPECT_EQ(RunDaemon(config), 1);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rimodo::service
