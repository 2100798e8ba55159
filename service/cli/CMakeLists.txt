# rimodo: every subcommand. rimodod: the daemons only (run, control), the binary deploy/ starts; it
# links neither sim/ nor the tools (plot, eval): checked by the daemon_link_carries_only_the_daemons test.
add_executable(rimodo main.cc)
target_link_libraries(rimodo PRIVATE rimodo_daemon rimodo_tools rimodo_monitor rimodo_simulation CLI11::CLI11)
add_executable(rimodod daemon_main.cc)
target_link_libraries(rimodod PRIVATE rimodo_daemon CLI11::CLI11)
