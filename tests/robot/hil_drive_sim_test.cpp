// Hardware in the loop, in process: the pick sequence drives the CANopen master
// (CanopenHal) against the CiA 402 drive simulator on the in-process bus, on a simulated
// clock. The simulator's gripper stops at the width the ground-truth evaluator finds when
// the gripper closes at the FK of the drives' actual joints (tools/sqgrasp/pick_world.hpp).
// Injected faults: a drive that faults mid-move, a node whose heartbeat stops, an SDO that
// is never answered, a gripper that closes on nothing. Each ends in a bounded time.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "hal_test_rig.hpp"
#include "perceived_scene.hpp"
#include "pick_world.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::robot {
namespace {

constexpr int kPeriodUs = 4000;

struct Observer final : PickObserver {
  cli::PickWorld* world{nullptr};
  const PickRequest* request{nullptr};
  std::vector<PickState> states;
  void OnState(const PickEvent& e) override {
    states.push_back(e.state);
    if (e.state == PickState::kClose && world != nullptr && e.candidate >= 0) {
      world->SetTipOffset(request->candidates[e.candidate].grasp_B.tip_offset);
    }
  }
};

struct Hil {
  Scene scene;
  std::unique_ptr<Pipeline> pipeline;  // owns the views in `result`
  FrameResult result;
  ArmModel arm;
  PickRequest request;
  std::unique_ptr<hal::testing::Rig> rig;
  std::unique_ptr<cli::PickWorld> world;
  Observer observer;
  bool gripper_on_truth{true};
};

std::unique_ptr<Hil> MakeHil(std::uint64_t seed) {
  auto h = std::make_unique<Hil>();
  h->pipeline = testing::PerceiveScene(seed, 4, &h->scene, &h->result);
  h->arm = ArmModel::FromOptions(ArmOptions{});
  h->arm.X_WB = cli::BaseOnSupportPlane(h->result, 0.45);
  h->request = cli::MakePickRequest(h->result, h->arm.X_WB.inverse());
  h->rig = std::make_unique<hal::testing::Rig>();
  h->rig->record_ = false;
  Hil* raw = h.get();
  h->world = std::make_unique<cli::PickWorld>(
      &h->rig->hal_,
      [raw](double width) {
        const hal::HalGripperLimits& g = raw->rig->config_.gripper;
        raw->rig->sim_.SetGripperObject(g.node_id,
                                        raw->gripper_on_truth ? width * g.counts_per_m : 0.0);
      },
      h->arm, GripperOptions{}, &h->scene, std::vector<Superquadric>{});
  h->observer.world = h->world.get();
  h->observer.request = &h->request;
  return h;
}

// Parks the arm at home, then runs the sequence; `inject` runs before every period.
PickSummary RunHil(Hil& h, PickSequence& seq, const std::function<void(Hil&, std::int64_t)>& inject,
                   std::int64_t* end_us) {
  JointVector home;
  for (int j = 0; j < kArmJoints; ++j) home[j] = PickOptions{}.home_joints[j];
  hal::testing::Rig& rig = *h.rig;
  std::int64_t now = rig.now_;
  EXPECT_TRUE(cli::ParkArm(h.world.get(), rig.config_, home, &now, [&rig](std::int64_t t) {
                rig.sim_.Update(t);
              }).ok());
  rig.now_ = now;
  EXPECT_TRUE(seq.Start(h.request, h.world.get(), &h.observer, rig.now_).ok());
  const std::int64_t start = rig.now_;
  while (rig.now_ - start < 120'000'000) {
    if (inject) inject(h, rig.now_ - start);
    rig.Step(kPeriodUs);
    if (!seq.Step(rig.now_)) break;
  }
  *end_us = rig.now_ - start;
  return seq.summary();
}

PickSequence MakeSequence(const Hil& h) {
  return PickSequence(h.arm, GripperOptions{}, MotionOptions{}, PickOptions{}, kPeriodUs * 1e-6);
}

TEST(HilDriveSim, SyntheticSceneToPlacedObjectOverCanopen) {
  auto h = MakeHil(3);
  PickSequence seq = MakeSequence(*h);
  std::int64_t end = 0;
  const PickSummary s = RunHil(*h, seq, nullptr, &end);
  ASSERT_EQ(s.final_state, PickState::kPlaced) << s.reason;
  EXPECT_TRUE(h->world->held());
  EXPECT_TRUE(h->world->evaluation().success);
  // FK of the drives' actual joints at closing against the chosen grasp: 2 mm, 1 degree.
  const PickCandidate& c = h->request.candidates[seq.candidate()];
  const RigidTransform X =
      GraspFrame(c.grasp_B.position_F, c.grasp_B.approach_F, c.grasp_B.closing_F);
  EXPECT_LT((h->world->X_BG_at_closing().translation() - X.translation()).norm(), 0.002);
  EXPECT_LT(
      Eigen::AngleAxisd(h->world->X_BG_at_closing().linear() * X.linear().transpose()).angle(),
      kPi / 180.0);
}

TEST(HilDriveSim, DriveFaultMidMoveEndsInTheSafeState) {
  auto h = MakeHil(3);
  PickSequence seq = MakeSequence(*h);
  std::int64_t end = 0;
  const PickSummary s = RunHil(
      *h, seq,
      [](Hil& hil, std::int64_t t) {
        if (t == 2'000'000)
          hil.rig->sim_.InjectOverCurrent(3, hal::cia402::State::kOperationEnabled);
      },
      &end);
  EXPECT_EQ(s.final_state, PickState::kSafeStopped) << s.reason;
  EXPECT_NE(std::string(s.reason).find("HAL fault"), std::string::npos) << s.reason;
  EXPECT_LT(end, 2'000'000 + 1'000'000);
}

TEST(HilDriveSim, HeartbeatLossEndsInTheSafeState) {
  auto h = MakeHil(3);
  PickSequence seq = MakeSequence(*h);
  std::int64_t end = 0;
  const PickSummary s = RunHil(
      *h, seq,
      [](Hil& hil, std::int64_t t) {
        if (t == 2'000'000) hil.rig->sim_.SetHeartbeatSilent(2, true);
      },
      &end);
  EXPECT_EQ(s.final_state, PickState::kSafeStopped) << s.reason;
  EXPECT_NE(std::string(s.reason).find("heartbeat"), std::string::npos) << s.reason;
  EXPECT_LT(end, 2'000'000 + 2'000'000);
}

TEST(HilDriveSim, UnansweredSdoEndsInTheSafeState) {
  auto h = MakeHil(3);
  h->rig->sim_.SetSdoSilent(4, true);
  PickSequence seq = MakeSequence(*h);
  // Configuration never completes: the sequence's own startup runs on the bare HAL.
  hal::testing::Rig& rig = *h->rig;
  ASSERT_TRUE(seq.Start(h->request, h->world.get(), &h->observer, rig.now_).ok());
  const std::int64_t start = rig.now_;
  while (rig.now_ - start < 60'000'000) {
    rig.Step(kPeriodUs);
    if (!seq.Step(rig.now_)) break;
  }
  EXPECT_EQ(seq.state(), PickState::kSafeStopped) << seq.summary().reason;
  EXPECT_LT(rig.now_ - start, 15'000'000);
}

TEST(HilDriveSim, GripperClosingOnNothingRetriesThenGivesUp) {
  auto h = MakeHil(3);
  h->gripper_on_truth = false;
  PickSequence seq = MakeSequence(*h);
  std::int64_t end = 0;
  const PickSummary s = RunHil(*h, seq, nullptr, &end);
  EXPECT_EQ(s.final_state, PickState::kNotPlaced) << s.reason;
  EXPECT_EQ(s.missed, PickOptions{}.max_attempts);
  int retreats = 0;
  for (PickState st : h->observer.states) retreats += st == PickState::kRetreat;
  EXPECT_EQ(retreats, PickOptions{}.max_attempts);
}

}  // namespace
}  // namespace sqgrasp::robot
