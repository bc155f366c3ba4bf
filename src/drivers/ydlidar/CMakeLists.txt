# YDLIDAR X4: protocol codecs, packet parser, scan assembler and the simulator's emitter. Pure
# standard C++ (plus core's status), so the libFuzzer target builds from these same sources.
autopilot_add_module(drivers_ydlidar
  SOURCES x4_protocol.cpp x4_parser.cpp x4_scan_assembler.cpp x4_emitter.cpp x4_decode.cpp
  PUBLIC_DEPS autopilot::core)
