# rimodo: the two commands a new user needs are `make demo` and `make test`.
# Both install what is missing (deploy/install-deps.sh, apt-get), then build.

BUILD      ?= build
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
GENERATOR  ?= Ninja
JOBS       ?= $(shell nproc)

.PHONY: package all deps build build-asan test test-unit test-asan demo bench bench-accuracy bench-fusion bench-localization bench-io bench-cost bench-wid bench-odom bench-control bench-integrity fuzz clean

all: build

deps:
	@bash deploy/install-deps.sh

# Release build with debug info: build/bin/rimodo and every test.
build: deps
	@cmake -S . -B $(BUILD) -G $(GENERATOR) -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

# AddressSanitizer + UndefinedBehaviorSanitizer build; its unit tests run in `make test`.
build-asan: deps
	@cmake -S . -B $(ASAN_BUILD) -G $(GENERATOR) -DCMAKE_BUILD_TYPE=Debug -DRIMODO_SANITIZE=ON >/dev/null
	@cmake --build $(ASAN_BUILD) -j $(JOBS)

# Every test: unit, integration and vcan (inside user-mode Linux when the kernel has no CAN),
# then the unit tests again under the sanitizers, then the fuzzers (FUZZ_SECONDS each). Fails if any
# test fails or could not run.
test: build build-asan
	@echo "== unit and integration tests =="
	@cd $(BUILD) && ctest --output-on-failure --no-tests=error -LE vcan -j 2 --timeout 600
	@echo "== vcan tests (their output shows where vcan came from: native or user-mode Linux) =="
	@cd $(BUILD) && ctest --verbose --no-tests=error -L vcan --timeout 600
	@echo "== unit tests under ASan + UBSan =="
	@cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  LSAN_OPTIONS=suppressions=$(abspath tests/lsan.supp) \
	  ctest --output-on-failure --no-tests=error -L unit -j 2 --timeout 600
	@$(MAKE) --no-print-directory fuzz

# The Debian package (deploy/packaging.cmake): $(BUILD)/rimodo_VERSION_ARCH.deb, then lintian on it.
package: build
	@cmake --build $(BUILD) --target package_docs
	@cd $(BUILD) && cpack -G DEB
	@lintian --tag-display-limit 0 $(BUILD)/rimodo_*.deb 2>&1 | grep -v "root privileges" || true

test-unit: build
	@cd $(BUILD) && ctest --output-on-failure -L unit -j 2

# The main job on its embedded default: a simulated Husky drive played in real time into vcan0,
# rimodo running on it, its output recorded with candump and compared with the truth.
demo: build
	@bash tests/demo/demo.sh $(BUILD)

# libFuzzer targets (clang), FUZZ_SECONDS each: the DBC parser, the candump line parser, the TOML
# config and truth.csv (these two link the main build's libraries, hence `build`).
fuzz: build
	@echo "== fuzzers ($(FUZZ_SECONDS) s each) =="
	@RIMODO_BUILD=$(abspath $(BUILD)) JOBS=$(JOBS) bash tests/fuzz/run-fuzzers.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

# DBC engine against dbcppp (built from ../shared into $(BUILD)/dbcppp once; skipped without
# ../shared), both in this run with the ratio; then the Google Benchmark figures (decode
# throughput, parse, encode), and a whole `rimodo dbc check` of the Ford file as a process next to
# `rimodo --help` (tests/bench/dbc_launch_bench.sh). Prints figures, asserts nothing.
bench: build
	@cmake --build $(BUILD) -j $(JOBS) --target dbc_bench dbc_vs_dbcppp rimodo
	@bash tests/bench/dbc_vs_dbcppp.sh $(BUILD)
	@bash tests/bench/dbc_launch_bench.sh $(BUILD)
	@$(BUILD)/bin/dbc_bench

# Estimator accuracy against the simulator's ground truth: a table per scenario and an SVG plot.
bench-accuracy: build
	@cmake --build $(BUILD) --target accuracy_bench
	@$(BUILD)/bin/accuracy_bench $(BUILD)/bench-accuracy 3

# Localisation: accuracy tables (DR, GNSS, batch, fixed-lag; multipath jump; outage), then the cost
# (Google Benchmark: fixed-lag update median/p99, a 1-hour drive every 10 min, the batch loop).
bench-localization: build
	@cmake --build $(BUILD) --target localization_bench localization_timing_bench
	@$(BUILD)/bin/localization_bench $(BUILD)/bench-localization 3
	@$(BUILD)/bin/localization_timing_bench
	@bash tests/bench/solver_instructions.sh $(BUILD)

bench-fusion: build
	@cmake --build $(BUILD) --target speed_fusion_bench
	@$(BUILD)/bin/speed_fusion_bench $(BUILD)/bench-fusion 3

# CAN I/O: replay throughput of a one-hour drive at 1 kHz gyros (frames/s, peak memory), then on
# vcan (user-mode Linux here) the latency from input frame to RIMODO_SPEED and rimodo run's CPU.
bench-io: build
	@bash tests/bench/io_bench.sh $(BUILD)

# What a frame costs, in counts (issue 20): instructions and system calls per input frame of
# `rimodo replay` on the e2o at the nominal rates, then rimodo run's system calls per input frame
# on vcan (user-mode Linux here; COST_BENCH_LIVE=0 skips it).
bench-cost: build
	@bash tests/bench/cost_bench.sh $(BUILD)

# The real drives of WID (../shared/data/wid): accuracy against the RTK reference, per trial.
bench-wid: build
	@bash tests/bench/wid_bench.sh $(BUILD)

# The odom frame's drift per heading source (issue 17): simulated scenarios x 3 seeds, and WID.
bench-odom: build
	@bash tests/bench/odom_bench.sh $(BUILD) 3

# The controllers in the closed loop (simulated time): cruise on rimodo's speed vs the speedometer, the loop.
bench-control: build
	@bash tests/bench/control_bench.sh $(BUILD)

# Integrity (issue 16): every fault of the injector x husky-loop, e2o-urban, long-cruise x 3 seeds through
# the replay pipeline, scored against the truth; a table, the targets marked. INTEGRITY_ARGS: e.g. --check,
# --json, --faults swap-wheels,clean, --scenarios e2o-urban, --seeds 1.
bench-integrity: build
	@cmake --build $(BUILD) --target integrity_bench
	@$(BUILD)/bin/integrity_bench --work $(BUILD)/bench-integrity --jobs 2 $(INTEGRITY_ARGS)

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD)
