# The real firmware in the loop: libsimavr runs the ATmega2560 ELF with models of the MX-28 and
# the MPU9250/AK8963 (the HIL tests' harness, and `autopilot sim --firmware ELF`).
find_path(SIMAVR_INCLUDE_DIR sim_avr.h PATH_SUFFIXES simavr REQUIRED)
find_library(SIMAVR_LIBRARY simavr REQUIRED)
find_library(LIBELF_LIBRARY elf REQUIRED)

autopilot_add_module(sim_hil
  SOURCES firmware_mega.cpp simavr_harness.cpp dynamixel_model.cpp mpu9250_model.cpp
  PUBLIC_DEPS autopilot::core autopilot::drivers_link autopilot::sim_vehicle)
target_include_directories(autopilot_sim_hil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(autopilot_sim_hil SYSTEM PRIVATE ${SIMAVR_INCLUDE_DIR})
target_link_libraries(autopilot_sim_hil PRIVATE ${SIMAVR_LIBRARY} ${LIBELF_LIBRARY})
