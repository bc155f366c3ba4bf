# Uses ccache for C and C++ when it is installed; a no-op otherwise.
find_program(AUTOPILOT_CCACHE ccache)
if(AUTOPILOT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${AUTOPILOT_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${AUTOPILOT_CCACHE})
  message(STATUS "autopilot: using ccache at ${AUTOPILOT_CCACHE}")
endif()
