// libFuzzer target: service::ParseConfig (toml++ and every key's range check) on arbitrary text.
// A config it accepts must pass its own Check() again: ParseConfig may not return what it would
// refuse.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "service/node/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto config = rimodo::service::ParseConfig(text, "fuzz.toml");
  if (config && !config->Check().ok()) std::abort();
  return 0;
}
