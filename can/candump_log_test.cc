#include "can/candump_log.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace rimodo::can {
namespace {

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

TEST(CandumpLog, ReaderSkipsAndCountsBadLinesNamingFileAndLine) {
  const auto path = std::filesystem::temp_directory_path() / "rimodo_candump_reader_test.log";
  {
    std::ofstream out(path);
    out << "(1.000000) can0 123#01\n"
        << "garbage\n"
        << "\n"
        << "(2.000000) can0 124#02\n";
  }
  auto reader = CandumpReader::Open(path);
  ASSERT_TRUE(reader) << reader.error();
  auto a = reader->Next();
  auto b = reader->Next();
  auto c = reader->Next();
  ASSERT_TRUE(a && b);
  EXPECT_FALSE(c);
  EXPECT_EQ(a->frame.id, 0x123u);
  EXPECT_EQ(b->frame.id, 0x124u);
  EXPECT_EQ(reader->bad_lines(), 1u);
  EXPECT_NE(reader->last_error().find("rimodo_candump_reader_test.log:2:"), std::string::npos) << reader->last_error();
  std::filesystem::remove(path);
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

}  // namespace
}  // namespace rimodo::can
