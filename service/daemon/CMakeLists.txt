# rimodo_daemon: the daemon shell on SocketCAN and the two daemons, rimodo run and rimodo control.
add_library(rimodo_daemon STATIC run.cc control_daemon.cc)
target_link_libraries(rimodo_daemon PUBLIC rimodo_node rimodo_can)
