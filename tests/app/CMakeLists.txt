autopilot_add_test(app_config_test
  SOURCES app_config_test.cpp
  LABELS unit
  DEPS autopilot::app)
# The app keeps its headers private; its own test reads them.
target_include_directories(app_config_test PRIVATE ${PROJECT_SOURCE_DIR}/src/app)

# The pre-flight check against the robot's serial devices on ptys (a few seconds each).
autopilot_add_test(doctor_test
  SOURCES doctor_test.cpp
  LABELS system
  DEPS autopilot::app)
target_include_directories(doctor_test PRIVATE ${PROJECT_SOURCE_DIR}/src/app)

autopilot_add_test(autopilot_system_test
  SOURCES autopilot_system_test.cpp subprocess.cpp
  LABELS system
  DEPS autopilot::msgs autopilot::drivers_ydlidar autopilot::dep_opencv
  TIMEOUT 180)
add_dependencies(autopilot_system_test autopilot autopilot_msgs_jar autopilot_msgs_decode_check)
target_compile_definitions(autopilot_system_test PRIVATE
  AUTOPILOT_BIN="$<TARGET_FILE:autopilot>"
  LCM_JAR="${LCM_JAR}"
  MSGS_JAR="${PROJECT_BINARY_DIR}/autopilot_msgs.jar"
  DECODE_CHECK_DIR="${PROJECT_BINARY_DIR}/tools/lcm_decode"
  JAVA_BIN="${Java_JAVA_EXECUTABLE}"
  LCM_LOGPLAYER="${LCM_LOGPLAYER}"
  AUTOPILOT_FIRMWARE_ELF_PATH="${AUTOPILOT_FIRMWARE_ELF}")
if(TARGET autopilot_firmware)
  add_dependencies(autopilot_system_test autopilot_firmware)
endif()

# The state estimator in the whole task graph, scored against the simulator's truth.
autopilot_add_test(estimation_system_test
  SOURCES estimation_system_test.cpp subprocess.cpp
  LABELS system
  DEPS autopilot::app autopilot::dep_opencv
  TIMEOUT 600)
add_dependencies(estimation_system_test autopilot)
target_include_directories(estimation_system_test PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
target_compile_definitions(estimation_system_test PRIVATE AUTOPILOT_BIN="$<TARGET_FILE:autopilot>")

# The delivery mission through the binary: --goal, --campaign, --report, COSTMAP.
# The 20-mission campaign takes ~4 min alone here, up to twice that beside other tests.
autopilot_add_test(navigation_system_test
  SOURCES navigation_system_test.cpp subprocess.cpp
  LABELS system
  DEPS autopilot::msgs
  TIMEOUT 1500)
add_dependencies(navigation_system_test autopilot)
target_compile_definitions(navigation_system_test PRIVATE AUTOPILOT_BIN="$<TARGET_FILE:autopilot>")


# The proving ground, small: one delivery per fault kind on two untuned seeds, fanned out by
# tools/campaign.py on GNU parallel (~22 missions, a few minutes of both cores).
autopilot_add_test(proving_ground_test
  SOURCES proving_ground_test.cpp subprocess.cpp
  LABELS system
  DEPS JsonCpp::JsonCpp
  TIMEOUT 1800)
add_dependencies(proving_ground_test autopilot)
target_compile_definitions(proving_ground_test PRIVATE AUTOPILOT_BIN="$<TARGET_FILE:autopilot>")

# The delivery page in headless Chromium against `autopilot sim --goals-from-web`.
add_test(NAME web_page_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web_page_test.sh $<TARGET_FILE:autopilot>
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/pyvenv-viewers)
set_tests_properties(web_page_test PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 400
  RESOURCE_LOCK pyvenv-viewers)
# 5 Foxglove clients and 5 pages on a delivery: the same mission and log, tasks within budget.
add_test(NAME viewer_load_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/viewer_load_test.sh $<TARGET_FILE:autopilot>
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/pyvenv-viewers)
# Alone on the machine: its figures are CPU times per activation.
set_tests_properties(viewer_load_test PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 400
  RESOURCE_LOCK pyvenv-viewers RUN_SERIAL TRUE)
