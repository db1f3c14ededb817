// The pick sequence behind the per-frame loop.
#include "run_arm.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.hpp"
#include "sqgrasp/fit/superquadric.hpp"

namespace sqgrasp::cli {

PickActuator::PickActuator(const Config& config, runtime::ArmKind kind, bool base_on_plane,
                           Logger* log)
    : config_(config),
      base_on_plane_(base_on_plane),
      log_(log),
      arm_(robot::ArmModel::FromOptions(config.arm)),
      request_(std::make_unique<robot::PickRequest>()) {
  if (config.hal.joints.count != robot::kArmJoints) {
    throw UsageError("configuration: hal.joints.count is " +
                     std::to_string(config.hal.joints.count) + ", the arm has 6 joints");
  }
  if (kind == runtime::ArmKind::kMock) {
    mock_ = std::make_unique<hal::MockHal>(config.hal, false, 64);
    hal_ = mock_.get();
  } else {
    hal::HalConfig hc = config.hal;
    hc.transport = "inproc";
    hc.frame_log.clear();
    bus_ = std::make_unique<hal::ConfiguredBus>();
    if (const Status s = bus_->Open(hc); !s.ok()) {
      throw UsageError(std::string("hal: ") + s.reason());
    }
    canopen_ = std::make_unique<hal::CanopenHal>(hc, bus_->transport());
    hal_ = canopen_.get();
  }
  robot::JointVector home;
  for (int j = 0; j < robot::kArmJoints; ++j) home[j] = config.pick.home_joints[j];
  const Status parked = ParkArm(hal_, config.hal, home, &hal_now_us_, [this](std::int64_t t) {
    if (bus_) bus_->Tick(t);
  });
  if (!parked.ok())
    throw std::runtime_error(std::string("cannot park the arm: ") + parked.reason());
  sequence_ = std::make_unique<robot::PickSequence>(arm_, config.pipeline.gripper, config.motion,
                                                    config.pick, config.hal.sync_period_us * 1e-6);
  // The simulated world of every pick, made once: Begin only refills it.
  if (mock_) {
    world_ = std::make_unique<PickWorld>(mock_.get(), arm_, config_.pipeline.gripper, nullptr,
                                         std::vector<Superquadric>{});
  } else {
    hal::ConfiguredBus* bus = bus_.get();
    world_ = std::make_unique<PickWorld>(
        canopen_.get(), [bus](double width) { bus->SetSimulatedGripperObject(width); }, arm_,
        config_.pipeline.gripper, nullptr, std::vector<Superquadric>{});
  }
  world_->Reserve(config.pipeline.capacities.max_objects);
}

Status PickActuator::Begin(const FrameResult& result, std::int64_t /*now_us*/) {
  if (!idle()) return Status::Error(StatusCode::kInvalidArgument, "the arm is busy");
  robot::ArmModel arm = arm_;
  if (base_on_plane_) {
    if (!result.plane.found) return Status::Error(StatusCode::kNotFound, "no support plane");
    arm.X_WB = BaseOnSupportPlane(result, config_.arm.base_offset);
  }
  MakePickRequest(result, arm.X_WB.inverse(), request_.get());
  if (request_->count == 0) return Status::Error(StatusCode::kNotFound, "no grasp candidates");
  // The simulated gripper (mock or drive simulator) closes on what perception found.
  world_->ResetPerceived(arm, result);
  hal::ArmGripperHal* target = world_.get();
  const Status s = sequence_->Start(*request_, target, this, hal_now_us_);
  if (!s.ok()) return s;
  running_ = true;
  ++started_;
  log_->Log(runtime::LogLevel::kInfo, "pick %d: %d candidates, best on object %d", started_,
            request_->count, request_->candidates[0].object);
  return Status::Ok();
}

void PickActuator::Advance() {
  hal_now_us_ += config_.hal.sync_period_us;
  if (bus_) bus_->Tick(hal_now_us_);
  hal_->Update(hal_now_us_).IgnoreError();
  if (running_ && !sequence_->Step(hal_now_us_)) {
    running_ = false;
    const robot::PickSummary& s = sequence_->summary();
    if (s.final_state == robot::PickState::kPlaced) ++placed_;
    if (s.final_state == robot::PickState::kSafeStopped) {
      ++safe_stops_;
      faulted_ = s.faulted;
    }
    log_->Log(s.final_state == robot::PickState::kSafeStopped ? runtime::LogLevel::kWarning
                                                              : runtime::LogLevel::kInfo,
              "pick %d: %s (%s)%s", started_, robot::ToString(s.final_state), s.reason,
              faulted_ ? "; HAL fault: no further pick until the service is restarted" : "");
  }
}

void PickActuator::Step(std::int64_t now_us) {
  const std::int64_t period = config_.hal.sync_period_us;
  if (last_real_us_ < 0) last_real_us_ = now_us;
  std::int64_t periods = (now_us - last_real_us_) / period;
  if (periods > 1000000 / period) {
    // Behind by more than a second (a stall): keep the HAL's clock continuous anyway.
    last_real_us_ = now_us - (1000000 / period) * period;
    periods = 1000000 / period;
  }
  for (std::int64_t i = 0; i < periods; ++i) Advance();
  last_real_us_ += periods * period;
}

void PickActuator::Stop(const char* why) {
  stopping_ = true;
  if (running_) {
    // A moving arm: the sequence's safe stop (quick stop, the gripper left as it is).
    sequence_->Stop(why);
  } else if (hal_->state() == hal::HalState::kActive && !hal_->transition_pending()) {
    // An arm standing at home: powered down normally (the drives close their brakes at
    // standstill before they disable the power stage).
    hal_->Deactivate(hal_now_us_).IgnoreError();
  }
}

bool PickActuator::settled() const {
  if (running_ || hal_->transition_pending()) return false;
  if (!stopping_) return true;
  // After Stop: nothing powered any more, and every joint at standstill.
  const hal::HalState s = hal_->state();
  if (s == hal::HalState::kActive || s == hal::HalState::kActivating ||
      s == hal::HalState::kDeactivating) {
    return false;
  }
  hal::JointStates js;
  hal_->ReadJointStates(&js);
  for (int j = 0; j < js.count; ++j) {
    if (js.enabled[j] || std::abs(js.velocity[j]) > 1e-6) return false;
  }
  return true;
}

void PickActuator::OnState(const robot::PickEvent& e) {
  if (e.state == robot::PickState::kClose && world_ && e.candidate >= 0) {
    world_->SetTipOffset(request_->candidates[e.candidate].grasp_B.tip_offset);
  }
  log_->Log(runtime::LogLevel::kDebug, "pick %d: %s %s", started_, robot::ToString(e.state),
            e.detail);
}

}  // namespace sqgrasp::cli
