autopilot_add_test(telemetry_test
  SOURCES telemetry_test.cpp
  LABELS unit
  DEPS autopilot::telemetry)

autopilot_add_test(mcap_test
  SOURCES mcap_test.cpp
  LABELS unit
  DEPS autopilot::telemetry PkgConfig::ZSTD)

# The export against the reference reader (PyPI's mcap), on 30 s of a sim delivery.
add_test(NAME mcap_reader_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mcap_reader_test.sh $<TARGET_FILE:autopilot>
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/pyvenv-viewers)
set_tests_properties(mcap_reader_test PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 300
  RESOURCE_LOCK pyvenv-viewers)

# A Foxglove WebSocket client against a running sim (and a slow one beside it).
add_test(NAME foxglove_ws_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/foxglove_ws_test.sh $<TARGET_FILE:autopilot>
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/pyvenv-viewers)
set_tests_properties(foxglove_ws_test PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 300
  RESOURCE_LOCK pyvenv-viewers)

# Any bytes through the LCM decoder and the Foxglove view (jsoncpp from Debian; the embedded
# definitions as the binary has them).
autopilot_add_fuzzer(lcm_types
  SOURCES
    lcm_fuzz.cpp
    ${PROJECT_SOURCE_DIR}/src/telemetry/lcm_types.cpp
    ${PROJECT_SOURCE_DIR}/src/telemetry/foxglove_view.cpp
    ${PROJECT_BINARY_DIR}/src/msgs/lcm_definitions.cpp
    ${PROJECT_SOURCE_DIR}/src/core/status.cpp
  CORPUS lcm_corpus
  FLAGS -I${PROJECT_SOURCE_DIR}/src/msgs -I/usr/include/jsoncpp -ljsoncpp)
