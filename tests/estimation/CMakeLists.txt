autopilot_add_test(estimation_test
  SOURCES icp_matcher_test.cpp
  LABELS unit
  DEPS autopilot::estimation)

foreach(part landmarks carmen robot)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
