# Benchmarks print figures; they are not timed tests. ctest runs them only with -L bench.
add_executable(wakeup_bench wakeup_bench.cpp)
target_link_libraries(wakeup_bench PRIVATE autopilot::core)
autopilot_set_warnings(wakeup_bench)
add_test(NAME wakeup_bench COMMAND wakeup_bench 10)
set_tests_properties(wakeup_bench PROPERTIES LABELS bench)

add_executable(parse_bench parse_bench.cpp)
target_link_libraries(parse_bench PRIVATE autopilot::drivers_nmea autopilot::drivers_ydlidar autopilot::drivers_link)
target_compile_definitions(parse_bench PRIVATE AUTOPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
autopilot_set_warnings(parse_bench)
add_test(NAME parse_bench COMMAND parse_bench 5)
set_tests_properties(parse_bench PROPERTIES LABELS bench)

add_executable(estimation_bench estimation_bench.cpp)
target_link_libraries(estimation_bench PRIVATE autopilot::estimation autopilot::estimation_landmarks)
autopilot_set_warnings(estimation_bench)
add_test(NAME estimation_bench COMMAND estimation_bench 50)
set_tests_properties(estimation_bench PROPERTIES LABELS bench)
