# libFuzzer harnesses (clang only): every parser and the HTTP request path. Built with
# -DTOOLPOSE_FUZZ=ON -DTOOLPOSE_SANITIZE=address,undefined; run by tests/fuzz/run.sh.
function(toolpose_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

toolpose_fuzzer(fuzz_candump toolpose::can)
toolpose_fuzzer(fuzz_dbc toolpose::can)
toolpose_fuzzer(fuzz_eds toolpose::can)
toolpose_fuzzer(fuzz_decode toolpose::can)
toolpose_fuzzer(fuzz_machine toolpose::machine)
toolpose_fuzzer(fuzz_urdf toolpose::machine)
toolpose_fuzzer(fuzz_tools toolpose::machine)
toolpose_fuzzer(fuzz_http toolpose::service)
toolpose_fuzzer(fuzz_sparkplug toolpose::service)
toolpose_fuzzer(fuzz_spool toolpose::service)
