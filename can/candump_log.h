// candump -L log format (can-utils): "(seconds.fraction) iface frame", e.g.
//   (1670001953.613500) can0 123#DEADBEEF
//   (1670001953.613500) can0 12345678#00     extended: 8 hex digits
//   (1670001953.613500) can0 123#R           remote (optionally R{len}, R8_{dlc})
//   (1670001953.613500) can0 123##1DEADBEEF  CAN FD, one hex digit of flags 0..F (1 BRS, 2 ESI, 4 FDF)
//   (1670001953.613500) can0 123#1122334455667788_C   classic frame with raw DLC 9..15
//   (1670001953.613500) can0 20000004#0000080000000000  error frame: CAN_ERR_FLAG | class bits
//   (1670001953.613500)  can0 123#00          candump pads names to the longest one it records
//   (1670001953.613500) can0 123#00 R         newer candump -x: direction (R/T), read and ignored
// Timestamps with 1 to 9 decimals are read; 6 are written (as candump does) unless asked for 9.
//
// candump's other output formats are read too (ParseAnyCandumpLine), as candump prints them:
//    can0  123   [4]  DE AD BE EF                       the default: no timestamp
//   (1670001953.613500)  can0  123   [4]  DE AD BE EF   -ta (also -tz, -td: seconds since start / delta)
//   (2022-12-02 17:25:53.613500)  can0  123   [4]  ...  -tA: local date and time (TZ applies)
//    can0  12345678   [8]  ...                          extended id
//    can0  123  [12]  11 22 ...                         CAN FD (two-digit length)
//    can0  123   [4]  remote request                    remote frame
//    can0  TX B -  123  [12]  ...                       -x: direction, BRS and ESI
//    can0  123   [2]  41 42                   'AB'      -a: ASCII after the data, ignored
//    can0  20000004   [8]  00 00 ...   ERRORFRAME       error frame (-e's explanation lines start with a tab)
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "can/compressed_input.h"
#include "can/frame.h"
#include "common/expected.h"

namespace rimodo::can {

// Parses one log line (without the newline). The error says what is wrong with the line.
Expected<TimedFrame> ParseCandumpLine(std::string_view line);

enum class CandumpFormat {
  kLog,        // candump -L
  kLong,       // candump's default: no timestamp
  kLongTime,   // candump -ta / -tz / -td: (seconds.fraction)
  kLongDate,   // candump -tA: (YYYY-MM-DD HH:MM:SS.fraction), local time
};
const char* ToString(CandumpFormat format);

struct ParsedCandumpLine {
  TimedFrame frame;  // t_ns is 0 when the line has no timestamp
  CandumpFormat format = CandumpFormat::kLog;
  bool has_timestamp() const { return format != CandumpFormat::kLong; }
};

// Parses a line in any of candump's formats (above). The error says what is wrong with the line.
Expected<ParsedCandumpLine> ParseAnyCandumpLine(std::string_view line);

// Parses a frame in can-utils' "123#DEADBEEF" notation (as cansend takes it).
Expected<Frame> ParseFrameText(std::string_view text);

// Formats one line, without a newline.
std::string FormatCandumpLine(const TimedFrame& frame, int decimals = 6);

struct CandumpReaderOptions {
  // false: Next() stops at the first malformed frame line and status() holds its error.
  // true: malformed frame lines are skipped and counted in bad_lines() (the last one's error is
  // kept in last_error()); status() stays ok unless reading the file fails.
  bool skip_bad_lines = false;
  // true: candump's other timestamped formats (-ta, -tA, ...) are frames too; a frame line without
  // a timestamp (candump's default format) is then a malformed line, not a skipped one.
  bool any_format = true;
};

// Reads a candump -L log as canplayer does: a line that does not start with '(' is not a frame
// (candump's "DROPCOUNT: ..." lines, comments, blank lines); it is skipped and counted. A line
// that starts with '(' must be a well-formed frame line. The file may be gzip or zstd compressed
// (can/compressed_input.h); corrupt or cut compressed data fails the reader with its reason.
class CandumpReader {
 public:
  static Expected<CandumpReader> Open(const std::filesystem::path& path, CandumpReaderOptions options = {});

  // Next frame; nullopt at the end of the file, or at a malformed line (then failed() is true
  // and status() says "file:line: why") unless the reader skips them.
  std::optional<TimedFrame> Next();

  // Ok, or why reading stopped before the end of the file: "file:line: why".
  const Status& status() const { return status_; }
  bool failed() const { return !status_.ok(); }

  uint64_t lines_read() const { return line_number_; }
  uint64_t skipped_lines() const { return skipped_lines_; }  // lines that are not frames
  uint64_t bad_lines() const { return bad_lines_; }          // malformed frame lines
  // The longest line read (candump -L's longest, a CAN FD frame, is under 200): longer ones are
  // malformed lines, skipped without being stored.
  static constexpr std::size_t kMaxLineChars = 4096;
  // A last line without its newline: a log cut while being written. Not a frame (its payload may
  // be cut short and still parse), counted and named in last_error().
  bool truncated_last_line() const { return truncated_last_line_; }
  const std::string& last_error() const { return last_error_; }
  // How far the reader has come through the file, 0..1 (compressed files: by compressed bytes).
  double progress() const {
    return file_size_ > 0 ? static_cast<double>(in_->file_bytes_consumed()) / static_cast<double>(file_size_) : 1.0;
  }

 private:
  CandumpReader() = default;
  uint64_t file_size_ = 0;
  std::filesystem::path path_;
  CandumpReaderOptions options_;
  std::unique_ptr<CompressedInput> in_;
  uint64_t line_number_ = 0;
  uint64_t skipped_lines_ = 0;
  uint64_t bad_lines_ = 0;
  bool truncated_last_line_ = false;
  std::string last_error_;
  std::string line_;  // the line buffer, kMaxLineChars + 1 (getline's terminator)
  Status status_;
};

// Writes PATH.partial and renames it to PATH on a good Close(): a run that fails or is killed
// halfway leaves no PATH that looks complete (issue 18), only the .partial (removed when the
// writer is destroyed without Close()).
class CandumpWriter {
 public:
  static Expected<CandumpWriter> Create(const std::filesystem::path& path, int decimals = 6);
  CandumpWriter(CandumpWriter&&) = default;
  CandumpWriter& operator=(CandumpWriter&&) = default;
  ~CandumpWriter();
  void Write(const TimedFrame& frame);
  Status Close();  // flushes, renames into place; reports a write error (disk full) if one happened

 private:
  CandumpWriter() = default;
  std::filesystem::path path_, partial_path_;
  std::unique_ptr<std::ofstream> out_;
  int decimals_ = 6;
};

}  // namespace rimodo::can
