# The install tree, an outside project using the CMake package, and the .deb.
add_test(NAME package.install_and_deb COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh)
set_tests_properties(package.install_and_deb PROPERTIES
  ENVIRONMENT "BUILD_DIR=${PROJECT_BINARY_DIR};SOURCE_DIR=${PROJECT_SOURCE_DIR}" TIMEOUT 600 RUN_SERIAL TRUE)
