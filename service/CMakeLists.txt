# The rimodo executable: config, CAN <-> DBC <-> estimator wiring, scheduling, health, CLI.
# The project's DBC files are built in, so the binary runs without them installed.
file(READ ${PROJECT_SOURCE_DIR}/dbc/rimodo.dbc RIMODO_DBC_TEXT)
file(READ ${PROJECT_SOURCE_DIR}/dbc/vehicles/e2o_dbw.dbc RIMODO_VEHICLE_DBC_TEXT)
configure_file(builtin_dbc.cc.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_dbc.cc @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/dbc/rimodo.dbc ${PROJECT_SOURCE_DIR}/dbc/vehicles/e2o_dbw.dbc)

add_library(rimodo_service STATIC
  config.cc pipeline.cc databases.cc replay.cc run.cc eval.cc sim_command.cc dbc_commands.cc truth.cc plot.cc
  control_node.cc closed_loop.cc control_daemon.cc sim_live.cc
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_dbc.cc)
target_link_libraries(rimodo_service PUBLIC rimodo_can rimodo_dbc rimodo_estimator rimodo_control rimodo_sim
  tomlplusplus::tomlplusplus spdlog::spdlog fmt::fmt)
target_compile_definitions(rimodo_service PUBLIC RIMODO_VERSION="${PROJECT_VERSION}")

add_executable(rimodo main.cc)
target_link_libraries(rimodo PRIVATE rimodo_service CLI11::CLI11)

rimodo_add_unit_test(service_test SOURCES config_test.cc pipeline_test.cc dbc_commands_test.cc truth_test.cc eval_test.cc plot_test.cc
  closed_loop_test.cc control_node_test.cc
  LIBS rimodo_service)
