toolpose_add_test(candump_test LIBS toolpose::can)
toolpose_add_test(line_reader_test LIBS toolpose::can ZLIB::ZLIB)
