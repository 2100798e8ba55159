#include "can/candump_log.h"

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <vector>
#include <limits>
#include <memory>

namespace rimodo::can {

namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool IsValidFdLength(size_t len) {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

// Hex data bytes with optional '.' separators between bytes (can-utils allows them).
bool ParseHexData(std::string_view s, size_t max_len, Frame* f, std::string* why) {
  size_t i = 0;
  f->len = 0;
  while (i < s.size()) {
    if (s[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= s.size()) {
      *why = "odd number of hex digits in the data";
      return false;
    }
    const int hi = HexValue(s[i]);
    const int lo = HexValue(s[i + 1]);
    if (hi < 0 || lo < 0) {
      *why = "'" + std::string(s.substr(i, 2)) + "' is not a hex byte";
      return false;
    }
    if (f->len >= max_len) {
      *why = "more than " + std::to_string(max_len) + " data bytes";
      return false;
    }
    f->data[f->len++] = static_cast<uint8_t>(hi << 4 | lo);
    i += 2;
  }
  return true;
}

}  // namespace

Expected<Frame> ParseFrameText(std::string_view text) {
  const size_t hash = text.find('#');
  if (hash == std::string_view::npos) return MakeError("no '#' between id and data in '" + std::string(text) + "'");
  const std::string_view id_text = text.substr(0, hash);
  if (id_text.size() != 3 && id_text.size() != 8) {
    return MakeError("id '" + std::string(id_text) + "' must have 3 (standard) or 8 (extended) hex digits");
  }
  uint32_t id = 0;
  for (char c : id_text) {
    const int v = HexValue(c);
    if (v < 0) return MakeError("id '" + std::string(id_text) + "' is not hex");
    id = id << 4 | static_cast<uint32_t>(v);
  }
  Frame f;
  if (id_text.size() == 8) {
    // As candump prints it: CAN_ERR_FLAG and the 29 class bits for an error frame, else the
    // 29-bit id (the EFF and RTR flag bits are never printed).
    constexpr uint32_t kErrFlag = 0x20000000u;
    if ((id & ~0x1FFFFFFFu) == kErrFlag) {
      f.error = true;
      id &= 0x1FFFFFFFu;
    } else if (id > 0x1FFFFFFFu) {
      return MakeError("extended id '" + std::string(id_text) + "' exceeds 29 bits (above them only CAN_ERR_FLAG 20000000)");
    }
    f.extended = !f.error;
  } else if (id > 0x7FFu) {
    return MakeError("standard id '" + std::string(id_text) + "' exceeds 11 bits");
  }
  f.id = id;
  std::string_view rest = text.substr(hash + 1);
  std::string why;
  if (!rest.empty() && rest[0] == '#') {  // CAN FD
    if (rest.size() < 2 || HexValue(rest[1]) < 0) return MakeError("CAN FD frame needs a hex flags digit after '##'");
    const int flags = HexValue(rest[1]);
    f.fd = true;
    f.fd_flags = static_cast<uint8_t>(flags);
    if (!ParseHexData(rest.substr(2), 64, &f, &why)) return MakeError(why);
    if (!IsValidFdLength(f.len)) return MakeError(std::to_string(f.len) + " bytes is not a CAN FD length");
    return f;
  }
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    f.remote = true;
    if (rest.size() >= 2) {
      const int len = HexValue(rest[1]);
      if (len < 0 || len > 8) return MakeError("remote frame length must be 0..8");
      f.len = static_cast<uint8_t>(len);
      if (rest.size() == 4 && rest[2] == '_' && len == 8) {
        const int dlc = HexValue(rest[3]);
        if (dlc < 9) return MakeError("raw DLC after '_' must be 9..F");
        f.raw_dlc = static_cast<uint8_t>(dlc);
      } else if (rest.size() > 2) {
        return MakeError("unexpected text '" + std::string(rest.substr(2)) + "' after the remote frame length");
      }
    }
    return f;
  }
  std::string_view data = rest;
  const size_t underscore = rest.find('_');
  if (underscore != std::string_view::npos) data = rest.substr(0, underscore);
  if (!ParseHexData(data, 8, &f, &why)) return MakeError(why);
  if (underscore != std::string_view::npos) {
    const std::string_view dlc_text = rest.substr(underscore + 1);
    const int dlc = dlc_text.size() == 1 ? HexValue(dlc_text[0]) : -1;
    if (f.len != 8 || dlc < 9) return MakeError("raw DLC '_" + std::string(dlc_text) + "' needs 8 data bytes and 9..F");
    f.raw_dlc = static_cast<uint8_t>(dlc);
  }
  return f;
}

namespace {

// "seconds.fraction" with 1..9 decimals, into nanoseconds.
Expected<TimeNs> ParseSecondsStamp(std::string_view stamp) {
  const size_t dot = stamp.find('.');
  if (dot == std::string_view::npos || dot == 0) return MakeError("timestamp '" + std::string(stamp) + "' is not seconds.fraction");
  const std::string_view sec_text = stamp.substr(0, dot);
  const std::string_view frac_text = stamp.substr(dot + 1);
  if (frac_text.empty() || frac_text.size() > 9) {
    return MakeError("timestamp '" + std::string(stamp) + "' must have 1 to 9 decimals");
  }
  int64_t sec = 0;
  int64_t frac = 0;
  for (char c : sec_text) {
    if (c < '0' || c > '9' || sec > 9'000'000'000LL) return MakeError("timestamp '" + std::string(stamp) + "' is not a number");
    sec = sec * 10 + (c - '0');
  }
  for (char c : frac_text) {
    if (c < '0' || c > '9') return MakeError("timestamp '" + std::string(stamp) + "' is not a number");
    frac = frac * 10 + (c - '0');
  }
  for (size_t i = frac_text.size(); i < 9; ++i) frac *= 10;
  if (sec > 9'000'000'000LL) {  // beyond int64 nanoseconds (year 2255); found by the fuzzer
    return MakeError("timestamp '" + std::string(stamp) + "' is out of range");
  }
  return sec * 1'000'000'000LL + frac;
}

// "YYYY-MM-DD HH:MM:SS.fraction" (candump -tA), local time as candump's localtime_r.
Expected<TimeNs> ParseDateStamp(std::string_view stamp) {
  auto bad = [&] { return MakeError("timestamp '" + std::string(stamp) + "' is not YYYY-MM-DD HH:MM:SS.fraction"); };
  if (stamp.size() < 21 || stamp[4] != '-' || stamp[7] != '-' || stamp[10] != ' ' || stamp[13] != ':' ||
      stamp[16] != ':' || stamp[19] != '.') {
    return bad();
  }
  auto number = [&](size_t pos, size_t n, int* out) {
    int v = 0;
    for (size_t i = pos; i < pos + n; ++i) {
      if (stamp[i] < '0' || stamp[i] > '9') return false;
      v = v * 10 + (stamp[i] - '0');
    }
    *out = v;
    return true;
  };
  std::tm tm{};
  int year = 0, month = 0;
  if (!number(0, 4, &year) || !number(5, 2, &month) || !number(8, 2, &tm.tm_mday) || !number(11, 2, &tm.tm_hour) ||
      !number(14, 2, &tm.tm_min) || !number(17, 2, &tm.tm_sec)) {
    return bad();
  }
  if (month < 1 || month > 12 || tm.tm_mday < 1 || tm.tm_mday > 31 || tm.tm_hour > 23 || tm.tm_min > 59 || tm.tm_sec > 60) {
    return bad();
  }
  tm.tm_year = year - 1900;
  tm.tm_mon = month - 1;
  tm.tm_isdst = -1;
  const std::time_t seconds = std::mktime(&tm);
  if (seconds == static_cast<std::time_t>(-1) || seconds < 0) return bad();
  Expected<TimeNs> fraction = ParseSecondsStamp("0" + std::string(stamp.substr(19)));
  if (!fraction) return bad();
  return static_cast<TimeNs>(seconds) * 1'000'000'000LL + *fraction;
}

bool IsHexText(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    if (HexValue(c) < 0) return false;
  }
  return true;
}

std::vector<std::string_view> SplitWhitespace(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

// candump's long format after the timestamp: "iface [TX|RX B|- E|-] id [len] data... [ascii|ERRORFRAME]".
Expected<TimedFrame> ParseLongFrame(std::string_view text) {
  const std::vector<std::string_view> tok = SplitWhitespace(text);
  if (tok.size() < 3) return MakeError("not a candump frame line: expected 'iface id [len] data'");
  TimedFrame out;
  out.iface = std::string(tok[0]);
  size_t i = 1;
  uint8_t fd_flags = 0;
  if (tok.size() >= 6 && (tok[1] == "TX" || tok[1] == "RX")) {  // candump -x
    if ((tok[2] != "B" && tok[2] != "-") || (tok[3] != "E" && tok[3] != "-")) {
      return MakeError("candump -x flags '" + std::string(tok[2]) + " " + std::string(tok[3]) + "' are not 'B|- E|-'");
    }
    if (tok[2] == "B") fd_flags |= Frame::kFdBrs;
    if (tok[3] == "E") fd_flags |= Frame::kFdEsi;
    i = 4;
  }
  const std::string_view id = tok[i];
  if (!IsHexText(id)) return MakeError("id '" + std::string(id) + "' is not hex");
  if (i + 1 >= tok.size()) return MakeError("no [length] after the id");
  const std::string_view len_text = tok[i + 1];
  if (len_text.size() < 3 || len_text.front() != '[' || len_text.back() != ']') {
    return MakeError("'" + std::string(len_text) + "' is not a [length]");
  }
  const std::string_view digits = len_text.substr(1, len_text.size() - 2);
  int len = 0;
  for (char c : digits) {
    if (c < '0' || c > '9' || len > 64) return MakeError("'" + std::string(len_text) + "' is not a [length]");
    len = len * 10 + (c - '0');
  }
  const bool fd = digits.size() == 2;  // candump prints "[%02d]" for CAN FD, "[%d]" for classic
  std::string frame_text(id);
  frame_text += '#';
  size_t j = i + 2;
  if (!fd && j + 1 < tok.size() + 1 && j < tok.size() && tok[j] == "remote" && j + 1 < tok.size() && tok[j + 1] == "request") {
    if (len > 8) return MakeError("remote frame length must be 0..8");
    frame_text += 'R';
    if (len > 0) frame_text += static_cast<char>('0' + len);
    j += 2;
  } else {
    if (fd) {
      frame_text += '#';
      frame_text += "0123456789ABCDEF"[fd_flags & 0xF];
    }
    for (int b = 0; b < len; ++b, ++j) {
      if (j >= tok.size()) return MakeError("[" + std::to_string(len) + "] but only " + std::to_string(b) + " data bytes");
      if (tok[j].size() != 2 || !IsHexText(tok[j])) return MakeError("'" + std::string(tok[j]) + "' is not a hex byte");
      frame_text += tok[j];
    }
  }
  if (j < tok.size()) {
    // What candump may print after the data: -a's ASCII in quotes, or ERRORFRAME.
    const std::string_view extra = tok[j];
    const bool ascii = extra.front() == '\'' || extra.front() == '`';
    if (!ascii && !(extra == "ERRORFRAME" && j + 1 == tok.size())) {
      return MakeError("unexpected text '" + std::string(extra) + "' after the data");
    }
  }
  auto frame = ParseFrameText(frame_text);
  if (!frame) return MakeError(frame.error());
  out.frame = *frame;
  return out;
}

}  // namespace

Expected<TimedFrame> ParseCandumpLine(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
  if (line.empty() || line[0] != '(') return MakeError("line does not start with '(timestamp)'");
  const size_t close = line.find(')');
  if (close == std::string_view::npos) return MakeError("no ')' after the timestamp");
  Expected<TimeNs> t_ns = ParseSecondsStamp(line.substr(1, close - 1));
  if (!t_ns) return MakeError(t_ns.error());
  TimedFrame out;
  out.t_ns = *t_ns;
  std::string_view rest = line.substr(close + 1);
  if (rest.empty() || rest[0] != ' ') return MakeError("no space after the timestamp");
  // candump pads the name on the left to the longest interface it records ("%*s"): "(t)  can0 ...".
  while (!rest.empty() && rest[0] == ' ') rest.remove_prefix(1);
  const size_t space = rest.find(' ');
  if (space == std::string_view::npos || space == 0) return MakeError("no interface name before the frame");
  out.iface = std::string(rest.substr(0, space));
  std::string_view frame_text = rest.substr(space + 1);
  // Newer candump may append a direction (" T" / " R"); accept and ignore it.
  const size_t trailing = frame_text.find(' ');
  if (trailing != std::string_view::npos) {
    const std::string_view extra = frame_text.substr(trailing + 1);
    if (extra != "T" && extra != "R") return MakeError("unexpected text '" + std::string(extra) + "' after the frame");
    frame_text = frame_text.substr(0, trailing);
  }
  auto frame = ParseFrameText(frame_text);
  if (!frame) return MakeError(frame.error());
  out.frame = *frame;
  return out;
}

const char* ToString(CandumpFormat format) {
  switch (format) {
    case CandumpFormat::kLog: return "candump -L";
    case CandumpFormat::kLong: return "candump (no timestamp)";
    case CandumpFormat::kLongTime: return "candump -ta";
    case CandumpFormat::kLongDate: return "candump -tA";
  }
  return "?";
}

Expected<ParsedCandumpLine> ParseAnyCandumpLine(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
  ParsedCandumpLine out;
  std::string_view rest = line;
  if (!line.empty() && line[0] == '(') {
    const size_t close = line.find(')');
    if (close == std::string_view::npos) return MakeError("no ')' after the timestamp");
    const std::string_view stamp = line.substr(1, close - 1);
    rest = line.substr(close + 1);
    // The long formats have a "[length]" column; -L has "id#data".
    const std::vector<std::string_view> tok = SplitWhitespace(rest);
    const bool long_format = std::any_of(tok.begin(), tok.end(), [](std::string_view t) {
      return t.size() >= 3 && t.front() == '[' && t.back() == ']';
    });
    if (!long_format) {
      Expected<TimedFrame> tf = ParseCandumpLine(line);
      if (!tf) return MakeError(tf.error());
      out.frame = std::move(tf).value();
      out.format = CandumpFormat::kLog;
      return out;
    }
    const bool date = stamp.find(' ') != std::string_view::npos || stamp.find('-') != std::string_view::npos;
    Expected<TimeNs> t_ns = date ? ParseDateStamp(stamp) : ParseSecondsStamp(stamp);
    if (!t_ns) return MakeError(t_ns.error());
    out.format = date ? CandumpFormat::kLongDate : CandumpFormat::kLongTime;
    Expected<TimedFrame> tf = ParseLongFrame(rest);
    if (!tf) return MakeError(tf.error());
    out.frame = std::move(tf).value();
    out.frame.t_ns = *t_ns;
    return out;
  }
  Expected<TimedFrame> tf = ParseLongFrame(rest);
  if (!tf) return MakeError(tf.error());
  out.frame = std::move(tf).value();
  out.format = CandumpFormat::kLong;
  return out;
}

namespace {

constexpr char kHexDigits[] = "0123456789ABCDEF";

// Appends v as `digits` decimal digits, zero-padded (v must fit).
void AppendDecimal(std::string* s, uint64_t v, int digits) {
  char buf[20];
  for (int i = digits - 1; i >= 0; --i, v /= 10) buf[i] = static_cast<char>('0' + v % 10);
  s->append(buf, static_cast<size_t>(digits));
}

void AppendHex(std::string* s, uint32_t v, int digits) {
  char buf[8];
  for (int i = digits - 1; i >= 0; --i, v >>= 4) buf[i] = kHexDigits[v & 0xF];
  s->append(buf, static_cast<size_t>(digits));
}

}  // namespace

std::string FormatCandumpLine(const TimedFrame& f, int decimals) {
  // By hand rather than snprintf: a replay writes hundreds of thousands of lines a second.
  std::string s;
  s.reserve(40 + f.iface.size() + 2 * f.frame.len);
  const int64_t sec = f.t_ns / 1'000'000'000LL;
  const int64_t ns = f.t_ns % 1'000'000'000LL;
  if (f.t_ns < 0 || sec >= 10'000'000'000LL) {
    char stamp[48];  // outside candump's range: as printf would have it
    std::snprintf(stamp, sizeof(stamp), "(%010lld.%0*lld) ", static_cast<long long>(sec), decimals == 9 ? 9 : 6,
                  static_cast<long long>(decimals == 9 ? ns : ns / 1000));
    s += stamp;
  } else {
    s += '(';
    AppendDecimal(&s, static_cast<uint64_t>(sec), 10);
    s += '.';
    if (decimals == 9) AppendDecimal(&s, static_cast<uint64_t>(ns), 9);
    else AppendDecimal(&s, static_cast<uint64_t>(ns / 1000), 6);
    s += ") ";
  }
  s += f.iface;
  s += ' ';
  const Frame& fr = f.frame;
  if (fr.error) AppendHex(&s, fr.id | 0x20000000u, 8);
  else AppendHex(&s, fr.id, fr.extended ? 8 : 3);
  s += '#';
  if (fr.fd) {
    s += '#';
    s += kHexDigits[fr.fd_flags & 0xF];
  } else if (fr.remote) {
    s += 'R';
    if (fr.len > 0) s += kHexDigits[fr.len & 0xF];
    if (fr.len == 8 && fr.raw_dlc > 8) {
      s += '_';
      s += kHexDigits[fr.raw_dlc & 0xF];
    }
    return s;
  }
  for (uint8_t i = 0; i < fr.len; ++i) {
    s += kHexDigits[fr.data[i] >> 4];
    s += kHexDigits[fr.data[i] & 0xF];
  }
  if (!fr.fd && fr.len == 8 && fr.raw_dlc > 8) {
    s += '_';
    s += kHexDigits[fr.raw_dlc & 0xF];
  }
  return s;
}

Expected<CandumpReader> CandumpReader::Open(const std::filesystem::path& path, CandumpReaderOptions options) {
  CandumpReader r;
  r.path_ = path;
  r.options_ = options;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return MakeError(ErrorKind::kInput, "candump log '" + path.string() + "' is a directory");
  auto in = CompressedInput::Open(path);
  if (!in) return MakeError(in.kind(), "candump log: " + in.error());
  r.in_ = std::move(in).value();
  r.file_size_ = std::filesystem::file_size(path, ec);
  if (ec) r.file_size_ = 0;
  return r;
}

std::optional<TimedFrame> CandumpReader::Next() {
  if (!status_.ok()) return std::nullopt;
  // Read into a bounded buffer: a line longer than kMaxLineChars is skipped to its newline without
  // being stored (a 400 MB line without one took 500 MB of memory through std::getline).
  if (line_.size() != kMaxLineChars + 1) line_.assign(kMaxLineChars + 1, '\0');
  for (;;) {
    in_->getline(line_.data(), static_cast<std::streamsize>(line_.size()));
    if (in_->bad()) break;
    const std::streamsize got = in_->gcount();
    bool too_long = false, cut = false;
    std::size_t len = 0;
    if (in_->fail() && !in_->eof()) {  // kMaxLineChars stored and no newline yet
      too_long = true;
      len = kMaxLineChars;
      in_->clear();
      in_->ignore(std::numeric_limits<std::streamsize>::max(), '\n');
      cut = in_->eof();
    } else if (in_->eof()) {
      if (got == 0) break;  // the end
      cut = true;           // the last line, without its newline
      len = static_cast<std::size_t>(got);
    } else {
      len = static_cast<std::size_t>(got) - 1;  // got counts the newline
    }
    ++line_number_;
    const std::string_view line(line_.data(), len);
    if (cut) {
      // No newline after it: the log was cut while this line was written.
      truncated_last_line_ = true;
      last_error_ = path_.string() + ":" + std::to_string(line_number_) + ": the last line has no newline (a cut log): not read as a frame";
      break;
    }
    // As canplayer: only a line that starts with '(' is a frame; DROPCOUNT lines, comments and
    // blank lines are not. With any_format, a line of candump's default format (it starts with a
    // space, then the interface) is a frame without a time: malformed, not skipped.
    if (line.empty() || line[0] != '(') {
      const bool untimed_frame = options_.any_format && !too_long && line.size() > 1 && line[0] == ' ' &&
                                 ParseAnyCandumpLine(line).has_value();
      if (!untimed_frame) {
        ++skipped_lines_;
        continue;
      }
    }
    Expected<TimedFrame> parsed = MakeError(ErrorKind::kInput, "");
    if (too_long) {
      parsed = MakeError(ErrorKind::kInput, "line longer than " + std::to_string(kMaxLineChars) + " characters: not a candump frame");
    } else {
      // -L first: the replay's hot path, without the other formats' tokenising (it allocates).
      parsed = line[0] == '(' ? ParseCandumpLine(line) : Expected<TimedFrame>(MakeError(ErrorKind::kInput, ""));
      if (!parsed && options_.any_format) {
        if (Expected<ParsedCandumpLine> any = ParseAnyCandumpLine(line); !any) {
          parsed = MakeError(ErrorKind::kInput, any.error());
        } else if (!any->has_timestamp()) {
          parsed = MakeError(ErrorKind::kInput, "a frame without a timestamp (candump's default format): record with candump -L");
        } else {
          parsed = std::move(any->frame);
        }
      }
    }
    if (parsed) return std::move(parsed).value();
    ++bad_lines_;
    last_error_ = path_.string() + ":" + std::to_string(line_number_) + ": " + parsed.error();
    if (!options_.skip_bad_lines) {
      status_ = MakeError(ErrorKind::kInput, last_error_);
      return std::nullopt;
    }
  }
  if (!in_->error().empty()) {
    status_ = MakeError(ErrorKind::kInput, path_.string() + ":" + std::to_string(line_number_ + 1) + ": " + in_->error());
  } else if (in_->bad()) {
    status_ = MakeError(path_.string() + ":" + std::to_string(line_number_ + 1) + ": read error");
  }
  return std::nullopt;
}

Expected<CandumpWriter> CandumpWriter::Create(const std::filesystem::path& path, int decimals) {
  CandumpWriter w;
  w.path_ = path;
  w.decimals_ = decimals;
  w.partial_path_ = path;
  w.partial_path_ += ".partial";
  w.out_ = std::make_unique<std::ofstream>(w.partial_path_, std::ios::trunc);
  if (!*w.out_) return MakeError("cannot create candump log '" + w.partial_path_.string() + "'");
  return w;
}

CandumpWriter::~CandumpWriter() {
  if (!out_) return;  // closed (or moved from)
  out_->close();
  std::error_code ec;
  std::filesystem::remove(partial_path_, ec);
}

void CandumpWriter::Write(const TimedFrame& frame) { *out_ << FormatCandumpLine(frame, decimals_) << '\n'; }

Status CandumpWriter::Close() {
  if (!out_) return Status::Ok();
  out_->flush();
  const bool ok = static_cast<bool>(*out_);
  out_->close();
  out_.reset();
  std::error_code ec;
  if (!ok) {
    std::filesystem::remove(partial_path_, ec);
    return MakeError("write error on '" + partial_path_.string() + "'");
  }
  std::filesystem::rename(partial_path_, path_, ec);
  if (ec) return MakeError("cannot move '" + partial_path_.string() + "' to '" + path_.string() + "': " + ec.message());
  return Status::Ok();
}

}  // namespace rimodo::can
