find_package(OpenSSL REQUIRED COMPONENTS Crypto)

autopilot_add_module(safety
  SOURCES input_check.cpp supervisor.cpp operator_commands.cpp
  PUBLIC_DEPS autopilot::core
  PRIVATE_DEPS OpenSSL::Crypto)
# The firmware's link protocol header (FirmwareState, FaultBit) lives with the firmware.
target_include_directories(autopilot_safety PRIVATE ${PROJECT_SOURCE_DIR})
add_subdirectory(node)
