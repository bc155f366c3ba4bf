# Finds every library of the design once, and gives each one a target to link. Modules link
# only what they use (PRIVATE where the library stays out of their public headers).

find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

# Runtime core: strict config and the command line.
find_package(tomlplusplus 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
# map_server's YAML (a lidar map's map.yaml).
find_package(yaml-cpp 0.7 REQUIRED)
# JSON: logged messages for viewers that do not speak LCM (MCAP export), the tools' reports.
find_package(jsoncpp CONFIG REQUIRED)
# The Foxglove WebSocket server: websocketpp (header-only) on standalone asio.
find_path(WEBSOCKETPP_INCLUDE_DIR websocketpp/server.hpp REQUIRED)
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
# MCAP chunk compression.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

# LCM has no CMake config in Debian: pkg-config (it needs glib's headers too).
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)
find_program(LCM_LOGPLAYER lcm-logplayer REQUIRED)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java REQUIRED)
find_package(Java 11 REQUIRED COMPONENTS Development)

# OSM files (header-only libosmium with expat/zlib/bz2) and geodesy.
find_path(OSMIUM_INCLUDE_DIR osmium/version.hpp REQUIRED)
find_package(EXPAT REQUIRED)
find_package(ZLIB REQUIRED)
find_package(BZip2 REQUIRED)
if(NOT TARGET autopilot::dep_osmium)
  add_library(autopilot_dep_osmium INTERFACE)
  target_include_directories(autopilot_dep_osmium SYSTEM INTERFACE ${OSMIUM_INCLUDE_DIR})
  target_link_libraries(autopilot_dep_osmium INTERFACE EXPAT::EXPAT ZLIB::ZLIB BZip2::BZip2 Threads::Threads)
  add_library(autopilot::dep_osmium ALIAS autopilot_dep_osmium)
endif()
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib 2 REQUIRED)

# The depth camera (OpenNI2: the Astra's depth, and .oni recordings).
pkg_check_modules(OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)
if(NOT TARGET autopilot::dep_openni2)
  add_library(autopilot_dep_openni2 INTERFACE)
  target_link_libraries(autopilot_dep_openni2 INTERFACE PkgConfig::OPENNI2)
  add_library(autopilot::dep_openni2 ALIAS autopilot_dep_openni2)
endif()

# systemd notify for the robot service.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# The heavy libraries.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(PCL 1.12 REQUIRED COMPONENTS common filters sample_consensus segmentation)
find_package(ompl REQUIRED)
find_package(mrpt-slam REQUIRED)
find_package(mrpt-maps REQUIRED)
find_package(mrpt-poses REQUIRED)
# Debian's Ceres was built against ATLAS: it exports ATLAS's libf77blas and libatlas in its link
# interface, and its FindSuiteSparse asks FindBLAS, which prefers ATLAS. Linked straight into a
# binary they come before the BLAS that update-alternatives picked (libblas.so.3, OpenBLAS once
# installed), and every sgemm_ in the process, libtorch's convolutions included, runs ATLAS's
# untuned generic kernels. The generic libblas.so and liblapack.so carry the same Fortran symbols.
set(BLA_VENDOR Generic)
find_package(Ceres 2 REQUIRED)
get_target_property(_autopilot_ceres_libs Ceres::ceres INTERFACE_LINK_LIBRARIES)
list(FILTER _autopilot_ceres_libs EXCLUDE REGEX "/lib(f77blas|atlas)\\.so$")
set_target_properties(Ceres::ceres PROPERTIES INTERFACE_LINK_LIBRARIES "${_autopilot_ceres_libs}")
find_package(octomap REQUIRED)
find_package(Torch REQUIRED)

# Interface targets for the libraries that only export variables.
if(NOT TARGET autopilot::dep_opencv)
  add_library(autopilot_dep_opencv INTERFACE)
  target_include_directories(autopilot_dep_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(autopilot_dep_opencv INTERFACE ${OpenCV_LIBS})
  add_library(autopilot::dep_opencv ALIAS autopilot_dep_opencv)

  add_library(autopilot_dep_pcl INTERFACE)
  target_include_directories(autopilot_dep_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
  target_compile_definitions(autopilot_dep_pcl INTERFACE ${PCL_DEFINITIONS})
  target_link_libraries(autopilot_dep_pcl INTERFACE ${PCL_LIBRARIES})
  add_library(autopilot::dep_pcl ALIAS autopilot_dep_pcl)

  add_library(autopilot_dep_ompl INTERFACE)
  target_include_directories(autopilot_dep_ompl SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(autopilot_dep_ompl INTERFACE ${OMPL_LIBRARIES})
  add_library(autopilot::dep_ompl ALIAS autopilot_dep_ompl)

  add_library(autopilot_dep_octomap INTERFACE)
  target_include_directories(autopilot_dep_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(autopilot_dep_octomap INTERFACE ${OCTOMAP_LIBRARIES})
  add_library(autopilot::dep_octomap ALIAS autopilot_dep_octomap)

  add_library(autopilot_dep_torch INTERFACE)
  target_include_directories(autopilot_dep_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(autopilot_dep_torch INTERFACE ${TORCH_LIBRARIES})
  add_library(autopilot::dep_torch ALIAS autopilot_dep_torch)
endif()

# Tests and benchmarks.
if(AUTOPILOT_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(AUTOPILOT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
