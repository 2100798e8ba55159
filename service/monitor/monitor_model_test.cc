#include "service/monitor/monitor_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "can/message_codec.h"
#include "can/secoc_gate.h"
#include "dbc/database.h"
#include "dbc/secoc.h"

namespace rimodo::service {
namespace {

constexpr can::TimeNs kT0 = 1'700'000'000'000'000'000;
constexpr can::TimeNs kMs = 1'000'000;

dbc::Database Rimodo() {
  auto db = dbc::Database::LoadFile(std::string(RIMODO_SOURCE_DIR) + "/dbc/rimodo.dbc");
  EXPECT_TRUE(db.has_value());
  return std::move(db).value();
}

std::unique_ptr<MonitorModel> Model(std::optional<dbc::SecOcKey> key = std::nullopt) {
  std::vector<dbc::Database> dbs;
  dbs.push_back(Rimodo());
  MonitorModelOptions options;
  options.status_message = "RIMODO_STATUS";
  options.speed_message = "RIMODO_SPEED";
  auto model = MonitorModel::Create(std::move(dbs), key, options);
  EXPECT_TRUE(model.has_value()) << (model ? "" : model.error());
  return std::move(model).value();
}

can::TimedFrame At(can::TimeNs t_ns, const can::Frame& f) { return can::TimedFrame{t_ns, "can0", f}; }

const MonitorRow* Row(const MonitorSnapshot& s, const std::string& name) {
  auto it = std::find_if(s.rows.begin(), s.rows.end(), [&](const MonitorRow& r) { return r.name == name; });
  return it == s.rows.end() ? nullptr : &*it;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

struct Sender {
  dbc::Database db = Rimodo();
  can::MessageCodec tx{db};
  can::Frame Gyro(double gyro_z = 0.5) { return *tx.Encode("WHEEL_GYRO_L", {{"GYRO_Z", gyro_z}}); }
};

TEST(MonitorModel, CountsABadCrcAgainstItsMessage) {
  auto model = Model();
  Sender s;
  for (int i = 0; i < 5; ++i) model->OnFrame(At(kT0 + i * 5 * kMs, s.Gyro()));
  can::Frame bad = s.Gyro();
  bad.data[0] ^= 0x5A;  // the CRC byte
  model->OnFrame(At(kT0 + 25 * kMs, bad));
  const MonitorSnapshot snap = model->Snapshot();
  const MonitorRow* row = Row(snap, "WHEEL_GYRO_L");
  ASSERT_NE(row, nullptr);
  EXPECT_EQ(row->count, 6u);
  EXPECT_EQ(row->bad_crc, 1u);
  EXPECT_EQ(row->e2e, "bad CRC");
  const std::string line = RenderRow(*row, 200);
  EXPECT_NE(line.find("bad CRC"), std::string::npos) << line;
}

TEST(MonitorModel, SaysOkOnceTheCounterSequenceIsConfirmed) {
  auto model = Model();
  Sender s;
  model->OnFrame(At(kT0, s.Gyro()));
  EXPECT_EQ(Row(model->Snapshot(), "WHEEL_GYRO_L")->e2e, "syncing");  // one frame is not yet a sequence
  model->OnFrame(At(kT0 + 5 * kMs, s.Gyro()));
  model->OnFrame(At(kT0 + 10 * kMs, s.Gyro()));
  const MonitorSnapshot snap = model->Snapshot();
  const MonitorRow* row = Row(snap, "WHEEL_GYRO_L");
  EXPECT_EQ(row->e2e, "ok");
  EXPECT_EQ(row->health, can::InputHealth::kOk);
  EXPECT_EQ(row->bad_crc + row->counter_jumps + row->repeated, 0u);
}

TEST(MonitorModel, CallsTheSameCounterARepeatAndALostFrameAJump) {
  auto model = Model();
  Sender s;
  can::TimeNs t = kT0;
  for (int i = 0; i < 4; ++i) model->OnFrame(At(t += 5 * kMs, s.Gyro()));
  const can::Frame f = s.Gyro();
  model->OnFrame(At(t += 5 * kMs, f));
  model->OnFrame(At(t += 5 * kMs, f));  // the same frame again: COUNTER gap 0
  EXPECT_EQ(Row(model->Snapshot(), "WHEEL_GYRO_L")->e2e, "repeat");
  (void)s.Gyro();                        // lost on the way: gap 2
  model->OnFrame(At(t += 10 * kMs, s.Gyro()));
  const MonitorSnapshot snap = model->Snapshot();
  const MonitorRow* row = Row(snap, "WHEEL_GYRO_L");
  EXPECT_EQ(row->e2e, "jump");
  EXPECT_EQ(row->repeated, 1u);
  EXPECT_EQ(row->counter_jumps, 1u);
}

TEST(MonitorModel, MeasuresTheRateOverItsWindowAndTheAgeWhileSilent) {
  auto model = Model();
  Sender s;
  for (int i = 0; i < 600; ++i) model->OnFrame(At(kT0 + i * 5 * kMs, s.Gyro()));  // 200 Hz for 3 s
  MonitorRow row = *Row(model->Snapshot(), "WHEEL_GYRO_L");
  EXPECT_NEAR(row.rate_hz, 200.0, 1.0);
  EXPECT_NEAR(row.age_s, 0.0, 1e-9);
  model->AdvanceTo(kT0 + 599 * 5 * kMs + 3000 * kMs);  // 3 s of silence
  row = *Row(model->Snapshot(), "WHEEL_GYRO_L");
  EXPECT_EQ(row.rate_hz, 0.0);
  EXPECT_NEAR(row.age_s, 3.0, 1e-9);
  EXPECT_EQ(row.health, can::InputHealth::kStale);
}

TEST(MonitorModel, MeasuresTheRateOfAYoungMessageFromItsFirstFrames) {
  auto model = Model();
  Sender s;
  for (int i = 0; i < 11; ++i) model->OnFrame(At(kT0 + i * 10 * kMs, s.Gyro()));  // 100 Hz for 0.1 s
  EXPECT_NEAR(Row(model->Snapshot(), "WHEEL_GYRO_L")->rate_hz, 100.0, 0.5);
}

TEST(MonitorModel, ShowsValuesWithUnitsAndChoicesByName) {
  auto model = Model();
  dbc::Database db = Rimodo();
  can::MessageCodec tx(db);
  model->OnFrame(At(kT0, *tx.Encode("WHEEL_GYRO_L", {{"GYRO_Z", 2.5}})));
  model->OnFrame(At(kT0 + kMs, *tx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.8}, {"SOURCE", 3}, {"VALID", 1}})));
  const MonitorSnapshot snap = model->Snapshot();
  EXPECT_NE(Row(snap, "WHEEL_GYRO_L")->values.find("GYRO_Z=2.5 rad/s"), std::string::npos)
      << Row(snap, "WHEEL_GYRO_L")->values;
  EXPECT_EQ(Row(snap, "WHEEL_GYRO_L")->values.find("CRC="), std::string::npos);  // the E2E column's
  EXPECT_NE(Row(snap, "RIMODO_SPEED")->values.find("SOURCE=fused"), std::string::npos);
}

TEST(MonitorModel, PutsRimodosStateHealthAndCalibrationsInTheHeader) {
  auto model = Model();
  dbc::Database db = Rimodo();
  can::MessageCodec tx(db);
  std::string before = Joined(model->Snapshot().header);
  EXPECT_NE(before.find("no RIMODO_STATUS seen"), std::string::npos) << before;
  model->OnFrame(At(kT0, *tx.Encode("RIMODO_STATUS", {{"PAGE", 0}, {"STATE", 2}, {"HEALTH_GYRO_L", 1},
                                                      {"HEALTH_GNSS", 2}})));
  model->OnFrame(At(kT0 + kMs, *tx.Encode("RIMODO_STATUS", {{"PAGE", 3}, {"SPEEDO_SCALE", 1.0123}})));
  model->OnFrame(At(kT0 + 2 * kMs, *tx.Encode("RIMODO_SPEED", {{"SPEED_MPS", 1.8}, {"SOURCE", 1}, {"VALID", 1}})));
  const std::string header = Joined(model->Snapshot().header);
  EXPECT_NE(header.find("STATE=running"), std::string::npos) << header;
  EXPECT_NE(header.find("HEALTH_GYRO_L=ok"), std::string::npos) << header;
  EXPECT_NE(header.find("HEALTH_GNSS=stale"), std::string::npos) << header;
  EXPECT_NE(header.find("SPEEDO_SCALE=1.0123"), std::string::npos) << header;  // page 3 kept beside page 0
  EXPECT_NE(header.find("VALID=1"), std::string::npos) << header;
  EXPECT_NE(header.find("SOURCE=wheel_imu"), std::string::npos) << header;
}

struct SignedSender {
  explicit SignedSender(const dbc::SecOcKey& key)
      : directory(*dbc::SecOcDirectory::Build(db)), signer(directory, *dbc::Cmac::Create(key)) {}
  dbc::Database db = Rimodo();
  can::MessageCodec tx{db};
  dbc::SecOcDirectory directory;
  can::SecOcFrameSigner signer;
  // The gyro frame and its authenticator.
  std::vector<can::Frame> Gyro() {
    can::Frame f = *tx.Encode("WHEEL_GYRO_L", {{"GYRO_Z", 0.25}});
    return {f, **signer.AuthFor(f)};
  }
};

TEST(MonitorModel, AuthenticatesFramesSignedWithItsKey) {
  auto model = Model(dbc::kDemoSecOcKey);
  SignedSender s(dbc::kDemoSecOcKey);
  can::TimeNs t = kT0;
  for (int i = 0; i < 3; ++i) {
    for (const can::Frame& f : s.Gyro()) model->OnFrame(At(t += kMs, f));
  }
  const MonitorSnapshot snap = model->Snapshot();
  const MonitorRow* row = Row(snap, "WHEEL_GYRO_L");
  EXPECT_EQ(row->auth, AuthState::kAuthentic);
  EXPECT_EQ(row->authentic, 3u);
  EXPECT_EQ(row->auth_failures, 0u);
  EXPECT_NE(Row(snap, "WHEEL_GATEWAY_AUTH"), nullptr);
  EXPECT_NE(RenderRow(*row, 200).find(" ok "), std::string::npos);
}

TEST(MonitorModel, CountsFramesSignedWithAnotherKeyAsBadMac) {
  auto model = Model(dbc::kDemoSecOcKey);
  dbc::SecOcKey other = dbc::kDemoSecOcKey;
  other[0] ^= 1;
  SignedSender s(other);
  can::TimeNs t = kT0;
  for (const can::Frame& f : s.Gyro()) model->OnFrame(At(t += kMs, f));
  const MonitorSnapshot snap = model->Snapshot();
  const MonitorRow* row = Row(snap, "WHEEL_GYRO_L");
  EXPECT_EQ(row->auth, AuthState::kBadMac);
  EXPECT_EQ(row->auth_failures, 1u);
  EXPECT_EQ(row->authentic, 0u);
}

TEST(MonitorModel, SaysNoKeyForAnAuthenticatedMessageItCannotCheck) {
  auto model = Model();
  SignedSender s(dbc::kDemoSecOcKey);
  for (const can::Frame& f : s.Gyro()) model->OnFrame(At(kT0, f));
  EXPECT_EQ(Row(model->Snapshot(), "WHEEL_GYRO_L")->auth, AuthState::kNoKey);
  EXPECT_EQ(Row(model->Snapshot(), "GNSS_FIX"), nullptr);
}

TEST(MonitorModel, ShowsTheRawBytesOfAnIdNoDatabaseKnows) {
  auto model = Model();
  can::Frame f;
  const uint8_t bytes[] = {0xDE, 0xAD};
  ASSERT_TRUE(can::MakeFrame(0x7AB, false, false, bytes, &f));
  model->OnFrame(At(kT0, f));
  const MonitorSnapshot snap = model->Snapshot();
  ASSERT_EQ(snap.rows.size(), 1u);
  EXPECT_EQ(snap.rows[0].name, "?");
  EXPECT_EQ(snap.rows[0].values, "DE AD");
  EXPECT_EQ(snap.unknown_frames, 1u);
  EXPECT_NE(RenderRow(snap.rows[0], 160).find("7AB"), std::string::npos);
}

TEST(MonitorModel, CountsBadLinesAndShowsTheLastReason) {
  auto model = Model();
  model->OnBadLine("input.log:3: no ')' after the timestamp");
  model->OnBadLine("input.log:7: bad hex");
  const std::string screen = Joined(RenderScreen(model->Snapshot(), MonitorView{}));
  EXPECT_NE(screen.find("bad lines 2 (last: input.log:7: bad hex)"), std::string::npos) << screen;
}

TEST(MonitorModel, FiltersRowsByNameOrHexIdIgnoringCase) {
  auto model = Model();
  dbc::Database db = Rimodo();
  can::MessageCodec tx(db);
  model->OnFrame(At(kT0, *tx.Encode("WHEEL_GYRO_L", {})));
  model->OnFrame(At(kT0, *tx.Encode("WHEEL_GYRO_R", {})));
  model->OnFrame(At(kT0, *tx.Encode("GNSS_STATUS", {})));
  const MonitorSnapshot snap = model->Snapshot();
  EXPECT_EQ(MatchingRows(snap, "gyro"), 2u);
  EXPECT_EQ(MatchingRows(snap, "0x121"), 1u);  // GNSS_STATUS is 289
  EXPECT_EQ(MatchingRows(snap, ""), 3u);
  MonitorView view;
  view.filter = "GYRO_R";
  const std::string screen = Joined(RenderScreen(snap, view));
  EXPECT_NE(screen.find("WHEEL_GYRO_R"), std::string::npos);
  EXPECT_EQ(screen.find("WHEEL_GYRO_L"), std::string::npos);
  EXPECT_EQ(screen.find("GNSS_STATUS"), std::string::npos);
}

TEST(MonitorModel, DrawsNoLineWiderThanTheScreenAndFillsItsHeight) {
  auto model = Model();
  Sender s;
  model->OnFrame(At(kT0, s.Gyro()));
  for (int width : {40, 80, 160}) {
    MonitorView view;
    view.width = width;
    view.height = 24;
    const auto lines = RenderScreen(model->Snapshot(), view);
    EXPECT_EQ(lines.size(), 24u);
    for (const auto& l : lines) EXPECT_LE(l.size(), static_cast<size_t>(width)) << l;
  }
}

TEST(MonitorModel, ScrollsRowsThatDoNotFitAndSaysWhichAreShown) {
  auto model = Model();
  dbc::Database db = Rimodo();
  can::MessageCodec tx(db);
  for (const dbc::Message& m : db.messages()) {
    if (!m.is_fd && m.length <= 8) model->OnFrame(At(kT0, *tx.Encode(m.name, {}, {dbc::RangePolicy::kClamp})));
  }
  const MonitorSnapshot snap = model->Snapshot();
  ASSERT_GT(snap.rows.size(), 6u);
  MonitorView view;
  view.height = RenderedChromeLines(snap) + 3;  // room for three rows
  view.scroll = 2;
  const auto lines = RenderScreen(snap, view);
  const std::string screen = Joined(lines);
  EXPECT_NE(screen.find(snap.rows[2].name), std::string::npos);
  EXPECT_NE(screen.find(snap.rows[4].name), std::string::npos);
  EXPECT_EQ(screen.find(" " + snap.rows[5].name + " "), std::string::npos);
  EXPECT_NE(lines.back().find("rows 3-5 of " + std::to_string(snap.rows.size())), std::string::npos) << lines.back();
}

TEST(MonitorModel, ScrollsTheValuesColumnSidewaysForLongMessages) {
  auto model = Model();
  Sender s;
  model->OnFrame(At(kT0, s.Gyro(2.5)));
  const MonitorSnapshot snap = model->Snapshot();
  const MonitorRow& row = *Row(snap, "WHEEL_GYRO_L");
  const size_t at = row.values.find("GYRO_Z=");
  ASSERT_NE(at, std::string::npos);
  const std::string shifted = RenderRow(row, 200, at);
  EXPECT_NE(shifted.find("  GYRO_Z=2.5 rad/s"), std::string::npos) << shifted;
  EXPECT_EQ(shifted.find("SAMPLE_COUNTER"), std::string::npos) << shifted;
  EXPECT_EQ(RenderRow(row, 200, 10000).substr(0, 13), RenderRow(row, 200).substr(0, 13));  // beyond: no values
}

TEST(MonitorModel, StartsItsCountsAgainWhenCleared) {
  auto model = Model();
  Sender s;
  can::Frame bad = s.Gyro();
  bad.data[0] ^= 1;
  model->OnFrame(At(kT0, bad));
  model->OnBadLine("x");
  model->ClearCounters();
  const MonitorSnapshot snap = model->Snapshot();
  EXPECT_EQ(snap.frames, 0u);
  EXPECT_EQ(snap.bad_lines, 0u);
  EXPECT_EQ(Row(snap, "WHEEL_GYRO_L")->count, 0u);
  EXPECT_EQ(Row(snap, "WHEEL_GYRO_L")->bad_crc, 0u);
}

TEST(MonitorModel, GivesTheSameScreenForTheSameFrames) {
  auto a = Model(), b = Model();
  Sender sa, sb;
  for (int i = 0; i < 50; ++i) {
    a->OnFrame(At(kT0 + i * 5 * kMs, sa.Gyro(i * 0.01)));
    b->OnFrame(At(kT0 + i * 5 * kMs, sb.Gyro(i * 0.01)));
  }
  EXPECT_EQ(RenderScreen(a->Snapshot(), MonitorView{}), RenderScreen(b->Snapshot(), MonitorView{}));
}

}  // namespace
}  // namespace rimodo::service
