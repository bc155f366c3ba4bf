# The Mega firmware: its host-built core (a normal module, unit-tested in tests/firmware) and the
# AVR ELF, built with avr-gcc by a custom command when the toolchain is installed.
set(AUTOPILOT_FIRMWARE_CORE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/core/dynamixel.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/firmware_core.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/link_receiver.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/motor.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/safety.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/sensors.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/steering.cpp)

autopilot_add_module(firmware_core SOURCES ${AUTOPILOT_FIRMWARE_CORE_SOURCES})
# "firmware/core/x.h" and "firmware/link_protocol.h" resolve from the repository root.
target_include_directories(autopilot_firmware_core PUBLIC ${PROJECT_SOURCE_DIR})

find_program(AUTOPILOT_AVR_GCC avr-gcc)
find_program(AUTOPILOT_AVR_OBJCOPY avr-objcopy)
find_program(AUTOPILOT_AVR_SIZE avr-size)
if(NOT AUTOPILOT_AVR_GCC OR NOT AUTOPILOT_AVR_OBJCOPY OR NOT AUTOPILOT_AVR_SIZE)
  message(WARNING "avr-gcc/avr-objcopy/avr-size not found: the Mega firmware is not built "
                  "(apt-get install gcc-avr avr-libc binutils-avr)")
  return()
endif()

set(fw_dir ${PROJECT_BINARY_DIR}/firmware)
set(fw_elf ${fw_dir}/autopilot_mega.elf)
set(fw_hex ${fw_dir}/autopilot_mega.hex)
set(fw_sources
  ${CMAKE_CURRENT_SOURCE_DIR}/src/clock_io.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/twi.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/uarts.cpp
  ${AUTOPILOT_FIRMWARE_CORE_SOURCES})
set(fw_headers
  ${CMAKE_CURRENT_SOURCE_DIR}/board.h
  ${CMAKE_CURRENT_SOURCE_DIR}/link_protocol.h
  ${CMAKE_CURRENT_SOURCE_DIR}/src/hal.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/dynamixel.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/firmware_core.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/link_receiver.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/motor.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/safety.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/sensors.h
  ${CMAKE_CURRENT_SOURCE_DIR}/core/steering.h)
# Only the repository root as include path: avr-libc's own headers, never the host's. No
# AVR_MCU/.mmcu section (simavr 1.6 loads .data wrongly with it, see DEPENDENCIES.md).
set(fw_flags -mmcu=atmega2560 -Os -std=gnu++14 -fno-exceptions -fno-rtti -fno-threadsafe-statics
  -ffunction-sections -fdata-sections -DF_CPU=16000000UL -Wall -Wextra -I${PROJECT_SOURCE_DIR})
if(AUTOPILOT_WERROR)
  list(APPEND fw_flags -Werror)
endif()
add_custom_command(
  OUTPUT ${fw_elf} ${fw_hex}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${fw_dir}
  COMMAND ${AUTOPILOT_AVR_GCC} ${fw_flags} ${fw_sources} -Wl,--gc-sections -lm -o ${fw_elf}
  COMMAND ${AUTOPILOT_AVR_OBJCOPY} -O ihex -R .eeprom ${fw_elf} ${fw_hex}
  COMMAND ${AUTOPILOT_AVR_SIZE} -C --mcu=atmega2560 ${fw_elf}
  DEPENDS ${fw_sources} ${fw_headers}
  COMMENT "avr-gcc: Mega firmware ${fw_elf}"
  VERBATIM)
add_custom_target(autopilot_firmware ALL DEPENDS ${fw_elf} ${fw_hex})
# The package ships the HEX (flashed with avrdude; firmware/README.md).
install(FILES ${fw_hex} DESTINATION share/autopilot/firmware)
set(AUTOPILOT_FIRMWARE_ELF ${fw_elf} CACHE INTERNAL "The Mega firmware ELF (for the HIL tests)")
set_property(GLOBAL PROPERTY AUTOPILOT_FIRMWARE_ELF ${fw_elf})
