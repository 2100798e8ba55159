# rimodo_dbc: DBC parser and signal codec, E2E and SecOC. Pure C++ (libcrypto for the CMAC);
# reads files, nothing else.
add_library(rimodo_dbc database.cc parser.cc codec.cc plan.cc e2e.cc secoc.cc)
target_link_libraries(rimodo_dbc PUBLIC rimodo_common PRIVATE OpenSSL::Crypto)
rimodo_add_unit_test(dbc_test SOURCES parser_test.cc codec_test.cc e2e_test.cc secoc_test.cc message_set_test.cc corpus_test.cc
  property_test.cc LIBS rimodo_dbc)
