# jsoncpp parses the tool's JSON output; PCL's VTK may have found it already.
if(NOT TARGET JsonCpp::JsonCpp)
  find_package(jsoncpp CONFIG REQUIRED)
endif()

autopilot_add_test(mapping_route_test
  SOURCES
    building_outlines_test.cpp
    osm_map_test.cpp
    places_test.cpp
    route_clearance_test.cpp
    route_graph_test.cpp
    route_tool_test.cpp
    router_test.cpp
    shared_osm_test.cpp
  LABELS unit
  DEPS autopilot::mapping_route autopilot::mapping_route_tool autopilot::dep_osmium
       autopilot::dep_opencv JsonCpp::JsonCpp ${GeographicLib_LIBRARIES})
target_include_directories(mapping_route_test SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})

# The same through the built binary (CLI wiring, default map and site origin, exit codes).
if(TARGET autopilot)
  autopilot_add_test(mapping_route_cli_test
    SOURCES route_cli_test.cpp ${PROJECT_SOURCE_DIR}/tests/app/subprocess.cpp
    LABELS system
    DEPS JsonCpp::JsonCpp)
  target_include_directories(mapping_route_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/app)
  add_dependencies(mapping_route_cli_test autopilot)
  target_compile_definitions(mapping_route_cli_test PRIVATE AUTOPILOT_BIN="$<TARGET_FILE:autopilot>")
endif()
