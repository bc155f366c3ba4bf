# Host unit tests of the Mega firmware's core (firmware/core), built with the host compiler.
autopilot_add_test(firmware_core_test
  SOURCES
    actuation_test.cpp
    dynamixel_test.cpp
    firmware_core_test.cpp
    link_receiver_test.cpp
    safety_test.cpp
  LABELS unit
  DEPS autopilot::firmware_core)
