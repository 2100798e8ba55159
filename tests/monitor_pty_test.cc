// rimodo monitor in a pseudo-terminal (forkpty, 40 x 160) against a log from rimodo sim: the screen
// shows the log's messages at their rates with E2E and SecOC ok, the keys filter, pause and quit;
// a log with corrupted CRCs shows their count; a bad line is counted, a missing interface is a clear
// error. The binary and the work folder come from CMake (RIMODO_BINARY, RIMODO_WORK).
#include <gtest/gtest.h>

#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kRimodo = RIMODO_BINARY;
const fs::path kWork = RIMODO_WORK;

int Shell(const std::string& command) { return std::system(command.c_str()); }

// The command's stdout and stderr, and its exit code.
std::pair<std::string, int> Capture(const std::string& command) {
  std::string out;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return {"", -1};
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof(buf), p)) > 0;) out.append(buf, n);
  const int status = ::pclose(p);
  return {out, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
}

class Pty {
 public:
  explicit Pty(const std::vector<std::string>& args, unsigned short rows = 40, unsigned short cols = 160) {
    struct winsize ws {};
    ws.ws_row = rows;
    ws.ws_col = cols;
    pid_ = ::forkpty(&fd_, nullptr, nullptr, &ws);
    if (pid_ == 0) {
      ::setenv("TERM", "xterm", 1);
      ::unsetenv("LINES");
      ::unsetenv("COLUMNS");
      std::vector<char*> argv;
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~Pty() {
    if (pid_ > 0 && !status_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) ::close(fd_);
  }
  bool started() const { return pid_ > 0; }

  // Reads what the program draws for `seconds` (or until it closes the terminal).
  void ReadFor(double seconds) {
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (Clock::now() < end && ReadSome(end)) {
    }
  }
  // Reads until `needle` has been drawn (true) or `seconds` passed (false).
  bool WaitFor(const std::string& needle, double seconds) {
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (out_.find(needle) == std::string::npos) {
      if (Clock::now() >= end || !ReadSome(end)) return out_.find(needle) != std::string::npos;
    }
    return true;
  }
  void Send(const std::string& keys) { ASSERT_EQ(::write(fd_, keys.data(), keys.size()), static_cast<ssize_t>(keys.size())); }
  // The exit code, reading its output meanwhile; nullopt if it has not exited within `seconds`.
  std::optional<int> WaitExit(double seconds) {
    const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (Clock::now() < end) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        ReadFor(0.2);  // what it wrote last
        status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return status_;
      }
      ReadSome(std::min(end, Clock::now() + std::chrono::milliseconds(20)));
    }
    return std::nullopt;
  }
  const std::string& output() const { return out_; }

 private:
  bool ReadSome(Clock::time_point end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
    struct pollfd p {fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(std::max<long long>(left, 0))) <= 0) return true;
    char buf[8192];
    const ssize_t n = ::read(fd_, buf, sizeof(buf));
    if (n <= 0) return false;  // EIO: the program closed the terminal
    out_.append(buf, static_cast<size_t>(n));
    return true;
  }
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string out_;
  std::optional<int> status_;
};

// The screen --print-last-screen prints after quitting: the text from the last title line on.
std::vector<std::string> LastScreen(const std::string& output) {
  const size_t at = output.rfind("rimodo monitor  log");
  std::vector<std::string> lines;
  if (at == std::string::npos) return lines;
  std::istringstream in(output.substr(at));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

std::optional<std::string> RowOf(const std::vector<std::string>& screen, const std::string& name) {
  for (const std::string& l : screen) {
    if (l.find(" " + name + " ") != std::string::npos && l.find("VALUES") == std::string::npos) return l;
  }
  return std::nullopt;
}

// A row's columns: ID NAME RATE COUNT AGE E2E(may be two words) ...
std::vector<std::string> Words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> w;
  for (std::string s; in >> s;) w.push_back(s);
  return w;
}

class MonitorPty : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(kWork);
    fs::create_directories(kWork);
    ASSERT_EQ(Shell(kRimodo + " sim --scenario husky-short -o " + (kWork / "sim").string() + " 2>/dev/null"), 0);
    ASSERT_EQ(Shell(kRimodo + " inject -f bad-crc:speedo@4:1 " + (kWork / "sim/input.log").string() + " -o " +
                  (kWork / "crc.log").string() + " 2>/dev/null"),
              0);
    // A log with a malformed frame line in its first second.
    std::ifstream in(kWork / "sim/input.log");
    std::ofstream out(kWork / "bad_line.log");
    std::string line;
    for (int i = 0; std::getline(in, line); ++i) {
      out << line << "\n";
      if (i == 100) out << "(1700000000.000000) can0 12G#00\n";
    }
  }
  static fs::path Log() { return kWork / "sim/input.log"; }
};

TEST_F(MonitorPty, ShowsTheLogsMessagesAtTheirRatesFiltersPausesAndQuitsOnQ) {
  Pty pty({kRimodo, "monitor", "--log", Log().string(), "--key", "demo", "--print-last-screen"});
  ASSERT_TRUE(pty.started());
  ASSERT_TRUE(pty.WaitFor("WHEEL_GYRO_L", 10.0)) << pty.output();
  const auto first_seen = Clock::now();
  EXPECT_TRUE(pty.WaitFor("GNSS_FIX", 3.0));
  pty.ReadFor(3.0);  // three seconds of the log at real speed: the rates settle
  pty.Send("/GYRO\n");
  EXPECT_TRUE(pty.WaitFor("filter: GYRO", 2.0));
  pty.Send("p");
  const auto paused_at = Clock::now();
  EXPECT_TRUE(pty.WaitFor("[PAUSED]", 2.0));
  pty.ReadFor(1.5);  // the view stays as it was
  pty.Send("q");
  const auto quit_at = Clock::now();
  const std::optional<int> rc = pty.WaitExit(3.0);
  ASSERT_TRUE(rc.has_value()) << "no exit within 3 s of q";
  EXPECT_EQ(*rc, 0);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - quit_at).count(), 1.5);

  const std::vector<std::string> screen = LastScreen(pty.output());
  ASSERT_FALSE(screen.empty()) << pty.output();
  std::string text;
  for (const auto& l : screen) text += l + "\n";
  std::printf("the last screen:\n%s", text.c_str());
  EXPECT_NE(screen[0].find("[PAUSED]"), std::string::npos) << text;
  EXPECT_NE(screen[0].find("filter: GYRO"), std::string::npos) << text;
  EXPECT_NE(text.find("bad lines 0"), std::string::npos) << text;
  EXPECT_NE(text.find("SecOC key: yes"), std::string::npos) << text;
  const auto gyro = RowOf(screen, "WHEEL_GYRO_L");
  ASSERT_TRUE(gyro.has_value()) << text;
  const std::vector<std::string> w = Words(*gyro);
  ASSERT_GE(w.size(), 8u) << *gyro;
  const double rate_hz = std::atof(w[2].c_str());
  EXPECT_NEAR(rate_hz, 200.0, 15.0) << *gyro;  // the sim's wheel gyros: 200 Hz
  EXPECT_EQ(w[5], "ok") << *gyro;              // E2E
  EXPECT_EQ(w[6], "ok") << *gyro;              // health
  EXPECT_EQ(w[7], "ok") << *gyro;              // SecOC
  EXPECT_EQ(w[8], "0") << *gyro;               // no bad CRC
  EXPECT_NE(gyro->find("GYRO_X="), std::string::npos) << *gyro;  // the values, cut at 160 columns
  EXPECT_TRUE(RowOf(screen, "WHEEL_GYRO_R").has_value()) << text;
  EXPECT_FALSE(RowOf(screen, "GNSS_FIX").has_value()) << "the filter let GNSS_FIX through:\n" << text;
  // Paused about 3 s into the log and quit 1.5 s later: the frozen view's log time is the pause's,
  // and the log ran at real speed until then.
  const size_t t_at = screen[0].find("t=");
  ASSERT_NE(t_at, std::string::npos);
  const double t_s = std::atof(screen[0].c_str() + t_at + 2);
  const double paused_after_s = std::chrono::duration<double>(paused_at - first_seen).count();
  std::printf("paused %.2f s after the first screen; the frozen view says t=%.1f s\n", paused_after_s, t_s);
  EXPECT_GT(t_s, paused_after_s - 0.6) << screen[0];
  EXPECT_LT(t_s, paused_after_s + 0.6) << screen[0];
}

TEST_F(MonitorPty, ClearsTheFilterOnEscScrollsASmallTerminalAndClearsTheCounts) {
  // 12 lines: 5 of chrome (title, counts, rimodo, columns, status), room for 7 of the log's 11 messages.
  Pty pty({kRimodo, "monitor", "--log", Log().string(), "--speed", "4", "--print-last-screen"}, 12, 160);
  ASSERT_TRUE(pty.WaitFor("WHEEL_GYRO_L", 10.0)) << pty.output();
  pty.Send("fGNSS_FIX\x1b");  // typed, then Esc: no filter
  pty.ReadFor(1.0);
  pty.Send("c");               // the counts start again, 4 s or more into the log
  pty.ReadFor(0.3);
  pty.Send("\x1b[6~");         // PgDn
  pty.ReadFor(0.5);
  pty.Send("q");
  ASSERT_EQ(pty.WaitExit(3.0), std::optional<int>(0));
  const std::vector<std::string> screen = LastScreen(pty.output());
  std::string text;
  for (const auto& l : screen) text += l + "\n";
  std::printf("the last screen:\n%s", text.c_str());
  EXPECT_EQ(screen[0].find("filter:"), std::string::npos) << text;
  // (Only the last screen can be read: ncurses draws the changes, not whole lines.)
  EXPECT_NE(screen.back().find("rows 5-11 of 11"), std::string::npos) << text;
  EXPECT_FALSE(RowOf(screen, "WHEEL_GYRO_L").has_value()) << "scrolled past:\n" << text;
  const auto speedo = RowOf(screen, "VEHICLE_SPEED");
  ASSERT_TRUE(speedo.has_value()) << text;
  // Cleared 4 s or more into the log: the count (50 Hz) is of the frames since, not the log's.
  const double count = std::atof(Words(*speedo)[3].c_str());
  const double t_s = std::atof(screen[0].c_str() + screen[0].find("t=") + 2);
  EXPECT_LT(count, 50.0 * (t_s - 3.0)) << *speedo << "\n" << screen[0];
  EXPECT_GT(count, 0.0) << *speedo;
}

TEST_F(MonitorPty, ShowsTheBadCrcCountOfALogWithCorruptedFrames) {
  // One second of the speedometer's frames (50 Hz) corrupted at 4 s; played at ten times speed.
  Pty pty({kRimodo, "monitor", "--log", (kWork / "crc.log").string(), "--speed", "10", "--print-last-screen"});
  ASSERT_TRUE(pty.WaitFor("VEHICLE_SPEED", 10.0)) << pty.output();
  pty.ReadFor(1.5);  // 15 s of the log
  pty.Send("q");
  ASSERT_EQ(pty.WaitExit(3.0), std::optional<int>(0));
  const std::vector<std::string> screen = LastScreen(pty.output());
  const auto speedo = RowOf(screen, "VEHICLE_SPEED");
  ASSERT_TRUE(speedo.has_value()) << pty.output();
  const std::vector<std::string> w = Words(*speedo);
  ASSERT_GE(w.size(), 9u);
  EXPECT_EQ(w[8], "50") << *speedo;  // BADCRC
  EXPECT_EQ(w[6], "ok") << *speedo;  // healthy again after the fault
  const auto gyro = RowOf(screen, "WHEEL_GYRO_L");
  ASSERT_TRUE(gyro.has_value());
  EXPECT_EQ(Words(*gyro)[8], "0") << *gyro;
  EXPECT_EQ(Words(*gyro)[7], "nokey") << *gyro;  // no --key: authenticated, not checked
}

TEST_F(MonitorPty, PrintsTheScreenAsTextAtTheEndOfTheLogWithoutATerminal) {
  const auto [out, rc] = Capture(kRimodo + " monitor --once --log " + (kWork / "crc.log").string() + " --key demo");
  EXPECT_EQ(rc, 0) << out;
  const auto speedo = RowOf([&] {
    std::vector<std::string> lines;
    std::istringstream in(out);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return lines;
  }(), "VEHICLE_SPEED");
  ASSERT_TRUE(speedo.has_value()) << out;
  EXPECT_EQ(Words(*speedo)[8], "50") << *speedo;
  EXPECT_NE(out.find("end of log"), std::string::npos) << out;
  EXPECT_EQ(out.find("\x1b["), std::string::npos) << "escape sequences in the text";
}

TEST_F(MonitorPty, CountsABadLineAndGoesOn) {
  const auto [out, rc] = Capture(kRimodo + " monitor --log " + (kWork / "bad_line.log").string() +
                                 " --snapshot-after 5");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("bad lines 1"), std::string::npos) << out;
  EXPECT_NE(out.find("WHEEL_GYRO_L"), std::string::npos) << out;
  EXPECT_NE(out.find("t=5.0 s"), std::string::npos) << out;
}

TEST_F(MonitorPty, ExitsWithARuntimeErrorForAMissingInterface) {
  const auto [out, rc] = Capture(kRimodo + " monitor --iface rimodo-none0 --snapshot-after 0");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("cannot open CAN interface 'rimodo-none0'"), std::string::npos) << out;
}

TEST_F(MonitorPty, RefusesTheLiveViewWithoutATerminalAndAnInputMissingOrTwice) {
  EXPECT_EQ(Capture(kRimodo + " monitor --log " + Log().string() + " < /dev/null").second, 2);
  EXPECT_EQ(Capture(kRimodo + " monitor --once").second, 2);
  EXPECT_EQ(Capture(kRimodo + " monitor --once --iface can0 --log " + Log().string()).second, 2);
}

}  // namespace
