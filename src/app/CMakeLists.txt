# The campaign's one-line JSON results; PCL's VTK may have found jsoncpp already.
if(NOT TARGET JsonCpp::JsonCpp)
  find_package(jsoncpp CONFIG REQUIRED)
endif()
autopilot_add_module(app
  SOURCES
    autopilot.cpp
    campaign.cpp
    operator_input.cpp
    sensor_graph.cpp
    service.cpp
    task_table.cpp
  PUBLIC_DEPS autopilot::core autopilot::config autopilot::control autopilot::control_node
              autopilot::safety autopilot::drivers_node autopilot::estimation_node
              autopilot::planning_node
              autopilot::safety_node autopilot::telemetry autopilot::sim
              autopilot::drivers_link autopilot::drivers_nmea autopilot::drivers_ydlidar
              autopilot::drivers_serial autopilot::drivers_camera autopilot::sim_hil
              autopilot::estimation_robot
              autopilot::estimation autopilot::calibration
  PRIVATE_DEPS PkgConfig::SYSTEMD JsonCpp::JsonCpp ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_app SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})

add_executable(autopilot main.cpp)
target_link_libraries(autopilot PRIVATE autopilot::app autopilot::msgs CLI11::CLI11)
target_include_directories(autopilot PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(autopilot PRIVATE AUTOPILOT_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
autopilot_set_warnings(autopilot)
# GCC 12 reports a null dereference inside CLI11's inlined string splitting (a false positive
# in a system header that -isystem cannot silence once inlined).
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# autopilot_add_command(<commands/file.cpp> <module targets...>): a tool subcommand joins the
# binary with the modules it runs; its Add...Commands function is listed in commands/commands.hpp.
function(autopilot_add_command source)
  target_sources(autopilot PRIVATE ${source})
  target_link_libraries(autopilot PRIVATE ${ARGN})
  set_source_files_properties(${source} PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
endfunction()

autopilot_add_command(commands/decode_command.cpp
  autopilot::drivers_link autopilot::drivers_nmea autopilot::drivers_ydlidar)
autopilot_add_command(commands/eval_estimation_command.cpp
  autopilot::estimation_landmarks autopilot::estimation_carmen autopilot::estimation_node)
autopilot_add_command(commands/estop_command.cpp)
autopilot_add_command(commands/operator_command.cpp autopilot::safety)
autopilot_add_command(commands/eval_trajectory_command.cpp)
autopilot_add_command(commands/route_command.cpp autopilot::mapping_route_tool autopilot::sim_world)
set_source_files_properties(commands/route_command.cpp PROPERTIES
  COMPILE_DEFINITIONS AUTOPILOT_MAPS_DIR="${PROJECT_SOURCE_DIR}/maps")
autopilot_add_command(commands/segment_command.cpp autopilot::perception_enet)
autopilot_add_command(commands/calibrate_command.cpp autopilot::calibration_tools)
autopilot_add_command(commands/omni_command.cpp autopilot::omni_tool)
autopilot_add_command(commands/config_command.cpp)
autopilot_add_command(commands/compare_command.cpp autopilot::telemetry)
autopilot_add_command(commands/export_command.cpp autopilot::telemetry)
autopilot_add_command(commands/site_command.cpp autopilot::sim_world autopilot::mapping_route_tool)
