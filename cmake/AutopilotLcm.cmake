# autopilot_lcm_types(<target> JAR <jar-name> TYPES <file.lcm...>)
# Runs lcm-gen at build time: C++ headers behind the INTERFACE target <target>, and Java classes
# compiled into <jar-name>.jar so that lcm-spy can decode every channel.
function(autopilot_lcm_types target)
  cmake_parse_arguments(ARG "" "JAR" "TYPES" ${ARGN})
  set(cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
  set(java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)
  set(headers)
  set(java_sources)
  foreach(lcm_file ${ARG_TYPES})
    get_filename_component(type_name ${lcm_file} NAME_WE)
    set(abs ${CMAKE_CURRENT_SOURCE_DIR}/${lcm_file})
    list(APPEND headers ${cpp_dir}/autopilot/${type_name}.hpp)
    list(APPEND java_sources ${java_dir}/autopilot/${type_name}.java)
    add_custom_command(
      OUTPUT ${cpp_dir}/autopilot/${type_name}.hpp ${java_dir}/autopilot/${type_name}.java
      COMMAND ${LCM_GEN} --cpp --cpp-hpath ${cpp_dir} --java --jpath ${java_dir} ${abs}
      DEPENDS ${abs}
      COMMENT "lcm-gen ${lcm_file}"
      VERBATIM)
  endforeach()

  add_custom_target(${target}_gen DEPENDS ${headers})
  add_library(${target} INTERFACE)
  add_dependencies(${target} ${target}_gen)
  target_include_directories(${target} SYSTEM INTERFACE ${cpp_dir})
  target_link_libraries(${target} INTERFACE PkgConfig::LCM)
  # lcm_coretypes.h encodes and decodes float and double arrays through int32_t/int64_t pointers:
  # with strict aliasing, -O2 may keep a float member's old value across a decode (seen here:
  # decoded IMU arrays read back as their zero initialisation). Every user of the types gets
  # -fno-strict-aliasing.
  target_compile_options(${target} INTERFACE -fno-strict-aliasing)

  set(jar ${PROJECT_BINARY_DIR}/${ARG_JAR}.jar)
  set(classes ${CMAKE_CURRENT_BINARY_DIR}/classes)
  add_custom_command(
    OUTPUT ${jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${classes}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${classes}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 11 -target 11 -cp ${LCM_JAR} -d ${classes}
            ${java_sources}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${jar} -C ${classes} .
    DEPENDS ${java_sources}
    COMMENT "Building ${ARG_JAR}.jar for lcm-spy"
    VERBATIM)
  add_custom_target(${target}_jar ALL DEPENDS ${jar})

  # The log checker the system tests use to prove lcm-spy can decode every channel.
  set(checker_dir ${PROJECT_BINARY_DIR}/tools/lcm_decode)
  set(checker_src ${PROJECT_SOURCE_DIR}/tools/lcm_decode/DecodeLog.java)
  add_custom_command(
    OUTPUT ${checker_dir}/DecodeLog.class
    COMMAND ${CMAKE_COMMAND} -E make_directory ${checker_dir}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 11 -target 11 -cp ${LCM_JAR} -d ${checker_dir} ${checker_src}
    DEPENDS ${checker_src}
    COMMENT "Building the LCM log decode check"
    VERBATIM)
  add_custom_target(${target}_decode_check ALL DEPENDS ${checker_dir}/DecodeLog.class)
endfunction()
