#include "service/daemon/systemd_notifier.h"

#include <systemd/sd-daemon.h>

#include <cstdlib>

namespace rimodo::service {

namespace {

// STATUS= is one line: a newline would end it and start a bogus assignment.
std::string OneLine(std::string_view text) {
  std::string line(text);
  for (char& c : line) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return line;
}

}  // namespace

SystemdNotifier::SystemdNotifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  enabled_ = socket != nullptr && socket[0] != '\0';
  uint64_t usec = 0;
  // > 0 only if WATCHDOG_USEC is set and WATCHDOG_PID is unset or this process.
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    watchdog_period_ = std::chrono::microseconds(static_cast<int64_t>(usec / 2));
  }
}

void SystemdNotifier::Send(const std::string& state) {
  if (!enabled_) return;
  if (sd_notify(0, state.c_str()) > 0) {
    ++sent_;
  } else {
    ++failed_;
  }
}

void SystemdNotifier::Ready(std::string_view status) {
  if (ready_) {
    Status(status);
    return;
  }
  ready_ = true;
  Send("READY=1\nSTATUS=" + OneLine(status));
}

void SystemdNotifier::Watchdog() { Send("WATCHDOG=1"); }

void SystemdNotifier::Status(std::string_view status) { Send("STATUS=" + OneLine(status)); }

void SystemdNotifier::Stopping(std::string_view status) { Send("STOPPING=1\nSTATUS=" + OneLine(status)); }

}  // namespace rimodo::service
