autopilot_add_test(mapping_local_costmap_test
  SOURCES local_costmap_test.cpp
  LABELS unit
  DEPS autopilot::mapping)

# Subfolders written separately (the OSM route graph); guarded while they are being written.
foreach(part route)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
