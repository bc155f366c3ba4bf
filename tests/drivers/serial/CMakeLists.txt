autopilot_add_test(drivers_serial_test
  SOURCES
    byte_pacer_test.cpp
    net_source_test.cpp
    options_test.cpp
    serial_port_test.cpp
    termios2_readback.cpp
    test_util.cpp
  LABELS unit
  DEPS autopilot::drivers_serial
  RUN_SERIAL)
