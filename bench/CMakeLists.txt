# Benchmarks print figures; they are not timed tests. ctest runs them only with -L bench.
add_executable(wakeup_bench wakeup_bench.cpp)
target_link_libraries(wakeup_bench PRIVATE autopilot::core)
autopilot_set_warnings(wakeup_bench)
add_test(NAME wakeup_bench COMMAND wakeup_bench 10)
set_tests_properties(wakeup_bench PROPERTIES LABELS bench)
