# NMEA 0183: the GNSS parser core (framing, sentences, fix epochs), the NEO-M8N encoder the
# simulator speaks, and `decode nmea`. Standard library only, so the fuzzer builds it directly.
autopilot_add_module(drivers_nmea
  SOURCES
    nmea_sentences.cpp
    nmea_parser.cpp
    nmea_encoder.cpp
    nmea_decode.cpp
  PUBLIC_DEPS autopilot::core)
