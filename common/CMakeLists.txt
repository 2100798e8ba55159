# Header-only vocabulary shared by every library: Status / Expected<T> (C++20 has no std::expected)
# with an ErrorKind, and the exit code of each kind (exit_code.h).
add_library(rimodo_common INTERFACE)
target_include_directories(rimodo_common INTERFACE ${PROJECT_SOURCE_DIR})
rimodo_add_unit_test(common_test SOURCES expected_test.cc ring_buffer_test.cc LIBS rimodo_common)
rimodo_add_unit_test(exit_code_test SOURCES exit_code_test.cc LIBS rimodo_common)
