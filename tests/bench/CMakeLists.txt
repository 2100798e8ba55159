# Benchmarks (Google Benchmark): `make bench` builds and runs them. Not part of `make test`.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(localization_timing_bench EXCLUDE_FROM_ALL localization_timing_bench.cc)
  target_link_libraries(localization_timing_bench PRIVATE rimodo_tools rimodo_sim benchmark::benchmark)
  add_executable(dbc_bench EXCLUDE_FROM_ALL dbc_bench.cc)
  target_link_libraries(dbc_bench PRIVATE rimodo_can rimodo_dbc benchmark::benchmark)
  target_compile_definitions(dbc_bench PRIVATE RIMODO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# rimodo's side of the comparison with dbcppp (make bench, dbc_vs_dbcppp.sh): dbcppp's harness design.
add_executable(dbc_vs_dbcppp EXCLUDE_FROM_ALL dbc_vs_dbcppp.cc)
target_link_libraries(dbc_vs_dbcppp PRIVATE rimodo_can rimodo_dbc)

# Accuracy against the simulator's truth (make bench-accuracy): prints a table, asserts nothing.
add_executable(accuracy_bench EXCLUDE_FROM_ALL accuracy_bench.cc)
target_link_libraries(accuracy_bench PRIVATE rimodo_tools rimodo_sim)
target_compile_definitions(accuracy_bench PRIVATE RIMODO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Speed fusion against the simulator's truth (make bench-fusion): prints a table, asserts nothing.
add_executable(speed_fusion_bench EXCLUDE_FROM_ALL speed_fusion_bench.cc)
target_link_libraries(speed_fusion_bench PRIVATE rimodo_tools rimodo_sim)
target_compile_definitions(speed_fusion_bench PRIVATE RIMODO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Localisation against the simulator's truth (make bench-localization): prints tables, asserts nothing.
add_executable(localization_bench EXCLUDE_FROM_ALL localization_bench.cc)
target_link_libraries(localization_bench PRIVATE rimodo_tools rimodo_sim)
target_compile_definitions(localization_bench PRIVATE RIMODO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Integrity: every fault of sim/fault_injector.h x scenario x seed through the replay pipeline (make
# bench-integrity): prints the table of issue 16; --check exits 1 when a target is missed. Built
# by default: make test runs its safety targets on one seed (tests/CMakeLists.txt).
add_executable(integrity_bench integrity_bench.cc)
target_link_libraries(integrity_bench PRIVATE rimodo_tools rimodo_sim CLI11::CLI11)
target_compile_definitions(integrity_bench PRIVATE RIMODO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
