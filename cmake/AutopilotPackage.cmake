# The Debian package (CPack DEB): `cmake --build B --target package`, or tools/package.sh.
#   /usr/bin/autopilot
#   /usr/share/autopilot/{config,maps,models,firmware}   the defaults the binary finds beside it
#   /usr/share/java/autopilot_msgs.jar                    the LCM types, for lcm-spy
#   /etc/autopilot/robot.toml                             a conffile: an overlay of the defaults
#   /lib/systemd/system/autopilot.service, /lib/udev/rules.d/99-autopilot.rules
# Its dependencies are read from the binary's shared libraries (dpkg-shlibdeps), the service
# user and folders made by the maintainer scripts (packaging/debian).
include(GNUInstallDirs)

install(TARGETS autopilot RUNTIME DESTINATION bin)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION share/autopilot/config
  FILES_MATCHING PATTERN "*.toml")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/maps/ DESTINATION share/autopilot/maps)
install(FILES ${PROJECT_SOURCE_DIR}/models/enet_road.pt ${PROJECT_SOURCE_DIR}/models/README.md
  DESTINATION share/autopilot/models)
install(FILES ${PROJECT_BINARY_DIR}/autopilot_msgs.jar DESTINATION share/java)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/config.md
              ${PROJECT_SOURCE_DIR}/docs/robot.md
  DESTINATION share/doc/autopilot)
install(FILES ${PROJECT_SOURCE_DIR}/packaging/robot.toml DESTINATION /etc/autopilot)
install(FILES ${PROJECT_SOURCE_DIR}/packaging/99-autopilot.rules DESTINATION /lib/udev/rules.d)
# The unit of tools/install_service.sh, with the package's paths.
file(READ ${PROJECT_SOURCE_DIR}/tools/autopilot.service unit)
string(REPLACE "/opt/autopilot/bin/autopilot" "/usr/bin/autopilot" unit "${unit}")
string(REPLACE "file:///opt/autopilot/README.md" "file:///usr/share/doc/autopilot/README.md"
       unit "${unit}")
string(REPLACE "# systemd unit for the robot (Jetson): install with tools/install_service.sh."
       "# systemd unit for the robot, from the autopilot package." unit "${unit}")
file(WRITE ${PROJECT_BINARY_DIR}/packaging/autopilot.service "${unit}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/tools/autopilot.service)
install(FILES ${PROJECT_BINARY_DIR}/packaging/autopilot.service DESTINATION /lib/systemd/system)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME autopilot)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "Autopilot maintainers <autopilot@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Autopilot of a campus delivery robot")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_WARN_ON_ABSOLUTE_INSTALL_DESTINATION OFF)
set(CPACK_STRIP_FILES ON)  # the build keeps its debug info; the robot does not need it
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # autopilot_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, systemd")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
  ${PROJECT_SOURCE_DIR}/packaging/debian/postinst
  ${PROJECT_SOURCE_DIR}/packaging/debian/prerm
  ${PROJECT_SOURCE_DIR}/packaging/debian/postrm
  ${PROJECT_SOURCE_DIR}/packaging/debian/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
  "The autopilot of a campus delivery robot: sensor drivers (YDLIDAR X4, u-blox NEO-M8N,\n the Arduino Mega firmware's link), EKF and lidar odometry, OctoMap costmap, A* routing\n over OpenStreetMap, ENet road segmentation, LCM telemetry, a Foxglove server and a\n delivery page; a systemd service with `autopilot doctor` for the pre-flight check.")
include(CPack)
