# autopilot_add_fuzzer(<name> SOURCES <files...> CORPUS <dir> [SECONDS <n>] [FLAGS <flags...>])
# (FLAGS: extra compiler and linker arguments, e.g. a Debian library's -I and -l)
# (SOURCES relative to the current folder or absolute, e.g. ${PROJECT_SOURCE_DIR}/src/core/status.cpp)
# A libFuzzer target built with clang (-fsanitize=fuzzer,address,undefined) from the parser's own
# sources, and a ctest `fuzz_<name>` (label fuzz) that runs it for SECONDS (default 15) from the
# committed seed corpus: a short campaign in every test run. Long campaigns: run the binary by
# hand (build/<preset>/fuzz/<name> -max_total_time=3600 CORPUS_COPY). The parsers fuzzed this way
# depend only on the standard library and header-only parts of core.
find_program(AUTOPILOT_CLANGXX clang++)

function(autopilot_add_fuzzer name)
  cmake_parse_arguments(ARG "" "CORPUS;SECONDS" "SOURCES;FLAGS" ${ARGN})
  if(NOT AUTOPILOT_CLANGXX)
    message(WARNING "clang++ not found: fuzzer ${name} is not built (tools/install_deps.sh installs it)")
    return()
  endif()
  if(NOT ARG_SECONDS)
    set(ARG_SECONDS 15)
  endif()
  set(out ${PROJECT_BINARY_DIR}/fuzz/${name})
  set(abs_sources)
  foreach(src ${ARG_SOURCES})
    if(IS_ABSOLUTE ${src})
      list(APPEND abs_sources ${src})
    else()
      list(APPEND abs_sources ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    endif()
  endforeach()
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/fuzz
    COMMAND ${AUTOPILOT_CLANGXX} -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined
            -fno-sanitize-recover=undefined -I${PROJECT_SOURCE_DIR}/include -I${PROJECT_SOURCE_DIR}
            ${abs_sources} ${ARG_FLAGS} -o ${out}
    DEPENDS ${abs_sources}
    COMMENT "libFuzzer target ${name}"
    VERBATIM)
  add_custom_target(fuzz_${name}_build ALL DEPENDS ${out})
  # The run works on a copy: the committed corpus only changes by hand.
  set(work ${PROJECT_BINARY_DIR}/fuzz/${name}_corpus)
  add_test(NAME fuzz_${name}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
            bash -c "rm -rf '${work}' && cp -r '${CMAKE_CURRENT_SOURCE_DIR}/${ARG_CORPUS}' '${work}' && '${out}' -max_total_time=${ARG_SECONDS} -rss_limit_mb=2048 -print_final_stats=1 '${work}'")
  set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()
