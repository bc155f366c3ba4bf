# One library per wire protocol / byte source; each is a pure parser or encoder core plus, where
# the robot needs it, a thin driver around it.
foreach(part serial nmea ydlidar link camera)
  # Guard while the parts are written in parallel; every part exists once the issue lands.
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
