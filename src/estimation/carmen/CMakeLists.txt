autopilot_add_module(estimation_carmen
  SOURCES carmen_eval.cpp
  PUBLIC_DEPS autopilot::core autopilot::estimation
  PRIVATE_DEPS autopilot::mapping)
