# rimodo_daemon: the daemon shell on SocketCAN (daemon_shell.h: channels, timers, signals, counters),
# the localizer's solver thread (solver_worker.h) and the two daemons, rimodo run and rimodo control.
find_package(Threads REQUIRED)
add_library(rimodo_daemon STATIC daemon_shell.cc systemd_notifier.cc logging.cc realtime.cc freshness_store.cc solver_worker.cc run.cc control_daemon.cc)
target_link_libraries(rimodo_daemon PUBLIC rimodo_node rimodo_can Threads::Threads PkgConfig::SYSTEMD)

rimodo_add_unit_test(daemon_test SOURCES daemon_shell_test.cc solver_worker_test.cc realtime_test.cc freshness_store_test.cc LIBS rimodo_daemon)
