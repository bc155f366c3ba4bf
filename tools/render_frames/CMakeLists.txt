# Rendered camera frames with CamVid-style labels, for training and evaluating the road
# segmentation on the simulator's world (models/README.md).
add_executable(render_frames render_frames.cpp)
target_link_libraries(render_frames PRIVATE autopilot::sim_world autopilot::dep_opencv CLI11::CLI11)
autopilot_set_warnings(render_frames)
set_source_files_properties(render_frames.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
