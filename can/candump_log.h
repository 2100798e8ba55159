// candump -L log format (can-utils): "(seconds.fraction) iface frame", e.g.
//   (1670001953.613500) can0 123#DEADBEEF
//   (1670001953.613500) can0 12345678#00     extended: 8 hex digits
//   (1670001953.613500) can0 123#R           remote (optionally R{len}, R8_{dlc})
//   (1670001953.613500) can0 123##1DEADBEEF  CAN FD, one hex digit of flags 0..F (1 BRS, 2 ESI, 4 FDF)
//   (1670001953.613500) can0 123#1122334455667788_C   classic frame with raw DLC 9..15
//   (1670001953.613500) can0 20000004#0000080000000000  error frame: CAN_ERR_FLAG | class bits
//   (1670001953.613500)  can0 123#00          candump pads names to the longest one it records
//   (1670001953.613500) can0 123#00 R         newer candump -x: direction (R/T), read and ignored
// Timestamps with 6 or 9 decimals are read; 6 are written (as candump does) unless asked for 9.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "can/frame.h"
#include "common/expected.h"

namespace rimodo::can {

// Parses one log line (without the newline). The error says what is wrong with the line.
Expected<TimedFrame> ParseCandumpLine(std::string_view line);

// Parses a frame in can-utils' "123#DEADBEEF" notation (as cansend takes it).
Expected<Frame> ParseFrameText(std::string_view text);

// Formats one line, without a newline.
std::string FormatCandumpLine(const TimedFrame& frame, int decimals = 6);

struct CandumpReaderOptions {
  // false: Next() stops at the first malformed frame line and status() holds its error.
  // true: malformed frame lines are skipped and counted in bad_lines() (the last one's error is
  // kept in last_error()); status() stays ok unless reading the file fails.
  bool skip_bad_lines = false;
};

// Reads a candump -L log as canplayer does: a line that does not start with '(' is not a frame
// (candump's "DROPCOUNT: ..." lines, comments, blank lines); it is skipped and counted. A line
// that starts with '(' must be a well-formed frame line.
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

 private:
  CandumpReader() = default;
  std::filesystem::path path_;
  CandumpReaderOptions options_;
  std::unique_ptr<std::ifstream> in_;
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
