# What `autopilot sim` scores and draws a mission by (never used to drive): the clearance copy
# of the world, the campaign's missions and faults, the judging and the report picture.
autopilot_add_module(sim_mission
  SOURCES
    campaign.cpp
    clearance.cpp
    faults.cpp
    mission_report.cpp
  PUBLIC_DEPS autopilot::core autopilot::sim_world autopilot::sim_vehicle autopilot::sim
              autopilot::mapping_route Eigen3::Eigen
  PRIVATE_DEPS autopilot::mapping_route_tool autopilot::dep_opencv)
