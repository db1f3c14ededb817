// The CAN bus `sqgrasp hal selftest` and `sqgrasp pick` drive the arm on: the transport of
// the `hal` configuration (hal/transport_factory.hpp) and, when hal.start_simulator says so,
// the drive simulator at its other end: in this process (hal.transport inproc) or as the
// sqgrasp-drive-sim process on the loopback UDP bus (hal.transport udp), started here with
// a control pipe and stopped when this object goes.
//
// The simulator's gripper is told what is between its fingers (SetSimulatedGripperObject),
// so that a simulated closing stops at an object's width or closes fully on nothing; on a
// real bus there is nothing to tell and the call says so.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "sqgrasp/hal/can.hpp"
#include "sqgrasp/hal/hal_config.hpp"
#include "sqgrasp/hal/transport_factory.hpp"

namespace sqgrasp::cli {

class ArmBus {
 public:
  ArmBus() = default;
  ~ArmBus() { StopSimulator(); }
  ArmBus(const ArmBus&) = delete;
  ArmBus& operator=(const ArmBus&) = delete;

  // Opens the transport, starts the simulator process (udp with start_simulator; given
  // `config_path` and the fault specs of sqgrasp-drive-sim --fault), then the frame log,
  // so that a simulator that cannot start leaves no log behind. False with `why`; `detail`
  // describes the bus.
  bool Open(const hal::HalConfig& config, const std::string& config_path,
            const std::vector<std::string>& sim_faults, std::string* detail, std::string* why);

  hal::CanTransport* transport() const { return bus_.transport(); }
  pid_t simulator_pid() const { return pid_; }
  const std::string& simulator_path() const { return sim_path_; }
  // True when a simulator (in process or started here) is at the other end.
  bool simulated() const { return inproc_ || pid_ > 0; }

  // Steps the in-process simulator (nothing for the other transports).
  void Tick(std::int64_t now_us) { bus_.Tick(now_us); }

  // The simulated gripper closes on an object `width_m` wide from now on (0 = nothing):
  // the in-process simulator directly, the process through its control pipe, before any
  // CAN frame sent after this call. False when no simulator is there to tell.
  bool SetSimulatedGripperObject(double width_m);
  // Sends `fault SPEC` down the control pipe (sqgrasp-drive-sim's fault specs); false
  // when there is no simulator process.
  bool InjectSimulatorFault(const std::string& spec);

  // Empty while the simulator process (if any) runs; else why it is gone.
  std::string SimulatorGone();
  // SIGTERM, then SIGKILL after 2 s; waits for it. Nothing when none runs.
  void StopSimulator();

 private:
  bool Spawn(const hal::HalConfig& c, const std::string& config_path,
             const std::vector<std::string>& faults, std::string* why);
  bool WriteControl(const std::string& line);

  hal::ConfiguredBus bus_;
  bool inproc_{false};
  pid_t pid_{-1};
  int control_fd_{-1};
  std::string sim_path_;
};

}  // namespace sqgrasp::cli
