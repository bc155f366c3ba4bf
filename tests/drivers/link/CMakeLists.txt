autopilot_add_test(drivers_link_test
  SOURCES link_test.cpp
  LABELS unit
  DEPS autopilot::drivers_link)

autopilot_add_fuzzer(link
  SOURCES link_fuzz.cpp ${PROJECT_SOURCE_DIR}/src/drivers/link/link_decoder.cpp
  CORPUS corpus)
