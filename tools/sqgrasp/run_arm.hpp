// The arm of `sqgrasp run` (loop.arm mock | sim): a runtime::Actuator that hands the best
// grasps of a frame to the pick sequence (robot/pick.hpp) as `sqgrasp pick` does, over the
// mock HAL (its gripper closing on the frame's perceived superquadrics, pick_world.hpp) or
// the CANopen master against the drive simulator on an in-process bus.
//
// The HAL runs on its own clock of whole SYNC periods, advanced by Step to follow the
// steady clock (at most one second of periods per call). Start-up parks the arm at home.
// Everything a pick needs (the request, the simulated world, the sequence's motion
// buffers) is made at start: neither Begin nor Step allocates.
//
// Stop: a running pick is ended by the sequence's safe stop (quick stop by controlword, the
// gripper left as it is, so a held object stays held; the drives close their holding
// brakes at standstill and then disable); an arm standing idle is powered down normally.
// settled() then holds once no transition is pending, no drive is enabled and every joint
// stands still.
//
// A pick that ends in a safe stop without a HAL fault (no reachable path, a state timeout)
// leaves the drives disabled; the next pick's start-up enables them again. A HAL fault
// (a drive fault, a lost node, the bus) leaves the arm stopped for good: no further pick
// until the service is restarted (perception goes on).
#pragma once

#include <cstdint>
#include <memory>

#include "canopen/canopen_hal.hpp"
#include "pick_world.hpp"
#include "service.hpp"
#include "sqgrasp/hal/transport_factory.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/runtime/loop.hpp"

namespace sqgrasp::cli {

class PickActuator final : public runtime::Actuator, private robot::PickObserver {
 public:
  // Opens the HAL of `kind` (kMock or kSim) and parks the arm at pick.home_joints; a
  // UsageError for an unusable configuration, a std::runtime_error when the arm cannot be
  // brought up. `base_on_plane`: stand the base on each frame's support plane.
  PickActuator(const Config& config, runtime::ArmKind kind, bool base_on_plane, Logger* log);

  bool idle() const override { return !running_ && !stopping_ && !faulted_; }
  bool moving() const override { return running_ || (stopping_ && !settled()); }
  Status Begin(const FrameResult& result, std::int64_t now_us) override;
  void Step(std::int64_t now_us) override;
  void Stop(const char* why) override;
  bool settled() const override;
  int picks_started() const override { return started_; }
  int picks_placed() const override { return placed_; }
  int safe_stops() const { return safe_stops_; }
  bool faulted() const { return faulted_; }

  // The mock HAL (loop.arm: mock; else null), for tests that read its command log.
  const hal::MockHal* mock() const { return mock_.get(); }
  hal::HalState hal_state() const { return hal_->state(); }
  // The sequence's state (kIdle before the first pick).
  robot::PickState pick_state() const { return sequence_->state(); }

 private:
  void OnState(const robot::PickEvent& event) override;
  void Advance();  // one SYNC period of the HAL (and the in-process bus)

  Config config_;
  bool base_on_plane_;
  Logger* log_;
  robot::ArmModel arm_;
  std::unique_ptr<hal::MockHal> mock_;
  std::unique_ptr<PickWorld> world_;
  std::unique_ptr<hal::ConfiguredBus> bus_;
  std::unique_ptr<hal::CanopenHal> canopen_;
  hal::ArmGripperHal* hal_{nullptr};
  std::unique_ptr<robot::PickSequence> sequence_;
  std::unique_ptr<robot::PickRequest> request_;
  std::int64_t hal_now_us_{0};
  std::int64_t last_real_us_{-1};
  bool running_{false};
  bool stopping_{false};
  bool faulted_{false};
  int started_{0};
  int placed_{0};
  int safe_stops_{0};
};

}  // namespace sqgrasp::cli
