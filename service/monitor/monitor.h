// rimodo monitor: a live terminal view of a CAN bus or a candump -L log (ncurses), like cantools'
// monitor: a row per message with its rate, count, age, E2E and SecOC state and last values, and
// rimodo's own health in the header. The logic is MonitorModel (monitor_model.h); this is the
// terminal, the input and the keys.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace rimodo::service {

struct MonitorOptions {
  std::string iface;                         // a SocketCAN interface (live), or
  std::filesystem::path log;                 // a candump -L log, played at its own pace
  double speed = 1.0;                        // the log's playback speed factor
  std::vector<std::filesystem::path> dbcs;   // --dbc, looked up first, in order
  std::filesystem::path config;              // its DBCs (after --dbc) and its [security] key
  // The SecOC key: "" the config's (none without a config), "none", "demo" (the simulator's), or
  // a file of 32 hex digits.
  std::string key;
  double rate_window_s = 2.0;
  // >= 0: no terminal; the screen as plain text on stdout after this many seconds of input (log
  // time, read as fast as it can be; live: seconds of listening), or at the end of the log.
  double snapshot_after_s = -1.0;
  bool once = false;                         // the snapshot at the end of the log
  int width = 160;                           // the snapshot's width (its height is every row)
  bool print_last_screen = false;            // after quitting, print the last screen as plain text
};

// The process exit code (common/exit_code.h): 0 after `q` or a snapshot; 2 for a bad command line
// (no input, or both, or no terminal for the live view); 1 for an interface that cannot be opened;
// 3 for a bad config or DBC; 4 for a DBC given with --dbc that does not load; 130 on SIGINT/SIGTERM.
int RunMonitor(const MonitorOptions& options);

}  // namespace rimodo::service
