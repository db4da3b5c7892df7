toolpose_add_test(candump_test LIBS toolpose::can)
toolpose_add_test(line_reader_test LIBS toolpose::can ZLIB::ZLIB)
toolpose_add_test(dbc_test LIBS toolpose::can DEFINITIONS TOOLPOSE_DBC_CORPUS="${PROJECT_SOURCE_DIR}/../shared/dbc-corpus")
toolpose_add_test(decode_test LIBS toolpose::can)
