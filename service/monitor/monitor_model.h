// rimodo monitor's logic without a terminal: fed timestamped frames, it keeps per-message
// statistics (count, rate over a sliding window, age, the last decoded values) and judges every
// frame as the daemon would (can::Judge, then can::InputMonitor's COUNTER rules; SecOC through
// can::SecOcGate), and renders the screen as plain lines for a width, a height, a filter and a
// scroll position. Time comes from the frames (log or kernel receive timestamps) and AdvanceTo(),
// never from a clock: the same frames give the same screen.
//
//   auto model = MonitorModel::Create(std::move(databases), key, {});
//   model->OnFrame(frame);                              // every frame, in the order received
//   model->AdvanceTo(now_ns);                           // ages grow while the bus is silent
//   std::vector<std::string> lines = RenderScreen(model->Snapshot(), view);
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "can/frame.h"
#include "can/input_monitor.h"
#include "can/message_codec.h"
#include "can/secoc_gate.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "dbc/secoc.h"

namespace rimodo::service {

struct MonitorModelOptions {
  double rate_window_s = 2.0;           // a message's rate: its frames of the last this many seconds
  can::InputMonitorOptions health;      // the daemon's [health] rules, per message
  // rimodo's own messages, by name (from the messages layer, messages::Catalog::name): the header
  // shows them. Empty, or not in the databases: no such header line.
  std::string status_message;           // RIMODO_STATUS
  std::string speed_message;            // RIMODO_SPEED
  Status Check() const;
};

// What a row's authentication column says (SecOC, dbc/secoc.h).
enum class AuthState {
  kNotAuthenticated,  // the message is not marked SecOC = 1
  kNoKey,             // it is, but the monitor has no key to check it with
  kWaiting,           // frames held, no authenticator has come yet
  kAuthentic,         // the newest authenticator proved a frame of it
  kBadMac,            // the newest authenticator fitted none of its held frames (forged, another key)
  kReplayed,          // the newest authenticator's freshness was not new
  kUnauthenticated,   // a held frame was pushed out without its authenticator
};
const char* ToString(AuthState state);

// One message's row, computed (plain data: a paused screen keeps it).
struct MonitorRow {
  uint32_t id = 0;
  bool extended = false;
  std::string name;          // "?" for an id no database knows
  uint64_t count = 0;
  double rate_hz = 0.0;
  double age_s = 0.0;        // model time minus the newest frame's
  bool e2e_protected = false;
  std::string e2e;           // the newest frame's verdict: ok, bad CRC, jump, repeat, ... ("-" unprotected and fine)
  can::InputHealth health = can::InputHealth::kAbsent;
  AuthState auth = AuthState::kNotAuthenticated;
  // Counts since the start or the last ClearCounters().
  uint64_t bad_crc = 0, counter_jumps = 0, repeated = 0, wrong_sequence = 0, bad_length = 0, bad_kind = 0;
  uint64_t authentic = 0, auth_failures = 0;  // auth_failures: bad MAC, replayed, unauthenticated
  std::string values;        // "SIG=value unit ..." (choices by name), or the raw bytes of an unknown id
};

struct MonitorSnapshot {
  double time_s = 0.0;           // model time since the first frame
  uint64_t frames = 0, error_frames = 0, unknown_frames = 0, bad_lines = 0;
  std::string last_bad_line;     // why the newest bad line was bad
  bool has_key = false;          // SecOC key present
  std::vector<std::string> header;  // rimodo's health lines (STATE, SOURCE, calibrations, HEALTH_*)
  std::vector<MonitorRow> rows;     // by (extended, id)
};

// How the screen is drawn (the front end's state).
struct MonitorView {
  int width = 160;
  int height = 40;               // lines; <= 0: as many as needed (every row: the snapshot mode)
  std::string filter;            // case-insensitive substring of a row's name or hex id; "" all
  size_t scroll = 0;             // the first matching row shown
  size_t values_offset = 0;      // characters of the VALUES column scrolled off to the left
  bool paused = false;
  std::string source;            // "log input.log x1", "can0"
  std::string status;            // the front end's line (end of log, the filter being typed, keys)
};

// The rows the filter keeps.
bool RowMatches(const MonitorRow& row, std::string_view filter);
size_t MatchingRows(const MonitorSnapshot& snapshot, std::string_view filter);
// The whole screen: title, rimodo's health, the column header, the rows, the status line; no line
// longer than view.width.
std::vector<std::string> RenderScreen(const MonitorSnapshot& snapshot, const MonitorView& view);
// The message rows' lines only (what RenderScreen shows under the column header, unscrolled).
std::string RenderColumnHeader(int width);
std::string RenderRow(const MonitorRow& row, int width, size_t values_offset = 0);
// Lines RenderScreen draws around the rows (for scrolling by a page).
int RenderedChromeLines(const MonitorSnapshot& snapshot);

class MonitorModel {
 public:
  // Frames are decoded by the first database that knows their id (as rimodo decode). `key`:
  // authenticated messages are checked with it; nullopt: they show kNoKey.
  static Expected<std::unique_ptr<MonitorModel>> Create(std::vector<dbc::Database> databases,
                                                        std::optional<dbc::SecOcKey> key,
                                                        const MonitorModelOptions& options = {});
  MonitorModel(const MonitorModel&) = delete;
  MonitorModel& operator=(const MonitorModel&) = delete;
  ~MonitorModel();

  void OnFrame(const can::TimedFrame& frame);
  // A line of the input that is not a frame it could read (counted and shown, never fatal).
  void OnBadLine(std::string_view why);
  // Model time moves to t_ns if later (frames move it too): ages and rates of silent messages.
  void AdvanceTo(can::TimeNs t_ns);
  // Counts start again (count, bad CRC, jumps, ...); the last values and the E2E state stay.
  void ClearCounters();

  MonitorSnapshot Snapshot() const;
  std::optional<can::TimeNs> now_ns() const { return now_ns_; }

 private:
  struct Db;
  struct Stats;
  MonitorModel() = default;
  Stats& RowFor(const can::Frame& frame, size_t* db_index);
  void Authenticate(size_t db_index, const can::TimedFrame& frame, Stats& row);
  std::string HeaderLine(const char* label, const Stats* row, const std::vector<size_t>& signals) const;

  MonitorModelOptions options_;
  std::vector<std::unique_ptr<Db>> dbs_;
  std::map<uint64_t, std::unique_ptr<Stats>> rows_;  // (extended << 32 | id)
  std::optional<can::TimeNs> first_ns_, now_ns_;
  uint64_t frames_ = 0, error_frames_ = 0, unknown_frames_ = 0, bad_lines_ = 0;
  std::string last_bad_line_;
  bool has_key_ = false;
};

}  // namespace rimodo::service
