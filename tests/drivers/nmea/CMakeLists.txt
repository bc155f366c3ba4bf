autopilot_add_test(drivers_nmea_test
  SOURCES
    nmea_parser_test.cpp
    nmea_capture_test.cpp
    nmea_encoder_test.cpp
  LABELS unit
  DEPS autopilot::drivers_nmea)

# Parser, decoders, assembler and encoder: standard library and header-only core, plus status.cpp
# for Validate()'s messages.
autopilot_add_fuzzer(nmea
  SOURCES
    nmea_fuzz.cpp
    ${PROJECT_SOURCE_DIR}/src/drivers/nmea/nmea_sentences.cpp
    ${PROJECT_SOURCE_DIR}/src/drivers/nmea/nmea_parser.cpp
    ${PROJECT_SOURCE_DIR}/src/drivers/nmea/nmea_encoder.cpp
    ${PROJECT_SOURCE_DIR}/src/core/status.cpp
  CORPUS corpus)

# Throughput figure (no ctest): build/<dir>/tests/drivers/nmea/nmea_bench
add_executable(nmea_bench nmea_bench.cpp)
target_link_libraries(nmea_bench PRIVATE autopilot::drivers_nmea)
target_compile_definitions(nmea_bench PRIVATE AUTOPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
autopilot_set_warnings(nmea_bench)
