autopilot_add_test(telemetry_test
  SOURCES telemetry_test.cpp
  LABELS unit
  DEPS autopilot::telemetry)

autopilot_add_test(mcap_test
  SOURCES mcap_test.cpp
  LABELS unit
  DEPS autopilot::telemetry PkgConfig::ZSTD)

# The export against the reference reader (PyPI's mcap), on a 15 s sim log.
add_test(NAME mcap_reader_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mcap_reader_test.sh $<TARGET_FILE:autopilot>
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/pyvenv-mcap)
set_tests_properties(mcap_reader_test PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 300)
