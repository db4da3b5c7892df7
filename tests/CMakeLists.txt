add_subdirectory(can)
add_subdirectory(kinematics)
add_subdirectory(machine)
add_subdirectory(tools)
