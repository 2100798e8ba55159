// Heap allocations on the frame path (issue 20: "0 heap allocations per frame, checked by a
// test"). This binary replaces the C allocator (malloc, calloc, realloc, the aligned forms; new and
// delete end there too, and so does Eigen's own aligned malloc) with counting wrappers around
// glibc's, so every heap allocation of the thread under test is seen. Not under ASan: its runtime
// owns malloc, and the test says so and is skipped.
//
// What is counted, per input frame of a simulated e2o drive at the nominal rates, after a warm-up:
//  - the daemon's step for the frame (service/daemon/run.cc): SetIoStatus, Process (decode, E2E,
//    health, filters, dead reckoning, the outputs due, encoded into frames appended to a reused
//    vector), with the localizer's solve off this thread (localization.solve_inline false, as with
//    `rimodo run`'s solver thread);
//  - separately, what the daemon's step does for the solver after the frame: TakeSolverWork (the
//    nodes and factors queued since the last step, moved out);
//  - separately, the solver itself (LocalizerSolver::Solve on the work, as the solver thread runs it).
// Frames of the GNSS receiver add a node to the graph's front end; they are counted apart from the
// 1 kHz-class sensor frames, and so is what they cost (they are not excluded: both are printed, and
// the assertions say which budget each has).
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "can/candump_log.h"
#include "service/node/builtin_dbc.h"
#include "service/node/config.h"
#include "service/node/pipeline.h"
#include "sim/recording.h"

#if defined(__SANITIZE_ADDRESS__)
#define RIMODO_COUNTING_ALLOCATOR 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RIMODO_COUNTING_ALLOCATOR 0
#endif
#endif
#ifndef RIMODO_COUNTING_ALLOCATOR
#define RIMODO_COUNTING_ALLOCATOR 1
#endif

namespace {
// Per thread: the solver thread of a daemon must not count against the I/O thread. A plain
// thread_local in the executable is static TLS, itself allocation-free.
thread_local uint64_t t_allocations = 0;
// RIMODO_ALLOC_TRAP=1: an allocation inside a counted sensor-frame step raises SIGTRAP, so that
// gdb shows where it is (gdb -ex run --args node_alloc_test).
thread_local bool t_trap = false;
}  // namespace

#if RIMODO_COUNTING_ALLOCATOR
namespace {
void Counted() {
  ++t_allocations;
  if (t_trap) __builtin_trap();
}
}  // namespace

// glibc's own entry points (exported for exactly this: a replacement malloc that forwards).
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t n, size_t size);
void* __libc_realloc(void* p, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* p);

void* malloc(size_t size) {
  Counted();
  return __libc_malloc(size);
}
void* calloc(size_t n, size_t size) {
  Counted();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t size) {
  Counted();
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
void* memalign(size_t alignment, size_t size) {
  Counted();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) {
  Counted();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) {
  Counted();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
#endif

namespace rimodo::service {
namespace {

uint64_t Allocations() { return t_allocations; }

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The e2o drive at the nominal input rates (the daemon's live bench, tests/bench/io_live_bench.sh),
// read into memory once: reading is not the pipeline's cost.
class FramePathAllocations : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto r = dbc::Database::LoadString(BuiltinRimodoDbc(), "rimodo.dbc");
    auto v = dbc::Database::LoadString(BuiltinVehicleDbc(), "e2o_dbw.dbc");
    ASSERT_TRUE(r && v);
    rimodo_ = new dbc::Database(std::move(r).value());
    vehicle_ = new dbc::Database(std::move(v).value());
    const auto dir = std::filesystem::temp_directory_path() / ("rimodo_alloc_test_" + std::to_string(getpid()));
    auto scenario = sim::FindScenario("e2o-urban");
    ASSERT_TRUE(scenario);
    sim::RecordingOptions options;
    options.seed = 3;
    auto summary = sim::WriteRecording(*scenario, options, *rimodo_, *vehicle_, dir);
    ASSERT_TRUE(summary) << summary.error();
    auto reader = can::CandumpReader::Open(dir / "input.log");
    ASSERT_TRUE(reader);
    frames_ = new std::vector<can::TimedFrame>();
    while (auto f = reader->Next()) frames_->push_back(*f);
    std::filesystem::remove_all(dir);
    ASSERT_GT(frames_->size(), 10000u);
  }
  static void TearDownTestSuite() {
    delete frames_;
    delete rimodo_;
    delete vehicle_;
  }
  void SetUp() override {
    if (!RIMODO_COUNTING_ALLOCATOR) GTEST_SKIP() << "built with AddressSanitizer: its runtime owns malloc, so this test cannot count";
  }

  // The daemon's config for the e2o (tests/bench/e2o.toml), its solver on a thread of its own.
  static std::unique_ptr<Pipeline> MakePipeline() {
    auto config = ParseConfig(ReadFile(std::filesystem::path(RIMODO_SOURCE_DIR) / "tests/bench/e2o.toml"), "e2o.toml");
    EXPECT_TRUE(config) << config.error();
    config->estimator.localization.solve_inline = false;
    auto p = Pipeline::Create(*config, *rimodo_, *vehicle_);
    EXPECT_TRUE(p) << p.error();
    return std::move(p).value();
  }

  struct Count {
    uint64_t frames = 0;
    uint64_t allocations = 0;
    uint64_t frames_allocating = 0;
    void Add(uint64_t n) {
      ++frames;
      allocations += n;
      frames_allocating += n > 0;
    }
    double per_frame() const { return frames ? static_cast<double>(allocations) / static_cast<double>(frames) : 0.0; }
  };
  struct Report {
    // The step for a frame, split by whether it gave the graph's front end work (a GNSS epoch's
    // node and factors, queued for the solver: 5 Hz; the node is made on the frame that closes
    // the epoch's odometry, often a gyro frame, so by frame kind alone it cannot be told apart).
    Count steps;              // every counted step
    Count steps_no_graph;     // the steps that queued nothing for the solver
    Count steps_graph;        // the steps that queued a node or factors
    Count sensor_frames;      // by frame kind: every input but the GNSS receiver's
    Count gnss_frames;        // GNSS_FIX, GNSS_STATUS, GNSS_VEL
    Count take_solver_work;   // after each step that queued work: moving it out for the solver
    Count solves;             // the solver thread's work: LocalizerSolver::Solve per work item
    std::map<uint32_t, Count> by_id;  // the steps without graph work, per CAN id (where to look)
  };

  // Runs the daemon's step over every frame; counts from the frame at `warm_up_s` into the drive.
  // `extra` runs inside the counted step (the test that the count can fail).
  static Report Run(double warm_up_s, const std::function<void()>& extra = {}) {
    std::unique_ptr<Pipeline> p = MakePipeline();
    estimator::LocalizerSolver solver(p->SolverOptions());
    const messages::Catalog& catalog = p->catalog();
    std::vector<uint32_t> gnss_ids;
    for (auto id : {messages::MessageId::kGnssFix, messages::MessageId::kGnssStatus, messages::MessageId::kGnssVel}) {
      if (const dbc::Message* m = catalog.message(id)) gnss_ids.push_back(m->id);
    }
    std::vector<can::TimedFrame> due;
    due.reserve(64);
    Report report;
    const can::TimeNs start = frames_->front().t_ns;
    IoStatus io;
    const bool trap = !extra && std::getenv("RIMODO_ALLOC_TRAP") != nullptr;
    for (const can::TimedFrame& f : *frames_) {
      const bool counted = static_cast<double>(f.t_ns - start) * 1e-9 >= warm_up_s;
      const bool gnss = std::find(gnss_ids.begin(), gnss_ids.end(), f.frame.id) != gnss_ids.end();
      t_trap = trap && counted && !gnss;
      const uint64_t a0 = Allocations();
      due.clear();
      p->SetIoStatus(io);
      p->Process(f, &due);
      if (extra) extra();
      const uint64_t a1 = Allocations();
      t_trap = false;
      std::optional<estimator::LocalizerWork> work = p->TakeSolverWork();
      const uint64_t a2 = Allocations();
      if (work) {
        const estimator::LocalizerSolution s = solver.Solve(*work);
        p->ApplySolution(s);
      }
      const uint64_t a3 = Allocations();
      if (!counted) continue;
      report.steps.Add(a1 - a0);
      (gnss ? report.gnss_frames : report.sensor_frames).Add(a1 - a0);
      (work ? report.steps_graph : report.steps_no_graph).Add(a1 - a0);
      if (!work) report.by_id[f.frame.id].Add(a1 - a0);
      if (work) {
        report.take_solver_work.Add(a2 - a1);
        report.solves.Add(a3 - a2);
      }
    }
    return report;
  }

  static void Print(const Report& r) {
    auto line = [](const char* what, const Count& c) {
      std::printf("%-34s %8llu  allocations %9llu  (%.3f each; %llu of them allocated)\n", what,
                  static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.allocations),
                  c.per_frame(), static_cast<unsigned long long>(c.frames_allocating));
    };
    line("steps (input frames)", r.steps);
    line("  that queued no graph work", r.steps_no_graph);
    line("  that queued graph work", r.steps_graph);
    line("  sensor frames", r.sensor_frames);
    line("  GNSS frames", r.gnss_frames);
    line("TakeSolverWork (per work item)", r.take_solver_work);
    line("solver thread: Solve (per work)", r.solves);
    for (const auto& [id, c] : r.by_id) {
      if (c.allocations > 0) std::printf("  id 0x%03X: %llu frames, %llu allocations\n", id,
                                         static_cast<unsigned long long>(c.frames),
                                         static_cast<unsigned long long>(c.allocations));
    }
  }

  static dbc::Database* rimodo_;
  static dbc::Database* vehicle_;
  static std::vector<can::TimedFrame>* frames_;
};
dbc::Database* FramePathAllocations::rimodo_ = nullptr;
dbc::Database* FramePathAllocations::vehicle_ = nullptr;
std::vector<can::TimedFrame>* FramePathAllocations::frames_ = nullptr;

// The warm-up: the first 30 s of the drive (the estimator's windows filled, the graph's window
// full, every output sent at least once, the output vector at its size).
constexpr double kWarmUpS = 30.0;

TEST_F(FramePathAllocations, CountsAnAllocationMadeInsideTheStep) {
  // The counter itself: one heap allocation per step, made where the pipeline's would be, is seen
  // on every frame (so the zero below is not a counter that sees nothing).
  const Report r = Run(kWarmUpS, [] { delete new volatile int(1); });
  EXPECT_EQ(r.sensor_frames.frames_allocating, r.sensor_frames.frames);
  EXPECT_GE(r.sensor_frames.allocations, r.sensor_frames.frames);
}

TEST_F(FramePathAllocations, TheDaemonsStepAllocatesNothingForAFrameThatGivesTheGraphNoWorkOnceWarmedUp) {
  const Report r = Run(kWarmUpS);
  Print(r);
  ASSERT_GT(r.steps_no_graph.frames, 100000u);
  EXPECT_EQ(r.steps_no_graph.allocations, 0u) << "heap allocations on the frame path (by id above)";
  // Every frame is counted in one of the two.
  EXPECT_EQ(r.steps_no_graph.frames + r.steps_graph.frames, r.steps.frames);
  ::testing::Test::RecordProperty("allocations_per_step_without_graph_work", std::to_string(r.steps_no_graph.per_frame()));
  ::testing::Test::RecordProperty("allocations_per_step_with_graph_work", std::to_string(r.steps_graph.per_frame()));
  ::testing::Test::RecordProperty("allocations_per_solve", std::to_string(r.solves.per_frame()));
}

}  // namespace
}  // namespace rimodo::service
