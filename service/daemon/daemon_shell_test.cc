#include "service/daemon/daemon_shell.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "service/daemon/daemon_commands.h"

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
