autopilot_add_test(planning_test
  SOURCES geometric_planner_test.cpp
  LABELS unit
  DEPS autopilot::planning)
