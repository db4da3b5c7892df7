# `cmake --install`: the programs, the libraries and their headers as a CMake package
# (find_package(toolpose) gives toolpose::kinematics, toolpose::can, toolpose::can_io,
# toolpose::machine, toolpose::historian and the service's rooms: toolpose::service_core,
# toolpose::service_http, a toolpose::service_NAME per sink and toolpose::service, the wiring),
# the systemd unit, man pages and the examples.
# `cpack -G DEB` packages the same tree (docs/guides/install.md).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

get_property(toolpose_sink_kinds GLOBAL PROPERTY TOOLPOSE_SINK_KINDS)
list(TRANSFORM toolpose_sink_kinds PREPEND toolpose_service_ OUTPUT_VARIABLE toolpose_sink_libraries)
set(TOOLPOSE_LIBRARIES toolpose_kinematics toolpose_can toolpose_can_io toolpose_machine toolpose_historian
    toolpose_service_core toolpose_service_http ${toolpose_sink_libraries} toolpose_service)
install(TARGETS toolpose toolposed RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT programs)
install(TARGETS ${TOOLPOSE_LIBRARIES} EXPORT toolposeTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT development
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
file(GLOB_RECURSE toolpose_include_dirs LIST_DIRECTORIES true RELATIVE ${PROJECT_SOURCE_DIR}
     ${PROJECT_SOURCE_DIR}/service/*)
list(FILTER toolpose_include_dirs INCLUDE REGEX "(^|/)include$")
list(TRANSFORM toolpose_include_dirs REPLACE "/include$" "")  # service/core, service/http, ...
foreach(dir kinematics can can/io machine ${toolpose_include_dirs})
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          COMPONENT development)
endforeach()
install(EXPORT toolposeTargets NAMESPACE toolpose:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/toolpose
        COMPONENT development)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/toolposeConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/toolposeConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/toolpose)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/toolposeConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/toolposeConfig.cmake ${PROJECT_BINARY_DIR}/toolposeConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/toolpose COMPONENT development)

# The unit, its ExecStart pointing at where this install (or package) puts toolposed: written at
# install time, when the prefix is known.
set(TOOLPOSE_UNIT_DIR "lib/systemd/system" CACHE STRING "Where the systemd unit is installed, relative to the prefix")
install(CODE "
  file(READ \"${PROJECT_SOURCE_DIR}/deploy/toolposed.service\" unit)
  string(REPLACE \"/usr/local/bin/toolposed\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/toolposed\" unit \"\${unit}\")
  string(REPLACE \"/usr/local/share/doc/toolpose/\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/doc/toolpose/\" unit \"\${unit}\")
  set(dest \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${TOOLPOSE_UNIT_DIR}\")
  file(MAKE_DIRECTORY \"\${dest}\")
  file(WRITE \"\${dest}/toolposed.service\" \"\${unit}\")
  message(STATUS \"Installing: \${dest}/toolposed.service\")
" COMPONENT programs)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/toolpose/examples
        COMPONENT programs)

# Man pages from --help (help2man, when installed; scripts/install-deps installs it): toolposed(1),
# toolpose(1) and one page per subcommand, toolpose-replay(1) and so on, as git does. Each
# subcommand's page is made through a two-line wrapper that runs `toolpose SUBCOMMAND`.
find_program(HELP2MAN help2man)
if(HELP2MAN)
  set(TOOLPOSE_SUBCOMMANDS fk dh replay decode sim mtconnect-devices)
  set(toolpose_name_fk "forward kinematics: the tool pose for given joint values")
  set(toolpose_name_dh "classic Denavit-Hartenberg parameters from joint axis lines")
  set(toolpose_name_replay "tool poses from a candump log")
  set(toolpose_name_decode "decode the signals of a candump log with a DBC or EDS file")
  set(toolpose_name_sim "CAN traffic of a machining program, as a candump log or live")
  set(toolpose_name_mtconnect-devices "the MTConnect device document for toolposed's SHDR adapter")
  set(toolpose_name_toolpose "the tool pose of a mill-turn machine relative to its spindle")
  set(toolpose_name_toolposed "live tool pose of a mill-turn machine over HTTP/JSON")
  set(man_dir ${PROJECT_BINARY_DIR}/man)
  set(pages)
  foreach(program toolpose toolposed)
    list(APPEND pages ${program})
  endforeach()
  foreach(sub ${TOOLPOSE_SUBCOMMANDS})
    list(APPEND pages toolpose-${sub})
  endforeach()
  # toolpose(1) points to each subcommand's page.
  set(see_also)
  foreach(sub ${TOOLPOSE_SUBCOMMANDS})
    list(APPEND see_also "\\fBtoolpose-${sub}\\fR(1)")
  endforeach()
  list(JOIN see_also ", " see_also)
  file(WRITE ${man_dir}/toolpose.h2m "[SEE ALSO]\nEach command's options: ${see_also}; the service: \\fBtoolposed\\fR(1).\n")
  foreach(page ${pages})
    set(include)
    if(page STREQUAL "toolpose")
      set(include "--include=${man_dir}/toolpose.h2m")
    endif()
    if(page STREQUAL "toolposed")
      set(exe $<TARGET_FILE:toolposed>)
      set(name ${toolpose_name_toolposed})
      set(target toolposed)
    elseif(page STREQUAL "toolpose")
      set(exe $<TARGET_FILE:toolpose>)
      set(name ${toolpose_name_toolpose})
      set(target toolpose)
    else()
      string(REPLACE "toolpose-" "" sub ${page})
      set(exe ${man_dir}/bin/${page})
      file(GENERATE OUTPUT ${exe} CONTENT "#!/bin/sh\nexec '$<TARGET_FILE:toolpose>' ${sub} \"$@\"\n"
           FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
      set(name ${toolpose_name_${sub}})
      set(target toolpose)
    endif()
    set(out ${man_dir}/${page}.1)
    add_custom_command(OUTPUT ${out}
      # The --help text is UTF-8 (its em dashes): help2man reads it in the C locale unless told,
      # and writes `???` for each.
      COMMAND ${HELP2MAN} --locale=C.UTF-8 --no-info --no-discard-stderr
              --version-string=${PROJECT_VERSION}
              "--name=${name}" ${include} --output=${out} ${exe}
      DEPENDS ${target} COMMENT "man page ${page}(1)" VERBATIM)
    list(APPEND TOOLPOSE_MAN_PAGES ${out})
  endforeach()
  add_custom_target(toolpose_man ALL DEPENDS ${TOOLPOSE_MAN_PAGES})
  install(FILES ${TOOLPOSE_MAN_PAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT programs)
endif()

# The users' guide and the copyright, where Debian keeps them (the unit's Documentation= points
# there).
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/interface.md
        ${PROJECT_SOURCE_DIR}/deploy/copyright
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/toolpose COMPONENT programs)
file(GLOB TOOLPOSE_GUIDES ${PROJECT_SOURCE_DIR}/docs/guides/*.md)
install(FILES ${TOOLPOSE_GUIDES} DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/toolpose/docs/guides
        COMPONENT programs)

# The static libraries keep their debug info in the build tree (RelWithDebInfo); installed with
# --strip (and in the packages) they lose it, as the programs do: 96 MB → a few MB.
install(CODE "
  if(CMAKE_INSTALL_DO_STRIP)
    foreach(lib ${TOOLPOSE_LIBRARIES})
      set(archive \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/lib\${lib}.a\")
      execute_process(COMMAND \"${CMAKE_STRIP}\" --strip-debug \"\${archive}\" RESULT_VARIABLE rc)
      if(NOT rc EQUAL 0)
        message(FATAL_ERROR \"strip --strip-debug \${archive} failed\")
      endif()
    endforeach()
  endif()
" COMPONENT development)

# cpack -G DEB: binaries stripped, dependencies from dpkg-shlibdeps; the unit runs as a
# DynamicUser, so the package makes no system user.
set(CPACK_PACKAGE_NAME toolpose)
set(CPACK_PACKAGE_VENDOR "toolpose")
set(CPACK_PACKAGE_CONTACT "toolpose maintainers <toolpose@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
# Two packages: toolpose (the programs, the unit, man pages, examples) and toolpose-dev (the
# libraries, headers and the CMake package), so that a machine that only runs the service does
# not carry the static libraries.
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL programs development)
set(CPACK_DEBIAN_PROGRAMS_PACKAGE_NAME toolpose)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_NAME toolpose-dev)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_SHLIBDEPS OFF)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_DEPENDS
    "libeigen3-dev (>= 3.4), nlohmann-json3-dev (>= 3.11), libboost-dev (>= 1.74), libspdlog-dev, libfmt-dev, libcli11-dev, zlib1g-dev, libmosquitto-dev, liburdfdom-dev, libssl-dev, libprotobuf-c-dev, libpq-dev")
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_ARCHITECTURE amd64)
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "Watches a mill-turn machine over CAN and serves the tool pose\n relative to the workpiece spindle over HTTP/JSON (toolposed), with command-line tools\n (toolpose) for candump captures, DBC files and forward kinematics.")
include(CPack)
