#include "service/daemon/freshness_store.h"

#include <sys/stat.h>

#include <charconv>
#include <fstream>
#include <sstream>
#include <string>

namespace rimodo::service {

namespace {

bool ParseU64(const std::string& text, uint64_t* out) {
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, *out);
  return ec == std::errc() && p == end;
}

}  // namespace

Expected<FreshnessState> ReadFreshnessFile(const std::filesystem::path& path) {
  FreshnessState state;
  std::ifstream in(path);
  if (!in) {
    if (!std::filesystem::exists(path)) return state;  // a first start
    return MakeError(ErrorKind::kConfig, "security.freshness_file: cannot read " + path.string());
  }
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string kind, a, b, extra;
    fields >> kind >> a >> b >> extra;
    uint64_t x = 0, y = 0;
    const auto bad = [&] {
      return MakeError(ErrorKind::kConfig, path.string() + ":" + std::to_string(n) + ": not 'tx NEXT' or 'rx DATA_ID LATEST': '" +
                                               line.substr(0, 80) + "'");
    };
    if (kind == "tx" && b.empty() && ParseU64(a, &x) && x > 0) {
      state.tx_next = std::max(state.tx_next, x);
    } else if (kind == "rx" && extra.empty() && ParseU64(a, &x) && ParseU64(b, &y) && x <= 0xFFFF) {
      uint64_t& at = state.rx_latest[static_cast<uint16_t>(x)];
      at = std::max(at, y);
    } else {
      return bad();
    }
  }
  return state;
}

Status WriteFreshnessFile(const std::filesystem::path& path, const FreshnessState& state) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return MakeError("security.freshness_file: cannot write " + tmp.string());
    out << "# rimodo SecOC freshness (security.freshness_file)\ntx " << state.tx_next << "\n";
    for (const auto& [id, latest] : state.rx_latest) out << "rx " << id << " " << latest << "\n";
    out.flush();
    if (!out) return MakeError("security.freshness_file: cannot write " + tmp.string());
  }
  ::chmod(tmp.c_str(), 0600);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return MakeError("security.freshness_file: cannot rename " + tmp.string() + ": " + ec.message());
  return Status::Ok();
}

Expected<FreshnessState> FreshnessKeeper::Start() {
  auto state = ReadFreshnessFile(path_);
  if (!state) return state;
  FreshnessState reserved = *state;
  reserved.tx_next = state->tx_next + kBlock;
  if (Status s = WriteFreshnessFile(path_, reserved); !s.ok()) return MakeError(ErrorKind::kConfig, s.message());
  reserved_until_ = reserved.tx_next;
  return state;
}

Status FreshnessKeeper::Keep(uint64_t tx_next, const std::map<uint16_t, uint64_t>& rx_latest, bool stopping) {
  FreshnessState state;
  state.rx_latest = rx_latest;
  if (stopping) {
    state.tx_next = std::max(tx_next, uint64_t{1});  // nothing above it was used
  } else {
    if (tx_next + kBlock / 2 > reserved_until_) reserved_until_ = tx_next + kBlock;
    state.tx_next = reserved_until_;
  }
  return WriteFreshnessFile(path_, state);
}

}  // namespace rimodo::service
