# ENet training on CamVid (road / not road); see models/README.md for how the shipped weights
# were trained and how to resume.
add_executable(train_enet train_enet.cpp)
target_link_libraries(train_enet PRIVATE autopilot::perception_enet_internal CLI11::CLI11)
autopilot_set_warnings(train_enet)
# CLI11 trips GCC 12 -Wnull-dereference inside its inlined string splitting (see src/app).
set_source_files_properties(train_enet.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
