#include "service/tools/dbc_commands.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <nlohmann/json.hpp>
#include <zlib.h>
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
            "{\"t\":1670001953.6135,\"t_ns\":1670001953613500000,\"iface\":\"can0\",\"id\":265,\"ext\":false,"
            "\"name\":\"MSG\",\"signals\":{\"SIG\":15,\"GEAR\":\"D\"}}\n");
}

TEST_F(DbcCommands, DecodeGivesUnknownFramesANullName) {
  ASSERT_EQ(Decode("(1.000000) vcan0 7FF#00\n", true), 0);
  EXPECT_EQ(out_.str(), "{\"t\":1.0,\"t_ns\":1000000000,\"iface\":\"vcan0\",\"id\":2047,\"ext\":false,\"name\":null}\n");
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
  EXPECT_THAT(out_.str(), HasSubstr("\"signals\":{\"SIG\":15},\"problems\":[\"frame has 2 of the message's 8 bytes\"]"));
  EXPECT_THAT(out_.str(), HasSubstr("\"signals\":{\"MUX\":7},\"problems\":[\"unknown multiplexor value 7 for MUX\"]"));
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
  EXPECT_THAT(out_.str(), HasSubstr("\"iface\":\"can1\""));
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

// The project's own DBC: RIMODO_SPEED is E2E protected (E2EDataID), encoded with its CRC by encode.
std::string RimodoSpeedFrame(unsigned counter, double speed_mps) {
  EncodeCommandOptions o;
  o.dbcs = {RIMODO_SOURCE_DIR "/dbc/rimodo.dbc"};
  o.message = "RIMODO_SPEED";
  o.assignments = {"SPEED_MPS=" + std::to_string(speed_mps), "VALID=1"};
  o.counter = counter;
  std::ostringstream out, err;
  EXPECT_EQ(RunEncode(o, out, err), 0) << err.str();
  std::string frame = out.str();
  while (!frame.empty() && frame.back() == '\n') frame.pop_back();
  return frame;
}

TEST_F(DbcCommands, DecodeChecksTheCrcAndCounterOfEveryProtectedFrame) {
  const std::string f0 = RimodoSpeedFrame(0, 2.5), f1 = RimodoSpeedFrame(1, 2.5), f4 = RimodoSpeedFrame(4, 2.5);
  std::string corrupt = RimodoSpeedFrame(5, 2.5);
  corrupt[9] = corrupt[9] == '0' ? '1' : '0';  // a bit of SPEED_MPS changed, the CRC left as it was
  const std::string log = "(1.000000) can0 " + f0 + "\n(1.010000) can0 " + f1 + "\n(1.020000) can0 " + f1 +
                          "\n(1.030000) can0 " + f4 + "\n(1.040000) can0 " + corrupt + "\n";
  DecodeCommandOptions o;
  o.dbcs = {RIMODO_SOURCE_DIR "/dbc/rimodo.dbc"};
  o.json = true;
  std::istringstream in(log);
  ASSERT_EQ(RunDecode(o, in, out_, err_), 0) << err_.str();
  std::istringstream lines(out_.str());
  std::vector<nlohmann::json> j;
  for (std::string line; std::getline(lines, line);) j.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(j.size(), 5u);
  EXPECT_EQ(j[0]["e2e"]["verdict"], "ok");
  EXPECT_FALSE(j[0]["e2e"].contains("counter_gap"));  // the first frame has nothing to follow
  EXPECT_EQ(j[1]["e2e"]["verdict"], "ok");
  EXPECT_EQ(j[1]["e2e"]["counter_gap"], 1);
  EXPECT_EQ(j[2]["e2e"]["verdict"], "COUNTER repeated");
  EXPECT_EQ(j[3]["e2e"]["verdict"], "COUNTER jump of 3");
  EXPECT_EQ(j[4]["e2e"]["verdict"], "bad CRC");
  EXPECT_EQ(j[4]["e2e"]["crc"], "bad");
  EXPECT_EQ(j[4]["problems"][0], "E2E: bad CRC");
  EXPECT_THAT(err_.str(), HasSubstr("5 frames, 5 decoded, 0 unknown, 3 with problems, 0 bad lines, E2E 2 ok of 5"));
  // The text says so too, and --strict fails on it.
  o.json = false;
  o.strict = true;
  std::istringstream again(log);
  out_.str("");
  EXPECT_EQ(RunDecode(o, again, out_, err_), ExitCode(ErrorKind::kInput));
  EXPECT_THAT(out_.str(), HasSubstr(") [E2E ok]\n"));
  EXPECT_THAT(out_.str(), HasSubstr("[E2E: bad CRC]\n"));
}

TEST_F(DbcCommands, DecodeReadsCandumpsDefaultAndDateFormats) {
  ::setenv("TZ", "UTC", 1);
  ::tzset();
  const std::string log =
      "  can0  109   [8]  1E 00 03 00 00 00 00 00\n"
      "(2022-12-02 17:25:53.613500)  can0  109   [8]  1E 00 03 00 00 00 00 00\n"
      "(1670001953.613500)  can0  109   [8]  1E 00 03 00 00 00 00 00\n";
  ASSERT_EQ(Decode(log, true), 0) << err_.str();
  std::istringstream lines(out_.str());
  std::vector<nlohmann::json> j;
  for (std::string line; std::getline(lines, line);) j.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(j.size(), 3u);
  EXPECT_TRUE(j[0]["t"].is_null());
  EXPECT_EQ(j[1]["t_ns"], 1670001953613500000LL);
  EXPECT_EQ(j[2]["t_ns"], 1670001953613500000LL);
  for (const auto& one : j) EXPECT_EQ(one["signals"]["GEAR"], "D");
  ::unsetenv("TZ");
  ::tzset();
}

TEST_F(DbcCommands, DecodePrintsChoiceNumbersWhenAskedTo) {
  DecodeCommandOptions o;
  o.dbcs = {dbc_};
  o.json = true;
  o.choices = false;
  std::istringstream in("(1.000000) can0 109#1E00030000000000\n");
  ASSERT_EQ(RunDecode(o, in, out_, err_), 0);
  EXPECT_THAT(out_.str(), HasSubstr("\"GEAR\":3"));
}

TEST_F(DbcCommands, DecodeReadsAGzipLogAndFailsOnACutOne) {
  const std::filesystem::path log = dir_ / "in.log.gz";
  std::string text;
  for (int i = 0; i < 2000; ++i) text += "(" + std::to_string(10 + i) + ".000000) can0 109#1E00030000000000\n";
  gzFile gz = gzopen(log.c_str(), "wb");
  ASSERT_NE(gz, nullptr);
  ASSERT_EQ(gzwrite(gz, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
  gzclose(gz);
  DecodeCommandOptions o;
  o.dbcs = {dbc_};
  o.input = log.string();
  std::istringstream unused;
  ASSERT_EQ(RunDecode(o, unused, out_, err_), 0) << err_.str();
  EXPECT_THAT(err_.str(), HasSubstr("2000 frames, 2000 decoded"));
  std::filesystem::resize_file(log, std::filesystem::file_size(log) - 12);
  err_.str("");
  EXPECT_EQ(RunDecode(o, unused, out_, err_), ExitCode(ErrorKind::kInput));
  EXPECT_THAT(err_.str(), HasSubstr("gzip stream is cut short"));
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
    const nlohmann::json j = nlohmann::json::parse(line);
    if (!j.contains("problems")) continue;
    const std::string message = j["name"];
    ASSERT_EQ(short_messages.count(message), 1u) << line.substr(0, 300);
    ASSERT_EQ(j["problems"].size(), 1u) << line.substr(0, 300);
    ASSERT_EQ(j["problems"][0], short_messages.at(message)) << line.substr(0, 300);
    ++short_frames[message];
  }
  EXPECT_EQ(n, 39546u);
  EXPECT_EQ(short_frames.size(), 4u);
}

}  // namespace
}  // namespace rimodo::service
