autopilot_add_test(estimation_test
  SOURCES icp_matcher_test.cpp
  LABELS unit
  DEPS autopilot::estimation)

add_subdirectory(landmarks)
add_subdirectory(carmen)
add_subdirectory(robot)
