# The README's and the guides' marked shell examples, run against the programs built here.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME docs.examples COMMAND ${Python3_EXECUTABLE} -m unittest -v doc_examples_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(docs.examples PROPERTIES TIMEOUT 300 ENVIRONMENT
  "TOOLPOSED=$<TARGET_FILE:toolposed>;TOOLPOSE=$<TARGET_FILE:toolpose>;TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
