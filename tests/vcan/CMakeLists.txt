# Real SocketCAN tests: vcan inside a user-mode Linux guest (the host kernel has no CAN).
add_executable(vcan_probe vcan_probe.cpp)
target_link_libraries(vcan_probe PRIVATE toolpose::can_io)
toolpose_set_warnings(vcan_probe)

add_test(NAME vcan.guest COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-guest.sh)
set_tests_properties(vcan.guest PROPERTIES
  ENVIRONMENT "TOOLPOSED=$<TARGET_FILE:toolposed>;TOOLPOSE=$<TARGET_FILE:toolpose>;VCAN_PROBE=$<TARGET_FILE:vcan_probe>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};TOOLPOSE_VCAN_RESULTS=${PROJECT_BINARY_DIR}/artifacts/vcan"
  SKIP_RETURN_CODE 77
  TIMEOUT 900
  RUN_SERIAL TRUE)
