# `cmake --install`: the programs, the libraries and their headers as a CMake package
# (find_package(toolpose) gives toolpose::kinematics, toolpose::can, toolpose::can_io,
# toolpose::machine, toolpose::service), the systemd unit, man pages and the examples.
# `cpack -G DEB` packages the same tree (docs/packaging in the README).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(TOOLPOSE_LIBRARIES toolpose_kinematics toolpose_can toolpose_can_io toolpose_machine toolpose_service)
install(TARGETS toolpose toolposed RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT programs)
install(TARGETS ${TOOLPOSE_LIBRARIES} EXPORT toolposeTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT development
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(dir kinematics can can/io machine service)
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
  set(dest \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${TOOLPOSE_UNIT_DIR}\")
  file(MAKE_DIRECTORY \"\${dest}\")
  file(WRITE \"\${dest}/toolposed.service\" \"\${unit}\")
  message(STATUS \"Installing: \${dest}/toolposed.service\")
" COMPONENT programs)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/toolpose/examples
        COMPONENT programs)

# Man pages from --help (help2man, when installed; scripts/install-deps installs it).
find_program(HELP2MAN help2man)
if(HELP2MAN)
  foreach(program toolpose toolposed)
    set(page ${PROJECT_BINARY_DIR}/man/${program}.1)
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
      COMMAND ${HELP2MAN} --no-info --no-discard-stderr --version-string=${PROJECT_VERSION}
              --name=${PROJECT_DESCRIPTION} --output=${page} $<TARGET_FILE:${program}>
      DEPENDS ${program} COMMENT "man page of ${program}")
    list(APPEND TOOLPOSE_MAN_PAGES ${page})
  endforeach()
  add_custom_target(toolpose_man ALL DEPENDS ${TOOLPOSE_MAN_PAGES})
  install(FILES ${TOOLPOSE_MAN_PAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT programs)
endif()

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
    "libeigen3-dev (>= 3.4), nlohmann-json3-dev (>= 3.11), libboost-dev (>= 1.74), libspdlog-dev, libcli11-dev, zlib1g-dev, libmosquitto-dev, liburdfdom-dev")
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_ARCHITECTURE amd64)
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "Watches a mill-turn machine over CAN and serves the tool pose\n relative to the workpiece spindle over HTTP/JSON (toolposed), with command-line tools\n (toolpose) for candump captures, DBC files and forward kinematics.")
include(CPack)
