# rimodo_node: config, the DBCs (built in, so the binary runs without them installed), the
# estimator's Pipeline and the controllers' ControlNode. No sockets, no files beyond the config.
file(READ ${PROJECT_SOURCE_DIR}/dbc/rimodo.dbc RIMODO_DBC_TEXT)
file(READ ${PROJECT_SOURCE_DIR}/dbc/vehicles/e2o_dbw.dbc RIMODO_VEHICLE_DBC_TEXT)
configure_file(builtin_dbc.cc.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_dbc.cc @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/dbc/rimodo.dbc ${PROJECT_SOURCE_DIR}/dbc/vehicles/e2o_dbw.dbc)

add_library(rimodo_node STATIC
  config.cc config_keys.cc databases.cc pipeline.cc control_node.cc ${CMAKE_CURRENT_BINARY_DIR}/builtin_dbc.cc)
target_link_libraries(rimodo_node PUBLIC rimodo_messages rimodo_can rimodo_dbc rimodo_estimator rimodo_control
  tomlplusplus::tomlplusplus spdlog::spdlog fmt::fmt)
target_compile_definitions(rimodo_node PUBLIC RIMODO_VERSION="${PROJECT_VERSION}")

rimodo_add_unit_test(node_test SOURCES config_test.cc config_keys_test.cc pipeline_test.cc control_node_test.cc
  LIBS rimodo_node rimodo_sim)
# Its own binary: it replaces malloc to count the frame path's heap allocations (no other test
# binary gets the counting allocator).
rimodo_add_unit_test(node_alloc_test SOURCES pipeline_alloc_test.cc LIBS rimodo_node rimodo_sim)
