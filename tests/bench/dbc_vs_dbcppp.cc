// rimodo's side of the comparison with dbcppp (make bench, tests/bench/dbc_vs_dbcppp.sh): the same
// measurement as dbcppp's two harnesses in ../shared/baselines/dbcppp, so that the ratio is fair.
//   dbc_vs_dbcppp decode LOG DBC...   every frame of a candump log whose id a DBC knows (the first
//                                     DBC that has it), all its signals to physical values; best of 30
//   dbc_vs_dbcppp parse DBC           the file's text (read beforehand) to a database; best of 15
// The output lines read as dbcppp's, with "rimodo" in front.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "dbc/database.h"
#include "dbc/plan.h"

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

std::string ReadAll(const char* path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

int Decode(const char* log_path, int dbc_count, char** dbc_paths) {
  std::vector<std::unique_ptr<rimodo::dbc::Database>> dbs;
  std::vector<const rimodo::dbc::Database*> views;
  for (int i = 0; i < dbc_count; ++i) {
    auto db = rimodo::dbc::Database::LoadFile(dbc_paths[i]);
    if (!db) {
      std::fprintf(stderr, "load fail %s: %s\n", dbc_paths[i], db.error().c_str());
      continue;
    }
    dbs.push_back(std::make_unique<rimodo::dbc::Database>(std::move(db).value()));
    views.push_back(dbs.back().get());
  }
  // One decoder over all the DBCs: the first that has an id decodes it (dbcppp's harness keeps
  // the first message of an id in one map, the same choice).
  const rimodo::dbc::DatabaseDecoder decoder(views);
  std::vector<rimodo::can::Frame> frames;
  std::ifstream log(log_path);
  std::string line;
  while (std::getline(log, line)) {
    if (auto f = rimodo::can::ParseCandumpLine(line)) frames.push_back(f->frame);
  }
  std::vector<rimodo::dbc::DecodedSignal> out(std::max<size_t>(decoder.max_signal_count(), 1));
  double sink = 0.0;
  size_t signals = 0, decoded = 0;
  double best = 1e9;
  for (int rep = 0; rep < 30; ++rep) {
    const auto t0 = Clock::now();
    signals = 0;
    decoded = 0;
    for (const rimodo::can::Frame& f : frames) {
      const rimodo::dbc::DecodePlan* plan = decoder.Find(f.id, f.extended);
      if (plan == nullptr) continue;
      ++decoded;
      const size_t n = plan->DecodeInto(f.payload(), out);
      for (size_t k = 0; k < n; ++k) sink += out[k].value;
      signals += n;
    }
    best = std::min(best, Seconds(t0));
  }
  std::printf("rimodo: %zu frames decoded, %zu signals; best %.3f ms; %.2f M frames/s, %.2f M signals/s (sink %g)\n",
              decoded, signals, best * 1e3, static_cast<double>(decoded) / best / 1e6,
              static_cast<double>(signals) / best / 1e6, sink);
  return decoded > 0 ? 0 : 1;
}

int Parse(const char* path) {
  const std::string text = ReadAll(path);
  double best = 1e9;
  size_t messages = 0;
  for (int i = 0; i < 15; ++i) {
    const auto t0 = Clock::now();
    auto db = rimodo::dbc::Database::LoadString(text, path);
    const double dt = Seconds(t0);
    best = std::min(best, dt);
    messages = db ? db->messages().size() : 0;
  }
  std::printf("rimodo parse %s: %zu messages, best %.2f ms\n", path, messages, best * 1e3);
  return messages > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 4 && std::strcmp(argv[1], "decode") == 0) return Decode(argv[2], argc - 3, argv + 3);
  if (argc == 3 && std::strcmp(argv[1], "parse") == 0) return Parse(argv[2]);
  std::fprintf(stderr, "usage: %s decode LOG DBC... | parse DBC\n", argv[0]);
  return 2;
}
