# rimodo: the front end, which runs decode, dbc check and encode itself and execs rimodo-full (next to
# it) for every other command; it links only dbc/ and can/ (no Ceres: the dbc_front_link test).
# rimodo-full: every subcommand. rimodod: the daemons only (run, control), the binary deploy/ starts; it
# links neither sim/ nor the tools (plot, eval): checked by the daemon_link_carries_only_the_daemons test.
add_executable(rimodo-full main.cc)
target_link_libraries(rimodo-full PRIVATE rimodo_daemon rimodo_tools rimodo_monitor rimodo_simulation CLI11::CLI11)
add_executable(rimodo front_main.cc)
target_link_libraries(rimodo PRIVATE rimodo_dbc_tools CLI11::CLI11)
target_compile_definitions(rimodo PRIVATE RIMODO_VERSION="${PROJECT_VERSION}")
add_dependencies(rimodo rimodo-full)  # it runs rimodo-full for most commands: build them together
add_executable(rimodod daemon_main.cc)
target_link_libraries(rimodod PRIVATE rimodo_daemon CLI11::CLI11)
