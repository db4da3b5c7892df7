toolpose_add_test(machine_file_test LIBS toolpose::machine)
toolpose_add_test(pose_test LIBS toolpose::machine)
toolpose_add_test(axis_decoder_test LIBS toolpose::machine)
toolpose_add_test(rate_test LIBS toolpose::machine)
toolpose_add_test(pose_assembler_test LIBS toolpose::machine)
toolpose_add_test(pose_pipeline_test LIBS toolpose::machine)
toolpose_add_test(drive_monitor_test LIBS toolpose::machine)
toolpose_add_test(mtconnect_test LIBS toolpose::machine)
# URDF machines against KDL (python3-pykdl, installed for Debian's own python3).
find_program(DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME machine.urdf_against_kdl COMMAND ${DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/urdf_kdl_test.py)
set_tests_properties(machine.urdf_against_kdl PROPERTIES
  ENVIRONMENT "TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1" TIMEOUT 300)
toolpose_add_test(pose_formation_property_test LIBS toolpose::machine)
toolpose_add_test(tools_test LIBS toolpose::machine)
toolpose_add_test(channels_test LIBS toolpose::machine)
# Tools against KDL: a recording with tool changes, the tree and tool table read independently.
add_test(NAME machine.tools_against_kdl COMMAND ${DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/tools_kdl_test.py)
set_tests_properties(machine.tools_against_kdl PROPERTIES
  ENVIRONMENT "TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1" TIMEOUT 300)
