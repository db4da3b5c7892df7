# toolpose_embed_text(TARGET SYMBOL FILE): compiles FILE's text into TARGET as
# `extern const std::string_view toolpose::embedded::SYMBOL`. CMake re-runs when FILE changes.
function(toolpose_embed_text target symbol file)
  get_filename_component(EMBED_FILE "${file}" ABSOLUTE)
  file(READ "${EMBED_FILE}" EMBED_CONTENT)
  string(FIND "${EMBED_CONTENT}" ")toolpose_embed\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${EMBED_FILE} contains the raw-string delimiter used for embedding")
  endif()
  set(EMBED_SYMBOL "${symbol}")
  set(out "${CMAKE_CURRENT_BINARY_DIR}/embedded_${symbol}.cpp")
  configure_file("${PROJECT_SOURCE_DIR}/cmake/embedded.cpp.in" "${out}" @ONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${EMBED_FILE}")
  target_sources(${target} PRIVATE "${out}")
  # One string literal per file: longer than the 65536 characters the standard promises, which
  # GCC and clang both take (clang warns under -Wpedantic).
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set_source_files_properties("${out}" PROPERTIES COMPILE_OPTIONS "-Wno-overlength-strings")
  endif()
endfunction()
