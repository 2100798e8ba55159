#include "service/monitor/monitor_model.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "dbc/e2e.h"

namespace rimodo::service {

const char* ToString(AuthState state) {
  switch (state) {
    case AuthState::kNotAuthenticated: return "-";
    case AuthState::kNoKey: return "nokey";
    case AuthState::kWaiting: return "wait";
    case AuthState::kAuthentic: return "ok";
    case AuthState::kBadMac: return "badmac";
    case AuthState::kReplayed: return "replay";
    case AuthState::kUnauthenticated: return "unauth";
  }
  return "?";
}

Status MonitorModelOptions::Check() const {
  if (!(rate_window_s > 0.0 && rate_window_s <= 60.0)) {
    return MakeError(ErrorKind::kUsage, "monitor: the rate window must be 0..60 s, got " + std::to_string(rate_window_s));
  }
  if (Status s = health.Check(); !s.ok()) return MakeError(ErrorKind::kConfig, s.message());
  return {};
}

struct MonitorModel::Db {
  explicit Db(dbc::Database database) : db(std::move(database)), codec(db) {}
  dbc::Database db;
  can::MessageCodec codec;
  std::optional<dbc::SecOcDirectory> directory;  // non-empty ones only
  std::unique_ptr<can::SecOcGate> gate;          // with a key only
  std::vector<can::TimedFrame> released;
};

struct MonitorModel::Stats {
  explicit Stats(const can::InputMonitorOptions& health) : monitor(1, health) {}
  uint32_t id = 0;
  bool extended = false;
  const dbc::Message* message = nullptr;
  std::optional<dbc::E2eLayout> e2e;
  uint64_t count = 0;
  std::deque<can::TimeNs> window;
  can::TimeNs first_ns = 0, last_ns = 0;
  std::vector<std::optional<dbc::DecodedSignal>> last;  // by the message's signal index: every mux page
  std::string e2e_text = "-";
  can::InputMonitor monitor;
  AuthState auth = AuthState::kNotAuthenticated;
  uint64_t bad_crc = 0, counter_jumps = 0, repeated = 0, wrong_sequence = 0, bad_length = 0, bad_kind = 0;
  uint64_t authentic = 0, auth_failures = 0;
  can::Frame raw;  // the newest frame, for an unknown id
};

namespace {

uint64_t Key(uint32_t id, bool extended) { return (uint64_t{extended} << 32) | id; }

// As many decimals as the signal's resolution has (a factor of 1e-7 degrees: 7), without trailing zeros.
std::string FormatNumber(double v, double factor) {
  char buf[64];
  if (!std::isfinite(v) || std::fabs(v) >= 1e15) {
    std::snprintf(buf, sizeof(buf), "%g", v);
    return buf;
  }
  const double f = std::fabs(factor);
  int decimals = 0;  // the fewest that write the factor exactly (0.00125: 5)
  for (double scaled = f; decimals < 9 && std::fabs(scaled - std::round(scaled)) > 1e-6 * scaled; scaled *= 10.0) {
    ++decimals;
  }
  std::snprintf(buf, sizeof(buf), "%.*f", f == 0.0 ? 6 : decimals, v);
  std::string out = buf;
  if (out.find('.') != std::string::npos) {
    while (out.back() == '0') out.pop_back();
    if (out.back() == '.') out.pop_back();
  }
  if (out == "-0") out = "0";
  return out;
}

std::string FormatSignal(const dbc::DecodedSignal& d) {
  const dbc::Signal& s = *d.signal;
  std::string out = s.name + "=";
  auto choice = s.value_descriptions.find(d.raw);
  if (choice != s.value_descriptions.end()) return out + choice->second;
  out += FormatNumber(d.value, s.value_type == dbc::ValueType::kInteger ? s.factor : 0.0);
  if (!s.unit.empty()) out += " " + s.unit;
  return out;
}

std::string HexBytes(const can::Frame& f) {
  std::string out;
  char buf[4];
  for (uint8_t i = 0; i < f.len; ++i) {
    std::snprintf(buf, sizeof(buf), "%02X", f.data[i]);
    if (i > 0) out += ' ';
    out += buf;
  }
  return out;
}

const char* VerdictText(can::FrameVerdict v, bool e2e_protected) {
  switch (v) {
    case can::FrameVerdict::kOk: return e2e_protected ? "ok" : "-";
    case can::FrameVerdict::kCounterJump: return "jump";
    case can::FrameVerdict::kBadCrc: return "bad CRC";
    case can::FrameVerdict::kTooShort: return "short";
    case can::FrameVerdict::kTooLong: return "long";
    case can::FrameVerdict::kRepeated: return "repeat";
    case can::FrameVerdict::kWrongSequence: return "wrongseq";
    case can::FrameVerdict::kSyncing: return "syncing";
  }
  return "?";
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string IdText(uint32_t id, bool extended) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), extended ? "%08X" : "%03X", id);
  return buf;
}

std::string Fit(std::string s, size_t width) {
  if (s.size() > width) s.resize(width);
  return s;
}

}  // namespace

MonitorModel::~MonitorModel() = default;

Expected<std::unique_ptr<MonitorModel>> MonitorModel::Create(std::vector<dbc::Database> databases,
                                                              std::optional<dbc::SecOcKey> key,
                                                              const MonitorModelOptions& options) {
  if (Status s = options.Check(); !s.ok()) return MakeError(s.kind(), s.message());
  std::unique_ptr<MonitorModel> model(new MonitorModel());
  model->options_ = options;
  model->has_key_ = key.has_value();
  for (dbc::Database& database : databases) {
    auto db = std::make_unique<Db>(std::move(database));
    auto directory = dbc::SecOcDirectory::Build(db->db);
    if (!directory) return MakeError(directory.kind(), directory.error());
    if (!directory->empty()) {
      db->directory = std::move(directory).value();
      if (key) {
        auto cmac = dbc::Cmac::Create(*key);
        if (!cmac) return MakeError(cmac.kind(), cmac.error());
        db->gate = std::make_unique<can::SecOcGate>(*db->directory, std::move(cmac).value(), can::SecOcGate::Options{});
      }
    }
    model->dbs_.push_back(std::move(db));
  }
  return model;
}

MonitorModel::Stats& MonitorModel::RowFor(const can::Frame& frame, size_t* db_index) {
  *db_index = dbs_.size();
  const dbc::Message* message = nullptr;
  for (size_t i = 0; i < dbs_.size() && message == nullptr; ++i) {
    message = dbs_[i]->db.FindMessage(frame.id, frame.extended);
    if (message != nullptr) *db_index = i;
  }
  auto [it, inserted] = rows_.try_emplace(Key(frame.id, frame.extended));
  if (inserted) {
    it->second = std::make_unique<Stats>(options_.health);
    Stats& row = *it->second;
    row.id = frame.id;
    row.extended = frame.extended;
    row.message = message;
    if (message != nullptr) {
      row.e2e = dbc::FindE2eLayout(*message);
      row.last.resize(message->signals.size());
      row.monitor.SetPeriodFromDbc(0, *message);
      const Db& db = *dbs_[*db_index];
      if (db.directory && db.directory->ForData(frame.id, frame.extended) != nullptr) {
        row.auth = db.gate ? AuthState::kWaiting : AuthState::kNoKey;
      }
    }
  }
  return *it->second;
}

void MonitorModel::Authenticate(size_t db_index, const can::TimedFrame& frame, Stats& row) {
  Db& db = *dbs_[db_index];
  if (!db.gate) return;
  const can::SecOcGateCounters before = db.gate->counters();
  db.released.clear();
  const can::SecOcGate::Route route = db.gate->Offer(frame, &db.released);
  const can::SecOcGateCounters& after = db.gate->counters();
  for (const can::TimedFrame& f : db.released) {
    auto it = rows_.find(Key(f.frame.id, f.frame.extended));
    if (it == rows_.end()) continue;
    ++it->second->authentic;
    it->second->auth = AuthState::kAuthentic;
  }
  const uint64_t unauthenticated = after.unauthenticated - before.unauthenticated;
  const uint64_t bad_mac = after.bad_mac - before.bad_mac;
  const uint64_t replayed = after.replayed - before.replayed;
  if (route == can::SecOcGate::Route::kHeld) {
    if (unauthenticated > 0) {
      row.auth_failures += unauthenticated;
      row.auth = AuthState::kUnauthenticated;
    }
    return;
  }
  if (route != can::SecOcGate::Route::kAuthFrame || unauthenticated + bad_mac + replayed == 0) return;
  // The authenticator's own row counts nothing against itself: the message it was for does.
  auto fields = db.directory->ReadAuth(frame.frame.payload());
  const dbc::SecOcDirectory::Entry* entry =
      fields ? db.directory->ForAuth(frame.frame.id, frame.frame.extended, fields->pdu) : nullptr;
  if (entry == nullptr) return;
  auto it = rows_.find(Key(entry->message->id, entry->message->is_extended));
  if (it == rows_.end()) return;
  Stats& target = *it->second;
  target.auth_failures += unauthenticated + bad_mac + replayed;
  target.auth = bad_mac > 0 ? AuthState::kBadMac : replayed > 0 ? AuthState::kReplayed : AuthState::kUnauthenticated;
}

void MonitorModel::OnFrame(const can::TimedFrame& tf) {
  const can::Frame& f = tf.frame;
  if (!first_ns_) first_ns_ = tf.t_ns;
  AdvanceTo(tf.t_ns);
  ++frames_;
  if (f.error) {
    ++error_frames_;
    return;
  }
  size_t db_index = 0;
  Stats& row = RowFor(f, &db_index);
  ++row.count;
  if (row.count == 1 || row.first_ns == 0) row.first_ns = tf.t_ns;
  row.last_ns = tf.t_ns;
  row.window.push_back(tf.t_ns);
  const auto window_ns = static_cast<can::TimeNs>(options_.rate_window_s * 1e9);
  while (!row.window.empty() && row.window.front() <= tf.t_ns - window_ns) row.window.pop_front();
  if (row.message == nullptr) {
    ++unknown_frames_;
    row.raw = f;
    return;
  }
  Authenticate(db_index, tf, row);
  if (f.remote) {
    ++row.bad_kind;
    row.e2e_text = "remote";
    return;
  }
  Expected<can::DecodedFrame> decoded = dbs_[db_index]->codec.Decode(f);
  if (!decoded) {
    ++row.bad_kind;
    row.e2e_text = "kind";
    return;
  }
  const can::FrameVerdict judged = can::Judge(f, *decoded);
  const can::FrameVerdict verdict = row.monitor.Sequence(0, judged, decoded->counter_gap, tf.t_ns);
  row.monitor.OnFrame(0, verdict, tf.t_ns);
  row.e2e_text = VerdictText(verdict, row.e2e.has_value());
  switch (verdict) {
    case can::FrameVerdict::kOk: case can::FrameVerdict::kSyncing: break;
    case can::FrameVerdict::kCounterJump: ++row.counter_jumps; break;
    case can::FrameVerdict::kBadCrc: ++row.bad_crc; break;
    case can::FrameVerdict::kTooShort: case can::FrameVerdict::kTooLong: ++row.bad_length; break;
    case can::FrameVerdict::kRepeated: ++row.repeated; break;
    case can::FrameVerdict::kWrongSequence: ++row.wrong_sequence; break;
  }
  if (judged == can::FrameVerdict::kTooShort || judged == can::FrameVerdict::kTooLong) return;  // not its signals
  for (const dbc::DecodedSignal& d : decoded->result.signals) {
    const auto index = static_cast<size_t>(d.signal - row.message->signals.data());
    if (index < row.last.size()) row.last[index] = d;
  }
}

void MonitorModel::OnBadLine(std::string_view why) {
  ++bad_lines_;
  last_bad_line_ = std::string(why);
}

void MonitorModel::AdvanceTo(can::TimeNs t_ns) {
  if (!now_ns_ || t_ns > *now_ns_) now_ns_ = t_ns;
  if (!first_ns_) first_ns_ = t_ns;
}

void MonitorModel::ClearCounters() {
  frames_ = error_frames_ = unknown_frames_ = bad_lines_ = 0;
  last_bad_line_.clear();
  for (auto& [key, row] : rows_) {
    row->count = 0;
    row->bad_crc = row->counter_jumps = row->repeated = row->wrong_sequence = row->bad_length = row->bad_kind = 0;
    row->authentic = row->auth_failures = 0;
  }
}

std::string MonitorModel::HeaderLine(const char* label, const Stats* row, const std::vector<size_t>& signals) const {
  std::string out = label;
  for (size_t i : signals) {
    if (row->last[i]) out += "  " + FormatSignal(*row->last[i]);
  }
  return out;
}

MonitorSnapshot MonitorModel::Snapshot() const {
  MonitorSnapshot s;
  const can::TimeNs now = now_ns_.value_or(0);
  s.time_s = first_ns_ ? static_cast<double>(now - *first_ns_) * 1e-9 : 0.0;
  s.frames = frames_;
  s.error_frames = error_frames_;
  s.unknown_frames = unknown_frames_;
  s.bad_lines = bad_lines_;
  s.last_bad_line = last_bad_line_;
  s.has_key = has_key_;
  const auto window_ns = static_cast<can::TimeNs>(options_.rate_window_s * 1e9);
  const Stats* status = nullptr;
  const Stats* speed = nullptr;
  for (const auto& [key, row_ptr] : rows_) {
    const Stats& st = *row_ptr;
    MonitorRow r;
    r.id = st.id;
    r.extended = st.extended;
    r.name = st.message ? st.message->name : "?";
    if (st.message && !options_.status_message.empty() && st.message->name == options_.status_message) status = &st;
    if (st.message && !options_.speed_message.empty() && st.message->name == options_.speed_message) speed = &st;
    r.count = st.count;
    size_t in_window = 0;
    can::TimeNs first_in_window = st.last_ns;
    for (auto it = st.window.rbegin(); it != st.window.rend() && *it > now - window_ns; ++it) {
      ++in_window;
      first_in_window = *it;
    }
    if (now - st.first_ns >= window_ns) {
      r.rate_hz = static_cast<double>(in_window) / options_.rate_window_s;
    } else if (in_window >= 2 && st.last_ns > first_in_window) {
      r.rate_hz = static_cast<double>(in_window - 1) / (static_cast<double>(st.last_ns - first_in_window) * 1e-9);
    }
    r.age_s = static_cast<double>(now - st.last_ns) * 1e-9;
    r.e2e_protected = st.e2e.has_value();
    r.e2e = st.e2e_text;
    r.health = st.message ? st.monitor.Health(0, now) : can::InputHealth::kAbsent;
    r.auth = st.auth;
    r.bad_crc = st.bad_crc;
    r.counter_jumps = st.counter_jumps;
    r.repeated = st.repeated;
    r.wrong_sequence = st.wrong_sequence;
    r.bad_length = st.bad_length;
    r.bad_kind = st.bad_kind;
    r.authentic = st.authentic;
    r.auth_failures = st.auth_failures;
    if (st.message == nullptr) {
      r.values = st.raw.fd ? "FD " + HexBytes(st.raw) : HexBytes(st.raw);
    } else {
      for (size_t i = 0; i < st.last.size(); ++i) {
        if (!st.last[i]) continue;
        const dbc::Signal* sig = st.last[i]->signal;
        if (st.e2e && (sig == st.e2e->crc || sig == st.e2e->counter)) continue;  // the E2E column's
        if (sig->mux_role == dbc::MuxRole::kMultiplexor) continue;              // every page is shown
        if (!r.values.empty()) r.values += "  ";
        r.values += FormatSignal(*st.last[i]);
      }
    }
    s.rows.push_back(std::move(r));
  }

  // rimodo's health: its status message's pages (state and input health; the calibrations) and its speed.
  if (status == nullptr) {
    s.header.push_back("rimodo   no " + (options_.status_message.empty() ? std::string("status message")
                                                                          : options_.status_message) +
                       " seen: rimodo is not on this bus, or not in this log");
  } else {
    std::vector<size_t> state, health, calibration;
    const auto& signals = status->message->signals;
    for (size_t i = 0; i < signals.size(); ++i) {
      const dbc::Signal& sig = signals[i];
      if ((status->e2e && (&sig == status->e2e->crc || &sig == status->e2e->counter)) ||
          sig.mux_role == dbc::MuxRole::kMultiplexor) {
        continue;
      }
      const bool page0 = sig.mux_role == dbc::MuxRole::kPlain || sig.mux_value == 0;
      if (page0 && sig.name.rfind("HEALTH_", 0) == 0) {
        health.push_back(i);
      } else if (page0) {
        state.push_back(i);
      } else {
        calibration.push_back(i);
      }
    }
    char age[64];
    std::snprintf(age, sizeof(age), "  (age %.2f s, E2E %s)", static_cast<double>(now - status->last_ns) * 1e-9,
                  status->e2e_text.c_str());
    s.header.push_back(HeaderLine("rimodo  ", status, state) + age);
    s.header.push_back(HeaderLine("inputs  ", status, health));
    s.header.push_back(HeaderLine("calib   ", status, calibration));
  }
  if (speed != nullptr) {
    std::vector<size_t> all;
    for (size_t i = 0; i < speed->last.size(); ++i) {
      const dbc::Signal& sig = speed->message->signals[i];
      if (speed->e2e && (&sig == speed->e2e->crc || &sig == speed->e2e->counter)) continue;
      all.push_back(i);
    }
    s.header.push_back(HeaderLine("speed   ", speed, all));
  }
  return s;
}

bool RowMatches(const MonitorRow& row, std::string_view filter) {
  if (filter.empty()) return true;
  const std::string f = Lower(filter);
  if (Lower(row.name).find(f) != std::string::npos) return true;
  std::string id = Lower(IdText(row.id, row.extended));
  if (id.find(f) != std::string::npos) return true;
  return ("0x" + id).find(f) != std::string::npos;
}

size_t MatchingRows(const MonitorSnapshot& snapshot, std::string_view filter) {
  return static_cast<size_t>(
      std::count_if(snapshot.rows.begin(), snapshot.rows.end(), [&](const MonitorRow& r) { return RowMatches(r, filter); }));
}

std::string RenderColumnHeader(int width) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-8s %-20s %8s %8s %6s %-8s %-7s %-6s %6s %5s %5s %6s  %s", "ID", "NAME", "RATE/Hz",
                "COUNT", "AGE/s", "E2E", "HEALTH", "AUTH", "BADCRC", "JUMP", "REPT", "NOAUTH", "VALUES");
  return Fit(buf, static_cast<size_t>(std::max(width, 0)));
}

std::string RenderRow(const MonitorRow& r, int width, size_t values_offset) {
  char buf[256];
  const std::string health = r.name == "?" ? "-" : can::ToString(r.health);
  std::snprintf(buf, sizeof(buf), "%-8s %-20.20s %8.1f %8llu %6.2f %-8.8s %-7.7s %-6.6s %6llu %5llu %5llu %6llu  ",
                IdText(r.id, r.extended).c_str(), r.name.c_str(), r.rate_hz, static_cast<unsigned long long>(r.count),
                r.age_s, r.e2e.c_str(), health.c_str(), ToString(r.auth), static_cast<unsigned long long>(r.bad_crc),
                static_cast<unsigned long long>(r.counter_jumps + r.wrong_sequence),
                static_cast<unsigned long long>(r.repeated), static_cast<unsigned long long>(r.auth_failures));
  const std::string values = values_offset < r.values.size() ? r.values.substr(values_offset) : std::string();
  return Fit(buf + values, static_cast<size_t>(std::max(width, 0)));
}

int RenderedChromeLines(const MonitorSnapshot& snapshot) {
  return 2 + static_cast<int>(snapshot.header.size()) + 1 + 1;  // title, summary, header, columns, status
}

std::vector<std::string> RenderScreen(const MonitorSnapshot& s, const MonitorView& view) {
  const auto width = static_cast<size_t>(std::max(view.width, 1));
  std::vector<std::string> lines;
  char buf[512];
  std::snprintf(buf, sizeof(buf), "rimodo monitor  %s  t=%.1f s%s%s%s", view.source.c_str(), s.time_s,
                view.paused ? "  [PAUSED]" : "", view.filter.empty() ? "" : "  filter: ", view.filter.c_str());
  lines.push_back(Fit(buf, width));
  std::snprintf(buf, sizeof(buf), "frames %llu  error frames %llu  unknown ids %llu  bad lines %llu%s%s  SecOC key: %s",
                static_cast<unsigned long long>(s.frames), static_cast<unsigned long long>(s.error_frames),
                static_cast<unsigned long long>(s.unknown_frames), static_cast<unsigned long long>(s.bad_lines),
                s.last_bad_line.empty() ? "" : " (last: ", s.last_bad_line.empty() ? "" : (s.last_bad_line + ")").c_str(),
                s.has_key ? "yes" : "none");
  lines.push_back(Fit(buf, width));
  for (const std::string& h : s.header) lines.push_back(Fit(h, width));
  lines.push_back(RenderColumnHeader(view.width));
  std::vector<const MonitorRow*> rows;
  for (const MonitorRow& r : s.rows) {
    if (RowMatches(r, view.filter)) rows.push_back(&r);
  }
  const int chrome = RenderedChromeLines(s);
  const size_t room = view.height <= 0 ? rows.size() : static_cast<size_t>(std::max(view.height - chrome, 0));
  const size_t first = std::min(view.scroll, rows.size());
  for (size_t i = first; i < rows.size() && i < first + room; ++i) lines.push_back(RenderRow(*rows[i], view.width, view.values_offset));
  if (view.height > 0) {
    while (lines.size() + 1 < static_cast<size_t>(view.height)) lines.emplace_back();
  }
  std::string status = view.status;
  if (view.values_offset > 0) status += "  values from column " + std::to_string(view.values_offset + 1);
  if (rows.size() > room) {
    std::snprintf(buf, sizeof(buf), "  rows %zu-%zu of %zu", rows.empty() ? 0 : first + 1,
                  std::min(rows.size(), first + room), rows.size());
    status += buf;
  }
  lines.push_back(Fit(status, width));
  return lines;
}

}  // namespace rimodo::service
