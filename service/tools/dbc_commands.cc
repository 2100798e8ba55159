#include "service/tools/dbc_commands.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <utility>
#include <string_view>

#include <nlohmann/json.hpp>

#include "can/candump_log.h"
#include "can/compressed_input.h"
#include "can/frame.h"
#include "dbc/codec.h"
#include "dbc/database.h"
#include "dbc/e2e.h"
#include "dbc/plan.h"

namespace rimodo::service {
namespace {

std::string Number(double v) {
  if (!std::isfinite(v)) return "null";  // JSON has no NaN or infinity
  std::array<char, 64> buf;
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

struct LoadedDbc {
  dbc::Database db;
  std::unique_ptr<dbc::DatabaseDecoder> decoder;
};

// Loads every file; warnings are printed, not fatal (decode what can be decoded).
bool LoadAll(const std::vector<std::filesystem::path>& files, std::vector<LoadedDbc>* out, std::ostream& err) {
  out->clear();
  out->reserve(files.size());
  for (const std::filesystem::path& file : files) {
    Expected<dbc::Database> db = dbc::Database::LoadFile(file);
    if (!db) {
      err << "rimodo: " << db.error() << "\n";
      return false;
    }
    for (const dbc::Diagnostic& d : db->warnings()) err << "warning: " << d.ToString() << "\n";
    out->push_back(LoadedDbc{std::move(db).value(), nullptr});
  }
  for (LoadedDbc& l : *out) l.decoder = std::make_unique<dbc::DatabaseDecoder>(l.db);  // after the moves
  return true;
}

}  // namespace

namespace {

// The E2E state of one frame of a protected message: its CRC, then its COUNTER against the
// previous frame of the same message on the same interface (AUTOSAR E2E profile 1's rules, as
// can::MessageCodec and can::InputMonitor apply them: gap 1 is in sequence, 0 a repeat, more is
// frames lost).
struct E2eState {
  bool checked = false;  // the message has an E2E layout
  std::string verdict;   // "ok", "bad CRC", "too short", "COUNTER repeated", "COUNTER jump of N"
  bool ok = true;
  int counter = -1;
  int counter_gap = -1;  // -1: the first frame of its message
  std::string crc = "ok";
};

class E2eChecker {
 public:
  E2eState Check(const std::string& iface, const dbc::Message& message, std::span<const uint8_t> payload) {
    auto layout_it = layouts_.find(&message);
    if (layout_it == layouts_.end()) layout_it = layouts_.emplace(&message, dbc::FindE2eLayout(message)).first;
    E2eState state;
    if (!layout_it->second) return state;
    const dbc::E2eLayout& layout = *layout_it->second;
    state.checked = true;
    const dbc::E2eCheck crc = dbc::E2eVerify(layout, payload);
    if (crc == dbc::E2eCheck::kTooShort) {
      state.crc = "too short";
      state.verdict = "too short";
      state.ok = false;
      return state;
    }
    state.counter = static_cast<int>(dbc::ExtractBits(payload, layout.counter->start_bit, layout.counter->length, layout.counter->byte_order) & 0xF);
    int& last = last_counter_.try_emplace({iface, &message}, -1).first->second;
    if (last >= 0) state.counter_gap = (state.counter - last + 16) % 16;
    if (crc == dbc::E2eCheck::kBadCrc) {
      state.crc = "bad";
      state.verdict = "bad CRC";
      state.ok = false;
      return state;  // a corrupt frame's COUNTER means nothing: the sequence goes on from the last good one
    }
    last = state.counter;
    if (state.counter_gap == 0) {
      state.verdict = "COUNTER repeated";
      state.ok = false;
    } else if (state.counter_gap > 1) {
      state.verdict = "COUNTER jump of " + std::to_string(state.counter_gap);
      state.ok = false;
    } else {
      state.verdict = "ok";
    }
    return state;
  }

 private:
  std::map<const dbc::Message*, std::optional<dbc::E2eLayout>> layouts_;
  std::map<std::pair<std::string, const dbc::Message*>, int> last_counter_;
};

}  // namespace

int RunDecode(const DecodeCommandOptions& options, std::istream& stdin_stream, std::ostream& out, std::ostream& err) {
  std::vector<LoadedDbc> dbcs;
  if (options.dbcs.empty()) {
    err << "rimodo decode: give at least one --dbc FILE\n";
    return ExitCode(ErrorKind::kUsage);
  }
  if (!LoadAll(options.dbcs, &dbcs, err)) return ExitCode(ErrorKind::kInput);
  size_t max_signals = 1;
  for (const LoadedDbc& l : dbcs) max_signals = std::max(max_signals, l.decoder->max_signal_count());
  std::vector<dbc::DecodedSignal> decoded(max_signals);

  std::unique_ptr<can::CompressedInput> file;
  std::istream* in = &stdin_stream;
  const std::string source = options.input == "-" ? "<stdin>" : options.input;
  if (options.input != "-") {
    auto opened = can::CompressedInput::Open(options.input);
    if (!opened) {
      err << "rimodo decode: " << opened.error() << "\n";
      return ExitCode(opened.kind() == ErrorKind::kInput ? ErrorKind::kInput : ErrorKind::kRuntime);
    }
    file = std::move(opened).value();
    in = file.get();
  }

  E2eChecker e2e_checker;
  uint64_t line_number = 0, frames = 0, known = 0, bad = 0, problems = 0, skipped = 0, e2e_checked = 0, e2e_failed = 0;
  std::string line, text;
  while (std::getline(*in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    // Not frames: comments, DROPCOUNT lines, and candump -e's explanation lines (a tab first).
    if (line[first] == '#' || line.compare(first, 9, "DROPCOUNT") == 0 || line[0] == '\t') {
      ++skipped;
      continue;
    }
    if (in->eof()) {
      // No newline after it: a log cut while this line was written (as can::CandumpReader).
      ++bad;
      err << source << ":" << line_number << ": the last line has no newline (a cut log): not read as a frame\n";
      break;
    }
    Expected<can::ParsedCandumpLine> parsed = can::ParseAnyCandumpLine(line);
    if (!parsed) {
      ++bad;
      err << source << ":" << line_number << ": " << parsed.error() << "\n";
      continue;
    }
    const can::TimedFrame& tf = parsed->frame;
    ++frames;
    const can::Frame& f = tf.frame;
    const dbc::DecodePlan* plan = nullptr;
    if (!f.error && !f.remote) {
      for (const LoadedDbc& l : dbcs) {
        if ((plan = l.decoder->Find(f.id, f.extended)) != nullptr) break;
      }
    }
    size_t n = 0;
    dbc::DecodeFlags flags;
    E2eState e2e;
    if (plan != nullptr) {
      ++known;
      n = plan->DecodeInto(f.payload(), decoded, &flags);
      e2e = e2e_checker.Check(tf.iface, plan->message(), f.payload());
      if (e2e.checked) ++e2e_checked;
      if (!e2e.ok) ++e2e_failed;
    }
    std::vector<std::string> notes;
    if (flags.truncated) {
      notes.push_back("frame has " + std::to_string(f.len) + " of the message's " +
                      std::to_string(plan->message().length) + " bytes");
    }
    if (flags.unknown_multiplexor) {
      const dbc::Signal& mux = plan->message().signals[static_cast<size_t>(flags.first_unknown_multiplexor)];
      notes.push_back("unknown multiplexor value " + std::to_string(flags.unknown_multiplexor_raw) + " for " + mux.name);
    }
    if (!e2e.ok) notes.push_back("E2E: " + e2e.verdict);
    if (!notes.empty()) ++problems;

    if (options.json) {
      nlohmann::ordered_json j;
      if (parsed->has_timestamp()) {
        j["t"] = static_cast<double>(tf.t_ns) * 1e-9;
        j["t_ns"] = tf.t_ns;  // exact; "t" is a double (about 0.1 us at today's epoch)
      } else {
        j["t"] = nullptr;
      }
      j["iface"] = tf.iface;
      j["id"] = f.id;
      j["ext"] = f.extended;
      if (plan == nullptr) {
        j["name"] = nullptr;
      } else {
        j["name"] = plan->message().name;
        nlohmann::ordered_json signals = nlohmann::ordered_json::object();
        for (size_t i = 0; i < n; ++i) {
          const dbc::Signal& s = *decoded[i].signal;
          auto choice = options.choices ? s.value_descriptions.find(decoded[i].raw) : s.value_descriptions.end();
          if (choice != s.value_descriptions.end()) {
            signals[s.name] = choice->second;
          } else if (const double v = decoded[i].value; std::isfinite(v) && v == std::trunc(v) && std::fabs(v) < 0x1p53) {
            signals[s.name] = static_cast<int64_t>(v);  // 15, not 15.0
          } else if (std::isfinite(v)) {
            signals[s.name] = v;
          } else {
            signals[s.name] = nullptr;  // JSON has no NaN or infinity
          }
        }
        j["signals"] = std::move(signals);
        if (e2e.checked) {
          nlohmann::ordered_json e;
          e["verdict"] = e2e.verdict;
          e["crc"] = e2e.crc;
          if (e2e.counter >= 0) e["counter"] = e2e.counter;
          if (e2e.counter_gap >= 0) e["counter_gap"] = e2e.counter_gap;
          j["e2e"] = std::move(e);
        }
      }
      if (!notes.empty()) j["problems"] = notes;
      text = j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
    } else {
      text = line;
      if (plan != nullptr) {
        text += " :: " + plan->message().name + "(";
        for (size_t i = 0; i < n; ++i) {
          const dbc::Signal& s = *decoded[i].signal;
          if (i > 0) text += ", ";
          text += s.name + ": ";
          auto choice = options.choices ? s.value_descriptions.find(decoded[i].raw) : s.value_descriptions.end();
          if (choice != s.value_descriptions.end()) {
            text += "'" + choice->second + "'";
          } else {
            text += Number(decoded[i].value);
            if (!s.unit.empty()) text += " " + s.unit;
          }
        }
        text += ")";
        if (e2e.ok && e2e.checked) text += " [E2E ok]";
        for (const std::string& note : notes) text += " [" + note + "]";
      }
    }
    text += '\n';
    out << text;
  }
  out.flush();
  if (file != nullptr && !file->error().empty()) {
    err << "rimodo decode: " << source << ": " << file->error() << " after line " << line_number << "\n";
    ++bad;
  }
  err << "rimodo decode: " << frames << " frames, " << known << " decoded, " << (frames - known) << " unknown, "
      << problems << " with problems, " << bad << " bad lines";
  if (e2e_checked > 0 || e2e_failed > 0) err << ", E2E " << (e2e_checked - std::min(e2e_checked, e2e_failed)) << " ok of " << e2e_checked;
  if (skipped > 0) err << ", " << skipped << " comment or DROPCOUNT lines skipped";
  err << "\n";
  if (bad > 0) {
    err << "rimodo decode: " << source << ": " << bad << " bad line" << (bad == 1 ? "" : "s")
        << (frames == 0 ? " and not one frame: not a candump log" : "") << "\n";
    return ExitCode(ErrorKind::kInput);
  }
  if (options.strict && (problems > 0 || frames > known)) {
    err << "rimodo decode: --strict: " << (frames - known) << " unknown, " << problems << " with problems\n";
    return ExitCode(ErrorKind::kInput);
  }
  return kExitSuccess;
}

int RunDbcCheck(const std::vector<std::filesystem::path>& files, bool strict, std::ostream& out, std::ostream& err) {
  int status = kExitSuccess;  // a file that does not load, or warnings in strict mode: the input data's code
  for (const std::filesystem::path& file : files) {
    Expected<dbc::Database> db = dbc::Database::LoadFile(file);
    if (!db) {
      err << "rimodo dbc check: " << db.error() << "\n";
      status = ExitCode(ErrorKind::kInput);
      continue;
    }
    size_t signals = 0;
    for (const dbc::Message& m : db->messages()) signals += m.signals.size();
    for (const dbc::Diagnostic& d : db->warnings()) out << d.ToString() << "\n";
    out << file.string() << ": " << db->messages().size() << " messages, " << signals << " signals, "
        << db->warnings().size() << " warnings\n";
    if (strict && !db->warnings().empty()) status = ExitCode(ErrorKind::kInput);
    // Warnings and not one message: not a DBC at all (a random 50 kB file gave 95 warnings and
    // exit 0). Real ones warn too (9 of the 25 opendbc files), so warnings alone do not fail
    // without --strict; and a DBC with no messages and no warnings (attributes only) is fine.
    if (db->messages().empty() && !db->warnings().empty()) {
      err << "rimodo dbc check: " << file.string() << ": no message and " << db->warnings().size()
          << " warnings: not a DBC\n";
      status = ExitCode(ErrorKind::kInput);
    }
  }
  return status;
}

int RunEncode(const EncodeCommandOptions& options, std::ostream& out, std::ostream& err) {
  std::vector<LoadedDbc> dbcs;
  if (options.dbcs.empty()) {
    err << "rimodo encode: give at least one --dbc FILE\n";
    return ExitCode(ErrorKind::kUsage);
  }
  if (!LoadAll(options.dbcs, &dbcs, err)) return ExitCode(ErrorKind::kInput);
  const dbc::Message* m = nullptr;
  for (const LoadedDbc& l : dbcs) {
    if ((m = l.db.FindMessage(options.message)) != nullptr) break;
  }
  if (m == nullptr) {
    err << "rimodo encode: no message " << options.message << " in the DBC\n";
    return ExitCode(ErrorKind::kUsage);  // the command line names what the DBC does not have
  }
  std::map<std::string, double> values;
  for (const std::string& assignment : options.assignments) {
    const size_t eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0) {
      err << "rimodo encode: expected SIGNAL=VALUE, found '" << assignment << "'\n";
      return ExitCode(ErrorKind::kUsage);
    }
    const std::string name = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    const dbc::Signal* s = m->FindSignal(name);
    if (s == nullptr) {
      err << "rimodo encode: " << m->name << " has no signal " << name << "\n";
      return ExitCode(ErrorKind::kUsage);
    }
    double value = 0.0;
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || p != text.data() + text.size()) {
      bool found = false;  // a choice name: its raw value, scaled
      for (const auto& [raw, label] : s->value_descriptions) {
        if (label == text) {
          value = static_cast<double>(raw) * s->factor + s->offset;
          found = true;
          break;
        }
      }
      if (!found) {
        err << "rimodo encode: '" << text << "' is neither a number nor a choice of " << m->name << "." << name << "\n";
        return ExitCode(ErrorKind::kUsage);
      }
    }
    values[name] = value;
  }
  dbc::EncodeOptions encode_options;
  encode_options.range_policy = options.clamp ? dbc::RangePolicy::kClamp : dbc::RangePolicy::kError;
  Expected<std::vector<uint8_t>> payload = dbc::Encode(*m, values, encode_options);
  if (!payload) {
    err << "rimodo encode: " << payload.error() << "\n";
    return ExitCode(ErrorKind::kUsage);  // a value the signal cannot carry (out of range: --clamp clamps it)
  }
  if (const std::optional<dbc::E2eLayout> e2e = dbc::FindE2eLayout(*m); e2e && values.count(e2e->crc->name) == 0) {
    const auto given = values.find(e2e->counter->name);
    const unsigned counter = given != values.end() ? static_cast<unsigned>(given->second) : options.counter;
    dbc::E2eProtect(*e2e, *payload, static_cast<uint8_t>(counter & 0xF));
  }
  can::Frame f;
  const bool fd = m->is_fd || payload->size() > 8;
  if (!can::MakeFrame(m->id, m->is_extended, fd, *payload, &f)) {
    err << "rimodo encode: message " << m->name << ": id or length " << payload->size() << " cannot be sent\n";
    return ExitCode(ErrorKind::kInput);  // the DBC's message
  }
  f.fd_flags = fd ? can::Frame::kFdBrs : 0;
  out << can::Describe(f) << "\n";
  return 0;
}

}  // namespace rimodo::service
