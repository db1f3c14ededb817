// Pick-and-place over many synthetic clutter scenes on the mock HAL, whose gripper closes
// on the true shapes (tools/sqgrasp/pick_world.hpp): picks attempted, placed, retries
// (missed closings), no reachable grasp, faults; planning time per pick (every candidate
// planned, retries included; median, max). Usage: bench_pick [SCENES] [OBJECTS]  (defaults 50 and
// 5).
#include <cstdio>
#include <memory>
#include <vector>

#include "bench_common.hpp"
#include "pick_world.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/sim/scene.hpp"

using namespace sqgrasp;

namespace {

struct TipObserver final : robot::PickObserver {
  cli::PickWorld* world{nullptr};
  const robot::PickRequest* request{nullptr};
  void OnState(const robot::PickEvent& e) override {
    if (e.state == robot::PickState::kClose && e.candidate >= 0) {
      world->SetTipOffset(request->candidates[e.candidate].grasp_B.tip_offset);
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  const long scenes = argc > 1 ? bench::ParseWhole(argv[1], 1) : 50;
  const long objects = argc > 2 ? bench::ParseWhole(argv[2], 1) : 5;
  if (scenes < 0 || objects < 0 || objects > 10 || argc > 3) {
    std::fprintf(stderr, "usage: bench_pick [SCENES] [OBJECTS (1-10)]\n");
    return 2;
  }
  int attempted = 0, placed = 0, not_placed = 0, unreachable = 0, faults = 0, missed = 0;
  int retried = 0;
  std::vector<double> planning_ms;
  const hal::HalConfig hal_config;
  for (long seed = 1; seed <= scenes; ++seed) {
    Scene scene;
    SceneOptions so;
    so.objects = static_cast<int>(objects);
    if (!MakeScene(so, CameraPose{}, static_cast<std::uint64_t>(seed), &scene).ok()) continue;
    SceneRenderer renderer(static_cast<int>(scene.objects.size()));
    SensorFrame frame(scene.intrinsics, static_cast<int>(scene.objects.size()));
    if (!renderer.Render(scene, SensorOptions{}, static_cast<std::uint64_t>(seed), &frame).ok()) {
      continue;
    }
    PipelineOptions po;
    po.camera.has_extrinsics = true;
    po.camera.X_WC = scene.X_WC;
    Pipeline pipeline(po);
    FrameResult result = pipeline.MakeResult();
    if (!pipeline.ProcessFrame(frame.cloud, &result).ok() || !result.plane.found) continue;
    robot::ArmModel arm = robot::ArmModel::FromOptions(robot::ArmOptions{});
    arm.X_WB = cli::BaseOnSupportPlane(result, robot::ArmOptions{}.base_offset);
    const robot::PickRequest request = cli::MakePickRequest(result, arm.X_WB.inverse());
    hal::MockHal mock(hal_config, false, 64);
    cli::PickWorld world(&mock, arm, po.gripper, &scene, {});
    robot::JointVector home;
    const robot::PickOptions pick;
    for (int j = 0; j < robot::kArmJoints; ++j) home[j] = pick.home_joints[j];
    std::int64_t now = 0;
    if (!cli::ParkArm(&world, hal_config, home, &now).ok()) continue;
    robot::PickSequence seq(arm, po.gripper, robot::MotionOptions{}, pick,
                            hal_config.sync_period_us * 1e-6);
    TipObserver observer;
    observer.world = &world;
    observer.request = &request;
    if (!seq.Start(request, &world, &observer, now).ok()) continue;
    ++attempted;
    for (int i = 0; i < 200000; ++i) {
      now += hal_config.sync_period_us;
      world.Update(now).IgnoreError();
      if (!seq.Step(now)) break;
    }
    const robot::PickSummary& s = seq.summary();
    placed += s.final_state == robot::PickState::kPlaced;
    not_placed += s.final_state == robot::PickState::kNotPlaced;
    unreachable += s.final_state == robot::PickState::kNotPlaced && s.attempts == 0;
    faults += s.final_state == robot::PickState::kSafeStopped;
    missed += s.missed;
    retried += s.missed > 0;
    planning_ms.push_back(s.planning_ms_total);
  }
  double max_ms = 0.0;
  for (double v : planning_ms) max_ms = std::max(max_ms, v);
  std::printf("bench_pick: %ld scenes of %ld objects, mock HAL, gripper on the true shapes\n",
              scenes, objects);
  std::printf("picks attempted %d, placed %d, not placed %d (no reachable grasp %d), faults %d\n",
              attempted, placed, not_placed, unreachable, faults);
  std::printf("missed closings %d (in %d picks that retried)\n", missed, retried);
  std::printf(
      "planning per pick (every candidate planned, retries included): median %.2f ms, max %.2f "
      "ms\n",
      bench::Median(planning_ms), max_ms);
  return 0;
}
