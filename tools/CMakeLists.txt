# toolpose::tools — the subcommands of the `toolpose` executable, as a library the tests call.
add_library(toolpose_tools
  command.cpp
  decode_command.cpp
  dh_command.cpp
  fk_command.cpp
  mtconnect_command.cpp
  input.cpp
  options.cpp
  replay_command.cpp
  replay_summary.cpp
  sim_command.cpp
  sim_frames.cpp
  sim_options.cpp
  sim_tools.cpp
  sim_programs.cpp
)
add_library(toolpose::tools ALIAS toolpose_tools)
target_include_directories(toolpose_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(toolpose_tools PUBLIC toolpose::machine toolpose::service_core CLI11::CLI11 PRIVATE toolpose::can_io toolpose::historian)
toolpose_set_warnings(toolpose_tools)

add_executable(toolpose main.cpp)
add_dependencies(toolpose toolpose_version)
target_include_directories(toolpose PRIVATE ${TOOLPOSE_GENERATED_DIR})
target_link_libraries(toolpose PRIVATE toolpose::tools)
toolpose_set_warnings(toolpose)
