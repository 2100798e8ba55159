// DBC engine benchmarks: decode throughput (frames/s, signals/s) over real frames, and parse
// time of the largest opendbc files. Data from ../shared/corpus (skipped when absent).
//   make bench      (or build/bin/dbc_bench --benchmark_filter=...)
#include <benchmark/benchmark.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "can/candump_log.h"
#include "dbc/codec.h"
#include "dbc/database.h"
#include "dbc/plan.h"
#include "dbc/e2e.h"
#include "dbc/secoc.h"

namespace {

using rimodo::dbc::Database;
using rimodo::dbc::DatabaseDecoder;
using rimodo::dbc::DecodedSignal;
using rimodo::dbc::DecodePlan;

const std::filesystem::path kShared = RIMODO_SOURCE_DIR "/../shared/corpus";

std::string ReadAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::unique_ptr<Database> Load(const std::filesystem::path& path) {
  auto db = Database::LoadFile(path);
  if (!db) return nullptr;
  return std::make_unique<Database>(std::move(db).value());
}

struct Corpus {
  std::vector<std::unique_ptr<Database>> dbs;
  std::unique_ptr<DatabaseDecoder> decoder;  // over all of dbs: the first that has an id decodes it
  std::vector<rimodo::can::Frame> frames;

  void MakeDecoder() {
    std::vector<const Database*> views;
    for (const auto& db : dbs) views.push_back(db.get());
    decoder = std::make_unique<DatabaseDecoder>(views);
  }
};

// The Kona EV log with its three DBCs (the first DBC that knows an id decodes it).
const Corpus* Kona() {
  static const std::unique_ptr<Corpus> corpus = [] {
    const std::filesystem::path dir = kShared / "logs" / "kona-ev";
    auto c = std::make_unique<Corpus>();
    for (const char* name : {"pcan.dbc", "ccan.dbc", "bcan.dbc"}) {
      if (auto db = Load(dir / name)) c->dbs.push_back(std::move(db));
    }
    c->MakeDecoder();
    std::ifstream in(dir / "2019-pcan-ccan-power-off-on-ready-off.log");
    std::string line;
    while (std::getline(in, line)) {
      if (auto f = rimodo::can::ParseCandumpLine(line)) c->frames.push_back(f->frame);
    }
    return c->frames.empty() || c->dbs.size() != 3 ? nullptr : std::move(c);
  }();
  return corpus.get();
}

// A few busy opendbc messages (by name) with random payloads of their length.
const Corpus* Opendbc() {
  static const std::unique_ptr<Corpus> corpus = [] {
    auto c = std::make_unique<Corpus>();
    const std::vector<std::pair<std::string, std::vector<std::string>>> picks = {
        {"opendbc/vw_mqb.dbc", {"ESP_21", "LWI_01", "Motor_20", "ACC_06", "Getriebe_11"}},
        {"opendbc/tesla_can.dbc", {"DI_torque1", "DI_torque2", "ESP_115h", "STW_ANGLHP_STAT"}},
        {"opendbc/hyundai_2015_ccan.dbc", {"WHL_SPD11", "EMS11", "SAS11", "TCS13", "CLU11"}},
    };
    std::mt19937 rng(1);
    for (const auto& [file, names] : picks) {
      auto db = Load(kShared / "dbc" / file);
      if (!db) return std::unique_ptr<Corpus>();
      for (const std::string& name : names) {
        const rimodo::dbc::Message* m = db->FindMessage(name);
        if (m == nullptr) continue;
        for (int k = 0; k < 64; ++k) {
          rimodo::can::Frame f;
          f.id = m->id;
          f.extended = m->is_extended;
          f.len = static_cast<uint8_t>(m->length);
          for (uint8_t i = 0; i < f.len; ++i) f.data[i] = static_cast<uint8_t>(rng());
          c->frames.push_back(f);
        }
      }
      c->dbs.push_back(std::move(db));
    }
    std::shuffle(c->frames.begin(), c->frames.end(), rng);
    c->MakeDecoder();
    return c->frames.empty() ? nullptr : std::move(c);
  }();
  return corpus.get();
}

// The hot path: look the id up, decode into a fixed buffer. No allocation per frame.
void DecodeFrames(benchmark::State& state, const Corpus* c) {
  if (c == nullptr) {
    state.SkipWithError("corpus not found under ../shared/corpus");
    return;
  }
  std::vector<DecodedSignal> out(512);
  uint64_t frames = 0, signals = 0;
  double sink = 0.0;
  for (auto _ : state) {
    for (const rimodo::can::Frame& f : c->frames) {
      const DecodePlan* plan = c->decoder->Find(f.id, f.extended);  // one lookup for all the DBCs
      ++frames;
      if (plan == nullptr) continue;
      const size_t n = plan->DecodeInto(f.payload(), out);
      signals += n;
      if (n > 0) sink += out[0].value;
    }
    benchmark::DoNotOptimize(sink);
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["signals/s"] = benchmark::Counter(static_cast<double>(signals), benchmark::Counter::kIsRate);
}

// The convenient API (dbc::Decode: a DecodeResult with a vector per frame) for comparison.
void DecodeFramesConvenient(benchmark::State& state, const Corpus* c) {
  if (c == nullptr) {
    state.SkipWithError("corpus not found under ../shared/corpus");
    return;
  }
  uint64_t frames = 0, signals = 0;
  for (auto _ : state) {
    for (const rimodo::can::Frame& f : c->frames) {
      const DecodePlan* plan = c->decoder->Find(f.id, f.extended);
      ++frames;
      if (plan == nullptr) continue;
      const rimodo::dbc::DecodeResult r = plan->Decode(f.payload());
      signals += r.signals.size();
      benchmark::DoNotOptimize(r.signals.data());
    }
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["signals/s"] = benchmark::Counter(static_cast<double>(signals), benchmark::Counter::kIsRate);
}

void BM_DecodeKonaLog(benchmark::State& state) { DecodeFrames(state, Kona()); }
void BM_DecodeOpendbcMessages(benchmark::State& state) { DecodeFrames(state, Opendbc()); }
void BM_DecodeKonaLogWithDecodeResult(benchmark::State& state) { DecodeFramesConvenient(state, Kona()); }
BENCHMARK(BM_DecodeKonaLog)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeOpendbcMessages)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DecodeKonaLogWithDecodeResult)->Unit(benchmark::kMillisecond);

// Encoding the busy opendbc messages with every plain signal given a raw value: the bits set one
// at a time (InsertBits per signal, what dbc::Encode did) against the EncodePlan (one 8-byte
// store per signal, multiplexing checked), and the convenient map form on a kept plan.
struct EncodeCase {
  const rimodo::dbc::Message* message;
  std::unique_ptr<rimodo::dbc::EncodePlan> plan;
  std::vector<rimodo::dbc::RawSignal> raws;
  std::map<std::string, double> values;
};

const std::vector<EncodeCase>* EncodeCases() {
  static const std::unique_ptr<std::vector<EncodeCase>> cases = [] {
    const Corpus* c = Opendbc();
    if (c == nullptr) return std::unique_ptr<std::vector<EncodeCase>>();
    auto out = std::make_unique<std::vector<EncodeCase>>();
    std::mt19937_64 rng(3);
    for (const auto& db : c->dbs) {
      for (const rimodo::dbc::Message& m : db->messages()) {
        if (m.signals.size() < 4 || m.length > 8) continue;
        EncodeCase e{&m, std::make_unique<rimodo::dbc::EncodePlan>(m), {}, {}};
        for (size_t k = 0; k < m.signals.size(); ++k) {
          const rimodo::dbc::Signal& s = m.signals[k];
          if (s.mux_role != rimodo::dbc::MuxRole::kPlain || !rimodo::dbc::SignalFits(s, m.length)) continue;
          const uint64_t raw = s.length >= 64 ? 0 : rng() & ((uint64_t{1} << s.length) - 1);
          e.raws.push_back({k, raw});
          e.values[s.name] = s.has_range() ? s.minimum : s.offset;
        }
        if (!e.raws.empty()) out->push_back(std::move(e));
        if (out->size() >= 64) break;
      }
    }
    return out;
  }();
  return cases.get();
}

void BM_EncodeBitsOneAtATime(benchmark::State& state) {
  const auto* cases = EncodeCases();
  if (cases == nullptr) return state.SkipWithError("corpus not found under ../shared/corpus");
  std::array<uint8_t, 8> payload{};
  uint64_t signals = 0;
  for (auto _ : state) {
    for (const EncodeCase& e : *cases) {
      payload.fill(0);
      for (const auto& r : e.raws) {
        const rimodo::dbc::Signal& s = e.message->signals[r.index];
        rimodo::dbc::InsertBits(std::span(payload.data(), e.message->length), s.start_bit, s.length, s.byte_order, r.raw);
      }
      signals += e.raws.size();
      benchmark::DoNotOptimize(payload.data());
    }
  }
  state.counters["signals/s"] = benchmark::Counter(static_cast<double>(signals), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EncodeBitsOneAtATime)->Unit(benchmark::kMicrosecond);

void BM_EncodeThroughPlan(benchmark::State& state) {
  const auto* cases = EncodeCases();
  if (cases == nullptr) return state.SkipWithError("corpus not found under ../shared/corpus");
  std::array<uint8_t, 8> payload{};
  std::array<rimodo::dbc::RawSignal, 64> raws;
  uint64_t signals = 0;
  for (auto _ : state) {
    for (const EncodeCase& e : *cases) {
      std::copy(e.raws.begin(), e.raws.end(), raws.begin());
      if (!e.plan->EncodeRaw(std::span(raws.data(), e.raws.size()), std::span(payload.data(), e.message->length)).ok()) {
        return state.SkipWithError("EncodeRaw failed");
      }
      signals += e.raws.size();
      benchmark::DoNotOptimize(payload.data());
    }
  }
  state.counters["signals/s"] = benchmark::Counter(static_cast<double>(signals), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EncodeThroughPlan)->Unit(benchmark::kMicrosecond);

void BM_EncodeMapThroughPlan(benchmark::State& state) {
  const auto* cases = EncodeCases();
  if (cases == nullptr) return state.SkipWithError("corpus not found under ../shared/corpus");
  uint64_t signals = 0;
  for (auto _ : state) {
    for (const EncodeCase& e : *cases) {
      auto payload = e.plan->Encode(e.values);
      if (!payload) return state.SkipWithError(payload.error().c_str());
      signals += e.values.size();
      benchmark::DoNotOptimize(payload->data());
    }
  }
  state.counters["signals/s"] = benchmark::Counter(static_cast<double>(signals), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EncodeMapThroughPlan)->Unit(benchmark::kMicrosecond);

void BM_Parse(benchmark::State& state, const std::string& file) {
  const std::string text = ReadAll(kShared / "dbc" / "opendbc" / file);
  if (text.empty()) {
    state.SkipWithError("file not found");
    return;
  }
  size_t messages = 0;
  for (auto _ : state) {
    auto db = Database::LoadString(text, file);
    messages = db ? db->messages().size() : 0;
    benchmark::DoNotOptimize(messages);
  }
  state.counters["KB"] = static_cast<double>(text.size()) / 1024.0;
  state.counters["messages"] = static_cast<double>(messages);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(text.size()));
}
BENCHMARK_CAPTURE(BM_Parse, ford_lincoln_base_pt, std::string("ford_lincoln_base_pt.dbc"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Parse, vw_mqb, std::string("vw_mqb.dbc"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Parse, hyundai_2015_ccan, std::string("hyundai_2015_ccan.dbc"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Parse, ESR, std::string("ESR.dbc"))->Unit(benchmark::kMillisecond);

// `dbc check`'s cost on a large multiplexed file (issue 18: 20k signals took 49 s when every
// pair of signals was compared): 100 messages of 1000 multiplexed signals, and one of 100 000.
void BM_ParseMultiplexed(benchmark::State& state) {
  const int per_message = static_cast<int>(state.range(0));
  std::string text = "BU_: ECU\n";
  for (int m = 0; m < 100000 / per_message; ++m) {
    text += "BO_ " + std::to_string(m + 1) + " MSG" + std::to_string(m) + ": 64 ECU\n";
    text += " SG_ MUX" + std::to_string(m) + " M : 0|16@1+ (1,0) [0|65535] \"\" ECU\n";
    for (int j = 0; j < per_message; ++j) {
      text += " SG_ S" + std::to_string(m) + "_" + std::to_string(j) + " m" + std::to_string(j) +
              " : 16|16@1+ (0.1,0) [0|6553.5] \"km/h\" ECU\n";
    }
  }
  size_t signals = 0;
  for (auto _ : state) {
    auto db = Database::LoadString(text, "multiplexed.dbc");
    signals = 0;
    if (db) {
      for (const auto& message : db->messages()) signals += message.signals.size();
    }
    benchmark::DoNotOptimize(signals);
  }
  state.counters["signals"] = static_cast<double>(signals);
  state.counters["KB"] = static_cast<double>(text.size()) / 1024.0;
}
BENCHMARK(BM_ParseMultiplexed)->Arg(1000)->Arg(100000)->Unit(benchmark::kMillisecond)->Iterations(3);

// What authenticating a frame costs (issue 18), beside what E2E costs: the CRC-8 of an 8-byte
// payload, and SecOC's AES-128-CMAC over data ID + payload + freshness, signed and verified.
const rimodo::dbc::SecOcKey kBenchKey = *rimodo::dbc::ParseSecOcKey("000102030405060708090a0b0c0d0e0f");

void BM_E2eCrc8Byte(benchmark::State& state) {
  std::array<uint8_t, 8> payload{1, 2, 3, 4, 5, 6, 7, 0};
  for (auto _ : state) {
    payload[0]++;
    benchmark::DoNotOptimize(rimodo::dbc::E2eCrc(0x0110, payload, 7));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_E2eCrc8Byte);

void BM_SecOcSign8Byte(benchmark::State& state) {
  auto cmac = rimodo::dbc::Cmac::Create(kBenchKey);
  rimodo::dbc::SecOcSigner signer(std::move(*cmac), rimodo::dbc::SecOcLayout{});
  std::array<uint8_t, 8> payload{1, 2, 3, 4, 5, 6, 7, 8};
  for (auto _ : state) {
    payload[0]++;
    benchmark::DoNotOptimize(*signer.Sign(0x0110, payload));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SecOcSign8Byte);

void BM_SecOcVerify8Byte(benchmark::State& state) {
  auto signer_cmac = rimodo::dbc::Cmac::Create(kBenchKey);
  auto verifier_cmac = rimodo::dbc::Cmac::Create(kBenchKey);
  rimodo::dbc::SecOcSigner signer(std::move(*signer_cmac), rimodo::dbc::SecOcLayout{});
  rimodo::dbc::SecOcVerifier verifier(std::move(*verifier_cmac), rimodo::dbc::SecOcLayout{});
  std::array<uint8_t, 8> payload{1, 2, 3, 4, 5, 6, 7, 8};
  std::vector<rimodo::dbc::SecOcSigner::Signed> frames(4096);
  for (auto& f : frames) f = *signer.Sign(0x0110, payload);
  size_t k = 0, authentic = 0;
  for (auto _ : state) {
    if (k == frames.size()) {  // sign the next batch outside the timing
      state.PauseTiming();
      for (auto& f : frames) f = *signer.Sign(0x0110, payload);
      k = 0;
      state.ResumeTiming();
    }
    const auto& f = frames[k++];
    authentic += verifier.Verify(0x0110, payload, f.freshness, f.mac) == rimodo::dbc::SecOcVerdict::kAuthentic;
  }
  if (static_cast<int64_t>(authentic) != state.iterations()) state.SkipWithError("a signed frame was not authentic");
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SecOcVerify8Byte);

}  // namespace

BENCHMARK_MAIN();
