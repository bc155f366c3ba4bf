# One library per wire protocol / byte source; each is a pure parser or encoder core plus, where
# the robot needs it, a thin driver around it.
add_subdirectory(serial)
add_subdirectory(nmea)
add_subdirectory(ydlidar)
add_subdirectory(link)
add_subdirectory(camera)
add_subdirectory(node)
