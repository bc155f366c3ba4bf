# Byte sources the drivers read (serial port, TCP, UDP) and the pty rig of the simulator/tests.
autopilot_add_module(drivers_serial
  SOURCES
    byte_pacer.cpp
    byte_source.cpp
    fd_io.cpp
    pty.cpp
    serial_port.cpp
    tcp_client_source.cpp
    tty_config.cpp
    udp_source.cpp
  PUBLIC_DEPS autopilot::core)
