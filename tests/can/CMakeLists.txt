toolpose_add_test(candump_test LIBS toolpose::can)
toolpose_add_test(bus_state_test LIBS toolpose::can)
toolpose_add_test(line_reader_test LIBS toolpose::can ZLIB::ZLIB)
toolpose_add_test(dbc_test LIBS toolpose::can DEFINITIONS TOOLPOSE_DBC_CORPUS="${PROJECT_SOURCE_DIR}/tests/data/dbc-corpus")
toolpose_add_test(decode_test LIBS toolpose::can)
toolpose_add_test(eds_test LIBS toolpose::can)
toolpose_add_test(canopen_test LIBS toolpose::can)
toolpose_add_test(time_format_test LIBS toolpose::can)
toolpose_add_test(socketcan_source_test LIBS toolpose::can_io)
toolpose_add_test(replay_source_test LIBS toolpose::can_io)
toolpose_add_test(candump_styles_test LIBS toolpose::can DEFINITIONS TOOLPOSE_CANDUMP_STYLES="${PROJECT_SOURCE_DIR}/tests/data/candump-styles")
toolpose_add_test(dbc_fixtures_test LIBS toolpose::can DEFINITIONS TOOLPOSE_DBC_FIXTURES="${PROJECT_SOURCE_DIR}/tests/data/dbc-fixtures")
# A second DBC implementation (Debian's python3-canmatrix) decoding the same frames.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME can.dbc_against_canmatrix COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dbc_canmatrix_test.py)
set_tests_properties(can.dbc_against_canmatrix PROPERTIES
  ENVIRONMENT "TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 300)
# Another CANopen implementation (node-canopen from npm, installed by scripts/install-deps).
add_test(NAME can.eds_against_node_canopen COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/eds_node_canopen_test.py)
set_tests_properties(can.eds_against_node_canopen PROPERTIES
  ENVIRONMENT "TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 120)
