# rimodo_tools: the offline tools (replay, eval, plot, decode/encode, dbc check) and the truth reader.
add_library(rimodo_tools STATIC replay.cc eval.cc plot.cc dbc_commands.cc truth.cc)
target_link_libraries(rimodo_tools PUBLIC rimodo_node)

rimodo_add_unit_test(tools_test SOURCES dbc_commands_test.cc truth_test.cc eval_test.cc plot_test.cc
  LIBS rimodo_tools rimodo_sim)
