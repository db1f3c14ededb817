// PickSequence: the whole chain from a synthetic scene to a placed object over the mock
// HAL, with the simulated world's gripper closing on the true shapes (tools/sqgrasp/
// pick_world.hpp): the command sequence, every limit at every SYNC period, FK at closing
// against the chosen grasp, success by the ground-truth evaluator; and the safe state.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "alloc_counter.hpp"
#include "perceived_scene.hpp"
#include "pick_world.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/robot/ik.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::robot {
namespace {

constexpr int kPeriodUs = 4000;

struct Recorder : PickObserver {
  std::vector<PickEvent> events;
  cli::PickWorld* world{nullptr};
  const PickRequest* request{nullptr};
  void OnState(const PickEvent& e) override {
    events.push_back(e);
    if (e.state == PickState::kClose && world != nullptr) {
      world->SetTipOffset(request->candidates[e.candidate].grasp_B.tip_offset);
    }
  }
};

struct Bench {
  Scene scene;
  std::unique_ptr<Pipeline> pipeline;
  FrameResult result;
  ArmModel arm;
  PickRequest request;
  hal::HalConfig hal_config;
  std::unique_ptr<hal::MockHal> mock;
  std::unique_ptr<cli::PickWorld> world;
  Recorder recorder;
};

// A synthetic scene perceived with the camera pose as extrinsics, the base on the table.
std::unique_ptr<Bench> MakeBench(std::uint64_t seed) {
  auto b = std::make_unique<Bench>();
  b->pipeline = testing::PerceiveScene(seed, 4, &b->scene, &b->result);
  const RigidTransform X_WB = cli::BaseOnSupportPlane(b->result, 0.45);
  ArmOptions ao;
  b->arm = ArmModel::FromOptions(ao);
  b->arm.X_WB = X_WB;
  b->request = cli::MakePickRequest(b->result, X_WB.inverse());
  b->mock = std::make_unique<hal::MockHal>(b->hal_config, false, 400000);
  std::vector<Superquadric> perceived;
  b->world = std::make_unique<cli::PickWorld>(b->mock.get(), b->arm, GripperOptions{}, &b->scene,
                                              perceived);
  b->recorder.world = b->world.get();
  b->recorder.request = &b->request;
  return b;
}

Status Park(Bench& b, std::int64_t* now) {
  JointVector home;
  for (int j = 0; j < kArmJoints; ++j) home[j] = PickOptions{}.home_joints[j];
  return cli::ParkArm(b.world.get(), b.hal_config, home, now);
}

PickSummary RunPick(Bench& b, PickSequence& seq, std::int64_t max_us = 120000000,
                    void (*inject)(Bench&, std::int64_t) = nullptr) {
  std::int64_t now = 0;
  EXPECT_TRUE(Park(b, &now).ok());
  EXPECT_TRUE(seq.Start(b.request, b.world.get(), &b.recorder, now).ok());
  while (now < max_us) {
    now += kPeriodUs;
    if (inject != nullptr) inject(b, now);
    b.world->Update(now).IgnoreError();
    if (!seq.Step(now)) break;
  }
  return seq.summary();
}

PickSequence MakeSequence(const Bench& b) {
  return PickSequence(b.arm, GripperOptions{}, MotionOptions{}, PickOptions{}, kPeriodUs * 1e-6);
}

TEST(PickSequenceMock, SyntheticSceneToPlacedObject) {
  auto b = MakeBench(3);
  ASSERT_GT(b->request.count, 0);
  PickSequence seq = MakeSequence(*b);
  const PickSummary summary = RunPick(*b, seq);
  ASSERT_EQ(summary.final_state, PickState::kPlaced) << summary.reason;

  // The command sequence: the states in order (a miss adds close, check, retreat, choose).
  std::vector<PickState> states;
  for (const PickEvent& e : b->recorder.events) {
    if (states.empty() || states.back() != e.state) states.push_back(e.state);
  }
  const std::vector<PickState> tail = {
      PickState::kToPregrasp, PickState::kApproach, PickState::kClose,
      PickState::kCheck,      PickState::kLift,     PickState::kToPlace,
      PickState::kOpen,       PickState::kHome,     PickState::kPlaced};
  ASSERT_GE(states.size(), tail.size() + 3);
  EXPECT_EQ(states[0], PickState::kStartup);
  EXPECT_EQ(states[1], PickState::kPerceive);
  EXPECT_EQ(states[2], PickState::kChoose);
  EXPECT_TRUE(std::equal(tail.begin(), tail.end(), states.end() - tail.size()));

  // The HAL's commands: configure, mode, activate first; then only accepted targets within
  // every limit at every period.
  const auto& records = b->mock->records();
  EXPECT_EQ(records[0].kind, hal::MockHal::CommandKind::kConfigure);
  EXPECT_EQ(b->mock->CountOf(hal::MockHal::CommandKind::kActivate), 1);
  Trajectory all(400000);
  int grippers = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto& r = records[i];
    EXPECT_TRUE(r.accepted) << "record " << i;
    if (r.kind == hal::MockHal::CommandKind::kGripper) ++grippers;
    if (r.kind != hal::MockHal::CommandKind::kJointTargets) continue;
    JointVector q;
    for (int j = 0; j < kArmJoints; ++j) q[j] = r.joints.position[j];
    ASSERT_TRUE(all.Push(q));
  }
  EXPECT_GE(grippers, 3);  // open, close, release
  JointVector start;
  hal::MockHal fresh(b->hal_config, false);
  hal::JointStates js;
  fresh.ReadJointStates(&js);
  for (int j = 0; j < kArmJoints; ++j) start[j] = js.position[j];
  const Status limits = seq.planner().CheckLimits(start, all, 1e-6);
  EXPECT_TRUE(limits.ok()) << limits.reason();

  // The gripper at the chosen grasp when it closed: 2 mm, 1 degree.
  const PickCandidate& chosen = b->request.candidates[seq.candidate()];
  const RigidTransform X_BG_planned =
      GraspFrame(chosen.grasp_B.position_F, chosen.grasp_B.approach_F, chosen.grasp_B.closing_F);
  const RigidTransform& X_BG = b->world->X_BG_at_closing();
  EXPECT_LT((X_BG.translation() - X_BG_planned.translation()).norm(), 0.002);
  EXPECT_LT(Eigen::AngleAxisd(X_BG.linear() * X_BG_planned.linear().transpose()).angle(),
            kPi / 180.0);
  // Success as judged by the evaluator on the true shapes.
  EXPECT_TRUE(b->world->held());
  EXPECT_TRUE(b->world->evaluation().success);
}

TEST(PickSequenceMock, SeveralScenesPlaceOrExplain) {
  int placed = 0;
  for (std::uint64_t seed : {1, 2, 4, 5, 6}) {
    auto b = MakeBench(seed);
    PickSequence seq = MakeSequence(*b);
    const PickSummary s = RunPick(*b, seq);
    EXPECT_TRUE(s.final_state == PickState::kPlaced || s.final_state == PickState::kNotPlaced)
        << seed << ": " << s.reason;
    placed += s.final_state == PickState::kPlaced;
  }
  EXPECT_GE(placed, 4);
}

TEST(PickSequenceSafety, FaultMidMoveEndsInTheSafeState) {
  auto b = MakeBench(3);
  PickSequence seq = MakeSequence(*b);
  auto inject = [](Bench& bench, std::int64_t now) {
    if (now == 6000000) bench.mock->InjectFault(3, hal::FaultKind::kDriveFault, "drive 3: fault");
  };
  const PickSummary s = RunPick(*b, seq, 120000000, inject);
  EXPECT_EQ(s.final_state, PickState::kSafeStopped);
  EXPECT_NE(std::string(s.reason).find("drive 3"), std::string::npos) << s.reason;
  EXPECT_LT(b->recorder.events.back().time_us, 6000000 + 2 * kPeriodUs);
}

TEST(PickSequenceSafety, StopRequestAndTimeoutEndInTheSafeState) {
  {
    auto b = MakeBench(3);
    PickSequence seq = MakeSequence(*b);
    std::int64_t now = 0;
    ASSERT_TRUE(Park(*b, &now).ok());
    ASSERT_TRUE(seq.Start(b->request, b->world.get(), &b->recorder, now).ok());
    for (int i = 0; i < 300; ++i) {
      now += kPeriodUs;
      b->world->Update(now).IgnoreError();
      seq.Step(now);
    }
    seq.Stop("signal 15");
    now += kPeriodUs;
    EXPECT_FALSE(seq.Step(now));
    EXPECT_EQ(seq.state(), PickState::kSafeStopped);
    EXPECT_EQ(b->mock->CountOf(hal::MockHal::CommandKind::kQuickStop), 1);
  }
  {
    // A HAL that never activates: the startup state times out.
    auto b = MakeBench(3);
    b->mock = std::make_unique<hal::MockHal>(b->hal_config, false, 4096, 60000000);
    b->world = std::make_unique<cli::PickWorld>(b->mock.get(), b->arm, GripperOptions{}, &b->scene,
                                                std::vector<Superquadric>{});
    PickSequence seq = MakeSequence(*b);
    std::int64_t now = 0;
    ASSERT_TRUE(seq.Start(b->request, b->world.get(), &b->recorder, now).ok());
    while (now < 30000000) {
      now += kPeriodUs;
      b->world->Update(now).IgnoreError();
      if (!seq.Step(now)) break;
    }
    const PickSummary& s = seq.summary();
    EXPECT_EQ(s.final_state, PickState::kSafeStopped);
    EXPECT_NE(std::string(s.reason).find("timeout in state startup"), std::string::npos)
        << s.reason;
  }
}

TEST(PickSequenceMock, SteppingAllocatesNothing) {
  // On the bare mock (the simulated world's evaluator allocates; it is test scaffolding):
  // its gripper closes on nothing, so this runs the miss and retry path too.
  auto b = MakeBench(3);
  PickSequence seq = MakeSequence(*b);
  b->recorder.events.reserve(1000);
  b->recorder.world = nullptr;
  std::int64_t now = 0;
  ASSERT_TRUE(Park(*b, &now).ok());
  ASSERT_TRUE(seq.Start(b->request, b->mock.get(), &b->recorder, now).ok());
  testing::AllocationScope scope;
  int periods = 0;
  for (; periods < 30000; ++periods) {
    now += kPeriodUs;
    b->mock->Update(now).IgnoreError();
    if (!seq.Step(now)) break;
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(seq.summary().missed, 0);
  EXPECT_EQ(seq.state(), PickState::kNotPlaced) << seq.summary().reason;
}

}  // namespace
}  // namespace sqgrasp::robot
