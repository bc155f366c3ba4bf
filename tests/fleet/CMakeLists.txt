# jsoncpp reads the state the node publishes; PCL's VTK may have found it already.
if(NOT TARGET JsonCpp::JsonCpp)
  find_package(jsoncpp CONFIG REQUIRED)
endif()

# VDA 5050 messages (validated against the specification's schemas) and the order rules.
autopilot_add_test(fleet_test
  SOURCES vda5050_test.cpp order_executor_test.cpp
  LABELS unit
  DEPS autopilot::fleet)

# Mosquitto with TLS, simulated robots and tools/fleet_dispatcher.py (fleet_test.sh): refused
# orders and credentials, a broker outage mid-delivery, three robots and ten deliveries. Real time,
# several processes: each runs alone.
foreach(part refusals outage deliveries timing)
  add_test(NAME fleet_${part}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fleet_test.sh $<TARGET_FILE:autopilot> ${PROJECT_SOURCE_DIR}
            ${part})
  set_tests_properties(fleet_${part} PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 600
                       RUN_SERIAL TRUE)
endforeach()

# The fleet row through its channels and an in-process transport.
autopilot_add_test(fleet_node_test
  SOURCES fleet_node_test.cpp
  LABELS unit
  DEPS autopilot::fleet_node JsonCpp::JsonCpp)
