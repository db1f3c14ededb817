# sqgrasp_hal: the hardware abstraction layer (arm and gripper over CANopen).
# Depends on nothing of the core: it shares only sqgrasp_base (Status) with it.

# The interfaces (include/sqgrasp/hal) with the CANopen master, the frame log and the
# trajectory helper; each backend is a sibling library that depends on the interface only.
add_library(sqgrasp_hal STATIC
  frame_log.cpp
  trajectory.cpp
  canopen/canopen.cpp
  canopen/cia402.cpp
  canopen/canopen_hal.cpp
)
target_include_directories(sqgrasp_hal PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sqgrasp_hal PUBLIC sqgrasp_base)

# The only library that includes <linux/can.h>.
add_library(sqgrasp_hal_socketcan STATIC socketcan/socketcan.cpp)
target_link_libraries(sqgrasp_hal_socketcan PUBLIC sqgrasp_hal)

# CAN frames over loopback UDP between processes.
add_library(sqgrasp_hal_udp STATIC udp/udp_can.cpp)
target_link_libraries(sqgrasp_hal_udp PUBLIC sqgrasp_hal)

# In-process bus with fault injection, for tests.
add_library(sqgrasp_hal_inproc STATIC inproc/inproc_bus.cpp)
target_link_libraries(sqgrasp_hal_inproc PUBLIC sqgrasp_hal)

# Mock arm + gripper for tests of the layers above.
add_library(sqgrasp_hal_mock STATIC mock/mock_hal.cpp)
target_link_libraries(sqgrasp_hal_mock PUBLIC sqgrasp_hal)

# The CiA 402 drive simulator (tools/drive_sim runs it over UDP; tests run it in-process).
add_library(sqgrasp_hal_sim STATIC sim/drive_sim.cpp)
target_link_libraries(sqgrasp_hal_sim PUBLIC sqgrasp_hal)

# Opens the bus a HalConfig names (socketcan, udp, or inproc with the simulator, and the
# frame log): for the programs; the one library that links every backend.
add_library(sqgrasp_hal_transports STATIC transport_factory.cpp)
target_link_libraries(sqgrasp_hal_transports PUBLIC sqgrasp_hal
  PRIVATE sqgrasp_hal_socketcan sqgrasp_hal_udp sqgrasp_hal_inproc sqgrasp_hal_sim)
