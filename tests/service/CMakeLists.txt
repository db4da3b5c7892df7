# The data path in C++, and tests against a real toolposed (Python standard library only), one
# CTest entry per class.
toolpose_add_test(data_path_test LIBS toolpose::service_core)
toolpose_add_test(systemd_test LIBS toolpose::service_core)
toolpose_add_test(sink_registry_test LIBS toolpose::service)
toolpose_add_test(api_writes_test LIBS toolpose::service_http
                  DEFINITIONS TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
toolpose_add_test(historian_test LIBS toolpose::historian
                  DEFINITIONS TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
toolpose_add_test(sparkplug_payload_test LIBS toolpose::service_sparkplug
                  DEFINITIONS TOOLPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(service_env
  TOOLPOSED=$<TARGET_FILE:toolposed>
  TOOLPOSE=$<TARGET_FILE:toolpose>
  TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  PYTHONDONTWRITEBYTECODE=1)
# toolpose_service_suites(MODULE NAME TIMEOUT CLASS...): one CTest entry per class of MODULE,
# service.NAME.CLASS.
function(toolpose_service_suites module name timeout)
  foreach(suite IN LISTS ARGN)
    set(test service.${name}.${suite})
    set(target ${module}.${suite})
    add_test(NAME ${test} COMMAND ${Python3_EXECUTABLE} -m unittest -v ${target}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(${test} PROPERTIES ENVIRONMENT "${service_env}" TIMEOUT ${timeout})
  endforeach()
endfunction()

toolpose_service_suites(http_test http 120 ReplayedValues BeforeTheFirstPose Stream Tools Shutdown)
toolpose_service_suites(limits_test limits 120 Limits)
toolpose_service_suites(writes_test writes 120 Tokens Writes Cors)
# HTTPS with certificates the test makes with openssl; clients: Python's ssl, curl, s_client.
toolpose_service_suites(tls_test tls 120 Https Expired MutualTls Reload StartErrors)

add_test(NAME service.abuse
         COMMAND ${Python3_EXECUTABLE} -m unittest -v abuse_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(service.abuse PROPERTIES ENVIRONMENT "${service_env}" TIMEOUT 300)

add_test(NAME service.browser.Dashboard
         COMMAND ${Python3_EXECUTABLE} -m unittest -v browser_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(service.browser.Dashboard PROPERTIES
  ENVIRONMENT "${service_env};TOOLPOSE_ARTIFACTS=${PROJECT_BINARY_DIR}/artifacts" TIMEOUT 120)

# MQTT against a real mosquitto (one per test, on a free port), one CTest entry per class.
toolpose_service_suites(mqtt_test mqtt 180 Publishing Security Fleet)

# Sparkplug B against a real mosquitto, with Eclipse Tahu's codec (npm) as the oracle.
toolpose_service_suites(sparkplug_test sparkplug 180 Node PrimaryHost Options)

# PostgreSQL 15: a cluster of the test's own (initdb, pg_ctl) in a temp dir.
toolpose_service_suites(postgres_test postgres 240 Replay Tls Schema Live Transient)

# MTConnect: the test plays the agent against the SHDR adapter; the device documents against the
# MTConnect 2.5 schema (xmllint).
toolpose_service_suites(mtconnect_test mtconnect 180 Adapter DeviceDocuments)

# Running unattended (docs/interface.md, "Running unattended"): stops that never hang, streams
# after a restart, standard input, systemd's protocol, bus state, logs that never flood.
toolpose_service_suites(unattended_test unattended 120 Stop StandardInput StreamAfterRestart Systemd BusState Logs Reload MqttTopic Bodies)
