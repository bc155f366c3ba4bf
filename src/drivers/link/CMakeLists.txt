autopilot_add_module(drivers_link
  SOURCES link_decode.cpp link_decoder.cpp
  PUBLIC_DEPS autopilot::core)
# The link protocol header lives with the firmware, which compiles the same file.
target_include_directories(autopilot_drivers_link PUBLIC ${PROJECT_SOURCE_DIR})
