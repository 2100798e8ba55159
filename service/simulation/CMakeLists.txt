# rimodo_simulation: the simulation drivers (rimodo sim): scenarios and WID trials to logs, the
# closed loop on simulated time, the DBW car live on a bus (through the daemon shell).
add_library(rimodo_simulation STATIC sim_command.cc closed_loop.cc sim_live.cc stream_fault_injector.cc)
target_link_libraries(rimodo_simulation PUBLIC rimodo_node rimodo_daemon rimodo_sim)

rimodo_add_unit_test(simulation_test SOURCES closed_loop_test.cc stream_fault_injector_test.cc LIBS rimodo_simulation)
