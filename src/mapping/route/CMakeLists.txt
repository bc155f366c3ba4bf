# The map and the router: OSM files, the routable graph, places, A*.
# boost::geometry (header-only) gives the R-tree of edge segments; PCL usually found it already.
if(NOT TARGET Boost::headers)
  find_package(Boost 1.74 REQUIRED)
endif()
autopilot_add_module(mapping_route
  SOURCES
    building_outlines.cpp
    drivable_edges.cpp
    osm_map.cpp
    places.cpp
    route_clearance.cpp
    route_graph.cpp
    router.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS autopilot::dep_osmium autopilot::dep_opencv Boost::headers ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_mapping_route SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})

# `autopilot places` / `autopilot route` behind the command file: JSON and the PNG (OpenCV);
# the site's map loaded for routing (the mission, the campaign).
autopilot_add_module(mapping_route_tool
  SOURCES
    map_picture.cpp
    route_png.cpp
    route_tool.cpp
    routing_map.cpp
  PUBLIC_DEPS autopilot::mapping_route
  PRIVATE_DEPS autopilot::dep_opencv)
