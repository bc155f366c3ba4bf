autopilot_add_module(sim_world
  SOURCES
    depth_render.cpp
    geometry.cpp
    site.cpp
    site_init.cpp
    world.cpp
    world_build.cpp
    world_obstacles.cpp
    world_pedestrians.cpp
  PUBLIC_DEPS autopilot::core autopilot::mapping_route
  PRIVATE_DEPS autopilot::dep_osmium ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_sim_world SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})

# Rays, drivable and footprint queries per second on the campus map (prints figures; no ctest).
add_executable(sim_world_bench world_bench.cpp)
target_link_libraries(sim_world_bench PRIVATE autopilot::sim_world)
target_compile_definitions(sim_world_bench PRIVATE
  AUTOPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
autopilot_set_warnings(sim_world_bench)
