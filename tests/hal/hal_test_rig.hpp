// A master and the drive simulator on one in-process bus, stepped on a simulated clock,
// plus a sniffer endpoint that records every frame with its time. Shared by the hal_*
// tests that run the CANopen master against the simulator.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "canopen/canopen_hal.hpp"
#include "inproc/inproc_bus.hpp"
#include "sim/drive_sim.hpp"
#include "sqgrasp/hal/hal_config.hpp"

namespace sqgrasp::hal::testing {

struct TimedFrame {
  std::int64_t time_us;
  CanFrame frame;
};

inline HalConfig DefaultTestConfig() {
  HalConfig c;
  c.transport = "inproc";
  return c;
}

class Rig {
 public:
  explicit Rig(const HalConfig& config = DefaultTestConfig(), double object_width_m = 0.0)
      : config_(config),
        bus_(4, 8192),
        master_ep_(bus_.Attach()),
        sim_ep_(bus_.Attach()),
        sniffer_(bus_.Attach()),
        sim_(sim_ep_),
        hal_(config, master_ep_) {
    sim_.AddNodesFromConfig(config, object_width_m);
  }

  // One tick: the simulator, then the master, then the sniffer drains what both sent.
  void Step(std::int64_t dt_us = 1000, bool run_master = true) {
    now_ += dt_us;
    sim_.Update(now_);
    if (run_master) (void)hal_.Update(now_);
    CanFrame f;
    while (sniffer_->Receive(&f) == CanResult::kOk) {
      if (record_) frames_.push_back({now_, f});
    }
  }

  // Steps until `done` holds or `limit_us` of simulated time passed; true if it held.
  bool RunUntil(const std::function<bool()>& done, std::int64_t limit_us,
                std::int64_t dt_us = 1000) {
    const std::int64_t end = now_ + limit_us;
    while (now_ < end) {
      if (done()) return true;
      Step(dt_us);
    }
    return done();
  }

  bool ConfigureAndActivate() {
    if (!hal_.Configure(now_).ok()) return false;
    if (!RunUntil([&] { return hal_.state() != HalState::kConfiguring; }, 5'000'000)) return false;
    if (hal_.state() != HalState::kInactive) return false;
    if (!hal_.Activate(now_).ok()) return false;
    RunUntil([&] { return hal_.state() != HalState::kActivating; }, 3'000'000);
    return hal_.state() == HalState::kActive;
  }

  std::string FirstFault() const {
    Fault f[ArmGripperHal::kMaxFaults];
    const int n = hal_.ReadFaults(f, ArmGripperHal::kMaxFaults);
    return n > 0 ? std::string(f[0].text) : std::string();
  }

  HalConfig config_;
  InprocBus bus_;
  InprocBus::Endpoint* master_ep_;
  InprocBus::Endpoint* sim_ep_;
  InprocBus::Endpoint* sniffer_;
  DriveSim sim_;
  CanopenHal hal_;
  std::int64_t now_{0};
  bool record_{true};
  std::vector<TimedFrame> frames_;
};

}  // namespace sqgrasp::hal::testing
