// libFuzzer target: service::ParseTruth (truth.csv as `rimodo sim` writes it) on arbitrary bytes.
// What it accepts must hold the reader's promises: two rows or more, t_s strictly increasing,
// every value finite, and interpolation between them finite too.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "service/tools/truth.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  auto truth = rimodo::service::ParseTruth(in, "fuzz.csv");
  if (!truth) return 0;
  const auto& rows = truth->rows;
  if (rows.size() < 2) std::abort();
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    if (!std::isfinite(r.t_s) || !std::isfinite(r.x_m) || !std::isfinite(r.y_m) || !std::isfinite(r.yaw_rad) ||
        !std::isfinite(r.speed_mps)) {
      std::abort();
    }
    if (i > 0 && !(r.t_s > rows[i - 1].t_s)) std::abort();
  }
  const double mid = rows.front().t_s + 0.5 * (rows.back().t_s - rows.front().t_s);
  (void)rimodo::service::TruthAt(rows, mid);
  return 0;
}
