autopilot_add_module(estimation
  SOURCES icp_matcher.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS mrpt::slam)

# Parts written in parallel (issue 5); each folder joins the build once it has a CMakeLists.txt.
foreach(part landmarks carmen robot)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
