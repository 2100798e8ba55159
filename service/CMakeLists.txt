# service/: the applications, one library per application so that each binary carries only what it
# needs (the layering: node <- daemon; node <- tools; node <- monitor; node, daemon, sim <- simulation; cli on top):
#   node/        the CAN-side nodes without I/O: config, DBC loading, the estimator's Pipeline, ControlNode
#   daemon/      the daemon shell on SocketCAN (channels, timers, signals, counters), rimodo run and control
#   tools/       the offline tools: replay, eval, plot, decode/encode, dbc check
#   monitor/     rimodo monitor, the live terminal view of a bus or a log (ncurses: the rimodo binary only)
#   simulation/  the simulation drivers: sim (scenarios, WID), --closed-loop, --live
#   cli/         the binaries: rimodo (every subcommand) and rimodod (run and control only: what deploy/ starts)
add_subdirectory(node)
add_subdirectory(daemon)
add_subdirectory(tools)
add_subdirectory(monitor)
add_subdirectory(simulation)
add_subdirectory(cli)
