# libFuzzer targets, a separate small project built with clang (Debian's clang + libclang-rt-14-dev):
#   cmake -S tests/fuzz -B build-fuzz -G Ninja && cmake --build build-fuzz
#   tests/fuzz/run-fuzzers.sh build-fuzz 60     (what `make fuzz`, and so `make test`, runs)
# Each target compiles the code it exercises with -fsanitize=fuzzer,address,undefined.
cmake_minimum_required(VERSION 3.25)
if(NOT CMAKE_CXX_COMPILER)
  set(CMAKE_CXX_COMPILER clang++)
endif()
project(rimodo_fuzz LANGUAGES CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzzers need clang++ (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
get_filename_component(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

set(FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
add_compile_options(-Wall -Wextra -Werror ${FUZZ_FLAGS})
add_link_options(-fsanitize=fuzzer,address,undefined)
include_directories(${ROOT})

set(DBC_SOURCES ${ROOT}/dbc/database.cc ${ROOT}/dbc/parser.cc ${ROOT}/dbc/codec.cc ${ROOT}/dbc/plan.cc)
add_executable(dbc_parser_fuzzer dbc_parser_fuzzer.cc ${DBC_SOURCES})
find_package(ZLIB REQUIRED)  # can/compressed_input.cc: gzip and zstd logs
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
add_executable(candump_line_fuzzer candump_line_fuzzer.cc ${ROOT}/can/candump_log.cc ${ROOT}/can/compressed_input.cc
  ${ROOT}/can/frame.cc ${DBC_SOURCES})
target_link_libraries(candump_line_fuzzer PRIVATE ZLIB::ZLIB PkgConfig::ZSTD)

# The config and truth.csv readers sit on the estimator, the controllers and the CAN layer (their
# Options checks, the message catalogue). Those are linked from the main build (RIMODO_BUILD, gcc,
# uninstrumented: the same headers and libstdc++) rather than built again here with the fuzzer's
# flags; the readers themselves, and toml++ (header-only here), are instrumented.
set(RIMODO_BUILD "${ROOT}/build" CACHE PATH "the main build, whose libraries the config and truth fuzzers link")
foreach(lib estimator/librimodo_estimator.a control/librimodo_control.a can/messages/librimodo_messages.a
    can/librimodo_can.a dbc/librimodo_dbc.a)
  if(NOT EXISTS "${RIMODO_BUILD}/${lib}")
    message(FATAL_ERROR "the config and truth fuzzers link ${RIMODO_BUILD}/${lib}: build the main project first "
                        "(make build), or give -DRIMODO_BUILD=DIR")
  endif()
endforeach()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenSSL 3 REQUIRED)
set(MAIN_DEPS ${RIMODO_BUILD}/estimator/librimodo_estimator.a ${RIMODO_BUILD}/control/librimodo_control.a
  ${RIMODO_BUILD}/can/messages/librimodo_messages.a ${RIMODO_BUILD}/can/librimodo_can.a
  ${RIMODO_BUILD}/dbc/librimodo_dbc.a OpenSSL::Crypto Ceres::ceres ${GeographicLib_LIBRARIES} spdlog::spdlog fmt::fmt
  ZLIB::ZLIB PkgConfig::ZSTD)

add_executable(config_fuzzer config_fuzzer.cc ${ROOT}/service/node/config.cc ${ROOT}/service/node/config_keys.cc)
target_compile_definitions(config_fuzzer PRIVATE TOML_HEADER_ONLY=1 TOML_EXCEPTIONS=1)
target_include_directories(config_fuzzer SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(config_fuzzer PRIVATE ${MAIN_DEPS} Eigen3::Eigen)

add_executable(truth_fuzzer truth_fuzzer.cc ${ROOT}/service/tools/truth.cc)
target_include_directories(truth_fuzzer SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(truth_fuzzer PRIVATE ${MAIN_DEPS} Eigen3::Eigen)
