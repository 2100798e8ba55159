// The project's own message set, and a smoke test over real-world DBC files.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "dbc/codec.h"
#include "dbc/database.h"
#include "dbc/e2e.h"
#include "dbc/secoc.h"

namespace rimodo::dbc {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using Bytes = std::vector<uint8_t>;

const std::string kRimodoDbc = RIMODO_SOURCE_DIR "/dbc/rimodo.dbc";
const std::string kVehicleDbc = RIMODO_SOURCE_DIR "/dbc/vehicles/e2o_dbw.dbc";
const std::string kCorpus = RIMODO_SOURCE_DIR "/../shared/corpus/dbc";

std::string AllWarnings(const Database& db) {
  std::string out;
  for (const Diagnostic& d : db.warnings()) out += d.ToString() + "\n";
  return out;
}

Database LoadStrict(const std::string& path) {
  Expected<Database> db = Database::LoadFile(path, LoadOptions{.strict = true});
  EXPECT_TRUE(db.has_value()) << (db.has_value() ? "" : db.error());
  return db.has_value() ? std::move(db).value() : Database();
}

TEST(MessageSet, LoadsWithoutWarnings) {
  for (const std::string& path : {kRimodoDbc, kVehicleDbc}) {
    Expected<Database> db = Database::LoadFile(path);
    ASSERT_TRUE(db.has_value()) << db.error();
    EXPECT_TRUE(db->warnings().empty()) << AllWarnings(*db);
    EXPECT_FALSE(db->messages().empty()) << path;
  }
  const Database rimodo = LoadStrict(kRimodoDbc);
  EXPECT_EQ(rimodo.messages().size(), 21u);  // 19 and the two SecOC authenticators
  // The odom pose and the map pose's correlations for a classic-CAN kit: 8 bytes, no CAN FD.
  for (const char* name : {"RIMODO_ODOM", "RIMODO_ODOM_YAW", "RIMODO_ODOM_COV", "RIMODO_POSE_COV"}) {
    ASSERT_NE(rimodo.FindMessage(name), nullptr) << name;
    EXPECT_EQ(rimodo.FindMessage(name)->length, 8u) << name;
  }
  EXPECT_THAT(rimodo.nodes(), ElementsAre("WHEEL_GATEWAY", "NAV_UNIT", "RIMODO"));
  // The pose's origin: 1e-7 deg latitude and longitude need a 12-byte CAN FD frame.
  const Message* origin = rimodo.FindMessage("RIMODO_ORIGIN");
  ASSERT_NE(origin, nullptr);
  EXPECT_TRUE(origin->is_fd);
  EXPECT_EQ(origin->length, 12u);
  EXPECT_EQ(*origin->cycle_time_ms, 1000.0);
}

TEST(MessageSet, EveryMessageButTheAuthenticatorsCarriesAnE2eLayoutWithItsCanIdAsDataId) {
  for (const std::string& path : {kRimodoDbc, kVehicleDbc}) {
    const Database db = LoadStrict(path);
    auto secoc = SecOcDirectory::Build(db);
    ASSERT_TRUE(secoc) << secoc.error();
    for (const Message& m : db.messages()) {
      if (secoc->IsAuth(m.id, m.is_extended)) {
        // Sent with each authenticated frame: its MAC is its protection, it has no E2E nor cycle.
        EXPECT_FALSE(FindE2eLayout(m).has_value()) << m.name;
        EXPECT_EQ(m.length, 8u) << m.name << ": a classic frame, for classic-CAN receivers";
        continue;
      }
      const std::optional<E2eLayout> layout = FindE2eLayout(m);
      ASSERT_TRUE(layout.has_value()) << m.name;
      EXPECT_EQ(layout->data_id, m.id) << m.name;
      EXPECT_EQ(layout->crc->start_bit, 0u) << m.name;
      EXPECT_EQ(layout->counter->start_bit, 8u) << m.name;
      EXPECT_TRUE(m.cycle_time_ms.has_value()) << m.name;
    }
  }
}

TEST(MessageSet, MarksTheTwelveByteMessagesAsCanFd) {
  const Database db = LoadStrict(kRimodoDbc);
  for (const Message& m : db.messages()) {
    EXPECT_EQ(m.is_fd, m.length > 8) << m.name;
    EXPECT_TRUE(LengthToDlc(m.length).has_value()) << m.name;
  }
  EXPECT_EQ(*db.FindMessage("RIMODO_POSE")->cycle_time_ms, 20.0);
}

TEST(MessageSet, MergesTheVehicleFileIntoRimodos) {
  Database db = LoadStrict(kRimodoDbc);
  const Status merged = db.Merge(LoadStrict(kVehicleDbc));
  ASSERT_TRUE(merged.ok()) << merged.message();
  EXPECT_EQ(db.messages().size(), 27u);
  ASSERT_NE(db.FindMessage(512, false), nullptr);
  EXPECT_EQ(db.FindMessage(512, false)->name, "VEHICLE_SPEED");
  EXPECT_NE(db.FindMessage("WHEEL_GYRO_L"), nullptr);
  EXPECT_FALSE(db.Merge(LoadStrict(kVehicleDbc)).ok());  // already there
}

// Encodes, protects, verifies and decodes one frame; returns the payload.
Bytes RoundTrip(const Message& m, const std::map<std::string, double>& values, uint8_t counter) {
  Expected<Bytes> payload = Encode(m, values);
  EXPECT_TRUE(payload.has_value()) << (payload.has_value() ? "" : payload.error());
  if (!payload.has_value()) return {};
  EXPECT_EQ(payload->size(), m.length);
  const E2eLayout layout = *FindE2eLayout(m);
  E2eProtect(layout, *payload, counter);
  EXPECT_EQ(E2eVerify(layout, *payload), E2eCheck::kOk) << m.name;
  const DecodeResult decoded = Decode(m, *payload);
  EXPECT_FALSE(decoded.truncated);
  EXPECT_TRUE(decoded.problems.empty());
  for (const auto& [name, value] : values) {
    const Signal& s = *m.FindSignal(name);
    EXPECT_TRUE(decoded.Get(name).has_value()) << m.name << "." << name;
    EXPECT_NEAR(decoded.Get(name).value_or(NAN), value, std::abs(s.factor) / 2) << m.name << "." << name;
  }
  EXPECT_EQ(*decoded.Get("COUNTER"), counter & 0xF);
  return *payload;
}

TEST(MessageSet, RoundTripsRimodoSpeed) {
  const Database db = LoadStrict(kRimodoDbc);
  const Message& m = *db.FindMessage("RIMODO_SPEED");
  // SPEED_MPS -12.345 -> raw -12345 in 18 bits from bit 16: 0x3CFC7 (two's complement).
  // Bytes 2, 3 and the low 2 bits of byte 4: C7 CF 03. ACCEL 0, SPEED_STD 0.05 -> 500 = 0x01F4.
  const Bytes payload =
      RoundTrip(m, {{"SPEED_MPS", -12.345}, {"VALID", 1}, {"SOURCE", 3}, {"SPEED_STD_MPS", 0.05}}, 9);
  ASSERT_EQ(payload.size(), 8u);
  EXPECT_EQ(payload[1], 0x09 | 0x30 | 0x80);  // COUNTER 9, SOURCE 3 << 4 (3 bits), VALID << 7
  EXPECT_EQ(payload[2], 0xC7);
  EXPECT_EQ(payload[3], 0xCF);
  EXPECT_EQ(payload[4], 0x03);
  EXPECT_EQ(payload[6], 0xF4);
  EXPECT_EQ(payload[7], 0x01);
}

TEST(MessageSet, RoundTripsTheCanFdPose) {
  const Database db = LoadStrict(kRimodoDbc);
  const Message& m = *db.FindMessage("RIMODO_POSE");
  const Bytes payload = RoundTrip(m, {{"X_M", -1234.567}, {"Y_M", 20000.001}, {"YAW_RAD", 3.1416}, {"VALID", 1}}, 15);
  ASSERT_EQ(payload.size(), 12u);
  EXPECT_EQ(payload[10], 0xB8);  // YAW raw 31416 = 0x7AB8
  EXPECT_EQ(payload[11], 0x7A);
}

TEST(MessageSet, RoundTripsEachPageOfTheStatusMessage) {
  const Database db = LoadStrict(kRimodoDbc);
  const Message& m = *db.FindMessage("RIMODO_STATUS");
  RoundTrip(m, {{"PAGE", 0}, {"STATE", 2}, {"HEALTH_GNSS", 3}, {"DROPPED_FRAMES", 65535}}, 1);
  RoundTrip(m, {{"PAGE", 1}, {"GYRO_BIAS_L_RADPS", -0.001}, {"WHEEL_RADIUS_L_M", 0.3125}}, 2);
  RoundTrip(m, {{"PAGE", 2}, {"GYRO_BIAS_R_RADPS", 0.32767}, {"WHEEL_RADIUS_R_M", 0.0}}, 3);
}

TEST(MessageSet, RoundTripsTheVehicleSpeed) {
  const Database db = LoadStrict(kVehicleDbc);
  const Bytes payload = RoundTrip(*db.FindMessage("VEHICLE_SPEED"), {{"SPEED_KPH", 42}}, 4);
  EXPECT_EQ(payload[2], 42);
}

TEST(MessageSet, RoundTripsTheDriveByWireMessagesAtTheirLimits) {
  const Database db = LoadStrict(kVehicleDbc);
  RoundTrip(*db.FindMessage("DBW_STATE"), {{"ENGAGED", 1}, {"BRAKE_PEDAL", 1}, {"ACCEL_PEDAL", 0}, {"STEER_OVERRIDE", 1},
                                           {"FAULT", 1}, {"FAULT_CODE", 127}, {"STEER_ANGLE_DEG", -327.68}}, 5);
  RoundTrip(*db.FindMessage("DBW_LONG_CMD"), {{"ENABLE", 1}, {"STATE", 3}, {"ACCEL_CMD_MPS2", -3.5},
                                              {"THROTTLE_PCT", 100}, {"BRAKE_PCT", 37.5}}, 6);
  RoundTrip(*db.FindMessage("DBW_STEER_CMD"), {{"ENABLE", 1}, {"STEER_ANGLE_CMD_DEG", 30.25}, {"CURVATURE_CMD_1PM", -0.2}}, 7);
  RoundTrip(*db.FindMessage("CRUISE_SETPOINT"), {{"ENGAGE", 1}, {"CANCEL", 0}, {"SET_SPEED_MPS", 2.0}}, 8);
  for (const char* name : {"DBW_STATE", "DBW_LONG_CMD", "DBW_STEER_CMD"}) {
    EXPECT_EQ(*db.FindMessage(name)->cycle_time_ms, 20.0) << name;  // 50 Hz
  }
}

std::vector<std::filesystem::path> DbcFilesIn(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".dbc") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Real-world files: none may crash, most must yield messages, and every warning has a place.
TEST(Corpus, LoadsRealWorldDbcFiles) {
  if (!std::filesystem::is_directory(kCorpus)) GTEST_SKIP() << "no DBC corpus at " << kCorpus;
  size_t files = 0;
  size_t with_messages = 0;
  for (const char* folder : {"opendbc", "cantools"}) {
    for (const std::filesystem::path& path : DbcFilesIn(std::filesystem::path(kCorpus) / folder)) {
      ++files;
      Expected<Database> db = Database::LoadFile(path);
      ASSERT_TRUE(db.has_value()) << db.error();
      if (!db->messages().empty()) ++with_messages;
      for (const Diagnostic& d : db->warnings()) {
        EXPECT_GT(d.line, 0) << d.ToString();
        EXPECT_EQ(d.file, path.string());
      }
      for (const Message& m : db->messages()) {  // decoding anything must be safe
        const Bytes zeros(64, 0);
        const Bytes ones(64, 0xFF);
        (void)Decode(m, zeros);
        (void)Decode(m, ones);
        (void)Decode(m, Bytes(3, 0x5A));
      }
    }
  }
  ASSERT_GT(files, 50u);
  EXPECT_GE(with_messages * 10, files * 9) << with_messages << " of " << files << " files have messages";
}

int LineOf(const std::string& text, size_t offset) {
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(offset), '\n'));
}

// ford_lincoln_base_pt.dbc had syntax errors that opendbc fixed later (commaai/opendbc#470, #720):
// a VAL_ missing its last text and ';', and a VAL_ prefixed with CM_. The stored copy may be the
// fixed one, so the test puts those errors back and checks they are reported where they are.
TEST(Corpus, LoadsMostOfFordLincolnBaseAndPlacesItsKnownSyntaxErrors) {
  const std::filesystem::path path = std::filesystem::path(kCorpus) / "opendbc" / "ford_lincoln_base_pt.dbc";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  Expected<Database> as_stored = Database::LoadFile(path);
  ASSERT_TRUE(as_stored.has_value()) << as_stored.error();
  EXPECT_GE(as_stored->messages().size(), 300u);  // 331 BO_ statements
  for (const Diagnostic& d : as_stored->warnings()) {
    EXPECT_GT(d.line, 0) << d.ToString();
    EXPECT_GT(d.column, 0) << d.ToString();
  }

  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string fixed = "VAL_ 934 SodSnsLeft_D_Stat 3 \"Second_Warning_Audio\" 2 \"System_Failure\" 1 \"Blocked\" 0 \"Clear\";";
  const size_t val = text.find(fixed);
  if (val == std::string::npos) GTEST_SKIP() << "the SodSnsLeft_D_Stat VAL_ has changed";
  text.replace(val, fixed.size(), "VAL_ 934 SodSnsLeft_D_Stat 3 \"Second_Warning_Audio\" 2 \"System_Failure\" 1 ");
  const size_t next_val = text.find("\nVAL_ ", val) + 1;
  text.insert(next_val, "CM_ ");
  const int broken_line = LineOf(text, val);

  Expected<Database> db = Database::LoadString(text, "ford.dbc");
  ASSERT_TRUE(db.has_value()) << db.error();
  EXPECT_EQ(db->messages().size(), as_stored->messages().size());
  ASSERT_EQ(db->warnings().size(), as_stored->warnings().size() + 2) << AllWarnings(*db);
  std::vector<std::string> new_warnings;
  for (const Diagnostic& d : db->warnings()) {
    if (d.line == broken_line || d.line == broken_line + 1) new_warnings.push_back(d.ToString());
  }
  ASSERT_EQ(new_warnings.size(), 2u) << AllWarnings(*db);
  EXPECT_THAT(new_warnings[0], HasSubstr("ford.dbc:" + std::to_string(broken_line) + ":"));
  EXPECT_THAT(new_warnings[0], HasSubstr("expected a value description"));
  EXPECT_THAT(new_warnings[1], HasSubstr("ford.dbc:" + std::to_string(broken_line + 1) + ":5: expected a comment"));
  EXPECT_FALSE(Database::LoadString(text, "ford.dbc", LoadOptions{.strict = true}).has_value());
}

TEST(Corpus, DecodesCp1252CommentsFromCantools) {
  const std::filesystem::path path = std::filesystem::path(kCorpus) / "cantools" / "cp1252.dbc";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  Expected<Database> db = Database::LoadFile(path, LoadOptions{.strict = true});
  ASSERT_TRUE(db.has_value()) << db.error();
}

}  // namespace
}  // namespace rimodo::dbc
