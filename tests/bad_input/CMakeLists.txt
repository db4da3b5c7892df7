# The bad-input catalogue: tests/data/bad/cases.json, checked through the real programs.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME bad_input.catalogue COMMAND ${Python3_EXECUTABLE} -m unittest -v bad_input_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(bad_input.catalogue PROPERTIES TIMEOUT 300 ENVIRONMENT
  "TOOLPOSED=$<TARGET_FILE:toolposed>;TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
