autopilot_lcm_types(autopilot_msgs JAR autopilot_msgs
  TYPES
    header_t.lcm
    costmap_t.lcm
    task_stats_t.lcm
    channel_stats_t.lcm
    runtime_stats_t.lcm
    drive_command_t.lcm
    safety_status_t.lcm
    run_info_t.lcm
    scan_t.lcm
    gnss_fix_t.lcm
    imu_t.lcm
    mega_state_t.lcm
    driver_stats_t.lcm
    sim_truth_t.lcm
    operator_command_t.lcm
    estop_t.lcm
    estimator_source_t.lcm
    pose_estimate_t.lcm
    lidar_odometry_t.lcm
    map_match_t.lcm
    route_t.lcm
    local_path_t.lcm
    mission_state_t.lcm
    initial_pose_t.lcm
    road_segmentation_t.lcm)
add_library(autopilot::msgs ALIAS autopilot_msgs)
