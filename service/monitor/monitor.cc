#include "service/monitor/monitor.h"

#include <utility>  // must precede Boost 1.74's Asio in C++20

#include <curses.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>

#include <boost/asio/io_context.hpp>

#include "can/candump_log.h"
#include "can/socketcan_channel.h"
#include "common/exit_code.h"
#include "dbc/secoc.h"
#include "service/monitor/monitor_model.h"
#include "service/node/config.h"
#include "service/node/databases.h"

namespace rimodo::service {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnStopSignal(int) { g_stop = 1; }

// A log's silence longer than this is skipped, not waited through (a clock step in the log).
constexpr can::TimeNs kMaxWaitNs = 2'000'000'000;

struct Setup {
  std::vector<dbc::Database> databases;
  std::optional<dbc::SecOcKey> key;
  MonitorModelOptions model;
};

Expected<Setup> Prepare(const MonitorOptions& options) {
  Setup setup;
  ServiceConfig config;  // the defaults: the built-in DBCs, no key
  if (!options.config.empty()) {
    auto loaded = LoadConfig(options.config);
    if (!loaded) return MakeError(loaded.kind(), loaded.error());
    config = std::move(loaded).value();
  }
  for (const std::filesystem::path& file : options.dbcs) {
    auto db = dbc::Database::LoadFile(file);
    if (!db) return MakeError(ErrorKind::kInput, db.error());
    for (const dbc::Diagnostic& d : db->warnings()) std::cerr << "warning: " << d.ToString() << "\n";
    if (db->messages().empty()) {  // as rimodo decode: a file that warns and has no message is no DBC
      return MakeError(ErrorKind::kInput, "--dbc " + file.string() + ": no message in it: not a DBC");
    }
    setup.databases.push_back(std::move(db).value());
  }
  // The config's DBCs (or the built-in ones) name rimodo's messages for the header, and decode
  // after the --dbc files (alone when no --dbc is given or a config is).
  auto schema = LoadDatabases(config);
  if (!schema) return MakeError(schema.kind(), schema.error());
  setup.model.status_message = (*schema)->catalog.name(messages::MessageId::kRimodoStatus);
  setup.model.speed_message = (*schema)->catalog.name(messages::MessageId::kRimodoSpeed);
  setup.model.health = config.HealthOptions();  // judged as rimodo run judges its inputs
  setup.model.rate_window_s = options.rate_window_s;
  if (options.dbcs.empty() || !options.config.empty()) {
    setup.databases.push_back(std::move((*schema)->rimodo));
    setup.databases.push_back(std::move((*schema)->vehicle));
  }
  if (options.key.empty()) {
    setup.key = config.security_key;
  } else if (options.key != "none") {
    auto key = LoadSecOcKey(options.key, std::filesystem::current_path());
    if (!key) return MakeError(ErrorKind::kUsage, "--key: " + key.error());
    setup.key = *key;
  }
  return setup;
}

// Where frames come from: a log (paced, or as fast as it reads) or a live interface.
class Input {
 public:
  virtual ~Input() = default;
  // Feeds the model what is due by now; false once there is nothing more to come (end of the log).
  virtual bool Pump(MonitorModel& model) = 0;
  virtual std::string status() const { return note_; }

 protected:
  std::string note_;
};

class LogInput : public Input {
 public:
  static Expected<std::unique_ptr<LogInput>> Open(const std::filesystem::path& path, double speed) {
    auto reader = can::CandumpReader::Open(path, {.skip_bad_lines = true});
    if (!reader) return MakeError(reader.kind(), reader.error());
    auto in = std::unique_ptr<LogInput>(new LogInput(std::move(reader).value(), speed));
    in->Read(nullptr);
    return in;
  }

  bool Pump(MonitorModel& model) override {
    if (!next_) return Finish(model);
    const auto wall = std::chrono::steady_clock::now();
    if (!started_) {
      started_ = true;
      wall0_ = wall;
      log0_ns_ = next_->t_ns;
    }
    const can::TimeNs play_ns = log0_ns_ + static_cast<can::TimeNs>(
        static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(wall - wall0_).count()) * speed_);
    if (!Feed(model, play_ns)) return false;
    model.AdvanceTo(play_ns);
    if (next_->t_ns - play_ns > kMaxWaitNs) {  // skip a long silence (a clock step)
      char buf[96];
      std::snprintf(buf, sizeof(buf), "skipped %.1f s of silence in the log",
                    static_cast<double>(next_->t_ns - play_ns) * 1e-9);
      note_ = buf;
      log0_ns_ += next_->t_ns - play_ns;
    }
    return true;
  }
  // Feeds every frame stamped up to until_ns (nullopt: all); false at the end of the log.
  bool Feed(MonitorModel& model, std::optional<can::TimeNs> until_ns) {
    while (next_ && (!until_ns || next_->t_ns <= *until_ns) && !g_stop) {
      model.OnFrame(*next_);
      Read(&model);
    }
    return next_ ? true : Finish(model);
  }
  // The log time of its first frame.
  std::optional<can::TimeNs> first_ns() const { return first_ns_; }

 private:
  LogInput(can::CandumpReader reader, double speed) : reader_(std::move(reader)), speed_(speed) {}
  void Read(MonitorModel* model) {
    const uint64_t bad_before = reader_.bad_lines();
    next_ = reader_.Next();
    if (reader_.bad_lines() > bad_before) pending_bad_ += reader_.bad_lines() - bad_before;
    if (model != nullptr) {
      for (; pending_bad_ > 0; --pending_bad_) model->OnBadLine(reader_.last_error());
    }
    if (next_ && !first_ns_) first_ns_ = next_->t_ns;
  }
  bool Finish(MonitorModel& model) {
    for (; pending_bad_ > 0; --pending_bad_) model.OnBadLine(reader_.last_error());
    if (!finished_) {
      finished_ = true;
      if (reader_.truncated_last_line()) model.OnBadLine(reader_.last_error());
      note_ = reader_.failed() ? "log read failed: " + reader_.status().message() : "end of log";
    }
    return false;
  }
  can::CandumpReader reader_;
  double speed_;
  std::optional<can::TimedFrame> next_;
  std::optional<can::TimeNs> first_ns_;
  uint64_t pending_bad_ = 0;
  bool started_ = false, finished_ = false;
  std::chrono::steady_clock::time_point wall0_;
  can::TimeNs log0_ns_ = 0;
};

class LiveInput : public Input {
 public:
  static Expected<std::unique_ptr<LiveInput>> Open(const std::string& iface, MonitorModel& model) {
    auto in = std::unique_ptr<LiveInput>(new LiveInput());
    can::ChannelOptions co;
    co.iface = iface;
    LiveInput* self = in.get();
    auto channel = can::SocketCanChannel::Open(
        in->io_, co, [&model](const can::TimedFrame& f) { model.OnFrame(f); },
        [self](const std::string& name, can::LinkState state, const std::string& why) {
          self->note_ = name + ": " + can::ToString(state) + (why.empty() ? "" : " (" + why + ")");
        });
    if (!channel) {
      return MakeError(ErrorKind::kRuntime, "cannot open CAN interface '" + iface + "': " + channel.error());
    }
    in->channel_ = std::move(channel).value();
    in->channel_->Start();
    return in;
  }
  bool Pump(MonitorModel& model) override {
    io_.poll();
    // Kernel receive stamps are CLOCK_REALTIME: so is the model's time between frames.
    model.AdvanceTo(std::chrono::duration_cast<std::chrono::nanoseconds>(
                        std::chrono::system_clock::now().time_since_epoch()).count());
    return true;
  }

 private:
  LiveInput() = default;
  boost::asio::io_context io_;
  std::unique_ptr<can::SocketCanChannel> channel_;
};

std::string SourceText(const MonitorOptions& options) {
  if (!options.iface.empty()) return options.iface;
  char buf[32];
  std::snprintf(buf, sizeof(buf), " x%g", options.speed);
  return "log " + options.log.filename().string() + buf;
}

// The lines without trailing blanks; a screen's empty padding lines are left out.
void PrintLines(const std::vector<std::string>& lines) {
  for (const std::string& l : lines) {
    std::string s = l;
    while (!s.empty() && s.back() == ' ') s.pop_back();
    if (s.empty()) continue;
    std::fputs(s.c_str(), stdout);
    std::fputc('\n', stdout);
  }
  std::fflush(stdout);
}

int RunSnapshot(const MonitorOptions& options, MonitorModel& model, Input& input, LogInput* log) {
  const auto wall0 = std::chrono::steady_clock::now();
  const auto after_ns = static_cast<can::TimeNs>(std::max(options.snapshot_after_s, 0.0) * 1e9);
  if (log != nullptr) {
    if (options.once || !log->first_ns()) {
      log->Feed(model, std::nullopt);
    } else if (log->Feed(model, *log->first_ns() + after_ns)) {
      model.AdvanceTo(*log->first_ns() + after_ns);  // the log goes on: its time is S s in
    }
  } else {
    while (!g_stop && std::chrono::steady_clock::now() - wall0 < std::chrono::nanoseconds(after_ns)) {
      input.Pump(model);
      ::usleep(10000);
    }
    input.Pump(model);
  }
  if (g_stop) return ExitCode(ErrorKind::kInterrupted);
  MonitorView view;
  view.width = options.width;
  view.height = 0;  // every row
  view.source = SourceText(options);
  view.status = input.status();
  PrintLines(RenderScreen(model.Snapshot(), view));
  return kExitSuccess;
}

int RunTerminal(const MonitorOptions& options, MonitorModel& model, Input& input) {
  SCREEN* screen = newterm(nullptr, stdout, stdin);
  if (screen == nullptr) {
    std::fprintf(stderr, "rimodo monitor: cannot use this terminal (TERM=%s)\n", std::getenv("TERM") ? std::getenv("TERM") : "");
    return ExitCode(ErrorKind::kUsage);
  }
  set_term(screen);
  cbreak();
  noecho();
  keypad(stdscr, TRUE);
  set_escdelay(25);
  curs_set(0);
  timeout(10);  // getch waits this many ms for a key: the loop's pace

  MonitorView view;
  view.source = SourceText(options);
  bool editing = false, running = true, more = true;
  MonitorSnapshot snapshot;
  std::vector<std::string> lines;
  std::string flash;  // a one-time note (counters cleared)
  auto last_draw = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  int rc = kExitSuccess;
  while (running) {
    if (g_stop) {
      rc = ExitCode(ErrorKind::kInterrupted);
      break;
    }
    if (more) more = input.Pump(model);
    bool dirty = false;
    for (int ch = getch(); ch != ERR; ch = getch()) {
      dirty = true;
      if (editing) {
        if (ch == '\n' || ch == '\r' || ch == KEY_ENTER) {
          editing = false;
        } else if (ch == 27) {  // Esc
          editing = false;
          view.filter.clear();
        } else if (ch == KEY_BACKSPACE || ch == 127 || ch == 8) {
          if (!view.filter.empty()) view.filter.pop_back();
        } else if (ch >= 32 && ch < 127) {
          view.filter += static_cast<char>(ch);
        }
        view.scroll = 0;
        continue;
      }
      const int page = std::max(1, LINES - RenderedChromeLines(snapshot));
      switch (ch) {
        case 'q': case 'Q': running = false; break;
        case 'p': case ' ': view.paused = !view.paused; break;
        case '/': case 'f': editing = true; break;
        case 27: view.filter.clear(); view.scroll = 0; break;
        case 'c': model.ClearCounters(); flash = "counters cleared"; break;
        case KEY_UP: if (view.scroll > 0) --view.scroll; break;
        case KEY_DOWN: ++view.scroll; break;
        case KEY_PPAGE: view.scroll -= std::min(view.scroll, static_cast<size_t>(page)); break;
        case KEY_NPAGE: view.scroll += static_cast<size_t>(page); break;
        case KEY_LEFT: view.values_offset -= std::min(view.values_offset, size_t{20}); break;
        case KEY_RIGHT: view.values_offset += 20; break;
        case KEY_HOME: view.scroll = 0; break;
        case KEY_END: view.scroll = static_cast<size_t>(-1); break;
        default: break;  // KEY_RESIZE and the rest: a redraw
      }
    }
    if (!running) break;
    const auto now = std::chrono::steady_clock::now();
    if (!dirty && now - last_draw < std::chrono::milliseconds(100)) continue;
    last_draw = now;
    if (!view.paused) snapshot = model.Snapshot();
    view.width = COLS;
    view.height = LINES;
    const size_t rows = MatchingRows(snapshot, view.filter);
    const size_t room = static_cast<size_t>(std::max(1, LINES - RenderedChromeLines(snapshot)));
    view.scroll = std::min(view.scroll, rows > room ? rows - room : 0);
    if (editing) {
      view.status = "filter (Enter applies, Esc clears): " + view.filter + "_";
    } else {
      view.status = "q quit  p/space pause  / filter  up/down PgUp/PgDn scroll  left/right values  c clear counters";
      const std::string note = flash.empty() ? input.status() : flash;
      if (!note.empty()) view.status += "  | " + note;
    }
    flash.clear();
    lines = RenderScreen(snapshot, view);
    erase();
    for (size_t i = 0; i < lines.size() && static_cast<int>(i) < LINES; ++i) {
      if (i == 0) attron(A_BOLD);
      mvaddnstr(static_cast<int>(i), 0, lines[i].c_str(), COLS);
      if (i == 0) attroff(A_BOLD);
    }
    refresh();
  }
  endwin();
  delscreen(screen);
  if (options.print_last_screen) PrintLines(lines);
  return rc;
}

}  // namespace

int RunMonitor(const MonitorOptions& options) {
  if (options.iface.empty() == options.log.empty()) {
    std::fprintf(stderr, "rimodo monitor: give one input: --iface IFACE or --log FILE\n");
    return ExitCode(ErrorKind::kUsage);
  }
  if (!(options.speed > 0.0 && options.speed <= 1000.0)) {
    std::fprintf(stderr, "rimodo monitor: --speed must be in (0, 1000], got %g\n", options.speed);
    return ExitCode(ErrorKind::kUsage);
  }
  if (options.once && options.log.empty()) {
    std::fprintf(stderr, "rimodo monitor: --once goes with --log (live, use --snapshot-after S)\n");
    return ExitCode(ErrorKind::kUsage);
  }
  if (options.width < 40 || options.width > 1000) {
    std::fprintf(stderr, "rimodo monitor: --width must be 40..1000, got %d\n", options.width);
    return ExitCode(ErrorKind::kUsage);
  }
  const bool snapshot = options.once || options.snapshot_after_s >= 0.0;
  if (!snapshot && (!::isatty(STDOUT_FILENO) || !::isatty(STDIN_FILENO))) {
    std::fprintf(stderr, "rimodo monitor: the live view needs a terminal; use --once or --snapshot-after S for text\n");
    return ExitCode(ErrorKind::kUsage);
  }
  auto setup = Prepare(options);
  if (!setup) {
    std::fprintf(stderr, "rimodo monitor: %s\n", setup.error().c_str());
    return ExitCode(setup.kind());
  }
  auto model = MonitorModel::Create(std::move(setup->databases), setup->key, setup->model);
  if (!model) {
    std::fprintf(stderr, "rimodo monitor: %s\n", model.error().c_str());
    return ExitCode(model.kind());
  }
  std::unique_ptr<Input> input;
  LogInput* log = nullptr;
  if (!options.log.empty()) {
    auto in = LogInput::Open(options.log, options.speed);
    if (!in) {
      std::fprintf(stderr, "rimodo monitor: %s\n", in.error().c_str());
      return ExitCode(in.kind());
    }
    log = in->get();
    input = std::move(in).value();
  } else {
    auto in = LiveInput::Open(options.iface, **model);
    if (!in) {
      std::fprintf(stderr, "rimodo monitor: %s\n", in.error().c_str());
      return ExitCode(in.kind());
    }
    input = std::move(in).value();
  }
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
  return snapshot ? RunSnapshot(options, **model, *input, log) : RunTerminal(options, **model, *input);
}

}  // namespace rimodo::service
