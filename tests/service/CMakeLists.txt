# The data path in C++, and tests against a real toolposed (Python standard library only), one
# CTest entry per class.
toolpose_add_test(data_path_test LIBS toolpose::service)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(service_env
  TOOLPOSED=$<TARGET_FILE:toolposed>
  TOOLPOSE=$<TARGET_FILE:toolpose>
  TOOLPOSE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  PYTHONDONTWRITEBYTECODE=1)
foreach(suite ReplayedValues BeforeTheFirstPose Stream Tools Shutdown)
  add_test(NAME service.http.${suite}
           COMMAND ${Python3_EXECUTABLE} -m unittest -v http_test.${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(service.http.${suite} PROPERTIES ENVIRONMENT "${service_env}" TIMEOUT 120)
endforeach()

add_test(NAME service.limits
         COMMAND ${Python3_EXECUTABLE} -m unittest -v limits_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(service.limits PROPERTIES ENVIRONMENT "${service_env}" TIMEOUT 120)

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
foreach(suite Publishing Security Fleet)
  add_test(NAME service.mqtt.${suite}
           COMMAND ${Python3_EXECUTABLE} -m unittest -v mqtt_test.${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(service.mqtt.${suite} PROPERTIES ENVIRONMENT "${service_env}" TIMEOUT 180)
endforeach()

# MTConnect: the test plays the agent against the SHDR adapter; the device documents against the
# MTConnect 2.5 schema (xmllint).
foreach(suite Adapter DeviceDocuments)
  add_test(NAME service.mtconnect.${suite}
           COMMAND ${Python3_EXECUTABLE} -m unittest -v mtconnect_test.${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(service.mtconnect.${suite} PROPERTIES ENVIRONMENT "${service_env}" TIMEOUT 180)
endforeach()
