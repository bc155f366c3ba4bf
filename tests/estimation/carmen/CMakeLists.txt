autopilot_add_test(estimation_carmen_test
  SOURCES carmen_eval_test.cpp
  LABELS unit
  DEPS autopilot::estimation_carmen)
