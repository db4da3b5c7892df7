toolpose_add_test(machine_file_test LIBS toolpose::machine)
toolpose_add_test(pose_test LIBS toolpose::machine)
toolpose_add_test(axis_decoder_test LIBS toolpose::machine)
toolpose_add_test(pose_assembler_test LIBS toolpose::machine)
