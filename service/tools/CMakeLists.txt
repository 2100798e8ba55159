# rimodo_tools: the offline tools (replay, eval, plot, decode/encode, dbc check, inject) and the truth
# reader. inject is sim/'s fault injector on a log: rimodod links none of this.
add_library(rimodo_tools STATIC replay.cc replay_summary.cc track_writer.cc eval.cc plot.cc dbc_commands.cc truth.cc inject.cc)
target_link_libraries(rimodo_tools PUBLIC rimodo_node rimodo_sim PUBLIC nlohmann_json::nlohmann_json)

rimodo_add_unit_test(tools_test SOURCES dbc_commands_test.cc truth_test.cc eval_test.cc plot_test.cc
  LIBS rimodo_tools rimodo_sim nlohmann_json::nlohmann_json ZLIB::ZLIB)
