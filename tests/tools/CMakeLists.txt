toolpose_add_test(fk_command_test LIBS toolpose::tools DEFINITIONS TOOLPOSE_EXE="$<TARGET_FILE:toolpose>" DEPENDS toolpose)
toolpose_add_test(dh_command_test LIBS toolpose::tools DEFINITIONS TOOLPOSE_EXE="$<TARGET_FILE:toolpose>" DEPENDS toolpose)
toolpose_add_test(cli_test LIBS toolpose::tools DEFINITIONS TOOLPOSE_EXE="$<TARGET_FILE:toolpose>" TOOLPOSED_EXE="$<TARGET_FILE:toolposed>" TOOLPOSE_VERSION="${PROJECT_VERSION}" DEPENDS toolpose toolposed)
toolpose_add_test(replay_command_test LIBS toolpose::tools ZLIB::ZLIB)
toolpose_add_test(decode_command_test LIBS toolpose::tools)
toolpose_add_test(sim_command_test LIBS toolpose::tools)
# A second CANopen implementation (Wireshark's dissector, Debian's tshark) reading the same bus.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME tools.canopen_against_tshark COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/canopen_tshark_test.py)
set_tests_properties(tools.canopen_against_tshark PROPERTIES
  ENVIRONMENT "TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1" TIMEOUT 300)
