#include "service/tools/dbc_commands.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rimodo::service {
namespace {

using ::testing::HasSubstr;

constexpr char kDbc[] = R"(VERSION ""
BU_: ECU
BO_ 265 MSG: 8 ECU
 SG_ SIG : 0|16@1+ (0.5,0) [0|1000] "km/h" Vector__XXX
 SG_ GEAR : 16|2@1+ (1,0) [0|3] "" Vector__XXX
BO_ 2147484672 EXT: 2 ECU
 SG_ MUX M : 0|8@1+ (1,0) [0|0] "" Vector__XXX
 SG_ A m1 : 8|8@1- (1,0) [0|0] "" Vector__XXX
BO_ 300 BIG: 12 ECU
 SG_ X : 0|8@1+ (1,0) [0|0] "" Vector__XXX
VAL_ 265 GEAR 0 "P" 1 "R" 2 "N" 3 "D" ;
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_ "VFrameFormat" BO_ 300 14;
)";

class DbcCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("rimodo_dbc_commands_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
    dbc_ = dir_ / "test.dbc";
    std::ofstream(dbc_) << kDbc;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  int Decode(const std::string& input, bool json, bool strict = false) {
    DecodeCommandOptions o;
    o.dbcs = {dbc_};
    o.json = json;
    o.strict = strict;
    std::istringstream in(input);
    out_.str("");
    err_.str("");
    return RunDecode(o, in, out_, err_);
  }

  std::filesystem::path dir_, dbc_;
  std::ostringstream out_, err_;
};

TEST_F(DbcCommands, DecodePrintsEachFrameAsJsonWithPhysicalValues) {
  ASSERT_EQ(Decode("(1670001953.613500) can0 109#1E00030000000000\n", true), 0);
  EXPECT_EQ(out_.str(),
            "{\"t\": 1670001953.6135, \"iface\": \"can0\", \"id\": 265, \"ext\": false, \"name\": \"MSG\", "
            "\"signals\": {\"SIG\": 15, \"GEAR\": 3}}\n");
}

TEST_F(DbcCommands, DecodeGivesUnknownFramesANullName) {
  ASSERT_EQ(Decode("(1.000000) vcan0 7FF#00\n", true), 0);
  EXPECT_EQ(out_.str(), "{\"t\": 1, \"iface\": \"vcan0\", \"id\": 2047, \"ext\": false, \"name\": null}\n");
}

TEST_F(DbcCommands, DecodePrintsTextWithUnitsAndChoiceNames) {
  ASSERT_EQ(Decode("(1.500000) can0 109#1E00030000000000\n(1.600000) can0 00000400#0105\n", false), 0);
  EXPECT_EQ(out_.str(),
            "(1.500000) can0 109#1E00030000000000 :: MSG(SIG: 15 km/h, GEAR: 'D')\n"
            "(1.600000) can0 00000400#0105 :: EXT(MUX: 1, A: 5)\n");
}

TEST_F(DbcCommands, DecodeReportsBadLinesWithTheirNumberGoesOnAndFailsWithTheInputDataCode) {
  const std::string log =
      "(1.000000) can0 109#1E00030000000000\n"
      "garbage\n"
      "\n"
      "(1.100000) can0 109#ZZ\n"
      "(1.200000) can0 109#1E00\n"
      "(1.300000) can0 00000400#07FF\n";
  ASSERT_EQ(Decode(log, true), ExitCode(ErrorKind::kInput));
  EXPECT_THAT(err_.str(), HasSubstr("<stdin>:2: "));
  EXPECT_THAT(err_.str(), HasSubstr("<stdin>:4: "));
  EXPECT_THAT(err_.str(), HasSubstr("3 frames, 3 decoded, 0 unknown, 2 with problems, 2 bad lines"));
  EXPECT_THAT(out_.str(), HasSubstr("\"signals\": {\"SIG\": 15}, \"problems\": [\"frame has 2 of the message's 8 bytes\"]"));
  EXPECT_THAT(out_.str(), HasSubstr("\"signals\": {\"MUX\": 7}, \"problems\": [\"unknown multiplexor value 7 for MUX\"]"));
}

TEST_F(DbcCommands, DecodeTakesALastLineWithoutItsNewlineForACutLogNotAFrame) {
  // "109#1E00" cut from "109#1E00030000000000" would decode as a 2-byte frame.
  ASSERT_EQ(Decode("(1.000000) can0 109#1E00030000000000\n(1.100000) can0 109#1E00", true),
            ExitCode(ErrorKind::kInput));
  EXPECT_THAT(err_.str(), HasSubstr("<stdin>:2: the last line has no newline"));
  EXPECT_THAT(err_.str(), HasSubstr("1 frames, 1 decoded"));
}

TEST_F(DbcCommands, DecodeOfAFileThatIsNotALogFailsAndSaysSo) {
  std::string garbage;
  for (int k = 0; k < 5000; ++k) garbage += static_cast<char>((k * 7919) % 251 + 1);
  garbage += "\n";
  EXPECT_EQ(Decode(garbage, false), ExitCode(ErrorKind::kInput));
  EXPECT_THAT(err_.str(), HasSubstr("not one frame: not a candump log"));
}

TEST_F(DbcCommands, DecodeSkipsCommentsAndDropcountLinesWithoutCallingThemBad) {
  const std::string log =
      "# recorded on the test bench\n"
      "(1.000000) can0 109#1E00030000000000\n"
      "DROPCOUNT: dropped 3 CAN frames on 'can0' socket (total drops 3)\n";
  EXPECT_EQ(Decode(log, false), 0);
  EXPECT_THAT(err_.str(), HasSubstr("1 frames, 1 decoded, 0 unknown, 0 with problems, 0 bad lines, 2 comment"));
}

TEST_F(DbcCommands, DecodeStrictFailsOnUnknownIdsAndProblemsThatPlainDecodeOnlyCounts) {
  const std::string unknown = "(1.000000) vcan0 7FF#00\n";
  const std::string short_frame = "(1.200000) can0 109#1E00\n";
  EXPECT_EQ(Decode(unknown, false), 0);
  EXPECT_EQ(Decode(unknown, false, true), ExitCode(ErrorKind::kInput));
  EXPECT_THAT(err_.str(), HasSubstr("--strict: 1 unknown, 0 with problems"));
  EXPECT_EQ(Decode(short_frame, false), 0);
  EXPECT_EQ(Decode(short_frame, false, true), ExitCode(ErrorKind::kInput));
  EXPECT_EQ(Decode("(1.000000) can0 109#1E00030000000000\n", false, true), 0);
}

TEST_F(DbcCommands, DecodeReadsALogFile) {
  const std::filesystem::path log = dir_ / "in.log";
  std::ofstream(log) << "(2.000000) can1 109#0200\n";
  DecodeCommandOptions o;
  o.dbcs = {dbc_};
  o.json = true;
  o.input = log.string();
  std::istringstream unused;
  ASSERT_EQ(RunDecode(o, unused, out_, err_), 0);
  EXPECT_THAT(out_.str(), HasSubstr("\"iface\": \"can1\""));
  o.input = (dir_ / "missing.log").string();
  EXPECT_EQ(RunDecode(o, unused, out_, err_), ExitCode(ErrorKind::kRuntime));
}

TEST_F(DbcCommands, CheckPrintsWarningsAndASummary) {
  const std::filesystem::path bad = dir_ / "bad.dbc";
  std::ofstream(bad) << "BO_ 1 M: 1 X\n SG_ S : 8|8@1+ (1,0) [0|0] \"\" X\nBO_ oops\n";
  std::ostringstream out, err;
  EXPECT_EQ(RunDbcCheck({bad}, false, out, err), 0);
  EXPECT_THAT(out.str(), HasSubstr("does not fit"));
  EXPECT_THAT(out.str(), HasSubstr(bad.string() + ": 1 messages, 1 signals, 2 warnings"));
  EXPECT_EQ(RunDbcCheck({bad}, true, out, err), ExitCode(ErrorKind::kInput));
  std::ostringstream out2;
  EXPECT_EQ(RunDbcCheck({dbc_}, true, out2, err), 0);
  EXPECT_THAT(out2.str(), HasSubstr(": 3 messages, 5 signals, 0 warnings"));
  EXPECT_EQ(RunDbcCheck({dir_ / "missing.dbc"}, false, out, err), ExitCode(ErrorKind::kInput));
}

TEST_F(DbcCommands, CheckFailsAFileWithWarningsAndNoMessageForNotBeingADbc) {
  const std::filesystem::path junk = dir_ / "junk.dbc";
  std::ofstream(junk) << "\x7f\x45LF garbage \"unterminated\nBO_ oops\n";
  std::ostringstream out, err;
  EXPECT_EQ(RunDbcCheck({junk}, false, out, err), ExitCode(ErrorKind::kInput));
  EXPECT_THAT(err.str(), HasSubstr("not a DBC"));
  const std::filesystem::path empty = dir_ / "empty.dbc";
  std::ofstream(empty) << "VERSION \"\"\nBU_: X\n";  // no message, no warning: a DBC
  EXPECT_EQ(RunDbcCheck({empty}, false, out, err), 0);
}

TEST_F(DbcCommands, EncodePrintsTheFrameForCansend) {
  EncodeCommandOptions o;
  o.dbcs = {dbc_};
  o.message = "MSG";
  o.assignments = {"SIG=15", "GEAR=D"};
  std::ostringstream out, err;
  ASSERT_EQ(RunEncode(o, out, err), 0) << err.str();
  EXPECT_EQ(out.str(), "109#1E00030000000000\n");

  o.message = "EXT";
  o.assignments = {"MUX=1", "A=-2"};
  std::ostringstream ext;
  ASSERT_EQ(RunEncode(o, ext, err), 0) << err.str();
  EXPECT_EQ(ext.str(), "00000400#01FE\n");

  o.message = "BIG";
  o.assignments = {"X=171"};
  std::ostringstream fd;
  ASSERT_EQ(RunEncode(o, fd, err), 0) << err.str();
  EXPECT_EQ(fd.str(), "12C##1AB0000000000000000000000\n");
}

TEST_F(DbcCommands, EncodeChecksRangesUnlessAskedToClamp) {
  EncodeCommandOptions o;
  o.dbcs = {dbc_};
  o.message = "MSG";
  o.assignments = {"SIG=2000"};
  std::ostringstream out, err;
  EXPECT_EQ(RunEncode(o, out, err), ExitCode(ErrorKind::kUsage));
  EXPECT_THAT(err.str(), HasSubstr("outside [0, 1000]"));
  o.clamp = true;
  ASSERT_EQ(RunEncode(o, out, err), 0);
  EXPECT_EQ(out.str(), "109#D007000000000000\n");
  o.assignments = {"NOPE=1"};
  EXPECT_EQ(RunEncode(o, out, err), ExitCode(ErrorKind::kUsage));
  o.assignments = {"GEAR=X"};
  EXPECT_EQ(RunEncode(o, out, err), ExitCode(ErrorKind::kUsage));
}

// The real Kona EV log (opendbc's hyundai_kona_ev DBCs): every line parses and every frame the
// DBCs know decodes with no unknown multiplexor value. The only problems are the short frames of
// the four messages whose DBC length is longer than what the car sends; those decode what fits.
TEST(KonaEvLog, DecodesWithItsDbcsWithoutAnError) {
  const std::filesystem::path dir = RIMODO_SOURCE_DIR "/../shared/corpus/logs/kona-ev";
  const std::filesystem::path log = dir / "2019-pcan-ccan-power-off-on-ready-off.log";
  if (!std::filesystem::exists(log)) GTEST_SKIP() << "no Kona EV log at " << log;
  DecodeCommandOptions o;
  o.dbcs = {dir / "pcan.dbc", dir / "ccan.dbc", dir / "bcan.dbc"};
  o.json = true;
  o.input = log.string();
  std::istringstream unused;
  std::ostringstream out, err;
  ASSERT_EQ(RunDecode(o, unused, out, err), 0);
  EXPECT_EQ(err.str(), "rimodo decode: 39546 frames, 31351 decoded, 8195 unknown, 1246 with problems, 0 bad lines\n");
  const std::map<std::string, std::string> short_messages = {
      {"FATC_5F5", "frame has 8 of the message's 64 bytes"},
      {"ParkingBrake", "frame has 7 of the message's 8 bytes"},
      {"UNK_164", "frame has 4 of the message's 8 bytes"},
      {"UpdateChargeSettings", "frame has 4 of the message's 8 bytes"},
  };
  std::istringstream lines(out.str());
  std::string line;
  size_t n = 0;
  std::map<std::string, size_t> short_frames;
  while (std::getline(lines, line)) {
    ++n;
    const size_t problems = line.find("\"problems\": [\"");
    if (problems == std::string::npos) continue;
    const size_t name = line.find("\"name\": \"") + 9;
    const std::string message = line.substr(name, line.find('"', name) - name);
    ASSERT_EQ(short_messages.count(message), 1u) << line.substr(0, 300);
    const std::string problem = line.substr(problems + 14, line.find('"', problems + 14) - problems - 14);
    ASSERT_EQ(problem, short_messages.at(message)) << line.substr(0, 300);
    ++short_frames[message];
  }
  EXPECT_EQ(n, 39546u);
  EXPECT_EQ(short_frames.size(), 4u);
}

}  // namespace
}  // namespace rimodo::service
