// The simulated world of `sqgrasp pick` and of the PickSequence/Hil tests: the mock HAL's
// (or the drive simulator's) gripper reports what the grasp did on the true shapes. When the
// sequence closes the gripper, the forward kinematics of the drives' actual joints places the
// gripper, the ground-truth evaluator (sim/grasp_eval.hpp) closes it on the scene, and the
// mock's fingers stop at the object's width when it is held or close fully when it is
// missed, so that a miss in simulation drives the retry path for real. Without ground truth
// (a real cloud) the fingers close on the perceived objects' superquadrics instead: along
// the closing line through the TCP, the chord of the first superquadric that contains it.
#pragma once

#include <functional>
#include <vector>

#include "mock/mock_hal.hpp"
#include "sqgrasp/hal/trajectory.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/robot/arm_model.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/sim/grasp_eval.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::cli {

// X_FB for a base standing on the support plane (z_B = the plane's up normal) `offset`
// metres beyond the objects' centre, seen from the camera: x_B points from the objects'
// centre away from the camera (the arm reaches towards the camera along -x_B, as a UR's
// front at q1 = 0), so that home behind the base is out of the camera's view.
RigidTransform BaseOnSupportPlane(const FrameResult& result, double offset);

// The frame's grasps in rank order (by score, best first, over every object; equal scores
// in object and grasp order), at most robot::kMaxPickCandidates of them, in B, with the
// objects' superquadrics and the support plane as obstacles. X_BF: the output frame F in
// the base frame. The first form fills *out in place and allocates nothing (the loop's
// arm); the second returns a new request.
void MakePickRequest(const FrameResult& result, const RigidTransform& X_BF,
                     robot::PickRequest* out);
robot::PickRequest MakePickRequest(const FrameResult& result, const RigidTransform& X_BF);

// Brings a freshly made HAL (the mock starts at the middle of its joint ranges) up and
// moves it to `joints` on a minimum-jerk move within its limits, leaving it active: the arm
// parked before the camera takes the frame. Advances *now_us by whole SYNC periods;
// `tick` (may be empty) steps the bus before each Update. `abort` (may be empty), asked
// every period, ends the park at once with a kFault status naming `abort`'s text, leaving
// the HAL as it is (the caller brings it to the safe state).
Status ParkArm(hal::ArmGripperHal* hal, const hal::HalConfig& config,
               const robot::JointVector& joints, std::int64_t* now_us,
               const std::function<void(std::int64_t)>& tick = nullptr,
               const std::function<const char*()>& abort = nullptr);

class PickWorld final : public hal::ForwardingHal {
 public:
  // `truth` (in W, may be null) and `perceived_W` (the frame's superquadrics in W): what the
  // gripper closes on. X_WB: the robot base in W.
  PickWorld(hal::MockHal* mock, const robot::ArmModel& arm, const GripperOptions& gripper,
            const Scene* truth, std::vector<Superquadric> perceived_W);
  // Any HAL whose gripper can be told the width it will stop at (0: closes fully), such as
  // the drive simulator's (DriveSim::SetGripperObject).
  PickWorld(hal::ArmGripperHal* inner, std::function<void(double width_m)> set_object_width,
            const robot::ArmModel& arm, const GripperOptions& gripper, const Scene* truth,
            std::vector<Superquadric> perceived_W);

  // A new pick in the same world object (the loop's arm, one PickWorld for the whole run):
  // the base X_WB of `arm` and the gripper closing on the frame's fitted superquadrics (in
  // F = W of the pick), no ground truth. Allocates nothing while the frame has at most as
  // many fitted objects as the capacity given by Reserve.
  void Reserve(int max_objects) { perceived_W_.reserve(static_cast<std::size_t>(max_objects)); }
  void ResetPerceived(const robot::ArmModel& arm, const FrameResult& result);

  // The fingertip offset of the grasp being executed (grasp.hpp Grasp::tip_offset).
  void SetTipOffset(double tip_offset) { tip_offset_ = tip_offset; }

  Status CommandGripper(const hal::GripperCommand& command) override;

  // The last closing: where FK put the gripper (in B, from the commanded joints) and what
  // the evaluator (or the perceived shapes) said.
  int closings() const { return closings_; }
  const RigidTransform& X_BG_at_closing() const { return X_BG_closing_; }
  bool held() const { return held_; }
  const eval::EvalResult& evaluation() const { return evaluation_; }
  bool used_truth() const { return truth_ != nullptr; }

 private:
  std::function<void(double)> set_object_width_;
  robot::ArmModel arm_;
  GripperOptions gripper_;
  const Scene* truth_;
  std::vector<Superquadric> perceived_W_;
  double tip_offset_{0.0};
  double open_width_{0.085};
  int closings_{0};
  RigidTransform X_BG_closing_{RigidTransform::Identity()};
  bool held_{false};
  eval::EvalResult evaluation_;
};

}  // namespace sqgrasp::cli
