// The daemons' side of systemd's service protocol (sd_notify(3), libsystemd): READY=1 once the
// first good input came (Type=notify), WATCHDOG=1 from the event loop at half WatchdogSec,
// STATUS= lines, STOPPING=1. Outside systemd (no NOTIFY_SOCKET) every call is a no-op.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace rimodo::service {

class SystemdNotifier {
 public:
  // Reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID from the environment (as systemd sets them).
  SystemdNotifier();

  // True if there is a manager to notify.
  bool enabled() const { return enabled_; }
  // Half the watchdog's timeout (systemd's advice), or zero if the watchdog is off for this process.
  std::chrono::microseconds watchdog_period() const { return watchdog_period_; }

  // READY=1 with a STATUS= line, once: later calls only update the status.
  void Ready(std::string_view status);
  void Watchdog();
  void Status(std::string_view status);
  void Stopping(std::string_view status);

  bool ready() const { return ready_; }
  uint64_t sent() const { return sent_; }
  uint64_t failed() const { return failed_; }  // sd_notify errors (the socket went away): counted, not fatal

 private:
  void Send(const std::string& state);

  bool enabled_ = false;
  bool ready_ = false;
  std::chrono::microseconds watchdog_period_{0};
  uint64_t sent_ = 0;
  uint64_t failed_ = 0;
};

}  // namespace rimodo::service
