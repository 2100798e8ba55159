# rimodo_monitor: rimodo monitor, the live terminal view (ncurses). Only the rimodo binary links it:
# rimodod, the car's daemon, carries no curses (checked by daemon_link_carries_only_the_daemons).
find_package(Curses REQUIRED)
add_library(rimodo_monitor STATIC monitor_model.cc monitor.cc)
target_link_libraries(rimodo_monitor PUBLIC rimodo_node rimodo_can PRIVATE ${CURSES_LIBRARIES})
target_include_directories(rimodo_monitor PRIVATE ${CURSES_INCLUDE_DIRS})

rimodo_add_unit_test(monitor_model_test TEST_PREFIX monitor. SOURCES monitor_model_test.cc LIBS rimodo_monitor)
