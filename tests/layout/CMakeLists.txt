# The layout's rules: which folder may include what, and the length of functions.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layout.rules COMMAND ${Python3_EXECUTABLE} -m unittest -v layout_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(layout.rules PROPERTIES TIMEOUT 120 ENVIRONMENT
  "TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
