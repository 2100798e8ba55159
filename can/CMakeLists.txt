# rimodo_can: SocketCAN channels on Boost.Asio, candump -L log reader/writer. Only can/ and
# service/ touch sockets.
add_library(rimodo_can frame.cc bus_state.cc candump_log.cc compressed_input.cc input_monitor.cc message_codec.cc secoc_gate.cc send_queue.cc reactor_socket.cc socketcan_channel.cc)
target_link_libraries(rimodo_can PUBLIC rimodo_common rimodo_dbc Boost::headers)
target_link_libraries(rimodo_can PRIVATE ZLIB::ZLIB PkgConfig::ZSTD)
target_compile_definitions(rimodo_can PUBLIC BOOST_ASIO_NO_DEPRECATED)
rimodo_add_unit_test(can_test SOURCES frame_test.cc bus_state_test.cc candump_log_test.cc compressed_input_test.cc message_codec_test.cc secoc_gate_test.cc send_queue_test.cc input_monitor_test.cc LIBS rimodo_can ZLIB::ZLIB PkgConfig::ZSTD)

# The messages layer (can/messages/): the wire schema as types, bound to the loaded DBCs.
add_subdirectory(messages)

# Its own binary: it interposes epoll_ctl and epoll_wait to count the reactor's calls (issue 20).
rimodo_add_unit_test(reactor_socket_test SOURCES reactor_socket_test.cc LIBS rimodo_can ${CMAKE_DL_LIBS})
