autopilot_add_test(drivers_ydlidar_test
  SOURCES
    x4_protocol_test.cpp
    x4_parser_test.cpp
    x4_roundtrip_test.cpp
  LABELS unit
  DEPS autopilot::drivers_ydlidar)

# Parser and assembler: standard library and header-only core, plus status.cpp for Validate().
autopilot_add_fuzzer(ydlidar_x4
  SOURCES
    x4_fuzz.cpp
    ${PROJECT_SOURCE_DIR}/src/drivers/ydlidar/x4_protocol.cpp
    ${PROJECT_SOURCE_DIR}/src/drivers/ydlidar/x4_parser.cpp
    ${PROJECT_SOURCE_DIR}/src/drivers/ydlidar/x4_scan_assembler.cpp
    ${PROJECT_SOURCE_DIR}/src/core/status.cpp
  CORPUS corpus)

# Regenerates the seed corpus (no ctest): ydlidar_x4_make_corpus tests/drivers/ydlidar/corpus
add_executable(ydlidar_x4_make_corpus make_x4_corpus.cpp)
target_link_libraries(ydlidar_x4_make_corpus PRIVATE autopilot::drivers_ydlidar)
autopilot_set_warnings(ydlidar_x4_make_corpus)

# Throughput figures (no ctest): build/<dir>/tests/drivers/ydlidar/ydlidar_x4_bench [seconds]
add_executable(ydlidar_x4_bench x4_bench.cpp)
target_link_libraries(ydlidar_x4_bench PRIVATE autopilot::drivers_ydlidar)
autopilot_set_warnings(ydlidar_x4_bench)
