// The CAN bus a HalConfig names, opened and owned, for the programs that talk to the arm
// (`sqgrasp hal selftest`, the per-frame loop, `sqgrasp pick`):
//
//   hal.transport  socketcan  the interface hal.interface, every standard frame
//                  udp        127.0.0.1:hal.udp_port, sending to hal.udp_peer_port (or to
//                             the peers it learns when that is 0)
//                  inproc     an in-process bus with the drive simulator of the configured
//                             joints and gripper on its other end, stepped by Tick
//
// with a candump log of every frame (hal.frame_log) around it when that is set. Opening
// allocates and belongs to start-up; transport() and Tick() allocate nothing. Only this
// library links every backend; the CANopen master needs the CanTransport alone.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/hal/can.hpp"
#include "sqgrasp/hal/hal_config.hpp"

namespace sqgrasp::hal {

class DriveSim;
class FrameLogTransport;
class InprocBus;
class SocketCanTransport;
class UdpCanTransport;

class ConfiguredBus {
 public:
  ConfiguredBus();
  ~ConfiguredBus();
  ConfiguredBus(const ConfiguredBus&) = delete;
  ConfiguredBus& operator=(const ConfiguredBus&) = delete;

  // OpenTransport, then OpenFrameLog.
  Status Open(const HalConfig& config);
  // Opens hal.transport (anything but socketcan and udp is the in-process bus); the
  // error carries the backend's reason ("socketcan can0: the kernel has no CAN support
  // ..."). Call once.
  Status OpenTransport(const HalConfig& config);
  // Puts the frame log of hal.frame_log (created or truncated here) around the open
  // transport; nothing when hal.frame_log is empty. Separate from OpenTransport so that
  // a caller can start the other end of a udp bus in between.
  Status OpenFrameLog(const HalConfig& config);

  // What the master sends and receives on: the log when there is one; nullptr before Open.
  CanTransport* transport() const { return transport_; }
  // "socketcan can0", "udp 127.0.0.1:40123", "inproc bus with the simulator in this
  // process", each followed by ", frame log PATH" when logging.
  const std::string& description() const { return description_; }
  // The local port of the udp bus (to tell the other end); 0 for the other transports.
  int udp_local_port() const;
  // Steps the in-process simulator to `now_us` (inproc only; nothing otherwise).
  void Tick(std::int64_t now_us);
  // The in-process simulator's gripper: an object `width_m` metres wide is between the
  // fingers from now on (0 = nothing: they close fully). False when there is no
  // in-process simulator or it has no gripper.
  bool SetSimulatedGripperObject(double width_m);

 private:
  std::unique_ptr<SocketCanTransport> socketcan_;
  std::unique_ptr<UdpCanTransport> udp_;
  std::unique_ptr<InprocBus> inproc_;
  std::unique_ptr<DriveSim> sim_;
  std::unique_ptr<FrameLogTransport> log_;
  CanTransport* transport_{nullptr};
  std::string description_;
  int gripper_node_{0};
  double gripper_counts_per_m_{0.0};
};

}  // namespace sqgrasp::hal
