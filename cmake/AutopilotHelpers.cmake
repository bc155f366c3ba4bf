# The two helpers every CMakeLists.txt in the tree uses: one adds a module, one adds a test.

# Project-wide warnings, applied to every target the helpers create.
function(autopilot_set_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
    -Woverloaded-virtual -Wconversion -Wsign-conversion -Wnull-dereference -Wformat=2
    -Wimplicit-fallthrough)
  if(AUTOPILOT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# autopilot_add_module(<name>
#   SOURCES <files...>            explicit list, no globbing
#   [PUBLIC_DEPS <targets...>]    dependencies visible through the public headers
#   [PRIVATE_DEPS <targets...>])  heavy libraries stay here, out of include/
# Creates the static library autopilot_<name> with the alias autopilot::<name>; its public
# headers live in include/autopilot/<name>/.
function(autopilot_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "autopilot_add_module(${name}): SOURCES is empty")
  endif()
  set(target autopilot_${name})
  add_library(${target} STATIC ${ARG_SOURCES})
  add_library(autopilot::${name} ALIAS ${target})
  target_include_directories(${target}
    PUBLIC ${PROJECT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  autopilot_set_warnings(${target})
endfunction()

# autopilot_add_test(<name>
#   SOURCES <files...>
#   LABELS <unit|replay|system|hil>   one label: gtest_discover_tests flattens a list
#   [DEPS <targets...>]
#   [TIMEOUT <seconds>]
#   [RUN_SERIAL])  the cases run alone: byte timing on ptys that parallel tests starve
# Builds a GoogleTest executable and registers its cases with ctest under the given labels.
function(autopilot_add_test name)
  cmake_parse_arguments(ARG "RUN_SERIAL" "TIMEOUT" "SOURCES;LABELS;DEPS" ${ARGN})
  list(LENGTH ARG_LABELS n_labels)
  if(NOT n_labels EQUAL 1)
    message(FATAL_ERROR "autopilot_add_test(${name}): give exactly one label")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${name} PRIVATE
    AUTOPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AUTOPILOT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  autopilot_set_warnings(${name})
  set(serial FALSE)
  if(ARG_RUN_SERIAL)
    set(serial TRUE)
  endif()
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${serial}
    DISCOVERY_TIMEOUT 60)
endfunction()
