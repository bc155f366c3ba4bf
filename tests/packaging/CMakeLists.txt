# The udev rules against the robot's adapters' attributes (udev(7) matching; no devices needed).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME udev_rules_test
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/udev_rules_check.py
          ${PROJECT_SOURCE_DIR}/packaging/99-autopilot.rules)
set_tests_properties(udev_rules_test PROPERTIES LABELS unit TIMEOUT 30)

# The amd64 package of this build, built with CPack and checked (~1 min).
add_test(NAME package_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(package_test PROPERTIES LABELS system TIMEOUT 300)

# The package installed into a fresh Debian root booted with systemd (systemd-nspawn): READY,
# telemetry, removal stops the service. Minutes and the mirror: label `package`, outside the
# default set (`ctest --preset default -L package -V`).
add_test(NAME package_install_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_in_root.sh ${PROJECT_BINARY_DIR}
          ${PROJECT_BINARY_DIR}/package-root)
set_tests_properties(package_install_test PROPERTIES LABELS package TIMEOUT 1200
  SKIP_RETURN_CODE 77)
