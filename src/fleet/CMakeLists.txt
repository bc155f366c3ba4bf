# The fleet link: VDA 5050 2.1 messages and order execution (jsoncpp), the MQTT client
# (libmosquitto, Debian's libmosquitto-dev), and the fleet row behind its channels.
if(NOT TARGET JsonCpp::JsonCpp)
  find_package(jsoncpp CONFIG REQUIRED)
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)

autopilot_add_module(fleet
  SOURCES vda5050.cpp order_executor.cpp mqtt_link.cpp
  PUBLIC_DEPS autopilot::core
  PRIVATE_DEPS JsonCpp::JsonCpp PkgConfig::MOSQUITTO)
add_subdirectory(node)
