toolpose_add_test(fk_command_test LIBS toolpose::tools DEFINITIONS TOOLPOSE_EXE="$<TARGET_FILE:toolpose>" DEPENDS toolpose)
toolpose_add_test(dh_command_test LIBS toolpose::tools DEFINITIONS TOOLPOSE_EXE="$<TARGET_FILE:toolpose>" DEPENDS toolpose)
toolpose_add_test(cli_test LIBS toolpose::tools DEFINITIONS TOOLPOSE_EXE="$<TARGET_FILE:toolpose>" DEPENDS toolpose)
