// libFuzzer target: can::ParseCandumpLine, ParseAnyCandumpLine (candump's other formats) and
// ParseFrameText on arbitrary lines; a parsed frame is formatted back as -L, parsed again (same
// frame), and decoded with a small multiplexed DBC.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "can/candump_log.h"
#include "dbc/database.h"
#include "dbc/plan.h"

namespace {

const rimodo::dbc::Database& Db() {
  static const rimodo::dbc::Database db = *rimodo::dbc::Database::LoadString(R"(
BO_ 291 STD: 8 X
 SG_ MUX M : 0|4@1+ (1,0) [0|0] "" X
 SG_ A m1 : 8|12@0- (0.5,1) [0|0] "" X
 SG_ B m2 : 4|60@1+ (1,0) [0|0] "" X
BO_ 2147483940 EXT: 64 X
 SG_ W : 100|64@0- (1,0) [0|0] "" X
 SG_ F : 480|32@1- (1,0) [0|0] "" X
SIG_VALTYPE_ 2147483940 F : 1;
)", "fuzz.dbc");
  return db;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const rimodo::dbc::DatabaseDecoder decoder(Db());
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  (void)rimodo::can::ParseFrameText(line);
  if (auto any = rimodo::can::ParseAnyCandumpLine(line)) {
    const std::string text = rimodo::can::FormatCandumpLine(any->frame, 9);
    auto again = rimodo::can::ParseCandumpLine(text);
    if (!again || !(again->frame == any->frame.frame) || again->t_ns != any->frame.t_ns || again->iface != any->frame.iface) {
      std::abort();  // any format, written as -L, reads back as the same frame
    }
  }
  auto tf = rimodo::can::ParseCandumpLine(line);
  if (!tf) return 0;
  const std::string text = rimodo::can::FormatCandumpLine(*tf, 9);
  auto again = rimodo::can::ParseCandumpLine(text);
  if (!again || !(again->frame == tf->frame) || again->t_ns != tf->t_ns || again->iface != tf->iface) {
    std::abort();  // formatting a parsed line must give the same frame back
  }
  if (const rimodo::dbc::DecodePlan* plan = decoder.Find(tf->frame.id, tf->frame.extended)) {
    std::vector<rimodo::dbc::DecodedSignal> out(plan->signal_count());
    plan->DecodeInto(tf->frame.payload(), out);
    (void)plan->Decode(tf->frame.payload());
  }
  return 0;
}
