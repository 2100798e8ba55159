#include "service/tools/dbc_commands.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string_view>

#include "can/candump_log.h"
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

// A candump timestamp as a JSON number, exact: seconds, then the fraction without trailing zeros.
std::string Seconds(can::TimeNs t_ns) {
  const bool negative = t_ns < 0;
  const uint64_t abs = negative ? static_cast<uint64_t>(-(t_ns + 1)) + 1 : static_cast<uint64_t>(t_ns);
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%s%llu.%09llu", negative ? "-" : "", static_cast<unsigned long long>(abs / 1000000000ull),
                static_cast<unsigned long long>(abs % 1000000000ull));
  std::string s = buf;
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s;
}

void JsonString(std::string_view text, std::string* out) {
  *out += '"';
  for (const char c : text) {
    switch (c) {
      case '"': *out += "\\\""; break;
      case '\\': *out += "\\\\"; break;
      case '\n': *out += "\\n"; break;
      case '\r': *out += "\\r"; break;
      case '\t': *out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
          *out += buf;
        } else {
          *out += c;
        }
    }
  }
  *out += '"';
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

  std::ifstream file;
  std::istream* in = &stdin_stream;
  const std::string source = options.input == "-" ? "<stdin>" : options.input;
  if (options.input != "-") {
    file.open(options.input, std::ios::binary);
    if (!file) {
      err << "rimodo decode: cannot open '" << options.input << "'\n";
      return ExitCode(ErrorKind::kRuntime);
    }
    in = &file;
  }

  uint64_t line_number = 0, frames = 0, known = 0, bad = 0, problems = 0, skipped = 0;
  std::string line, text;
  while (std::getline(*in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    if (line[first] == '#' || line.compare(first, 9, "DROPCOUNT") == 0) {  // not frames
      ++skipped;
      continue;
    }
    if (in->eof()) {
      // No newline after it: a log cut while this line was written (as can::CandumpReader).
      ++bad;
      err << source << ":" << line_number << ": the last line has no newline (a cut log): not read as a frame\n";
      break;
    }
    Expected<can::TimedFrame> tf = can::ParseCandumpLine(line);
    if (!tf) {
      ++bad;
      err << source << ":" << line_number << ": " << tf.error() << "\n";
      continue;
    }
    ++frames;
    const can::Frame& f = tf->frame;
    const dbc::DecodePlan* plan = nullptr;
    if (!f.error && !f.remote) {
      for (const LoadedDbc& l : dbcs) {
        if ((plan = l.decoder->Find(f.id, f.extended)) != nullptr) break;
      }
    }
    size_t n = 0;
    dbc::DecodeFlags flags;
    if (plan != nullptr) {
      ++known;
      n = plan->DecodeInto(f.payload(), decoded, &flags);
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
    if (!notes.empty()) ++problems;

    text.clear();
    if (options.json) {
      text += "{\"t\": " + Seconds(tf->t_ns) + ", \"iface\": ";
      JsonString(tf->iface, &text);
      text += ", \"id\": " + std::to_string(f.id) + ", \"ext\": " + (f.extended ? "true" : "false") + ", \"name\": ";
      if (plan == nullptr) {
        text += "null";
      } else {
        JsonString(plan->message().name, &text);
        text += ", \"signals\": {";
        for (size_t i = 0; i < n; ++i) {
          if (i > 0) text += ", ";
          JsonString(decoded[i].signal->name, &text);
          text += ": " + Number(decoded[i].value);
        }
        text += "}";
      }
      if (!notes.empty()) {
        text += ", \"problems\": [";
        for (size_t i = 0; i < notes.size(); ++i) {
          if (i > 0) text += ", ";
          JsonString(notes[i], &text);
        }
        text += "]";
      }
      text += "}";
    } else {
      text = line;
      if (plan != nullptr) {
        text += " :: " + plan->message().name + "(";
        for (size_t i = 0; i < n; ++i) {
          const dbc::Signal& s = *decoded[i].signal;
          if (i > 0) text += ", ";
          text += s.name + ": ";
          auto choice = s.value_descriptions.find(decoded[i].raw);
          if (choice != s.value_descriptions.end()) {
            text += "'" + choice->second + "'";
          } else {
            text += Number(decoded[i].value);
            if (!s.unit.empty()) text += " " + s.unit;
          }
        }
        text += ")";
        for (const std::string& note : notes) text += " [" + note + "]";
      }
    }
    text += '\n';
    out << text;
  }
  out.flush();
  err << "rimodo decode: " << frames << " frames, " << known << " decoded, " << (frames - known) << " unknown, "
      << problems << " with problems, " << bad << " bad lines";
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
