# rimodo_dbc_tools: decode, encode and dbc check alone, on dbc/ and can/: what the rimodo front end
# links (service/cli/front_main.cc), without the estimator's solver stack.
add_library(rimodo_dbc_tools STATIC dbc_commands.cc)
target_link_libraries(rimodo_dbc_tools PUBLIC rimodo_can rimodo_dbc rimodo_common PRIVATE nlohmann_json::nlohmann_json)

# rimodo_tools: the offline tools (replay, eval, plot, decode/encode, dbc check, inject) and the truth
# reader. inject is sim/'s fault injector on a log: rimodod links none of this. librsvg, which only
# plot's PNG output needs, is not linked at all: its headers here, the library opened by dlopen
# when a PNG is asked for (plot_svg.cc: its ~50 libraries slowed every start of rimodo). dbc_commands.cc is rimodo_dbc_tools'.
pkg_check_modules(RSVG REQUIRED librsvg-2.0)  # librsvg2-dev: rimodo plot -o X.png
add_library(rimodo_tools STATIC replay.cc replay_summary.cc track_writer.cc eval.cc plot.cc plot_svg.cc
  truth.cc inject.cc)
target_link_libraries(rimodo_tools PUBLIC rimodo_dbc_tools rimodo_node rimodo_sim nlohmann_json::nlohmann_json PRIVATE ${CMAKE_DL_LIBS})
target_include_directories(rimodo_tools SYSTEM PRIVATE ${RSVG_INCLUDE_DIRS})

rimodo_add_unit_test(tools_test SOURCES dbc_commands_test.cc truth_test.cc eval_test.cc plot_test.cc
  LIBS rimodo_tools rimodo_sim nlohmann_json::nlohmann_json ZLIB::ZLIB)
