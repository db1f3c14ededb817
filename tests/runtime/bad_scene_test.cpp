// Bad scenes (issue 18), each through the whole Pipeline and through the per-frame Loop with
// a scripted frame source: all NaN, all one depth, the table only, objects and no table, an
// object larger than the gripper can hold, objects cut by the image border, a thousand tiny
// clusters, points at +-1e30 and denormals, frames of the wrong size, a frame whose every
// pixel is a depth edge. Each gives a defined result: no grasp with a reason, or a grasp
// that is valid (finite, within the gripper's opening, unit directions); no allocation, a
// bounded amount of work (thread CPU time), and the loop goes on to the next frame, whose
// result is the same as if no bad frame had come before it.
#include <gtest/gtest.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sqgrasp/capture/pcd_source.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/runtime/loop.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::runtime {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
// Thread CPU seconds one frame may take, far above a normal frame under AddressSanitizer
// (about 0.1 s): a guard against runaway work, not a speed figure (tools/bench/ has those).
constexpr double kMaxFrameCpuS = 5.0;

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

enum class Expect : std::uint8_t {
  kNoGrasp,  // best_object -1, with a reason
  kGrasp,    // a valid best grasp
  kEither,   // either, but defined: a valid grasp or a reason
};

struct BadScene {
  std::string name;
  OrganizedCloud cloud;
  Expect expect;
};

const Intrinsics& K() {
  static const Intrinsics k = Intrinsics::KinectV1Depth();
  return k;
}

// A 640x480 frame of camera-frame points at depth z(u, v) (NaN: no reading).
template <typename DepthFn>
OrganizedCloud FromDepth(DepthFn depth) {
  OrganizedCloud cloud(K().width, K().height, false);
  for (int v = 0; v < K().height; ++v) {
    for (int u = 0; u < K().width; ++u) {
      const double z = depth(u, v);
      cloud.at(u, v) = std::isfinite(z) ? K().Unproject(u, v, z).cast<float>()
                                        : Eigen::Vector3f(kNan, kNan, kNan);
    }
  }
  return cloud;
}

// A table scene as the synthetic Kinect sees it, with the objects given.
struct TableScene {
  Scene scene;
  SensorFrame frame{Intrinsics::KinectV1Depth(), 16};

  explicit TableScene(const CameraPose& pose = CameraPose{}) {
    scene.X_WC = CameraLookingAt(scene.table.TopCenter(), pose);
  }
  void Add(ObjectKind kind, const SuperquadricShape& s, double x, double y, double yaw = 0.3) {
    SceneObject o;
    o.kind = kind;
    o.shape = Shape::Superellipsoid(s);
    o.X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    o.X_WO.translation() =
        Eigen::Vector3d(x, y, scene.table.height + BoundingBox(o.shape).half_extents.z());
    scene.objects.push_back(o);
  }
  // Where the ray of pixel (u, v) meets the table's top, world x and y.
  Eigen::Vector2d OnTable(double u, double v) const {
    const Eigen::Vector3d dir_W =
        scene.X_WC.linear() * Eigen::Vector3d((u - K().cx) / K().fx, (v - K().cy) / K().fy, 1.0);
    const Eigen::Vector3d o_W = scene.X_WC.translation();
    const double t = (scene.table.height - o_W.z()) / dir_W.z();
    return (o_W + t * dir_W).head<2>();
  }
  OrganizedCloud Render(std::uint64_t seed = 5) {
    SceneRenderer renderer(16);
    const Status s = renderer.Render(scene, SensorOptions{}, seed, &frame);
    EXPECT_TRUE(s.ok()) << s.reason();
    return frame.cloud;
  }
};

SuperquadricShape Sq(double a1, double a2, double a3, double e1, double e2) {
  SuperquadricShape s;
  s.a = Eigen::Vector3d(a1, a2, a3);
  s.e1 = e1;
  s.e2 = e2;
  return s;
}
const SuperquadricShape kCan = Sq(0.03, 0.03, 0.05, 0.1, 1.0);   // a cylinder 6 cm across
const SuperquadricShape kBall = Sq(0.03, 0.03, 0.03, 1.0, 1.0);  // a ball 6 cm across

// Three graspable objects on the table: the good frame the loop must still perceive after
// every bad one.
OrganizedCloud GoodFrame() {
  static const OrganizedCloud cloud = [] {
    TableScene t;
    t.Add(ObjectKind::kCylinder, kCan, -0.08, 0.0);
    t.Add(ObjectKind::kSphere, kBall, 0.06, 0.05);
    t.Add(ObjectKind::kBox, Sq(0.025, 0.035, 0.04, 0.1, 0.1), 0.05, -0.08);
    return t.Render(11);
  }();
  return cloud;
}

std::vector<BadScene> MakeBadScenes() {
  std::vector<BadScene> scenes;
  scenes.push_back({"all NaN", FromDepth([](int, int) { return double{kNan}; }), Expect::kNoGrasp});
  scenes.push_back(
      {"all one depth (1 m)", FromDepth([](int, int) { return 1.0; }), Expect::kNoGrasp});
  {
    TableScene t;
    scenes.push_back({"the table only", t.Render(), Expect::kNoGrasp});
  }
  {
    // The objects' pixels alone: no table, no floor (label 0 and no reading elsewhere).
    TableScene t;
    t.Add(ObjectKind::kCylinder, kCan, -0.08, 0.0);
    t.Add(ObjectKind::kSphere, kBall, 0.06, 0.05);
    OrganizedCloud c = t.Render();
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (t.frame.labels[i] == 0) c[i] = Eigen::Vector3f(kNan, kNan, kNan);
    }
    scenes.push_back({"objects and no table", std::move(c), Expect::kEither});
  }
  {
    // A box 28 x 24 x 16 cm: wider than the gripper's opening (8.5 cm) every way.
    TableScene t;
    t.Add(ObjectKind::kBox, Sq(0.14, 0.12, 0.08, 0.1, 0.1), 0.0, 0.0, 0.0);
    scenes.push_back({"an object larger than the gripper", t.Render(), Expect::kNoGrasp});
  }
  {
    // Objects straddling the left, right and bottom borders, one whole in the middle.
    TableScene t;
    const Eigen::Vector2d at[] = {t.OnTable(0.0, 240.0), t.OnTable(639.0, 200.0),
                                  t.OnTable(330.0, 479.0)};
    for (const Eigen::Vector2d& p : at) {
      EXPECT_LT(std::abs(p.x()), t.scene.table.length / 2 - kCan.a.x());  // on the table
      EXPECT_LT(std::abs(p.y()), t.scene.table.width / 2 - kCan.a.x());
      t.Add(ObjectKind::kCylinder, kCan, p.x(), p.y());
    }
    t.Add(ObjectKind::kSphere, kBall, 0.0, 0.0);
    scenes.push_back({"objects cut by the image border", t.Render(), Expect::kEither});
  }
  // A table 1 m below the camera with 1000 bumps of 3 x 3 pixels, 2 cm high.
  scenes.push_back({"a thousand tiny clusters", FromDepth([](int u, int v) {
                      const int du = u - 40, dv = v - 40;
                      const bool bump = du >= 0 && dv >= 0 && du < 40 * 14 && dv < 25 * 16 &&
                                        du % 14 < 3 && dv % 16 < 3;
                      return bump ? 0.98 : 1.0;
                    }),
                    Expect::kNoGrasp});
  {
    // The good frame with every 13th point at +1e30, every 17th at -1e30, every 19th a
    // denormal, and a block of pure denormals where the first object stands.
    OrganizedCloud c = GoodFrame();
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (i % 13 == 0) c[i] = Eigen::Vector3f(1e30f, 1e30f, 1e30f);
      if (i % 17 == 0) c[i] = Eigen::Vector3f(-1e30f, 1e30f, -1e30f);
      if (i % 19 == 0) c[i] = Eigen::Vector3f(1e-40f, -1e-41f, 1e-42f);
    }
    for (int v = 200; v < 260; ++v) {
      for (int u = 250; u < 320; ++u) c.at(u, v) = Eigen::Vector3f(1e-40f, 2e-40f, 3e-40f);
    }
    scenes.push_back({"points at +-1e30 and denormals", std::move(c), Expect::kEither});
  }
  {
    // 320 x 240: every other pixel of the good frame (a frame smaller than configured).
    OrganizedCloud c(320, 240, false, static_cast<std::size_t>(640) * 480);
    const OrganizedCloud& good = GoodFrame();
    for (int v = 0; v < 240; ++v) {
      for (int u = 0; u < 320; ++u) c.at(u, v) = good.at(2 * u, 2 * v);
    }
    scenes.push_back({"a 320x240 frame", std::move(c), Expect::kEither});
  }
  {
    // One row of 640 points (an unorganized cloud, height 1) and a single point.
    OrganizedCloud row(640, 1, false, static_cast<std::size_t>(640) * 480);
    const OrganizedCloud& good = GoodFrame();
    for (int u = 0; u < 640; ++u) row.at(u, 0) = good.at(u, 300);
    scenes.push_back({"a 640x1 frame", std::move(row), Expect::kEither});
    OrganizedCloud one(1, 1, false, static_cast<std::size_t>(640) * 480);
    one.at(0, 0) = good.at(320, 240);
    scenes.push_back({"a 1x1 frame", std::move(one), Expect::kNoGrasp});
  }
  {
    // Wider than the configured 640 pixels, with fewer points than a 640x480 frame.
    OrganizedCloud wide(1000, 100, false);
    const OrganizedCloud& good = GoodFrame();
    for (int v = 0; v < 100; ++v) {
      for (int u = 0; u < 1000; ++u) wide.at(u, v) = good.at(u % 640, 200 + v);
    }
    scenes.push_back({"a 1000x100 frame", std::move(wide), Expect::kNoGrasp});
  }
  // Every pixel a depth step: 1 m and 1.25 m alternating pixel by pixel.
  scenes.push_back({"every pixel an edge",
                    FromDepth([](int u, int v) { return (u + v) % 2 ? 1.0 : 1.25; }),
                    Expect::kNoGrasp});
  return scenes;
}

// Rendered once for every test here.
const std::vector<BadScene>& BadScenes() {
  static const std::vector<BadScene> scenes = MakeBadScenes();
  return scenes;
}

// The best grasp of a frame is valid, or there is none and the reason says why: kNotFound
// (nothing there) or kDegenerate (too little to estimate a support plane from).
void ExpectDefined(const std::string& name, const FrameResult& r, Expect expect,
                   const PipelineOptions& options) {
  SCOPED_TRACE(name);
  EXPECT_TRUE(r.status.ok() || r.status.code() == StatusCode::kNotFound ||
              r.status.code() == StatusCode::kDegenerate ||
              r.status.code() == StatusCode::kCapacityExceeded)
      << ToString(r.status.code()) << ": " << r.status.reason();
  EXPECT_GE(r.object_count, 0);
  EXPECT_LE(r.object_count, options.capacities.max_objects);
  if (r.best_object < 0) {
    EXPECT_NE(expect, Expect::kGrasp) << r.best_status.reason();
    const Status& why = r.status.ok() ? r.best_status : r.status;
    EXPECT_GT(std::strlen(why.reason()), 0u);
    return;
  }
  EXPECT_NE(expect, Expect::kNoGrasp) << "a grasp on object " << r.best_object;
  ASSERT_LT(r.best_object, r.object_count);
  const DetectedObject& o = r.objects[r.best_object];
  ASSERT_GE(r.best_grasp, 0);
  ASSERT_LT(r.best_grasp, o.grasps.count);
  const Grasp& g = o.grasps.grasps[r.best_grasp];
  EXPECT_TRUE(g.position_F.allFinite() && g.pregrasp_F.allFinite());
  EXPECT_NEAR(g.approach_F.norm(), 1.0, 1e-6);
  EXPECT_NEAR(g.closing_F.norm(), 1.0, 1e-6);
  EXPECT_TRUE(std::isfinite(g.score));
  EXPECT_GT(g.opening, 0.0);
  EXPECT_LE(g.opening, options.gripper.max_opening + 1e-9);
  EXPECT_LE(g.width, g.opening + 1e-9);
  // A real object: its superquadric is no larger than the gripper's reach of the scene.
  EXPECT_TRUE(o.fit.sq.shape.a.allFinite());
  EXPECT_LT(o.fit.sq.shape.a.maxCoeff(), 1.0);
}

PipelineOptions Options() { return PipelineOptions{}; }

TEST(BadSceneTest, EveryBadSceneThroughThePipelineGivesADefinedResultWithoutAllocating) {
  const PipelineOptions options = Options();
  Pipeline pipeline(options);
  FrameResult result = pipeline.MakeResult();
  // Warm-up: the first frame may touch lazily-initialized library state.
  ASSERT_TRUE(pipeline.ProcessFrame(GoodFrame(), &result).ok()) << result.status.reason();
  ASSERT_GE(result.best_object, 0) << result.best_status.reason();
  for (const BadScene& s : BadScenes()) {
    const double t0 = ThreadCpuSeconds();
    const testing::AllocationScope scope;
    pipeline.ProcessFrame(s.cloud, &result).IgnoreError();
    const std::size_t allocations = scope.count();
    const double cpu = ThreadCpuSeconds() - t0;
    EXPECT_EQ(allocations, 0u) << s.name;
    EXPECT_LT(cpu, kMaxFrameCpuS) << s.name;
    ExpectDefined(s.name, result, s.expect, options);
    std::printf("[ scene    ] %-36s %5.3f s cpu, %2d objects, %s\n", s.name.c_str(), cpu,
                result.object_count,
                result.best_object >= 0
                    ? "a grasp"
                    : (result.status.ok() ? result.best_status.reason() : result.status.reason()));
  }
}

TEST(BadSceneTest, ReasonsNameWhatIsMissing) {
  Pipeline pipeline(Options());
  FrameResult r = pipeline.MakeResult();
  auto run = [&](const char* name) -> const FrameResult& {
    for (const BadScene& s : BadScenes()) {
      if (s.name == name) {
        pipeline.ProcessFrame(s.cloud, &r).IgnoreError();
        return r;
      }
    }
    ADD_FAILURE() << "no scene " << name;
    return r;
  };
  EXPECT_NE(std::string(run("all NaN").status.reason()).find("plane"), std::string::npos)
      << r.status.reason();
  // The table alone: a plane, nothing on it.
  EXPECT_TRUE(run("the table only").plane.found);
  EXPECT_EQ(r.object_count, 0);
  EXPECT_EQ(r.status.code(), StatusCode::kNotFound);
  // Objects without their table: no support plane to stand on, so nothing to pick.
  EXPECT_NE(std::string(run("objects and no table").status.reason()).find("no support plane"),
            std::string::npos)
      << r.status.reason();
  // A thousand clusters, each too small to be an object: all grown, all dropped.
  run("a thousand tiny clusters");
  EXPECT_EQ(r.object_count, 0);
  EXPECT_EQ(r.segment.regions, 1000) << r.status.reason();
  // The box is seen and fitted, but the gripper cannot close on it.
  run("an object larger than the gripper");
  ASSERT_GE(r.object_count, 1) << r.status.reason();
  EXPECT_EQ(r.best_object, -1);
  EXPECT_EQ(r.objects[0].grasps.count, 0);
  EXPECT_GT(std::strlen(r.objects[0].grasps.status.reason()), 0u);
  // The ball in the middle of the border scene stays graspable.
  run("objects cut by the image border");
  EXPECT_GE(r.object_count, 1);
}

TEST(BadSceneTest, FramesLargerThanTheCapacitiesAreRefusedByThePipeline) {
  Pipeline pipeline(Options());
  FrameResult r = pipeline.MakeResult();
  for (const auto& [w, h] : {std::pair{641, 480}, std::pair{640, 481}, std::pair{2000, 2000}}) {
    const OrganizedCloud big(w, h, false);
    EXPECT_EQ(pipeline.ProcessFrame(big, &r).code(), StatusCode::kCapacityExceeded)
        << w << "x" << h;
    EXPECT_NE(std::string(r.status.reason()).find("exceeds the configured 640x480"),
              std::string::npos)
        << r.status.reason();
    EXPECT_EQ(r.object_count, 0);
    EXPECT_EQ(r.best_object, -1);
  }
  const OrganizedCloud empty(0, 0, false, 16);
  pipeline.ProcessFrame(empty, &r).IgnoreError();
  EXPECT_EQ(r.best_object, -1);
  EXPECT_GT(std::strlen(r.status.reason()), 0u);
}

TEST(BadSceneTest, AFrameWiderThanConfiguredIsRefusedBeforeAnyStage) {
  Pipeline pipeline(Options());
  FrameResult r = pipeline.MakeResult();
  for (const BadScene& s : BadScenes()) {
    if (s.name != "a 1000x100 frame") continue;
    EXPECT_EQ(pipeline.ProcessFrame(s.cloud, &r).code(), StatusCode::kCapacityExceeded);
    EXPECT_STREQ(r.status.reason(), "frame 1000x100 exceeds the configured 640x480");
    EXPECT_FALSE(r.plane.found);
    return;
  }
  ADD_FAILURE() << "no 1000x100 scene";
}

// Plays its frames in order (each into the loop's cloud, reshaped to the frame's size).
class ScriptedSource final : public capture::FrameSource {
 public:
  explicit ScriptedSource(std::vector<OrganizedCloud> frames) : frames_(std::move(frames)) {}
  Status Start() override { return Status::Ok(); }
  capture::FrameStatus Next(OrganizedCloud& cloud, capture::FrameInfo& info, int) override {
    if (next_ >= frames_.size()) return capture::FrameStatus::kEndOfStream;
    const OrganizedCloud& from = frames_[next_];
    if (!cloud.Reset(from.width(), from.height())) return capture::FrameStatus::kEndOfStream;
    std::copy_n(from.data(), from.size(), cloud.data());
    info.frame_index = next_;
    info.source_index = next_++;
    info.timestamp_s = capture::MonotonicSeconds();
    capture::CountFinite(cloud, info);
    return capture::FrameStatus::kFrame;
  }
  void Stop() override {}
  const char* name() const override { return "scripted"; }

 private:
  std::vector<OrganizedCloud> frames_;
  std::size_t next_{0};
};

// An arm that is always idle and checks every grasp it is handed.
class CheckingArm final : public Actuator {
 public:
  explicit CheckingArm(double max_opening) : max_opening_(max_opening) {}
  bool idle() const override { return true; }
  bool moving() const override { return false; }
  Status Begin(const FrameResult& r, std::int64_t) override {
    ++begun_;
    const Grasp& g = r.objects[r.best_object].grasps.grasps[r.best_grasp];
    if (!g.position_F.allFinite() || !(g.opening > 0.0) || g.opening > max_opening_ + 1e-9) {
      ++bad_;
    }
    return Status::Ok();
  }
  void Step(std::int64_t) override {}
  void Stop(const char*) override {}
  bool settled() const override { return true; }
  int picks_started() const override { return begun_; }
  int picks_placed() const override { return 0; }
  int begun_{0};
  int bad_{0};

 private:
  double max_opening_;
};

struct LoopRun {
  std::vector<std::string> reasons;
  std::vector<int> best_object;
  std::vector<double> best_score;
  std::vector<int> object_count;
  LoopCounters counters;
  int handed_to_arm{0};
  int bad_grasps{0};
  double max_cpu_s{0.0};
};

LoopRun RunLoop(std::vector<OrganizedCloud> frames, double deadline_ms) {
  const std::size_t n = frames.size();
  ScriptedSource source(std::move(frames));
  EXPECT_TRUE(source.Start().ok());
  LoopOptions options;
  options.deadline_ms = deadline_ms;
  options.warmup_frames = 0;
  const PipelineOptions pipeline = Options();
  CheckingArm arm(pipeline.gripper.max_opening);
  Loop loop(options, pipeline, &source, &arm);
  LoopRun run;
  for (std::size_t i = 0; i < n; ++i) {
    const double t0 = ThreadCpuSeconds();
    EXPECT_EQ(loop.Step(), capture::FrameStatus::kFrame) << "frame " << i;
    run.max_cpu_s = std::max(run.max_cpu_s, ThreadCpuSeconds() - t0);
    const FrameReport& r = loop.report();
    EXPECT_EQ(r.frame_index, i);
    EXPECT_GT(std::strlen(r.reason), 0u) << "frame " << i;
    EXPECT_EQ(r.best_object >= 0, std::strcmp(r.reason, "ok") == 0)
        << "frame " << i << ": " << r.reason;
    char line[2048];
    EXPECT_GT(FormatFrameJson(r, line, sizeof(line)), 0u) << "frame " << i;
    run.reasons.emplace_back(r.reason);
    run.best_object.push_back(r.best_object);
    run.best_score.push_back(r.best_score);
    run.object_count.push_back(r.object_count);
  }
  EXPECT_EQ(loop.Step(), capture::FrameStatus::kEndOfStream);
  run.counters = loop.counters();
  run.handed_to_arm = arm.begun_;
  run.bad_grasps = arm.bad_;
  return run;
}

TEST(BadSceneTest, TheLoopGoesOnAfterEveryBadSceneAndItsNextFrameIsUnchanged) {
  // Each bad scene followed by the good frame, without a deadline (deterministic).
  const std::vector<BadScene>& scenes = BadScenes();
  std::vector<OrganizedCloud> frames;
  frames.push_back(GoodFrame());
  for (const BadScene& s : scenes) {
    frames.push_back(s.cloud);
    frames.push_back(GoodFrame());
  }
  const LoopRun run = RunLoop(frames, 0.0);
  ASSERT_EQ(run.reasons.size(), frames.size());
  EXPECT_EQ(run.counters.frames, frames.size());
  EXPECT_EQ(run.counters.perceived, frames.size());
  EXPECT_EQ(run.bad_grasps, 0);
  ASSERT_GE(run.best_object[0], 0) << run.reasons[0];
  for (std::size_t k = 0; k < scenes.size(); ++k) {
    const std::size_t bad = 1 + 2 * k, good = bad + 1;
    SCOPED_TRACE(scenes[k].name);
    if (scenes[k].expect == Expect::kNoGrasp) {
      EXPECT_EQ(run.best_object[bad], -1) << run.reasons[bad];
    }
    // The good frame after it: the same answer as the first good frame.
    EXPECT_EQ(run.reasons[good], run.reasons[0]);
    EXPECT_EQ(run.best_object[good], run.best_object[0]);
    EXPECT_EQ(run.best_score[good], run.best_score[0]);
    EXPECT_EQ(run.object_count[good], run.object_count[0]);
  }
  // Every frame with a grasp went to the (idle) arm.
  int with_grasp = 0;
  for (int b : run.best_object) with_grasp += b >= 0;
  EXPECT_EQ(run.handed_to_arm, with_grasp);
  EXPECT_LT(run.max_cpu_s, kMaxFrameCpuS);
}

TEST(BadSceneTest, UnderTheFrameDeadlineEveryBadSceneEndsAndIsCounted) {
  std::vector<OrganizedCloud> frames;
  for (const BadScene& s : BadScenes()) frames.push_back(s.cloud);
  frames.push_back(GoodFrame());
  const std::size_t n = frames.size();
  const LoopRun run = RunLoop(std::move(frames), 33.3);
  EXPECT_EQ(run.counters.frames, n);
  EXPECT_EQ(run.bad_grasps, 0);
  EXPECT_LE(run.counters.deadline_misses, n);
  EXPECT_LT(run.max_cpu_s, kMaxFrameCpuS);
  // The last, good frame is perceived: objects found, a grasp or the deadline's reason.
  EXPECT_GE(run.object_count.back(), 1) << run.reasons.back();
}

// Through the pcd source (preloaded and read per frame): a file of more points than the
// frame holds is skipped with a note, the next file is delivered, the loop goes on.
TEST(BadSceneTest, ThePcdSourceSkipsAFrameLargerThanConfiguredAndTheLoopGoesOn) {
  const std::string folder = ::testing::TempDir() + "/bad_scene_pcd_" + std::to_string(::getpid());
  std::filesystem::create_directories(folder);
  io::WritePcdFile(folder + "/000_big.pcd", OrganizedCloud(641, 480, false),
                   io::PcdEncoding::kBinary);
  io::WritePcdFile(folder + "/001_good.pcd", GoodFrame(), io::PcdEncoding::kBinary);
  for (const int budget_mb : {512, 0}) {
    SCOPED_TRACE(budget_mb ? "preloaded" : "read per frame");
    capture::PcdSourceOptions o;
    o.folder = folder;
    o.memory_budget_mb = budget_mb;
    capture::PcdSource source(o);
    ASSERT_TRUE(source.Start().ok());
    LoopOptions options;
    options.deadline_ms = 0.0;
    Loop loop(options, Options(), &source, nullptr);
    ASSERT_EQ(loop.Step(), capture::FrameStatus::kFrame);
    EXPECT_EQ(loop.report().source_index, 1u);
    EXPECT_STREQ(loop.report().reason, "ok");
    EXPECT_EQ(loop.Step(), capture::FrameStatus::kEndOfStream);
    EXPECT_EQ(loop.counters().frames, 1u);
  }
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace sqgrasp::runtime
