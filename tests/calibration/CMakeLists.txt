autopilot_add_test(calibration_test
  SOURCES sphere_fit_test.cpp calibration_file_test.cpp
  LABELS unit
  DEPS autopilot::calibration)

# Synthetic checkerboard scenes of known ground truth, shared by the camera tests.
add_library(calibration_test_scenes STATIC synthetic_board.cpp)
target_link_libraries(calibration_test_scenes PUBLIC autopilot::calibration autopilot::dep_opencv)
autopilot_set_warnings(calibration_test_scenes)

autopilot_add_test(calibration_camera_test
  SOURCES camera_intrinsics_test.cpp
  LABELS unit
  DEPS calibration_test_scenes)

autopilot_add_test(calibration_camera_lidar_test
  SOURCES camera_lidar_test.cpp
  LABELS unit
  DEPS autopilot::calibration autopilot::dep_opencv)

autopilot_add_test(calibration_imu_test
  SOURCES imu_calibration_test.cpp
  LABELS unit
  DEPS autopilot::calibration)

autopilot_add_test(calibration_steering_test
  SOURCES steering_calibration_test.cpp
  LABELS unit
  DEPS autopilot::calibration autopilot::sim_vehicle)

autopilot_add_test(calibration_tools_test
  SOURCES tools_test.cpp
  LABELS unit
  DEPS calibration_test_scenes autopilot::calibration_tools)

# The steering calibration over the link into the real firmware ELF in simavr.
if(TARGET autopilot::sim_hil AND TARGET autopilot::firmware_core)
  autopilot_add_test(calibration_steering_hil_test
    SOURCES steering_link_hil_test.cpp
    LABELS hil
    DEPS autopilot::calibration_tools autopilot::sim_hil autopilot::firmware_core)
  target_compile_definitions(calibration_steering_hil_test PRIVATE
    AUTOPILOT_FIRMWARE_ELF_PATH="${AUTOPILOT_FIRMWARE_ELF}")
  # The EEPROM is read through simavr's ioctl.
  target_include_directories(calibration_steering_hil_test SYSTEM PRIVATE ${SIMAVR_INCLUDE_DIR})
  target_link_libraries(calibration_steering_hil_test PRIVATE ${SIMAVR_LIBRARY} ${LIBELF_LIBRARY})
  if(TARGET autopilot_firmware)
    add_dependencies(calibration_steering_hil_test autopilot_firmware)
  endif()
endif()
