function(toolpose_tools_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE toolpose::tools GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             TOOLPOSE_EXE="$<TARGET_FILE:toolpose>")
  add_dependencies(${name} toolpose)
  toolpose_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST)
endfunction()

toolpose_tools_test(fk_command_test)
toolpose_tools_test(dh_command_test)
toolpose_tools_test(cli_test)
