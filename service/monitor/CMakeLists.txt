# rimodo_monitor: rimodo monitor, the live terminal view of a bus or a log. The model (no terminal).
add_library(rimodo_monitor STATIC monitor_model.cc)
target_link_libraries(rimodo_monitor PUBLIC rimodo_node rimodo_can)

rimodo_add_unit_test(monitor_model_test TEST_PREFIX monitor. SOURCES monitor_model_test.cc LIBS rimodo_monitor)
