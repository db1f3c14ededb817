// The pick-and-place sequence over the HAL interface (hal/hal.hpp): an explicit state
// machine, stepped once per SYNC period, with a timeout per state. Config section `pick`.
//
//   perceive -> choose -> to_pregrasp -> approach -> close -> check -> lift -> to_place
//     -> open -> home -> placed
// choose takes the frame's grasps in rank order, the first whose pregrasp and grasp have
// an IK solution within limits and whose whole path (joint move, approach line, lift line,
// joint move to the place pose) is inside the safety box, within every joint limit and
// collision-free; the gripper's reported opening after closing decides held or missed
// (nearly closed = missed, wider than the object = not held). A miss opens, retreats along
// the approach line to the pregrasp and tries the next candidate, up to max_attempts.
// On a HAL fault, a state timeout or Stop(): quick stop with the gripper left as it is
// (a held object stays held), which powers the drives down onto their holding brakes, then
// the sequence ends in kSafeStopped with the reason. Every state change is reported to the
// observer. Nothing allocates after construction.
#pragma once

#include <array>
#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/hal/hal.hpp"
#include "sqgrasp/robot/motion.hpp"

namespace sqgrasp::robot {

inline constexpr int kMaxPickCandidates = 64;

enum class PickState {
  kIdle,
  kStartup,  // configuring and powering the HAL
  kPerceive,
  kChoose,
  kToPregrasp,
  kApproach,
  kClose,
  kCheck,
  kRetreat,  // a miss: open and back along the approach
  kLift,
  kToPlace,
  kOpen,
  kHome,
  kPlaced,       // done: the object is at the place pose, the arm home
  kNotPlaced,    // done: no reachable grasp, or every attempt missed
  kSafeStopped,  // done: fault, timeout or stop request; the drives are stopped
};
const char* ToString(PickState s);

struct PickOptions {
  int max_attempts{3};
  double grip_force{40.0};            // N
  double lift_height{0.10};           // m, straight up after closing
  double missed_opening{0.004};       // m: closing below this is a miss
  double width_tolerance{0.010};      // m: opening beyond width + this is "not held"
  double settle_tolerance{0.002};     // rad: a move ends when every joint is this close
  double motion_timeout_margin{1.0};  // s beyond a trajectory's duration
  double gripper_timeout{3.0};        // s for the gripper to open or close
  double hal_timeout{10.0};           // s for the HAL to configure and activate
  // Joint positions (rad) of home (parked behind the base, out of the camera's view when the
  // base stands beyond the objects) and of the place pose (beside the base).
  std::array<double, kArmJoints> home_joints{3.1416, -1.9, 1.9, -1.571, -1.571, 0.0};
  std::array<double, kArmJoints> place_joints{1.5708, -1.9, 1.9, -1.571, -1.571, 0.0};
  Status Validate() const;
};

// One grasp the frame offers, in the base frame B.
struct PickCandidate {
  int object{-1};  // index of the object in the frame (and in the collision scene)
  int grasp{-1};   // rank within that object's grasps
  Grasp grasp_B;
};

struct PickRequest {
  int count{0};
  std::array<PickCandidate, kMaxPickCandidates> candidates{};
  CollisionScene scene;  // obstacles in B (the targets are ignored while held)
  Eigen::Vector3d up_B{Eigen::Vector3d::UnitZ()};
};

struct PickEvent {
  PickState state{PickState::kIdle};
  std::int64_t time_us{0};
  int object{-1};
  int grasp{-1};
  int candidate{-1};
  JointVector joints{JointVector::Zero()};  // the drives' actual positions
  char detail[200]{};
};

class PickObserver {
 public:
  virtual ~PickObserver() = default;
  virtual void OnState(const PickEvent& event) = 0;
};

// What the sequence ended with: counts for the exit line.
struct PickSummary {
  PickState final_state{PickState::kIdle};
  int attempts{0};
  int missed{0};
  int failed_ik{0};         // candidates without an IK solution within limits
  int failed_collision{0};  // ... whose path collides or leaves the safety box
  int failed_limits{0};     // ... whose path cannot keep the joint limits
  double planning_ms_max{0.0};
  double planning_ms_total{0.0};
  hal::FaultKind fault{hal::FaultKind::kBus};
  bool faulted{false};
  char reason[200]{};
};

class PickSequence {
 public:
  PickSequence(const ArmModel& arm, const GripperOptions& gripper, const MotionOptions& motion,
               const PickOptions& options, double period_s);

  // Starts a pick of `request` (copied) on `hal`, which must be stepped by the caller's
  // Update at every period, before Step. `observer` may be null.
  Status Start(const PickRequest& request, hal::ArmGripperHal* hal, PickObserver* observer,
               std::int64_t now_us);
  // One SYNC period. Returns false when the sequence has ended (summary() says how).
  bool Step(std::int64_t now_us);
  // A stop request (operator, signal): the safe state at the next Step.
  void Stop(const char* why);

  PickState state() const { return state_; }
  const PickSummary& summary() const { return summary_; }
  int candidate() const { return candidate_; }
  const Trajectory& trajectory() const { return *active_; }
  const MotionPlanner& planner() const { return planner_; }

 private:
  void Enter(PickState s, std::int64_t now_us, const char* format, ...)
      __attribute__((format(printf, 4, 5)));
  void SafeStop(std::int64_t now_us, const char* why);
  bool ChooseNext(std::int64_t now_us);
  // Streams the active trajectory; true when it ended and the joints settled.
  bool Stream(std::int64_t now_us);
  void StartTrajectory(Trajectory* t, std::int64_t now_us);
  JointVector Actual() const;
  bool TimedOut(std::int64_t now_us) const { return now_us > deadline_us_; }

  MotionPlanner planner_;
  GripperOptions gripper_;
  PickOptions options_;
  double period_s_;
  PickRequest request_;
  hal::ArmGripperHal* hal_{nullptr};
  PickObserver* observer_{nullptr};
  PickState state_{PickState::kIdle};
  PickSummary summary_;
  std::int64_t entered_us_{0};
  std::int64_t deadline_us_{0};
  int candidate_{-1};
  int next_candidate_{0};
  bool stop_requested_{false};
  char stop_reason_[120]{};
  bool gripper_sent_{false};
  JointVector home_{JointVector::Zero()};
  JointVector place_{JointVector::Zero()};
  // The planned path of the chosen candidate, and the one being streamed.
  Trajectory to_pregrasp_;
  Trajectory approach_;
  Trajectory lift_;
  Trajectory to_place_;
  Trajectory scratch_;  // retreat, home
  Trajectory* active_{&scratch_};
  int stream_index_{0};
  hal::JointTargets targets_;
};

}  // namespace sqgrasp::robot
