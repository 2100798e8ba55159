#include "can/candump_log.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace rimodo::can {
namespace {

// A temporary log file with the given lines, removed when it goes out of scope.
class TempLog {
 public:
  TempLog(const std::string& name, const std::vector<std::string>& lines)
      : path_(std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".log")) {
    std::ofstream out(path_, std::ios::binary);
    for (const std::string& l : lines) out << l << '\n';
  }
  ~TempLog() { std::filesystem::remove(path_); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// The number of decimals of a line's timestamp ("(1.000000) ..." has 6).
int Decimals(const std::string& line) { return static_cast<int>(line.find(')') - line.find('.') - 1); }

TEST(CandumpLog, ParsesAClassicFrameLine) {
  auto r = ParseCandumpLine("(1670001953.613500) can0 123#DEADBEEF");
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->t_ns, 1670001953613500000LL);
  EXPECT_EQ(r->iface, "can0");
  EXPECT_EQ(r->frame.id, 0x123u);
  EXPECT_FALSE(r->frame.extended);
  ASSERT_EQ(r->frame.len, 4);
  EXPECT_EQ(r->frame.data[0], 0xDE);
  EXPECT_EQ(r->frame.data[3], 0xEF);
}

TEST(CandumpLog, ParsesNineDecimalTimestampsToTheNanosecond) {
  auto r = ParseCandumpLine("(0000000001.000000123) vcan0 123#");
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->t_ns, 1000000123LL);
  EXPECT_EQ(r->frame.len, 0);
}

// Found by tests/fuzz/candump_line_fuzzer: seconds * 1e9 overflowed int64 (undefined behaviour).
TEST(CandumpLog, RejectsTimestampsBeyondTheNanosecondRange) {
  auto r = ParseCandumpLine("(16167001953.618200) can0 540#D9");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("out of range"), std::string::npos) << r.error();
  EXPECT_TRUE(ParseCandumpLine("(9000000000.000000) can0 540#D9"));
}

TEST(CandumpLog, TellsExtendedIdsByTheirEightDigits) {
  auto r = ParseCandumpLine("(1.000000) can1 00000123#01");
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->frame.extended);
  EXPECT_EQ(r->frame.id, 0x123u);
}

TEST(CandumpLog, ParsesCanFdFlagsAndLength) {
  auto r = ParseCandumpLine("(1.000000) can0 124##3001122334455667788990011");
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->frame.fd);
  EXPECT_TRUE(r->frame.brs());
  EXPECT_TRUE(r->frame.esi());
  EXPECT_EQ(r->frame.len, 12);
}

TEST(CandumpLog, ParsesRemoteFramesWithAndWithoutLength) {
  auto r = ParseCandumpLine("(1.000000) can0 123#R");
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->frame.remote);
  EXPECT_EQ(r->frame.len, 0);
  r = ParseCandumpLine("(1.000000) can0 123#R5");
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->frame.len, 5);
}

TEST(CandumpLog, KeepsARawDlcAboveEight) {
  auto r = ParseCandumpLine("(1.000000) can0 123#1122334455667788_C");
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->frame.raw_dlc, 12);
  EXPECT_EQ(FormatCandumpLine(*r), "(0000000001.000000) can0 123#1122334455667788_C");
}

TEST(CandumpLog, ExplainsWhatIsWrongWithABadLine) {
  EXPECT_NE(ParseCandumpLine("1.0 can0 123#00").error().find("timestamp"), std::string::npos);
  EXPECT_NE(ParseCandumpLine("(1.000000) can0 1234#00").error().find("3 (standard) or 8"), std::string::npos);
  EXPECT_NE(ParseCandumpLine("(1.000000) can0 123#0").error().find("odd number"), std::string::npos);
  EXPECT_NE(ParseCandumpLine("(1.000000) can0 123#001122334455667788").error().find("more than 8"), std::string::npos);
  EXPECT_NE(ParseCandumpLine("(1.000000) can0 800#00").error().find("11 bits"), std::string::npos);
  EXPECT_NE(ParseCandumpLine("(1.000000) can0 123##0000102030405060708").error().find("CAN FD length"),
            std::string::npos);
}

TEST(CandumpLog, FormatsWhatItParsesByteForByte) {
  for (const char* line : {"(1670001953.613500) can0 123#DEADBEEF", "(0000000001.000000) can1 1FFFFFFF#",
                           "(0000000002.500000) vcan0 301##1001122334455667788990011",
                           "(0000000002.600000) vcan0 301##5001122334455667788990011", "(0000000003.000001) can0 7FF#R8",
                           "(0000000004.000000) can0 20000004#0000080000000000"}) {
    auto r = ParseCandumpLine(line);
    ASSERT_TRUE(r) << line << ": " << r.error();
    EXPECT_EQ(FormatCandumpLine(*r), line);
  }
}

TEST(CandumpLog, WriterOutputIsReadBackIdentically) {
  const auto path = std::filesystem::temp_directory_path() / "rimodo_candump_writer_test.log";
  auto writer = CandumpWriter::Create(path);
  ASSERT_TRUE(writer) << writer.error();
  TimedFrame tf;
  tf.t_ns = 1234567890123456000LL;
  tf.iface = "vcan0";
  tf.frame.id = 0x300;
  tf.frame.len = 2;
  tf.frame.data[0] = 0xAB;
  tf.frame.data[1] = 0xCD;
  writer->Write(tf);
  ASSERT_TRUE(writer->Close().ok());
  auto reader = CandumpReader::Open(path);
  ASSERT_TRUE(reader);
  auto back = reader->Next();
  ASSERT_TRUE(back);
  EXPECT_EQ(back->t_ns, tf.t_ns);
  EXPECT_EQ(back->iface, tf.iface);
  EXPECT_EQ(back->frame, tf.frame);
  std::filesystem::remove(path);
}

TEST(CandumpLog, ReformatsEveryNotationByteForByte) {
  for (const std::string line : {
           "(1670001953.613500) can0 123#DEADBEEF",              // standard id, 3 digits
           "(1670001953.613500) can0 000#",                      // no data
           "(1670001953.613500) can0 12345678#0011223344556677",  // extended id, 8 digits
           "(1670001953.613500) can0 00000001#",                 // extended although it fits 11 bits
           "(1670001953.613500123) can0 123#01",                 // 9 decimals
           "(0000000000.000000000) can0 123#01",
           "(1670001953.613500) can0 123#R",                     // remote
           "(1670001953.613500) can0 123#R3",                    // remote with a length
           "(1670001953.613500) can0 1ABCDEF0#R8",
           "(1670001953.613500) can0 123#R8_9",                  // remote with a raw DLC
           "(1670001953.613500) can0 123#R8_F",
           "(1670001953.613500) can0 123#1122334455667788_9",    // classic with a raw DLC
           "(1670001953.613500) can0 123#1122334455667788_F",
           "(1670001953.613500) can0 123##0",                    // CAN FD, no data
           "(1670001953.613500) can0 123##1DEADBEEF",
           "(1670001953.613500) can0 12345678##F00112233445566778899AABBCCDDEEFF",
           "(1670001953.613500) can0 20000004#0000080000000000",  // error frame
           "(1670001953.613500) can0 3FFFFFFF#",
           "(1670001953.613500) a_long_iface_name 7FF#FF",
       }) {
    auto r = ParseCandumpLine(line);
    ASSERT_TRUE(r) << line << ": " << r.error();
    EXPECT_EQ(FormatCandumpLine(*r, Decimals(line)), line);
  }
}

TEST(CandumpLog, KeepsEveryFdFlagsNibbleExactly) {
  for (int flags = 0; flags < 16; ++flags) {
    const std::string line = std::string("(0000000001.000000) can0 123##") + "0123456789ABCDEF"[flags] + "0102";
    auto r = ParseCandumpLine(line);
    ASSERT_TRUE(r) << line << ": " << r.error();
    EXPECT_TRUE(r->frame.fd);
    EXPECT_EQ(r->frame.fd_flags, flags);
    EXPECT_EQ(r->frame.brs(), (flags & 1) != 0);
    EXPECT_EQ(r->frame.esi(), (flags & 2) != 0);
    EXPECT_EQ(FormatCandumpLine(*r), line);
  }
}

TEST(CandumpLog, TellsErrorFramesByTheErrorFlagInAnEightDigitId) {
  auto r = ParseCandumpLine("(1.000000) can0 20000004#0000080000000000");
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->frame.error);
  EXPECT_FALSE(r->frame.extended);
  EXPECT_EQ(r->frame.id, 0x4u);  // the error class, CAN_ERR_CRTL
  EXPECT_EQ(r->frame.len, 8);
  EXPECT_EQ(r->frame.data[2], 0x08);
}

TEST(CandumpLog, ReadsTheRawDlcOfARemoteFrame) {
  auto r = ParseCandumpLine("(1.000000) can0 123#R8_C");
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->frame.remote);
  EXPECT_EQ(r->frame.len, 8);
  EXPECT_EQ(r->frame.raw_dlc, 12);
}

// candump -L can0 vcan10 prints "%*s" with the longest name's width: "(t)   can0 ..." and "(t) vcan10 ...".
TEST(CandumpLog, ParsesInterfaceNamesPaddedToTheLongestAsCandumpPrintsThem) {
  for (const char* line : {"(1670001953.613500)  can0 123#01", "(1670001953.613500)      can0 123#01",
                           "(1670001953.613500)  can0 123#01 R"}) {
    auto r = ParseCandumpLine(line);
    ASSERT_TRUE(r) << line << ": " << r.error();
    EXPECT_EQ(r->iface, "can0") << line;
    EXPECT_EQ(FormatCandumpLine(*r), "(1670001953.613500) can0 123#01");
  }
  TempLog log("rimodo_candump_padded", {"(1670001953.613500)   can0 123#01", "(1670001953.613600) vcan10 124#02"});
  auto reader = CandumpReader::Open(log.path());
  ASSERT_TRUE(reader) << reader.error();
  auto a = reader->Next();
  auto b = reader->Next();
  ASSERT_TRUE(a && b) << reader->status().message();
  EXPECT_EQ(a->iface, "can0");
  EXPECT_EQ(b->iface, "vcan10");
  EXPECT_FALSE(reader->Next());
  EXPECT_FALSE(reader->failed());
}

// Newer candump -x appends the direction; it is accepted and dropped.
TEST(CandumpLog, AcceptsAndIgnoresTheDirectionSuffix) {
  for (const char* suffix : {" R", " T"}) {
    auto with = ParseCandumpLine(std::string("(1.000000) can0 123##1AABB") + suffix);
    ASSERT_TRUE(with) << with.error();
    auto without = ParseCandumpLine("(1.000000) can0 123##1AABB");
    EXPECT_EQ(with->frame, without->frame);
    EXPECT_EQ(with->iface, "can0");
    EXPECT_EQ(FormatCandumpLine(*with), "(0000000001.000000) can0 123##1AABB");
  }
}

TEST(CandumpLog, MalformedLinesSayWhatIsWrong) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"(1.000000) can0 123#0G", "'0G' is not a hex byte"},
      {"(1.000000) can0 X23#00", "is not hex"},
      {"(1.000000) can0 1234#00", "3 (standard) or 8 (extended)"},
      {"(1.000000) can0 12#00", "3 (standard) or 8 (extended)"},
      {"(1.0000000000) can0 123#00", "1 to 9 decimals"},
      {"(1.) can0 123#00", "1 to 9 decimals"},
      {"(1.000000) can0 123##100112233445566778899AABBCC", "13 bytes is not a CAN FD length"},
      {"(1.000000) can0 123##", "hex flags digit"},
      {"(1.000000) can0 123##G00", "hex flags digit"},
      {"(1.000000) can0 40000000#00", "exceeds 29 bits"},
      {"(1.000000) can0 60000004#00", "exceeds 29 bits"},
      {"(1.000000) can0 800#00", "11 bits"},
      {"(1.000000) 123#00", "no interface name"},
      {"(1.000000)  123#00", "no interface name"},
      {"(1.000000)", "no space after the timestamp"},
      {"(1.000000)can0 123#00", "no space after the timestamp"},
      {"(1.000000 can0 123#00", "no ')'"},
      {"(1x000000) can0 123#00", "seconds.fraction"},
      {"(1.00000x) can0 123#00", "not a number"},
      {"(1.000000) can0 12300", "no '#'"},
      {"(1.000000) can0 123#0", "odd number"},
      {"(1.000000) can0 123#001122334455667788", "more than 8"},
      {"(1.000000) can0 123#R9", "remote frame length"},
      {"(1.000000) can0 123#R8_5", "9..F"},
      {"(1.000000) can0 123#R8_CX", "unexpected text '_CX'"},
      {"(1.000000) can0 123#R5_C", "unexpected text '_C'"},
      {"(1.000000) can0 123#11223344556677_C", "needs 8 data bytes"},
      {"(1.000000) can0 123#1122334455667788_8", "9..F"},
      {"(1.000000) can0 123#1122334455667788_CC", "9..F"},
      {"(1.000000) can0 123#00 X", "unexpected text 'X'"},
  };
  for (const auto& [line, why] : cases) {
    auto r = ParseCandumpLine(line);
    ASSERT_FALSE(r) << line << " parsed";
    EXPECT_NE(r.error().find(why), std::string::npos) << line << ": " << r.error();
    // In a log, after a good line: the error names the file and line 2.
    TempLog log("rimodo_candump_malformed", {"(1.000000) can0 123#01", line, "(3.000000) can0 123#03"});
    auto reader = CandumpReader::Open(log.path());
    ASSERT_TRUE(reader) << reader.error();
    EXPECT_TRUE(reader->Next());
    EXPECT_FALSE(reader->Next()) << line;
    ASSERT_TRUE(reader->failed()) << line;
    EXPECT_EQ(reader->status().message(), log.path().string() + ":2: " + r.error());
    EXPECT_EQ(reader->status().kind(), ErrorKind::kInput) << line << ": the input data's fault (exit code 4)";
  }
}

TEST(CandumpLog, ReaderSkipsAndCountsLinesThatAreNotFrames) {
  TempLog log("rimodo_candump_skipped", {
                                            "(1.000000) can0 123#01",
                                            "DROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 3)",
                                            "",
                                            "# a comment",
                                            " (2.000000) can0 123#02",  // canplayer ignores it too
                                            "\r",
                                            "(3.000000) can0 124#03",
                                        });
  auto reader = CandumpReader::Open(log.path());
  ASSERT_TRUE(reader) << reader.error();
  auto a = reader->Next();
  auto b = reader->Next();
  ASSERT_TRUE(a && b) << reader->status().message();
  EXPECT_EQ(a->frame.data[0], 0x01);
  EXPECT_EQ(b->frame.data[0], 0x03);
  EXPECT_FALSE(reader->Next());
  EXPECT_FALSE(reader->failed()) << reader->status().message();
  EXPECT_EQ(reader->skipped_lines(), 5u);
  EXPECT_EQ(reader->bad_lines(), 0u);
  EXPECT_EQ(reader->lines_read(), 7u);
}

TEST(CandumpLog, ReaderStopsAtTheFirstMalformedLineAndSaysFileAndLine) {
  TempLog log("rimodo_candump_stop", {"(1.000000) can0 123#01", "DROPCOUNT: dropped 1 CAN frame on 'can0' socket",
                                      "(garbage) can0 12#", "(4.000000) can0 124#04", "(oops"});
  auto reader = CandumpReader::Open(log.path());
  ASSERT_TRUE(reader) << reader.error();
  EXPECT_TRUE(reader->Next());
  EXPECT_FALSE(reader->Next());
  ASSERT_TRUE(reader->failed());
  EXPECT_NE(reader->status().message().find(log.path().string() + ":3: "), std::string::npos)
      << reader->status().message();
  EXPECT_FALSE(reader->Next()) << "a failed reader stays stopped";
  EXPECT_EQ(reader->lines_read(), 3u);
  EXPECT_EQ(reader->bad_lines(), 1u);
  EXPECT_EQ(reader->skipped_lines(), 1u);
}

TEST(CandumpLog, ReaderCanSkipAndCountMalformedLinesInstead) {
  TempLog log("rimodo_candump_skip_bad", {"(1.000000) can0 123#01", "garbage", "(garbage) can0 12#",
                                          "(2.000000) can0 124#02", "(3.000000) can0 1234#03"});
  auto reader = CandumpReader::Open(log.path(), {.skip_bad_lines = true});
  ASSERT_TRUE(reader) << reader.error();
  auto a = reader->Next();
  auto b = reader->Next();
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->frame.id, 0x123u);
  EXPECT_EQ(b->frame.id, 0x124u);
  EXPECT_FALSE(reader->Next());
  EXPECT_FALSE(reader->failed());
  EXPECT_EQ(reader->bad_lines(), 2u);
  EXPECT_EQ(reader->skipped_lines(), 1u);
  EXPECT_NE(reader->last_error().find(log.path().string() + ":5:"), std::string::npos) << reader->last_error();
}

// tests/vcan/candump_notations.log is played through can-utils by tests/vcan/candump_compat_test.sh
// as "a log rimodo's writer wrote": it must be exactly that.
TEST(CandumpLog, TheNotationsLogPlayedThroughCanUtilsIsWhatTheWriterWrites) {
  const std::filesystem::path path = std::filesystem::path(RIMODO_SOURCE_DIR) / "tests/vcan/candump_notations.log";
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::string line;
  int lines = 0, fd_flags_seen = 0;
  bool remote = false, raw_dlc = false, error = false, extended = false;
  while (std::getline(in, line)) {
    ++lines;
    auto r = ParseCandumpLine(line);
    ASSERT_TRUE(r) << path.string() << ":" << lines << ": " << r.error();
    EXPECT_EQ(FormatCandumpLine(*r), line) << path.string() << ":" << lines;
    if (r->frame.fd) fd_flags_seen |= 1 << r->frame.fd_flags;
    remote |= r->frame.remote;
    raw_dlc |= r->frame.raw_dlc != 0;
    error |= r->frame.error;
    extended |= r->frame.extended;
  }
  EXPECT_EQ(fd_flags_seen, 0xFFFF) << "every FD flags nibble";
  EXPECT_TRUE(remote && raw_dlc && error && extended);
}

// A random frame of any kind candump prints, valid as the kernel would deliver it.
TimedFrame RandomFrame(std::mt19937_64& rng, int decimals) {
  static constexpr uint8_t kFdLengths[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  static const char* const kIfaces[] = {"can0", "vcan1", "can_fd10", "x"};
  auto below = [&rng](uint64_t n) { return rng() % n; };
  TimedFrame tf;
  tf.t_ns = static_cast<int64_t>(below(9'000'000'001ULL)) * 1'000'000'000LL + static_cast<int64_t>(below(1'000'000'000));
  if (decimals == 6) tf.t_ns -= tf.t_ns % 1000;
  tf.iface = kIfaces[below(4)];
  Frame& f = tf.frame;
  f.extended = below(2) == 1;
  f.id = static_cast<uint32_t>(below(f.extended ? 0x20000000u : 0x800u));
  switch (below(5)) {
    case 0:  // classic
      f.len = static_cast<uint8_t>(below(9));
      break;
    case 1:  // classic with a raw DLC
      f.len = 8;
      f.raw_dlc = static_cast<uint8_t>(9 + below(7));
      break;
    case 2:  // remote, maybe with a length, maybe with a raw DLC
      f.remote = true;
      f.len = static_cast<uint8_t>(below(9));
      if (f.len == 8 && below(2) == 1) f.raw_dlc = static_cast<uint8_t>(9 + below(7));
      return tf;
    case 3:  // CAN FD, any flags
      f.fd = true;
      f.fd_flags = static_cast<uint8_t>(below(16));
      f.len = kFdLengths[below(16)];
      break;
    default:  // error frame: the class bits in the id
      f.error = true;
      f.extended = false;
      f.id = static_cast<uint32_t>(below(0x20000000u));
      f.len = static_cast<uint8_t>(below(9));
      break;
  }
  for (uint8_t i = 0; i < f.len; ++i) f.data[i] = static_cast<uint8_t>(below(256));
  return tf;
}

TEST(CandumpLog, RandomFramesOfEveryKindRoundTripThroughTheTextExactly) {
  std::mt19937_64 rng(20201115);
  for (int i = 0; i < 20000; ++i) {
    const int decimals = i % 2 == 0 ? 6 : 9;
    const TimedFrame tf = RandomFrame(rng, decimals);
    const std::string line = FormatCandumpLine(tf, decimals);
    auto back = ParseCandumpLine(line);
    ASSERT_TRUE(back) << line << ": " << back.error();
    ASSERT_EQ(back->frame, tf.frame) << line;
    ASSERT_EQ(back->t_ns, tf.t_ns) << line;
    ASSERT_EQ(back->iface, tf.iface) << line;
    ASSERT_EQ(FormatCandumpLine(*back, decimals), line);
  }
}

TEST(CandumpLog, WriterWritesNineDecimalsWhenAsked) {
  TempLog log("rimodo_candump_nine", {});
  auto writer = CandumpWriter::Create(log.path(), 9);
  ASSERT_TRUE(writer) << writer.error();
  TimedFrame tf;
  tf.t_ns = 1'000'000'123LL;
  tf.iface = "can0";
  tf.frame.id = 0x1;
  writer->Write(tf);
  ASSERT_TRUE(writer->Close().ok());
  std::ifstream in(log.path());
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "(0000000001.000000123) can0 001#");
}

TEST(CandumpLog, ReaderTakesALastLineWithoutItsNewlineForACutLogNotAFrame) {
  // "(1.000000) can0 123#1122" cut from "...#11223344": it would parse as a 2-byte frame.
  const auto path = std::filesystem::temp_directory_path() / ("rimodo_cut_" + std::to_string(::getpid()) + ".log");
  {
    std::ofstream out(path, std::ios::binary);
    out << "(0.500000) can0 123#11223344\n(1.000000) can0 123#1122";
  }
  auto reader = CandumpReader::Open(path);
  ASSERT_TRUE(reader) << reader.error();
  int frames = 0;
  while (auto f = reader->Next()) {
    ++frames;
    EXPECT_EQ(f->frame.len, 4);
  }
  EXPECT_EQ(frames, 1);
  EXPECT_FALSE(reader->failed());
  EXPECT_TRUE(reader->truncated_last_line());
  EXPECT_NE(reader->last_error().find(":2: the last line has no newline"), std::string::npos) << reader->last_error();
  std::filesystem::remove(path);
}

TEST(CandumpLog, ReaderSaysADirectoryIsOneInsteadOfCrashing) {
  auto reader = CandumpReader::Open(std::filesystem::temp_directory_path());
  ASSERT_FALSE(reader);
  EXPECT_NE(reader.error().find("is a directory"), std::string::npos) << reader.error();
}

TEST(CandumpLog, WriterLeavesNoCompleteLookingLogUntilItIsClosed) {
  const auto dir = std::filesystem::temp_directory_path();
  const auto path = dir / ("rimodo_partial_" + std::to_string(::getpid()) + ".log");
  auto partial = path;
  partial += ".partial";
  TimedFrame tf;
  tf.frame.id = 0x123;
  tf.frame.len = 1;
  {
    auto w = CandumpWriter::Create(path);
    ASSERT_TRUE(w) << w.error();
    w->Write(tf);
    EXPECT_FALSE(std::filesystem::exists(path)) << "a run still writing (or killed) leaves no PATH";
    EXPECT_TRUE(std::filesystem::exists(partial));
  }  // destroyed without Close(): a failed run
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(partial));
  auto w = CandumpWriter::Create(path);
  ASSERT_TRUE(w);
  w->Write(tf);
  ASSERT_TRUE(w->Close().ok());
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(partial));
  std::filesystem::remove(path);
}

TEST(CandumpLog, ReaderSkipsALineTooLongToBeAFrameWithoutStoringItAndGoesOn) {
  // 10 MB without a newline between two frames: a malformed line (not kept whole in memory).
  const auto path = std::filesystem::temp_directory_path() / ("rimodo_long_" + std::to_string(::getpid()) + ".log");
  {
    std::ofstream out(path, std::ios::binary);
    out << "(0.500000) can0 123#11\n(" << std::string(10'000'000, '1') << "\n";
    out << "(1.000000) can0 124#" << std::string(128, 'A') << "\n";  // a 64-byte FD frame is no problem
    out << "(1.500000) can0 125##1" << std::string(128, '0') << "\n";
  }
  auto reader = CandumpReader::Open(path, {.skip_bad_lines = true});
  ASSERT_TRUE(reader) << reader.error();
  std::vector<uint32_t> ids;
  while (auto f = reader->Next()) ids.push_back(f->frame.id);
  EXPECT_FALSE(reader->failed());
  EXPECT_EQ(reader->bad_lines(), 2u) << reader->last_error();  // the long one, and 124#: 64 bytes need FD's ##
  EXPECT_EQ(ids, (std::vector<uint32_t>{0x123, 0x125}));
  EXPECT_FALSE(reader->truncated_last_line());
  auto strict = CandumpReader::Open(path);
  ASSERT_TRUE(strict);
  ASSERT_TRUE(strict->Next());
  EXPECT_FALSE(strict->Next());
  EXPECT_NE(strict->status().message().find(":2: line longer than 4096 characters"), std::string::npos) << strict->status().message();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace rimodo::can

namespace rimodo::can {
namespace {

TEST(CandumpFormats, ReadsTimestampsWithAnyNumberOfDecimalsUpToNine) {
  for (const auto& [line, t_ns] : std::vector<std::pair<std::string, TimeNs>>{
           {"(12.5) can0 123#00", 12'500'000'000LL},
           {"(12.125) can0 123#00", 12'125'000'000LL},
           {"(12.1234567) can0 123#00", 12'123'456'700LL}}) {
    auto tf = ParseCandumpLine(line);
    ASSERT_TRUE(tf) << line << ": " << tf.error();
    EXPECT_EQ(tf->t_ns, t_ns) << line;
  }
}

TEST(CandumpFormats, ReadsCandumpsDefaultFormatWithoutATimestamp) {
  auto p = ParseAnyCandumpLine("  vcan0  123   [4]  DE AD BE EF");
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->format, CandumpFormat::kLong);
  EXPECT_FALSE(p->has_timestamp());
  EXPECT_EQ(p->frame.iface, "vcan0");
  EXPECT_EQ(FormatCandumpLine(p->frame), "(0000000000.000000) vcan0 123#DEADBEEF");
}

TEST(CandumpFormats, ReadsTheLongFormatWithAnAbsoluteTimestamp) {
  auto p = ParseAnyCandumpLine("(1670001953.613500)  can0  12345678   [8]  01 02 03 04 05 06 07 08");
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->format, CandumpFormat::kLongTime);
  EXPECT_EQ(p->frame.t_ns, 1670001953'613500000LL);
  EXPECT_TRUE(p->frame.frame.extended);
  EXPECT_EQ(FormatCandumpLine(p->frame), "(1670001953.613500) can0 12345678#0102030405060708");
}

TEST(CandumpFormats, ReadsTheDateFormatAsLocalTime) {
  ::setenv("TZ", "UTC", 1);
  ::tzset();
  auto p = ParseAnyCandumpLine("(2022-12-02 17:25:53.613500)  can0  123   [2]  AA BB");
  ASSERT_TRUE(p) << p.error();
  EXPECT_EQ(p->format, CandumpFormat::kLongDate);
  EXPECT_EQ(p->frame.t_ns, 1670001953'613500000LL);  // 2022-12-02T17:25:53Z
  ::setenv("TZ", "CET-1", 1);
  ::tzset();
  auto cet = ParseAnyCandumpLine("(2022-12-02 18:25:53.613500)  can0  123   [2]  AA BB");
  ASSERT_TRUE(cet) << cet.error();
  EXPECT_EQ(cet->frame.t_ns, 1670001953'613500000LL);
  ::unsetenv("TZ");
  ::tzset();
}

TEST(CandumpFormats, ReadsRemoteFdErrorAsciiAndExtraInfoColumns) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"  can0  123   [4]  remote request", "(0000000000.000000) can0 123#R4"},
      {"  can0  123   [0]  remote request", "(0000000000.000000) can0 123#R"},
      {"  can0  123  [12]  00 11 22 33 44 55 66 77 88 99 AA BB", "(0000000000.000000) can0 123##000112233445566778899AABB"},
      {"  can0  TX B E  123  [02]  AA BB", "(0000000000.000000) can0 123##3AABB"},
      {"  can0  RX - -  123   [2]  AA BB", "(0000000000.000000) can0 123#AABB"},
      {"  can0  123   [2]  41 42                     'AB'", "(0000000000.000000) can0 123#4142"},
      {"  can0  20000004   [8]  00 00 08 00 00 00 00 00   ERRORFRAME", "(0000000000.000000) can0 20000004#0000080000000000"},
  };
  for (const auto& [line, want] : cases) {
    auto p = ParseAnyCandumpLine(line);
    ASSERT_TRUE(p) << line << ": " << p.error();
    EXPECT_EQ(FormatCandumpLine(p->frame), want) << line;
  }
}

TEST(CandumpFormats, TheLogFormatReadsTheSameThroughEitherParser) {
  const std::string line = "(1670001953.613500) can0 123##1AABB";
  auto any = ParseAnyCandumpLine(line);
  ASSERT_TRUE(any) << any.error();
  EXPECT_EQ(any->format, CandumpFormat::kLog);
  EXPECT_EQ(FormatCandumpLine(any->frame), line);
}

TEST(CandumpFormats, BadLongLinesSayWhatIsWrong) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"  can0  123   [4]  DE AD BE", "only 3 data bytes"},
      {"  can0  123   [4]  DE AD BE EFF", "not a hex byte"},
      {"  can0  123   4  DE AD BE EF", "is not a [length]"},
      {"  can0  1G3   [1]  00", "not hex"},
      {"  can0  123   [1]  00 junk", "unexpected text 'junk'"},
      {"(2022-13-02 17:25:53.613500)  can0  123   [1]  00", "YYYY-MM-DD"},
      {"  can0  TX x E  123  [02]  AA BB", "-x flags"},
      {"  can0", "expected 'iface id [len] data'"},
  };
  for (const auto& [line, want] : cases) {
    auto p = ParseAnyCandumpLine(line);
    ASSERT_FALSE(p) << line;
    EXPECT_NE(p.error().find(want), std::string::npos) << line << ": " << p.error();
  }
}

TEST(CandumpFormats, TheReaderTakesTimestampedLongLinesAndRefusesUntimedOnesByLine) {
  TempLog log("formats", {"(1.500000)  can0  123   [1]  01", "  can0  123   [1]  02", "(2.000000) can0 123#03"});
  auto reader = CandumpReader::Open(log.path(), {.skip_bad_lines = true});
  ASSERT_TRUE(reader) << reader.error();
  auto a = reader->Next();
  ASSERT_TRUE(a);
  EXPECT_EQ(a->t_ns, 1'500'000'000LL);
  auto b = reader->Next();
  ASSERT_TRUE(b);
  EXPECT_EQ(b->frame.data[0], 3);
  EXPECT_FALSE(reader->Next());
  EXPECT_EQ(reader->bad_lines(), 1u);
  EXPECT_NE(reader->last_error().find(":2: a frame without a timestamp"), std::string::npos) << reader->last_error();
}

}  // namespace
}  // namespace rimodo::can
