#include <string>
#include <variant>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "dbc/database.h"

namespace rimodo::dbc {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

Database LoadOrDie(std::string_view text) {
  Expected<Database> db = Database::LoadString(text, "test.dbc");
  EXPECT_TRUE(db.has_value()) << (db.has_value() ? "" : db.error());
  return db.has_value() ? std::move(db).value() : Database();
}

std::string AllWarnings(const Database& db) {
  std::string out;
  for (const Diagnostic& d : db.warnings()) out += d.ToString() + "\n";
  return out;
}

constexpr char kBasic[] = R"(VERSION "1.2.3"

NS_ :
	NS_DESC_
	CM_
	BA_DEF_
	SIG_VALTYPE_

BS_:

BU_: ECU1 ECU2,ECU3

VAL_TABLE_ Gears 0 "P" 1 "R" 2 "N" 3 "D" ;

BO_ 2566844926 EXT_MSG: 8 ECU1
 SG_ Speed : 0|16@1+ (0.01,0) [0|655.35] "km/h" ECU2,ECU3
 SG_ Torque : 16|12@1- (0.5,-10) [-1000|1000] "Nm" ECU2 ECU3
 SG_ Level : 32|32@1- (1,0) [0|0] "" Vector__XXX

BO_ 100 STD_MSG: 4 ECU2
 SG_ Gear : 7|3@0+ (1,0) [0|3] "" ECU1

CM_ "database comment";
CM_ BU_ ECU1 "engine";
CM_ BO_ 2566844926 "line one
line two with \"quotes\"";
CM_ SG_ 100 Gear "gear lever";
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_ SG_ "SigNote" STRING;
BA_DEF_ BO_ "GenMsgSendType" ENUM "Cyclic","OnEvent";
BA_DEF_ "BusType" STRING;
BA_DEF_DEF_ "GenMsgCycleTime" 0;
BA_DEF_DEF_ "GenMsgSendType" "Cyclic";
BA_ "BusType" "CAN";
BA_ "GenMsgCycleTime" BO_ 2566844926 20;
BA_ "GenMsgSendType" BO_ 100 1;
BA_ "SigNote" SG_ 100 Gear "three bits";
VAL_ 2566844926 Torque -1 "reverse" 0 "none" 1 "forward" ;
VAL_ 100 Gear 0 "P" 1 "R" 2 "N" 3 "D" ;
SIG_VALTYPE_ 2566844926 Level : 1;
)";

TEST(Parser, LoadsMessagesSignalsCommentsAndAttributes) {
  const Database db = LoadOrDie(kBasic);
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  EXPECT_EQ(db.version(), "1.2.3");
  EXPECT_THAT(db.nodes(), ElementsAre("ECU1", "ECU2", "ECU3"));
  ASSERT_EQ(db.messages().size(), 2u);

  // 2566844926 = 0x98FEF1FE: bit 31 is the extended flag.
  const Message* ext = db.FindMessage(0x18FEF1FE, true);
  ASSERT_NE(ext, nullptr);
  EXPECT_EQ(ext->name, "EXT_MSG");
  EXPECT_EQ(ext->length, 8u);
  EXPECT_EQ(ext->transmitter, "ECU1");
  EXPECT_EQ(ext->comment, "line one\nline two with \"quotes\"");
  ASSERT_TRUE(ext->cycle_time_ms.has_value());
  EXPECT_EQ(*ext->cycle_time_ms, 20.0);
  EXPECT_EQ(ext->IntAttribute("GenMsgCycleTime"), 20);

  const Signal* speed = ext->FindSignal("Speed");
  ASSERT_NE(speed, nullptr);
  EXPECT_EQ(speed->start_bit, 0u);
  EXPECT_EQ(speed->length, 16u);
  EXPECT_EQ(speed->byte_order, ByteOrder::kLittleEndian);
  EXPECT_FALSE(speed->is_signed);
  EXPECT_DOUBLE_EQ(speed->factor, 0.01);
  EXPECT_DOUBLE_EQ(speed->maximum, 655.35);
  EXPECT_EQ(speed->unit, "km/h");
  EXPECT_THAT(speed->receivers, ElementsAre("ECU2", "ECU3"));

  const Signal* torque = ext->FindSignal("Torque");
  ASSERT_NE(torque, nullptr);
  EXPECT_TRUE(torque->is_signed);
  EXPECT_DOUBLE_EQ(torque->offset, -10.0);
  EXPECT_DOUBLE_EQ(torque->minimum, -1000.0);
  EXPECT_THAT(torque->receivers, ElementsAre("ECU2", "ECU3"));  // space separated
  EXPECT_EQ(torque->value_descriptions.at(-1), "reverse");
  EXPECT_EQ(torque->value_descriptions.at(1), "forward");

  const Signal* level = ext->FindSignal("Level");
  ASSERT_NE(level, nullptr);
  EXPECT_EQ(level->value_type, ValueType::kFloat32);
  EXPECT_TRUE(level->receivers.empty());  // Vector__XXX = nobody
  EXPECT_FALSE(level->has_range());

  const Message* std_msg = db.FindMessage("STD_MSG");
  ASSERT_NE(std_msg, nullptr);
  EXPECT_EQ(std_msg->id, 100u);
  EXPECT_FALSE(std_msg->is_extended);
  EXPECT_FALSE(std_msg->cycle_time_ms.has_value());  // the default 0 means "not cyclic"
  EXPECT_EQ(std_msg->attributes.at("GenMsgSendType"), AttributeValue(std::string("OnEvent")));
  const Signal* gear = std_msg->FindSignal("Gear");
  ASSERT_NE(gear, nullptr);
  EXPECT_EQ(gear->byte_order, ByteOrder::kBigEndian);
  EXPECT_EQ(gear->comment, "gear lever");
  EXPECT_EQ(gear->attributes.at("SigNote"), AttributeValue(std::string("three bits")));
  EXPECT_EQ(gear->value_descriptions.size(), 4u);
}

TEST(Parser, FindsMessagesByIdOnlyWithTheRightFrameFormat) {
  const Database db = LoadOrDie(kBasic);
  EXPECT_EQ(db.FindMessage(0x18FEF1FE, false), nullptr);
  EXPECT_EQ(db.FindMessage(100, true), nullptr);
  EXPECT_NE(db.FindMessage(100, false), nullptr);
  EXPECT_EQ(db.FindMessage("NO_SUCH_MESSAGE"), nullptr);
  EXPECT_EQ(db.messages()[0].FindSignal("Nope"), nullptr);
  EXPECT_FALSE(db.messages()[0].IntAttribute("Nope").has_value());
}

TEST(Parser, ReportsAMalformedLineWithItsLineNumberAndLoadsTheRest) {
  constexpr char kText[] =
      "VERSION \"\"\n"                                              // 1
      "BU_: A\n"                                                    // 2
      "BO_ 1 FIRST: 8 A\n"                                          // 3
      " SG_ Good : 0|8@1+ (1,0) [0|0] \"\" A\n"                     // 4
      " SG_ Bad : 8|8@2+ (1,0) [0|0] \"\" A\n"                      // 5: byte order 2
      " SG_ AlsoGood : 16|8@1+ (1,0) [0|0] \"\" A\n"                // 6
      "BO_ 2 SECOND: 8 A\n"                                         // 7
      " SG_ X : 0|8@1+ (1,0) [0|0] \"\" A\n"                        // 8
      "VAL_ 2 X 1 \"one\" 2\n"                                      // 9: no text, no ';'
      "CM_ VAL_ 2 X 1 \"one\";\n"                                   // 10: CM_ of a VAL_
      "BO_ 3 THIRD: 2 A\n"                                          // 11
      " SG_ Y : 0|8@1+ (1,0) [0|0] \"\" A\n";                       // 12
  const Database db = LoadOrDie(kText);
  ASSERT_EQ(db.warnings().size(), 3u) << AllWarnings(db);

  const Diagnostic& bad_sign = db.warnings()[0];
  EXPECT_EQ(bad_sign.file, "test.dbc");
  EXPECT_EQ(bad_sign.line, 5);
  EXPECT_EQ(bad_sign.column, 16);  // the '2'
  EXPECT_THAT(bad_sign.message, HasSubstr("byte order"));
  EXPECT_THAT(bad_sign.ToString(), HasSubstr("test.dbc:5:16: expected byte order"));

  // The value 2 without text: reported at the end of line 9, where the text is missing.
  EXPECT_EQ(db.warnings()[1].line, 9);
  EXPECT_EQ(db.warnings()[1].column, 19);
  EXPECT_THAT(db.warnings()[1].message,
              HasSubstr("expected a value description, found the next statement 'CM_' on line 10"));
  EXPECT_EQ(db.warnings()[2].line, 10);
  EXPECT_EQ(db.warnings()[2].column, 5);
  EXPECT_THAT(db.warnings()[2].message, HasSubstr("found name 'VAL_'"));

  ASSERT_EQ(db.messages().size(), 3u);
  const Message* first = db.FindMessage("FIRST");
  ASSERT_NE(first, nullptr);
  EXPECT_EQ(first->signals.size(), 2u);
  EXPECT_NE(first->FindSignal("AlsoGood"), nullptr);
  EXPECT_TRUE(db.FindMessage("SECOND")->signals[0].value_descriptions.empty());
  ASSERT_NE(db.FindMessage("THIRD"), nullptr);
  EXPECT_EQ(db.FindMessage("THIRD")->signals.size(), 1u);
}

TEST(Parser, StrictModeTurnsTheFirstWarningIntoAnError) {
  constexpr char kText[] =
      "BO_ 1 M: 8 A\n"
      " SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n"
      "BO_ 2 N 8 A\n";  // missing ':'
  Expected<Database> lenient = Database::LoadString(kText, "bad.dbc");
  ASSERT_TRUE(lenient.has_value());
  EXPECT_EQ(lenient->messages().size(), 1u);
  EXPECT_EQ(lenient->warnings().size(), 1u);

  Expected<Database> strict = Database::LoadString(kText, "bad.dbc", LoadOptions{.strict = true});
  ASSERT_FALSE(strict.has_value());
  EXPECT_THAT(strict.error(), HasSubstr("bad.dbc:3:9: expected ':'"));
}

TEST(Parser, StrictModeAcceptsACleanFile) {
  Expected<Database> db = Database::LoadString(kBasic, "clean.dbc", LoadOptions{.strict = true});
  EXPECT_TRUE(db.has_value()) << (db.has_value() ? "" : db.error());
}

TEST(Parser, ConvertsLatin1CommentTextToUtf8) {
  // "Gr\xFC\xDF" is latin-1 for "Grüß"; \x80 is the euro sign in cp1252.
  const std::string text =
      "BO_ 1 M: 8 A\n"
      " SG_ T : 0|8@1+ (1,0) [0|0] \"\xB0" "C\" A\n"
      "CM_ BO_ 1 \"Gr\xFC\xDF \x80 5\";\n";
  const Database db = LoadOrDie(text);
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  ASSERT_EQ(db.messages().size(), 1u);
  EXPECT_EQ(db.messages()[0].comment, "Gr\xC3\xBC\xC3\x9F \xE2\x82\xAC 5");
  EXPECT_EQ(db.messages()[0].signals[0].unit, "\xC2\xB0" "C");
}

TEST(Parser, KeepsValidUtf8AsIs) {
  const std::string text = "BO_ 1 M: 8 A\nCM_ BO_ 1 \"Gr\xC3\xBC\xC3\x9F\";\n";
  const Database db = LoadOrDie(text);
  EXPECT_EQ(db.messages()[0].comment, "Gr\xC3\xBC\xC3\x9F");
}

TEST(Parser, SkipsOtherKnownStatementsWithoutWarnings) {
  constexpr char kText[] = R"(VERSION ""
NS_ :
	BA_DEF_REL_
	SG_MUL_VAL_
BS_: 500 : 12,34;
BU_: A B
BO_ 1 M: 8 A
 SG_ S : 0|8@1+ (1,0) [0|0] "" B
BO_TX_BU_ 1 : A,B;
EV_ Ev1: 0 [0|100] "" 0 1 DUMMY_NODE_VECTOR0 Vector__XXX;
ENVVAR_DATA_ Ev1: 4;
SGTYPE_ T1 : 8@1+ (1,0) [0|0] "" 0, Tbl;
SIG_GROUP_ 1 Group1 1 : S;
BA_DEF_REL_ BU_SG_REL_ "Rel" INT 0 10;
BA_DEF_DEF_REL_ "Rel" 0;
BA_REL_ "Rel" BU_SG_REL_ B SG_ 1 S 3;
BU_SG_REL_ B SG_ 1 S;
BU_BO_REL_ A 1;
CAT_DEF_ 1 Cat 0;
CAT_ BO_ 1 1;
FILTER 0 BO_ 1;
SIG_TYPE_REF_ 1 S : T1;
CM_ EV_ Ev1 "environment";
VAL_ Ev1 0 "off" 1 "on";
BA_ "X" BU_ A 1;
// a line comment
BO_ 2 LAST: 1 B
)";
  const Database db = LoadOrDie(kText);
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  EXPECT_EQ(db.messages().size(), 2u);
  EXPECT_NE(db.FindMessage("LAST"), nullptr);
}

TEST(Parser, ParsesMultiplexIndicatorsAndNamesTheMultiplexor) {
  constexpr char kText[] = R"(BO_ 2147483649 CASCADE: 8 Vector__XXX
 SG_ B_1 m1 : 24|8@1- (1,0) [0|0] "" Vector__XXX
 SG_ B_0 m0 : 16|8@1- (1,0) [0|0] "" Vector__XXX
 SG_ A_2_MUX_B m2M : 8|8@1- (1,0) [0|0] "" Vector__XXX
 SG_ A_1 m1 : 8|8@1- (1,0) [0|0] "" Vector__XXX
 SG_ MUX_A M : 0|8@1- (1,0) [0|0] "" Vector__XXX
BO_ 2 SIMPLE: 2 X
 SG_ SEL M : 0|4@1+ (1,0) [0|0] "" X
 SG_ P0 m0 : 8|8@1+ (1,0) [0|0] "" X
 SG_ P1 m12 : 8|8@1+ (1,0) [0|0] "" X
SG_MUL_VAL_ 2147483649 B_1 A_2_MUX_B 1-1;
SG_MUL_VAL_ 2147483649 B_0 A_2_MUX_B 0-0;
SG_MUL_VAL_ 2147483649 A_2_MUX_B MUX_A 2-2;
SG_MUL_VAL_ 2147483649 A_1 MUX_A 1 - 1;
)";
  const Database db = LoadOrDie(kText);
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  const Message* cascade = db.FindMessage(1, true);
  ASSERT_NE(cascade, nullptr);
  EXPECT_EQ(cascade->FindSignal("MUX_A")->mux_role, MuxRole::kMultiplexor);
  EXPECT_EQ(cascade->FindSignal("MUX_A")->multiplexor, "");
  const Signal* mux_b = cascade->FindSignal("A_2_MUX_B");
  EXPECT_EQ(mux_b->mux_role, MuxRole::kMultiplexedMultiplexor);
  EXPECT_EQ(mux_b->mux_value, 2u);
  EXPECT_EQ(mux_b->multiplexor, "MUX_A");
  EXPECT_EQ(cascade->FindSignal("B_0")->multiplexor, "A_2_MUX_B");
  EXPECT_EQ(cascade->FindSignal("A_1")->multiplexor, "MUX_A");

  const Message* simple = db.FindMessage("SIMPLE");
  ASSERT_NE(simple, nullptr);
  EXPECT_EQ(simple->FindSignal("P1")->mux_role, MuxRole::kMultiplexed);
  EXPECT_EQ(simple->FindSignal("P1")->mux_value, 12u);
  EXPECT_EQ(simple->FindSignal("P1")->multiplexor, "SEL");
  EXPECT_EQ(simple->FindSignal("SEL")->mux_role, MuxRole::kMultiplexor);
}

TEST(Parser, WarnsAboutMultiplexedSignalsWithoutAMultiplexor) {
  constexpr char kText[] =
      "BO_ 1 M: 8 A\n"
      " SG_ P0 m0 : 8|8@1+ (1,0) [0|0] \"\" A\n";
  const Database db = LoadOrDie(kText);
  ASSERT_EQ(db.warnings().size(), 1u);
  EXPECT_EQ(db.warnings()[0].line, 2);
  EXPECT_THAT(db.warnings()[0].message, HasSubstr("no multiplexor"));
}

TEST(Parser, WarnsAboutOverlappingSignalsAndSignalsThatDoNotFit) {
  constexpr char kText[] =
      "BO_ 1 M: 2 A\n"                                       // 1
      " SG_ A : 0|8@1+ (1,0) [0|0] \"\" A\n"                 // 2
      " SG_ B : 4|8@1+ (1,0) [0|0] \"\" A\n"                 // 3 overlaps A
      " SG_ C : 12|8@1+ (1,0) [0|0] \"\" A\n"                // 4 bits 12..19: beyond 2 bytes
      " SG_ D : 23|8@0+ (1,0) [0|0] \"\" A\n"                // 5 Motorola bits 16..23: beyond, overlaps C
      "BO_ 2 N: 8 A\n"                                       // 6
      " SG_ SEL M : 0|8@1+ (1,0) [0|0] \"\" A\n"             // 7
      " SG_ X m0 : 8|8@1+ (1,0) [0|0] \"\" A\n"              // 8
      " SG_ Y m1 : 8|8@1+ (1,0) [0|0] \"\" A\n";             // 9 same bits as X: fine
  const Database db = LoadOrDie(kText);
  std::vector<std::pair<int, std::string>> found;
  for (const Diagnostic& d : db.warnings()) found.emplace_back(d.line, d.message);
  ASSERT_EQ(found.size(), 4u) << AllWarnings(db);
  EXPECT_EQ(found[0].first, 3);
  EXPECT_THAT(found[0].second, HasSubstr("B overlaps signal A"));
  EXPECT_EQ(found[1].first, 4);
  EXPECT_THAT(found[1].second, HasSubstr("C (start bit 12, 8 bits) does not fit in the 2-byte message M"));
  EXPECT_EQ(found[2].first, 5);
  EXPECT_THAT(found[2].second, HasSubstr("D (start bit 23, 8 bits) does not fit"));
  EXPECT_EQ(found[3].first, 5);
  EXPECT_THAT(found[3].second, HasSubstr("D overlaps signal C"));
}

TEST(Parser, FindsOverlapsWithinOneMultiplexorValueAcrossMultiplexorsAndWithUnmultiplexedSignals) {
  // Twice: as is (up to 64 signals: every pair compared) and with 60 more signals of other
  // multiplexor values on bits no other signal uses (more than 64: bucketed by bit). The same
  // overlaps either way.
  for (const int padding : {0, 60}) {
    SCOPED_TRACE(padding);
    std::string text =
        "BO_ 2147483649 N: 8 A\n"                                          // 1
        " SG_ SEL M : 0|8@1+ (1,0) [0|0] \"\" A\n"                         // 2
        " SG_ X0 m0 : 8|8@1+ (1,0) [0|0] \"\" A\n"                         // 3
        " SG_ X1 m1 : 8|8@1+ (1,0) [0|0] \"\" A\n"                         // 4 other value: fine
        " SG_ Y0 m0 : 12|8@1+ (1,0) [0|0] \"\" A\n"                        // 5 same value: overlaps X0
        " SG_ PLAIN : 30|4@1+ (1,0) [0|0] \"\" A\n"                        // 6
        " SG_ Z1 m1 : 28|8@1+ (1,0) [0|0] \"\" A\n"                        // 7 overlaps PLAIN
        " SG_ SUB m2M : 40|8@1+ (1,0) [0|0] \"\" A\n"                      // 8
        " SG_ S5 m5 : 8|8@1+ (1,0) [0|0] \"\" A\n"                         // 9 SUB=5 within SEL=2: fine with X0, X1
        " SG_ R : 16|8@1+ (1,0) [0|0] \"\" A\n"                            // 10 ranges below
        " SG_ Q : 16|8@1+ (1,0) [0|0] \"\" A\n"                            // 11 ranges below
        " SG_ T : 16|8@1+ (1,0) [0|0] \"\" A\n";                           // 12 no mux: overlaps Y0, R, Q
    for (int k = 0; k < padding; ++k) {
      text += " SG_ PAD" + std::to_string(k) + " m" + std::to_string(10 + k) + " : 48|8@1+ (1,0) [0|0] \"\" A\n";
    }
    text +=
        "SG_MUL_VAL_ 2147483649 SUB SEL 2-2;\n"
        "SG_MUL_VAL_ 2147483649 S5 SUB 5-5;\n"
        "SG_MUL_VAL_ 2147483649 R SEL 3-4;\n"
        "SG_MUL_VAL_ 2147483649 Q SEL 4-6;\n";                              // R and Q share 4
    const Database db = LoadOrDie(text);
    std::vector<std::pair<int, std::string>> found;
    for (const Diagnostic& d : db.warnings()) found.emplace_back(d.line, d.message);
    ASSERT_EQ(found.size(), 6u) << AllWarnings(db);
    EXPECT_EQ(found[0].first, 5);
    EXPECT_THAT(found[0].second, HasSubstr("Y0 overlaps signal X0"));
    EXPECT_EQ(found[1].first, 7);
    EXPECT_THAT(found[1].second, HasSubstr("Z1 overlaps signal PLAIN"));
    EXPECT_EQ(found[2].first, 11);
    EXPECT_THAT(found[2].second, HasSubstr("Q overlaps signal R"));
    EXPECT_EQ(found[3].first, 12);
    EXPECT_THAT(found[3].second, HasSubstr("T overlaps signal Y0"));
    EXPECT_EQ(found[4].first, 12);
    EXPECT_THAT(found[4].second, HasSubstr("T overlaps signal R"));
    EXPECT_EQ(found[5].first, 12);
    EXPECT_THAT(found[5].second, HasSubstr("T overlaps signal Q"));
  }
}

TEST(Parser, InAMessageOfTwentyThousandMultiplexedSignalsReportsTheOneOverlapOnceAndEachDuplicateName) {
  std::string text = "BO_ 1 BIG: 64 A\n SG_ SEL M : 0|16@1+ (1,0) [0|0] \"\" A\n";
  for (int k = 0; k < 20000; ++k) {
    text += " SG_ S" + std::to_string(k) + " m" + std::to_string(k) + " : 16|16@1+ (1,0) [0|0] \"\" A\n";
  }
  text += " SG_ LATE m7 : 24|16@1+ (1,0) [0|0] \"\" A\n";   // line 20003: overlaps S7 over 8 bits
  text += " SG_ S9 m9 : 40|8@1+ (1,0) [0|0] \"\" A\n";      // line 20004: a second S9
  const Database db = LoadOrDie(text);
  std::vector<std::pair<int, std::string>> found;
  for (const Diagnostic& d : db.warnings()) found.emplace_back(d.line, d.message);
  ASSERT_EQ(found.size(), 2u) << AllWarnings(db);
  EXPECT_EQ(found[0].first, 20003);
  EXPECT_THAT(found[0].second, HasSubstr("LATE overlaps signal S7"));
  EXPECT_EQ(found[1].first, 20004);
  EXPECT_THAT(found[1].second, HasSubstr("duplicate signal name S9"));
}

TEST(Parser, WarnsAboutDuplicateMessageIdsAndNamesAtTheBoLine) {
  constexpr char kText[] =
      "BO_ 1 M: 8 A\n"
      "BO_ 1 N: 8 A\n"
      "BO_ 2 M: 8 A\n"
      "BO_ 2147483649 EXT_ONE: 8 A\n";  // extended 1: a different frame
  const Database db = LoadOrDie(kText);
  ASSERT_EQ(db.warnings().size(), 2u) << AllWarnings(db);
  EXPECT_EQ(db.warnings()[0].line, 2);
  EXPECT_THAT(db.warnings()[0].message, HasSubstr("same id 0x1 as message M"));
  EXPECT_EQ(db.warnings()[1].line, 3);
  EXPECT_THAT(db.warnings()[1].message, HasSubstr("duplicate message name M"));
  EXPECT_EQ(db.FindMessage(1, false)->name, "M");  // the first one wins
}

TEST(Parser, WarnsAboutReferencesToUnknownMessagesAndSignals) {
  constexpr char kText[] =
      "BO_ 1 M: 8 A\n"
      " SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\n"
      "CM_ BO_ 7 \"who\";\n"
      "VAL_ 1 T 0 \"zero\";\n";
  const Database db = LoadOrDie(kText);
  ASSERT_EQ(db.warnings().size(), 2u) << AllWarnings(db);
  EXPECT_THAT(db.warnings()[0].ToString(), HasSubstr("test.dbc:3:5: unknown message id 7"));
  EXPECT_THAT(db.warnings()[1].ToString(), HasSubstr("test.dbc:4:6: message M has no signal T"));
}

TEST(Parser, DetectsCanFdFramesFromVFrameFormat) {
  constexpr char kText[] = R"(BO_ 1 CLASSIC: 8 A
BO_ 2 FD_BY_INDEX: 64 A
BO_ 3 FD_BY_LABEL: 12 A
BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD","ExtendedCAN_FD";
BA_DEF_DEF_ "VFrameFormat" "StandardCAN";
BA_ "VFrameFormat" BO_ 2 14;
BA_ "VFrameFormat" BO_ 3 "ExtendedCAN_FD";
)";
  const Database db = LoadOrDie(kText);
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  EXPECT_FALSE(db.FindMessage("CLASSIC")->is_fd);
  EXPECT_TRUE(db.FindMessage("FD_BY_INDEX")->is_fd);
  EXPECT_TRUE(db.FindMessage("FD_BY_LABEL")->is_fd);
  EXPECT_EQ(db.FindMessage("FD_BY_INDEX")->attributes.at("VFrameFormat"),
            AttributeValue(std::string("StandardCAN_FD")));
}

TEST(Parser, ParsesFloatAndDoubleValueTypes) {
  constexpr char kText[] =
      "BO_ 1 M: 16 A\n"
      " SG_ F : 0|32@1- (1,0) [0|0] \"\" A\n"
      " SG_ D : 64|64@1- (1,0) [0|0] \"\" A\n"
      " SG_ I : 32|16@1- (1,0) [0|0] \"\" A\n"
      "SIG_VALTYPE_ 1 F : 1;\n"
      "SIG_VALTYPE_ 1 D : 2;\n"
      "SIG_VALTYPE_ 1 I : 1;\n";  // a 16-bit float does not exist
  const Database db = LoadOrDie(kText);
  const Message& m = db.messages()[0];
  EXPECT_EQ(m.FindSignal("F")->value_type, ValueType::kFloat32);
  EXPECT_EQ(m.FindSignal("D")->value_type, ValueType::kFloat64);
  EXPECT_EQ(m.FindSignal("I")->value_type, ValueType::kInteger);
  ASSERT_EQ(db.warnings().size(), 1u);
  EXPECT_EQ(db.warnings()[0].line, 7);
}

TEST(Parser, ReadsNumbersInExponentNotationAndNamesStartingWithDigits) {
  constexpr char kText[] =
      "BO_ 1178 2017_6: 8 XXX\n"
      " SG_ LAT : 0|32@1- (1E-07,-1.5e+2) [-90|90] \"deg\" XXX\n";
  const Database db = LoadOrDie(kText);
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  const Signal& lat = db.messages()[0].signals[0];
  EXPECT_EQ(db.messages()[0].name, "2017_6");
  EXPECT_DOUBLE_EQ(lat.factor, 1e-7);
  EXPECT_DOUBLE_EQ(lat.offset, -150.0);
  EXPECT_DOUBLE_EQ(lat.minimum, -90.0);
}

TEST(Parser, AcceptsCrLfLineEnds) {
  const Database db = LoadOrDie("BO_ 1 M: 8 A\r\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" A\r\nBO_ 2 N: 8 A\r\n");
  EXPECT_TRUE(db.warnings().empty()) << AllWarnings(db);
  EXPECT_EQ(db.messages().size(), 2u);
}

TEST(Parser, FormatsDiagnosticsAsFileLineColumnMessage) {
  const Diagnostic d{"a.dbc", 12, 3, "expected ';'"};
  EXPECT_EQ(d.ToString(), "a.dbc:12:3: expected ';'");
}

TEST(Parser, FailsToLoadAMissingFile) {
  Expected<Database> db = Database::LoadFile("/nonexistent/x.dbc");
  ASSERT_FALSE(db.has_value());
  EXPECT_THAT(db.error(), HasSubstr("/nonexistent/x.dbc"));
}

TEST(Parser, SaysADirectoryGivenAsADbcIsOneInsteadOfAborting) {
  // `rimodo dbc check /tmp` threw std::ios_failure out of main (exit 134).
  Expected<Database> db = Database::LoadFile(std::filesystem::temp_directory_path());
  ASSERT_FALSE(db.has_value());
  EXPECT_THAT(db.error(), HasSubstr("is a directory"));
}

TEST(Database, MergesAnotherDatabaseAndRefusesDuplicates) {
  Database a = LoadOrDie("BO_ 1 A1: 8 X\nBO_ 2 A2: 8 X\n");
  const Database b = LoadOrDie("BU_: Y\nBO_ 3 B1: 8 Y\n");
  const Database same_id = LoadOrDie("BO_ 2 OTHER: 8 Y\n");
  const Database same_name = LoadOrDie("BO_ 9 A1: 8 Y\n");

  EXPECT_TRUE(a.Merge(b).ok());
  EXPECT_EQ(a.messages().size(), 3u);
  ASSERT_NE(a.FindMessage(3, false), nullptr);
  EXPECT_EQ(a.FindMessage("B1")->id, 3u);
  EXPECT_THAT(a.nodes(), ElementsAre("Y"));

  const Status id_clash = a.Merge(same_id);
  EXPECT_FALSE(id_clash.ok());
  EXPECT_THAT(id_clash.message(), HasSubstr("OTHER"));
  EXPECT_THAT(id_clash.message(), HasSubstr("A2"));
  const Status name_clash = a.Merge(same_name);
  EXPECT_FALSE(name_clash.ok());
  EXPECT_THAT(name_clash.message(), HasSubstr("A1"));
  EXPECT_EQ(a.messages().size(), 3u);  // nothing added on failure
}

}  // namespace
}  // namespace rimodo::dbc
