# ENet road segmentation (libtorch): the network, its training parts, the inference core and the
# CamVid evaluation. libtorch and OpenCV stay in the .cpp files and private headers.
autopilot_add_module(perception_enet
  SOURCES
    enet_model.cpp
    enet_training.cpp
    road_segmenter.cpp
    segmentation_eval.cpp
  PUBLIC_DEPS autopilot::core
  PRIVATE_DEPS autopilot::perception autopilot::dep_torch autopilot::dep_opencv)

# The network and training parts (private headers of this folder, libtorch in them) for the
# training tool and the tests; nothing else should link this.
add_library(autopilot_perception_enet_internal INTERFACE)
target_include_directories(autopilot_perception_enet_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(autopilot_perception_enet_internal
  INTERFACE autopilot::perception_enet autopilot::dep_torch autopilot::dep_opencv)
add_library(autopilot::perception_enet_internal ALIAS autopilot_perception_enet_internal)

add_subdirectory(${PROJECT_SOURCE_DIR}/tools/train_enet ${CMAKE_BINARY_DIR}/tools/train_enet)
