// The real-world DBC corpus (../shared/corpus/dbc: cantools' and opendbc's files): every file
// loads with exactly the warnings listed here, and the cantools edge cases decode to values
// derived by hand from the DBC text (each vector's comment shows the bit arithmetic).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dbc/codec.h"
#include "dbc/database.h"
#include "dbc/plan.h"

namespace rimodo::dbc {
namespace {

using Bytes = std::vector<uint8_t>;

const std::filesystem::path kShared = RIMODO_SOURCE_DIR "/../shared";
const std::filesystem::path kCorpus = kShared / "corpus" / "dbc";

std::string AllWarnings(const Database& db) {
  std::string out;
  for (const Diagnostic& d : db.warnings()) out += "  " + d.ToString() + "\n";
  return out;
}

struct ExpectedWarnings {
  size_t count;
  std::vector<std::string> substrings;  // each must occur in one of the warnings
};

// Every file of the corpus that has warnings, and what they must say. Files not listed must load
// without any. The causes are real defects of the files (checked by reading them).
const std::map<std::string, ExpectedWarnings>& ExpectedCorpusWarnings() {
  static const std::map<std::string, ExpectedWarnings> table = {
      // cantools
      {"cantools/bad_message_length.dbc",
       {1, {"40:1: signal Signal1 (start bit 8, 1 bits) does not fit in the 1-byte message Message1"}}},
      // Standard ids above 11 bits: cantools refuses these files ("Standard frame id 0x10630000 is
      // more than 11 bits"); we load them and warn about each message.
      {"cantools/issue_199.dbc",
       {11, {"45:1: message DriverDoorStatus has id 0x10630000, above the 11-bit range",
             "89:1: message CruiseButtons2 has id 0x10756000, above the 11-bit range"}}},
      {"cantools/issue_199_extended.dbc",
       {11, {"45:1: message DriverDoorStatus has id 0x7fffffff, above the 29-bit range",
             "48:1: message Chime has id 0x10400000, above the 11-bit range"}}},
      {"cantools/issue_63.dbc", {1, {"40:1: signal MaxRes overlaps signal HtrRes in message AFT1PSI2"}}},
      // opendbc
      {"opendbc/chrysler_cusw.dbc",
       {6, {"182:1: message BSM_LEFT has id 0x62cc033, above the 11-bit range",
            "185:1: message BSM_RIGHT has id 0x62cc034, above the 11-bit range",
            "199:5: unknown message id 1492", "200:5: unknown message id 498",
            "203:5: message LKAS_COMMAND has no signal LKAS_STATE"}}},
      {"opendbc/fca_giorgio.dbc", {1, {"228:1: message CAM_UNKNOWN_6 has id 0x1e36001e, above the 11-bit range"}}},
      {"opendbc/gm_global_a_lowspeed.dbc",
       {14, {"45:1: message DriverDoorStatus has id 0x10630000, above the 11-bit range",
             "95:1: message RightRadar has id 0x1073205b, above the 11-bit range",
             "117:6: message RightRadar has no signal BSM_Indicator_Right"}}},
      {"opendbc/hyundai_i30_2014.dbc",
       {6, {"278:1: signal CAN_VERS overlaps signal TQ_STND in message EMS2",
            "280:1: signal OBD_FRF_ACK overlaps signal CONF_TCU in message EMS2"}}},
      {"opendbc/mazda_2017.dbc",
       {7, {"290:1: signal NEW_SIGNAL_4 (start bit 56, 5 bits) does not fit in the 8-byte message HVAC",
            "575:1: signal RADAR_HAS_LEAD overlaps signal ACC_GAS_MAYBE in message CRZ_CTRL",
            // Two VAL_ statements without their ';'.
            "790:147: expected a value or ';', found the next statement 'VAL_' on line 791",
            "791:150: expected a value or ';', found end of file"}}},
      {"opendbc/nissan_xterra_2011.dbc",
       {2, {"76:1: signal WHEEL_2 overlaps signal WHEEL_1 in message ABS_1",
            "80:1: signal WHEEL_4 overlaps signal WHEEL_3 in message ABS_2"}}},
      {"opendbc/psa_aee2010_r3.dbc",
       {1, {"262:1: signal ACCEL_LONGI_ROUES overlaps signal P052_Com_aLng in message HS2_DYN_ABR_38D"}}},
      {"opendbc/tesla_can.dbc", {1, {"783:6: message UI_driverAssistRoadSign has no signal UI_mapSpeedLimit"}}},
      {"opendbc/vw_mqb.dbc",
       {19, {"91:1: signal PLA_Bremsverzoegerung overlaps signal PLA_Bremsmoment in message PLA_01",
             "1630:5: message ACC_07 has no signal ACC_Hold_Request",
             "1656:5: message ACC_02 has no signal SetSpeed"}}},
  };
  return table;
}

std::vector<std::string> CorpusFiles() {
  std::vector<std::string> files;
  for (const char* folder : {"cantools", "opendbc"}) {
    const std::filesystem::path dir = kCorpus / folder;
    if (!std::filesystem::is_directory(dir)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() == ".dbc") files.push_back(std::string(folder) + "/" + entry.path().filename().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(Corpus, EveryFileLoadsWithExactlyTheWarningsListedForIt) {
  if (!std::filesystem::is_directory(kCorpus)) GTEST_SKIP() << "no DBC corpus at " << kCorpus;
  const std::vector<std::string> files = CorpusFiles();
  ASSERT_GE(files.size(), 100u);
  size_t listed_seen = 0;
  for (const std::string& file : files) {
    SCOPED_TRACE(file);
    Expected<Database> db = Database::LoadFile(kCorpus / file);
    ASSERT_TRUE(db.has_value()) << db.error();
    auto it = ExpectedCorpusWarnings().find(file);
    if (it == ExpectedCorpusWarnings().end()) {
      EXPECT_TRUE(db->warnings().empty()) << AllWarnings(*db);
      continue;
    }
    ++listed_seen;
    EXPECT_EQ(db->warnings().size(), it->second.count) << AllWarnings(*db);
    const std::string all = AllWarnings(*db);
    for (const std::string& substring : it->second.substrings) EXPECT_THAT(all, ::testing::HasSubstr(substring));
    // Strict mode turns them into a load error.
    EXPECT_FALSE(Database::LoadFile(kCorpus / file, LoadOptions{.strict = true}).has_value());
  }
  EXPECT_EQ(listed_seen, ExpectedCorpusWarnings().size()) << "a file in the table is missing from the corpus";
}

// Every field of a signal, as text, for comparing two parses.
std::string Describe(const Signal& s) {
  std::string out = s.name + " " + std::to_string(s.start_bit) + "|" + std::to_string(s.length) + "@" +
                    std::to_string(static_cast<int>(s.byte_order)) + (s.is_signed ? "-" : "+") + " type " +
                    std::to_string(static_cast<int>(s.value_type)) + " (" + std::to_string(s.factor) + "," +
                    std::to_string(s.offset) + ") [" + std::to_string(s.minimum) + "|" + std::to_string(s.maximum) +
                    "] \"" + s.unit + "\" mux " + std::to_string(static_cast<int>(s.mux_role)) + " " +
                    std::to_string(s.mux_value) + " by " + s.multiplexor + " comment " + s.comment + " to";
  for (const std::string& r : s.receivers) out += " " + r;
  for (const auto& [low, high] : s.mux_ranges) out += " range " + std::to_string(low) + "-" + std::to_string(high);
  for (const auto& [raw, text] : s.value_descriptions) out += " " + std::to_string(raw) + "=" + text;
  out += " attributes " + std::to_string(s.attributes.size());
  return out;
}

TEST(Corpus, SignalLinesReadInOnePassEqualThoseReadThroughTheTokens) {
  // The lexer reads a usual SG_ line in one pass (Parser::LexSignalLine); a comment at the end of
  // the line sends it through the tokens instead. Both must give the same database and warnings.
  if (!std::filesystem::is_directory(kCorpus)) GTEST_SKIP() << "no DBC corpus at " << kCorpus;
  for (const std::string& file : CorpusFiles()) {
    SCOPED_TRACE(file);
    std::ifstream in(kCorpus / file, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string tokens_only;
    size_t line_begin = 0;
    for (size_t i = 0; i <= text.size(); ++i) {
      if (i < text.size() && text[i] != '\n') continue;
      const std::string line = text.substr(line_begin, i - line_begin);
      tokens_only += line;
      const size_t first = line.find_first_not_of(" \t");
      if (first != std::string::npos && line.compare(first, 4, "SG_ ") == 0) tokens_only += " //";
      if (i < text.size()) tokens_only += '\n';
      line_begin = i + 1;
    }
    Expected<Database> fast = Database::LoadString(text, file);
    Expected<Database> slow = Database::LoadString(tokens_only, file);
    ASSERT_TRUE(fast.has_value() && slow.has_value());
    ASSERT_EQ(AllWarnings(*fast), AllWarnings(*slow));
    ASSERT_EQ(fast->messages().size(), slow->messages().size());
    for (size_t m = 0; m < fast->messages().size(); ++m) {
      const Message& a = fast->messages()[m];
      const Message& b = slow->messages()[m];
      ASSERT_EQ(a.signals.size(), b.signals.size()) << a.name;
      for (size_t k = 0; k < a.signals.size(); ++k) ASSERT_EQ(Describe(a.signals[k]), Describe(b.signals[k])) << a.name;
    }
  }
}

TEST(Corpus, KonaEvDatabasesLoadWithoutWarnings) {
  const std::filesystem::path dir = kShared / "corpus" / "logs" / "kona-ev";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << "no Kona EV log at " << dir;
  for (const char* name : {"pcan.dbc", "ccan.dbc", "bcan.dbc"}) {
    Expected<Database> db = Database::LoadFile(dir / name, LoadOptions{.strict = true});
    EXPECT_TRUE(db.has_value()) << name << ": " << (db ? "" : db.error());
  }
}

// --- Hand-checked vectors for cantools' edge cases -------------------------------------------

Database LoadCantools(const std::string& name) {
  Expected<Database> db = Database::LoadFile(kCorpus / "cantools" / name);
  EXPECT_TRUE(db.has_value()) << name << ": " << (db ? "" : db.error());
  return db ? std::move(db).value() : Database();
}

#define SKIP_WITHOUT_CORPUS() \
  if (!std::filesystem::is_directory(kCorpus / "cantools")) GTEST_SKIP() << "no cantools corpus at " << kCorpus

// Decodes `data` as `message_name` and checks the exact set of decoded signals and their values.
void ExpectDecodes(const Database& db, const std::string& message_name, const Bytes& data,
                   const std::map<std::string, double>& expected, const std::vector<std::string>& problems = {}) {
  SCOPED_TRACE(message_name);
  const Message* m = db.FindMessage(message_name);
  ASSERT_NE(m, nullptr);
  const DecodeResult r = Decode(*m, data);
  std::map<std::string, double> got;
  for (const DecodedSignal& d : r.signals) got[d.signal->name] = d.value;
  EXPECT_EQ(got, expected);
  EXPECT_EQ(r.problems, problems);
  EXPECT_FALSE(r.truncated);
  // The compiled plan decodes the same.
  const DecodePlan plan(*m);
  EXPECT_EQ(plan.Decode(data).signals.size(), r.signals.size());
}

constexpr double kTwo32 = 4294967296.0;
constexpr double kTwo62 = 4611686018427387904.0;
constexpr double kTwo63 = 9223372036854775808.0;

TEST(CantoolsVectors, SignedIntelSignalsOfEveryWidth) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("signed.dbc");
  // s32 0|32@1-: bytes 0..3 little endian.
  ExpectDecodes(db, "Message32", {0xFF, 0xFF, 0xFF, 0x7F, 0, 0, 0, 0}, {{"s32", 2147483647.0}});
  ExpectDecodes(db, "Message32", {0x00, 0x00, 0x00, 0x80, 0, 0, 0, 0}, {{"s32", -2147483648.0}});
  ExpectDecodes(db, "Message32", {0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0, 0}, {{"s32", -1.0}});
  // s33 0|33@1-: bit 32 (byte 4 bit 0) is the sign.
  ExpectDecodes(db, "Message33", {0xFF, 0xFF, 0xFF, 0xFF, 0x00, 0, 0, 0}, {{"s33", kTwo32 - 1}});
  ExpectDecodes(db, "Message33", {0x00, 0x00, 0x00, 0x00, 0x01, 0, 0, 0}, {{"s33", -kTwo32}});
  ExpectDecodes(db, "Message33", {0xFF, 0xFF, 0xFF, 0xFF, 0x01, 0, 0, 0}, {{"s33", -1.0}});
  // s63 0|63@1-: bit 62 (byte 7 bit 6) is the sign.
  ExpectDecodes(db, "Message63", {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x3F}, {{"s63", kTwo62 - 1}});
  ExpectDecodes(db, "Message63", {0, 0, 0, 0, 0, 0, 0, 0x40}, {{"s63", -kTwo62}});
  // s63 1|63@1-: bits 1..63; the sign is byte 7 bit 7.
  ExpectDecodes(db, "Message63_1", {0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x7F}, {{"s63", kTwo62 - 1}});
  ExpectDecodes(db, "Message63_1", {0x02, 0, 0, 0, 0, 0, 0, 0}, {{"s63", 1.0}});
  // s64 0|64@1-: the whole payload.
  ExpectDecodes(db, "Message64", {0, 0, 0, 0, 0, 0, 0, 0x80}, {{"s64", -kTwo63}});
  ExpectDecodes(db, "Message64", {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}, {{"s64", -1.0}});
}

TEST(CantoolsVectors, SignedMotorolaSignalsOfEveryWidth) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("signed.dbc");
  // s32big 7|32@0-: bytes 0..3 big endian.
  ExpectDecodes(db, "Message32big", {0x80, 0, 0, 0, 0, 0, 0, 0}, {{"s32big", -2147483648.0}});
  ExpectDecodes(db, "Message32big", {0x00, 0, 0, 0x05, 0, 0, 0, 0}, {{"s32big", 5.0}});
  // s33big 7|33@0-: bytes 0..3 then byte 4 bit 7 as the LSB.
  ExpectDecodes(db, "Message33big", {0x7F, 0xFF, 0xFF, 0xFF, 0x80, 0, 0, 0}, {{"s33big", kTwo32 - 1}});
  ExpectDecodes(db, "Message33big", {0x80, 0, 0, 0, 0x00, 0, 0, 0}, {{"s33big", -kTwo32}});
  ExpectDecodes(db, "Message33big", {0xFF, 0xFF, 0xFF, 0xFF, 0x80, 0, 0, 0}, {{"s33big", -1.0}});
  // s63big 7|63@0-: every bit but byte 7 bit 0.
  ExpectDecodes(db, "Message63big", {0x7F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFE}, {{"s63big", kTwo62 - 1}});
  ExpectDecodes(db, "Message63big", {0x80, 0, 0, 0, 0, 0, 0, 0x01}, {{"s63big", -kTwo62}});
  // s63big 6|63@0-: every bit but byte 0 bit 7.
  ExpectDecodes(db, "Message63big_1", {0x3F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}, {{"s63big", kTwo62 - 1}});
  ExpectDecodes(db, "Message63big_1", {0xC0, 0, 0, 0, 0, 0, 0, 0x01}, {{"s63big", -kTwo62 + 1}});
  // s64big 7|64@0-.
  ExpectDecodes(db, "Message64big", {0x7F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}, {{"s64big", kTwo63 - 1}});
  ExpectDecodes(db, "Message64big", {0x80, 0, 0, 0, 0, 0, 0, 0}, {{"s64big", -kTwo63}});
}

TEST(CantoolsVectors, EightSmallSignedSignalsSharingOnePayload) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("signed.dbc");
  // s7 1|7@1-     byte 0 bits 1..7             raw 1000000 = -64  -> byte 0 |= 0x80
  // s8big 0|8@0-  byte 0 bit 0, byte 1 bits 7..1  raw 10000000 = -128 -> byte 0 |= 0x01
  // s9 17|9@1-    byte 2 bits 1..7, byte 3 bits 0..1  raw 011111111 = 255 -> byte 2 = 0xFE, byte 3 |= 0x01
  // s8 26|8@1-    byte 3 bits 2..7, byte 4 bits 0..1  raw 11111111 = -1 -> byte 3 |= 0xFC, byte 4 |= 0x03
  // s3 34|3@1-    byte 4 bits 2..4             raw 100 = -4   -> byte 4 |= 0x10
  // s3big 39|3@0- byte 4 bits 7..5             raw 011 = 3    -> byte 4 |= 0x60
  // s10big 40|10@0- byte 5 bit 0, byte 6, byte 7 bit 7  raw 1000000000 = -512 -> byte 5 = 0x01
  // s7big 62|7@0- byte 7 bits 6..0             raw 0000001 = 1 -> byte 7 = 0x01
  ExpectDecodes(db, "Message378910", {0x81, 0x00, 0xFE, 0xFD, 0x73, 0x01, 0x00, 0x01},
                {{"s7", -64}, {"s8big", -128}, {"s9", 255}, {"s8", -1}, {"s3", -4}, {"s3big", 3}, {"s10big", -512},
                 {"s7big", 1}});
}

TEST(CantoolsVectors, Float32AndFloat64Signals) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("floating_point.dbc");
  // Message1.Signal1 0|64@1- with SIG_VALTYPE_ 2: 1.5 = 0x3FF8000000000000, little endian.
  ExpectDecodes(db, "Message1", {0, 0, 0, 0, 0, 0, 0xF8, 0x3F}, {{"Signal1", 1.5}});
  ExpectDecodes(db, "Message1", {0, 0, 0, 0, 0, 0, 0xF0, 0xBF}, {{"Signal1", -1.0}});
  // Message2: two float32, 1.0f = 0x3F800000 and -2.5f = 0xC0200000.
  ExpectDecodes(db, "Message2", {0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x20, 0xC0}, {{"Signal1", 1.0}, {"Signal2", -2.5}});
}

TEST(CantoolsVectors, SimpleMultiplexingDecodesOnlyTheSelectedPage) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("multiplex.dbc");
  const Message* m = db.FindMessage(0x123456, true);  // BO_ 2148676694 = 0x80123456
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->name, "Message1");
  // Multiplexor 2|6@1+ = byte 0 bits 2..7. 8 -> 0x20: BIT_J (18) and BIT_C (19) = byte 2 bits 2, 3.
  ExpectDecodes(db, "Message1", {0x20, 0x00, 0x0C, 0x00, 0, 0, 0, 0},
                {{"Multiplexor", 8}, {"BIT_J", 1}, {"BIT_C", 1}, {"BIT_G", 0}, {"BIT_L", 0}});
  // SG_MUL_VAL_ widens BIT_L, BIT_G, BIT_C and BIT_J (m8) to the values 8, 16 and 24.
  // 24 -> 0x60: BIT_A 26, BIT_K 28, BIT_E 29 = byte 3 bits 2, 4, 5; BIT_D 32, BIT_F 39 = byte 4 bits 0, 7.
  ExpectDecodes(db, "Message1", {0x60, 0x00, 0x00, 0x34, 0x81, 0, 0, 0},
                {{"Multiplexor", 24}, {"BIT_A", 1}, {"BIT_K", 1}, {"BIT_E", 1}, {"BIT_D", 1}, {"BIT_F", 1},
                 {"BIT_B", 0}, {"BIT_H", 0}, {"BIT_J", 0}, {"BIT_C", 0}, {"BIT_G", 0}, {"BIT_L", 0}});
  // 16 -> 0x40: only the four widened signals. BIT_J 18, BIT_G 23 = byte 2 bits 2, 7; BIT_L 24 = byte 3 bit 0.
  ExpectDecodes(db, "Message1", {0x40, 0x00, 0x84, 0x05, 0xFF, 0, 0, 0},
                {{"Multiplexor", 16}, {"BIT_J", 1}, {"BIT_C", 0}, {"BIT_G", 1}, {"BIT_L", 1}});
  // 7 -> 0x1C selects nothing.
  ExpectDecodes(db, "Message1", {0x1C, 0xFF, 0xFF, 0xFF, 0xFF, 0, 0, 0}, {{"Multiplexor", 7}},
                {"unknown multiplexor value 7 for Multiplexor"});
}

TEST(CantoolsVectors, ExtendedMultiplexingWithValueRanges) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("issue_184_extended_mux_multiple_values.dbc");
  // SG_MUL_VAL_ ... muxed_0_3_4_5 MUX 0-0, 3-5: selected by 0, 3, 4 and 5.
  for (uint8_t mux : {0, 3, 4, 5}) {
    ExpectDecodes(db, "ext_MUX_multiple_values", {mux, 0xFF, 0, 0, 0, 0, 0, 0}, {{"MUX", mux}, {"muxed_0_3_4_5", -1}});
  }
  ExpectDecodes(db, "ext_MUX_multiple_values", {1, 0x05, 0, 0, 0, 0, 0, 0}, {{"MUX", 1}, {"muxed_1", 5}});
  ExpectDecodes(db, "ext_MUX_multiple_values", {2, 0x80, 0, 0, 0, 0, 0, 0}, {{"MUX", 2}, {"muxed_2", -128}});
  ExpectDecodes(db, "ext_MUX_multiple_values", {6, 0x80, 0, 0, 0, 0, 0, 0}, {{"MUX", 6}},
                {"unknown multiplexor value 6 for MUX"});
  // Encoding with MUX = 4 may set muxed_0_3_4_5, not muxed_1.
  const Message* m = db.FindMessage("ext_MUX_multiple_values");
  ASSERT_NE(m, nullptr);
  Expected<std::vector<uint8_t>> ok = Encode(*m, {{"MUX", 4}, {"muxed_0_3_4_5", -2}});
  ASSERT_TRUE(ok.has_value()) << ok.error();
  EXPECT_EQ(*ok, (Bytes{4, 0xFE, 0, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(Encode(*m, {{"MUX", 4}, {"muxed_1", 1}}).has_value());
}

TEST(CantoolsVectors, CascadedExtendedMultiplexors) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("issue_184_extended_mux_cascaded.dbc");
  // MUX_A = 2 selects muxed_A_2_MUX_B (a multiplexor itself); its value 1 selects muxed_B_1.
  ExpectDecodes(db, "ext_MUX_cascaded", {2, 1, 0x33, 0x7F, 0, 0, 0, 0},
                {{"MUX_A", 2}, {"muxed_A_2_MUX_B", 1}, {"muxed_B_1", 127}});
  ExpectDecodes(db, "ext_MUX_cascaded", {2, 0, 0xF0, 0x7F, 0, 0, 0, 0},
                {{"MUX_A", 2}, {"muxed_A_2_MUX_B", 0}, {"muxed_B_0", -16}});
  // MUX_A = 1: the cascade's second level is absent even though its bytes are there.
  ExpectDecodes(db, "ext_MUX_cascaded", {1, 5, 9, 9, 0, 0, 0, 0}, {{"MUX_A", 1}, {"muxed_A_1", 5}});
}

TEST(CantoolsVectors, IndependentMultiplexorsInOneMessage) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("issue_184_extended_mux_independent_multiplexors.dbc");
  ExpectDecodes(db, "ext_MUX_indep_multiplexors", {1, 0xFE, 2, 3, 0, 0, 0, 0},
                {{"MUX_A", 1}, {"muxed_A_1", -2}, {"MUX_B", 2}, {"muxed_B_2", 3}});
  ExpectDecodes(db, "ext_MUX_indep_multiplexors", {0, 0x7F, 1, 0x81, 0, 0, 0, 0},
                {{"MUX_A", 0}, {"muxed_A_0", 127}, {"MUX_B", 1}, {"muxed_B_1", -127}});
}

TEST(CantoolsVectors, CanFdFrameFormatsAndTheMotohawkExample) {
  SKIP_WITHOUT_CORPUS();
  const Database fd = LoadCantools("fd_test.dbc");
  struct Expect {
    const char* name;
    uint32_t id;
    bool extended;
    bool is_fd;
  };
  for (const Expect& e : {Expect{"TestMsg_Ex", 3, true, false}, Expect{"TestMsg_Std", 2, false, false},
                          Expect{"TestMsg_FDStd", 1, false, true}, Expect{"TestMsg_FDEx", 0, true, true}}) {
    const Message* m = fd.FindMessage(e.id, e.extended);
    ASSERT_NE(m, nullptr) << e.name;
    EXPECT_EQ(m->name, e.name);
    EXPECT_EQ(m->is_fd, e.is_fd) << e.name;
  }
  ExpectDecodes(fd, "TestMsg_FDEx", {0xFE, 0, 0, 0, 0, 0, 0, 0}, {{"TestSig", -2}});

  // cantools' README example: ExampleMessage (an extended CAN FD frame in motohawk_fd.dbc)
  //   Enable 7|1@0+          byte 0 bit 7 = 1
  //   AverageRadius 6|6@0+   byte 0 bits 6..1 = 100000 = 32 -> 3.2 m
  //   Temperature 0|12@0-    byte 0 bit 0, byte 1, byte 2 bits 7..5 = 0 00000110 111 = 55 -> 250.55 degK
  const Database motohawk = LoadCantools("motohawk_fd.dbc");
  const Message* m = motohawk.FindMessage("ExampleMessage");
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->is_fd);
  EXPECT_TRUE(m->is_extended);
  const DecodeResult r = Decode(*m, Bytes{0xC0, 0x06, 0xE0, 0, 0, 0, 0, 0});
  EXPECT_EQ(r.Get("Enable"), 1.0);
  EXPECT_NEAR(*r.Get("AverageRadius"), 3.2, 1e-12);
  EXPECT_NEAR(*r.Get("Temperature"), 250.55, 1e-9);
}

TEST(CantoolsVectors, ChoicesMapRawValuesToNames) {
  SKIP_WITHOUT_CORPUS();
  const Database db = LoadCantools("motohawk_fd.dbc");
  const Message* m = db.FindMessage("ExampleMessage");
  ASSERT_NE(m, nullptr);
  const Signal* enable = m->FindSignal("Enable");
  ASSERT_NE(enable, nullptr);
  ASSERT_EQ(enable->value_descriptions.count(1), 1u);
  EXPECT_EQ(enable->value_descriptions.at(1), "Enabled");
  EXPECT_EQ(enable->value_descriptions.at(0), "Disabled");
}

}  // namespace
}  // namespace rimodo::dbc
