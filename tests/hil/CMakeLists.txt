# Hardware-in-the-loop: the firmware ELF in libsimavr with device models (src/sim/hil, see
# README.md).
find_program(AVR_GCC avr-gcc)

# The models are plain C++.
autopilot_add_test(hil_models_test
  SOURCES models_test.cpp
  LABELS unit
  DEPS autopilot::sim_hil)

# The probe firmware that brings the harness up without the real firmware.
set(HIL_PROBE_ELF "")
if(AVR_GCC)
  set(HIL_PROBE_ELF ${CMAKE_CURRENT_BINARY_DIR}/hil_probe.elf)
  add_custom_command(OUTPUT ${HIL_PROBE_ELF}
    COMMAND ${AVR_GCC} -mmcu=atmega2560 -Os -std=gnu99 -Wall -Wextra -Werror
            -DF_CPU=16000000UL -o ${HIL_PROBE_ELF}
            ${CMAKE_CURRENT_SOURCE_DIR}/test_firmware/hil_probe.c
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_firmware/hil_probe.c
    COMMENT "avr-gcc: HIL probe firmware"
    VERBATIM)
  add_custom_target(hil_probe_firmware DEPENDS ${HIL_PROBE_ELF})
endif()

autopilot_add_test(hil_harness_test
  SOURCES harness_test.cpp
  LABELS hil
  DEPS autopilot::sim_hil)
target_compile_definitions(hil_harness_test PRIVATE AUTOPILOT_HIL_PROBE_ELF="${HIL_PROBE_ELF}")
if(AVR_GCC)
  add_dependencies(hil_harness_test hil_probe_firmware)
endif()

# The real firmware in the loop; skips when the ELF is absent.
if(NOT AUTOPILOT_FIRMWARE_ELF)
  set(AUTOPILOT_FIRMWARE_ELF "")
endif()
autopilot_add_test(hil_firmware_test
  SOURCES firmware_hil_test.cpp
  LABELS hil
  DEPS autopilot::sim_hil autopilot::drivers_link)
target_compile_definitions(hil_firmware_test PRIVATE
  AUTOPILOT_FIRMWARE_ELF_PATH="${AUTOPILOT_FIRMWARE_ELF}")
if(TARGET autopilot_firmware)
  add_dependencies(hil_firmware_test autopilot_firmware)
endif()
