cmake_minimum_required(VERSION 3.25)
project(rimodo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(RIMODO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RIMODO_UNIT_TESTS_ONLY "Build only libraries and unit tests (the sanitizer build)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Installed as the Debian package lays it out (deploy/packaging.cmake): /usr/bin, /etc/rimodo.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "install prefix" FORCE)
endif()

# Warnings are errors everywhere in our code; third-party headers come in as SYSTEM
# through their imported targets, so -Wpedantic applies to our code only.
add_compile_options(-Wall -Wextra -Wpedantic -Werror)
if(RIMODO_SANITIZE)
  # -O1 as ASan recommends: at -O0 the Eigen/Ceres-heavy localisation tests run 10x slower.
  add_compile_options(-O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenSSL 3 REQUIRED)  # libcrypto: AES-128-CMAC for SecOC (dbc/secoc.h)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)  # sd_notify, the journal (libsystemd-dev)
find_package(ZLIB REQUIRED)                                      # gzip logs (can/compressed_input.h)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)         # zstd logs
find_package(nlohmann_json 3 REQUIRED)                           # the tools' JSON output

enable_testing()
include(GoogleTest)

# rimodo_add_unit_test(NAME [TEST_PREFIX P] SOURCES... LIBS ...): a gtest binary beside its code, labelled
# "unit"; TEST_PREFIX is put before each discovered test's name (so that ctest -R finds a folder's).
function(rimodo_add_unit_test name)
  cmake_parse_arguments(ARG "" "TEST_PREFIX" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE RIMODO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} TEST_PREFIX "${ARG_TEST_PREFIX}" PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endfunction()

# Layering: one library per folder, dependencies one way only:
#   common <- dbc <- can <- sim <- service
#   common <- estimator <- control <- service
#   estimator, control, dbc never see Boost.Asio or sockets (checked by tests/layering.cmake).
add_subdirectory(common)
add_subdirectory(dbc)
add_subdirectory(estimator)
add_subdirectory(control)
add_subdirectory(can)
add_subdirectory(sim)
if(NOT RIMODO_UNIT_TESTS_ONLY)
  add_subdirectory(service)
  include(deploy/packaging.cmake)
endif()
add_subdirectory(tests)
