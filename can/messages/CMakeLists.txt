# rimodo_messages: one struct per message of dbc/rimodo.dbc and dbc/vehicles/e2o_dbw.dbc and the
# Catalog that binds them to the loaded DBCs. The only place outside dbc/ and the tests that names
# the DBCs' signals (checked by tests/schema_names.cmake).
add_library(rimodo_messages message_catalog.cc)
target_link_libraries(rimodo_messages PUBLIC rimodo_can)
rimodo_add_unit_test(messages_test SOURCES message_catalog_test.cc LIBS rimodo_messages)
