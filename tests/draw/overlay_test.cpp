// The frame overlay: a known superquadric's projected outline and a grasp's gripper where
// they must be, hidden outline parts lighter, identical bytes on a rerun, intrinsics
// recovered from organized clouds (synthetic and the shared real ones), and a snapshot
// (render + PNG file) of a real pipeline frame without any heap allocation.
#include "sqgrasp/draw/overlay.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "alloc_counter.hpp"
#include "shared_data.hpp"
#include "sqgrasp/io/file_bytes.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::testing {
namespace {

// A wall facing the camera at depth z (no colour: the shaded depth background), and a frame
// result with one fitted sphere of radius r on the optical axis at depth `centre_z`, with
// one grasp at its centre approaching along +z (away from the camera), closing along x.
struct KnownScene {
  Capacities capacities;
  Intrinsics intrinsics;
  OrganizedCloud cloud;
  FrameResult frame;
  double radius{0.05};
  double centre_z{0.8};

  explicit KnownScene(double wall_z) : cloud(640, 480, /*with_rgb=*/false), frame(capacities) {
    intrinsics.fx = 580.0;
    intrinsics.fy = 560.0;
    intrinsics.cx = 330.0;
    intrinsics.cy = 250.0;
    for (int v = 0; v < 480; ++v) {
      for (int u = 0; u < 640; ++u) {
        cloud.at(u, v) = intrinsics.Unproject(u, v, wall_z).cast<float>();
      }
    }
    frame.width = 640;
    frame.height = 480;
    frame.organized = true;
    frame.object_count = 1;
    DetectedObject& o = frame.objects[0];
    o.id = 0;
    o.fit.status = Status::Ok();
    o.fit.sq.shape.a = Eigen::Vector3d::Constant(radius);
    o.fit.sq.shape.e1 = 1.0;
    o.fit.sq.shape.e2 = 1.0;
    o.fit.sq.X_FS = RigidTransform::Identity();
    o.fit.sq.X_FS.translation() = Eigen::Vector3d(0.0, 0.0, centre_z);
    o.sq_F = o.fit.sq;
    Grasp& g = o.grasps.grasps[0];
    g.position_F = Eigen::Vector3d(0.0, 0.0, centre_z);
    g.approach_F = Eigen::Vector3d::UnitZ();
    g.closing_F = Eigen::Vector3d::UnitX();
    g.pregrasp_F = g.position_F - 0.1 * g.approach_F;
    g.width = 2.0 * radius;
    g.opening = 2.0 * radius + 0.02;
    g.score = 0.9;
    o.grasps.count = 1;
    o.grasps.status = Status::Ok();
    frame.best_object = 0;
    frame.best_grasp = 0;
  }

  // Semi-axes of the sphere's silhouette (an ellipse about the principal point): the cone
  // of half-angle asin(r / z) through the image plane.
  Eigen::Vector2d SilhouetteAxes() const {
    const double t = radius / std::sqrt(centre_z * centre_z - radius * radius);
    return {intrinsics.fx * t, intrinsics.fy * t};
  }
};

bool NearColour(const draw::Image& image, double u, double v, Rgb colour, int within) {
  const int cu = static_cast<int>(std::lround(u));
  const int cv = static_cast<int>(std::lround(v));
  for (int dv = -within; dv <= within; ++dv) {
    for (int du = -within; du <= within; ++du) {
      if (image.Inside(cu + du, cv + dv) && image.at(cu + du, cv + dv) == colour) return true;
    }
  }
  return false;
}

Rgb Lighter(Rgb c) {
  return {static_cast<std::uint8_t>((c.r + 255) / 2), static_cast<std::uint8_t>((c.g + 255) / 2),
          static_cast<std::uint8_t>((c.b + 255) / 2)};
}

TEST(OverlayTest, OutlineOfAKnownSuperquadricPassesThroughItsProjectedSilhouette) {
  KnownScene scene(/*wall_z=*/1.2);
  draw::OverlayRenderer renderer(scene.capacities, GripperOptions{});
  ASSERT_TRUE(renderer.Render(scene.cloud, scene.frame, scene.intrinsics, {}).ok());
  const draw::Image& image = renderer.image();
  ASSERT_EQ(image.width(), 640);
  ASSERT_EQ(image.height(), 480);
  const Eigen::Vector2d axes = scene.SilhouetteAxes();
  const Rgb outline = draw::ObjectColor(0);
  // Every 10 degrees of the silhouette there is outline within 2 px ...
  for (int deg = 0; deg < 360; deg += 10) {
    const double t = deg * kPi / 180.0;
    const double u = scene.intrinsics.cx + axes.x() * std::cos(t);
    const double v = scene.intrinsics.cy + axes.y() * std::sin(t);
    EXPECT_TRUE(NearColour(image, u, v, outline, 2)) << deg << " degrees at " << u << "," << v;
  }
  // ... and every outline pixel near the object lies within 2 px of the silhouette.
  int outline_pixels = 0;
  for (int v = 150; v < 350; ++v) {
    for (int u = 230; u < 430; ++u) {
      if (!(image.at(u, v) == outline)) continue;
      ++outline_pixels;
      const double x = (u - scene.intrinsics.cx) / axes.x();
      const double y = (v - scene.intrinsics.cy) / axes.y();
      const double rho = std::hypot(x, y);
      const double off_px = std::abs(rho - 1.0) * std::min(axes.x(), axes.y());
      EXPECT_LE(off_px, 2.0) << u << "," << v;
    }
  }
  EXPECT_GT(outline_pixels, 150);
}

TEST(OverlayTest, GripperIsDrawnAtTheProjectedGraspPosition) {
  KnownScene scene(/*wall_z=*/1.2);
  // Move the grasp off the sphere's centre, so that only the gripper marks its position.
  Grasp& g = scene.frame.objects[0].grasps.grasps[0];
  g.position_F = Eigen::Vector3d(0.12, -0.06, 0.9);
  g.pregrasp_F = g.position_F - 0.1 * g.approach_F;
  draw::OverlayRenderer renderer(scene.capacities, GripperOptions{});
  ASSERT_TRUE(renderer.Render(scene.cloud, scene.frame, scene.intrinsics, {}).ok());
  const draw::Image& image = renderer.image();
  const Eigen::Vector2d tcp = scene.intrinsics.Project(g.position_F);
  // The TCP ring (radius 5 px for the best grasp) all around the projected position.
  int on_ring = 0;
  for (int deg = 0; deg < 360; deg += 30) {
    const double t = deg * kPi / 180.0;
    on_ring += NearColour(image, tcp.x() + 5.0 * std::cos(t), tcp.y() + 5.0 * std::sin(t),
                          draw::kBestGraspColor, 1)
                   ? 1
                   : 0;
  }
  EXPECT_EQ(on_ring, 12);
  // The fingers: each finger's pad centre (TCP -+ opening / 2 along closing) is on a
  // drawn box edge within 2 px... seen head-on, the pad is a rectangle around that point.
  for (const double side : {-1.0, 1.0}) {
    const Eigen::Vector3d pad = g.position_F + side * (0.5 * g.opening) * g.closing_F;
    const Eigen::Vector2d uv = scene.intrinsics.Project(pad);
    EXPECT_TRUE(NearColour(image, uv.x(), uv.y(), draw::kBestGraspColor, 2)) << side;
  }
  // Nothing green far from the gripper (the palm is 130 mm x 60 mm at about 0.8 m).
  for (int v = 0; v < 480; v += 4) {
    for (int u = 0; u < 640; u += 4) {
      if (!(image.at(u, v) == draw::kBestGraspColor) || v < 14) continue;
      EXPECT_LT((Eigen::Vector2d(u, v) - tcp).norm(), 140.0) << u << "," << v;
    }
  }
}

TEST(OverlayTest, OutlineBehindMeasuredSurfacesIsLighter) {
  KnownScene scene(/*wall_z=*/0.6);  // a wall in front of the sphere hides it
  scene.frame.best_object = -1;
  scene.frame.objects[0].grasps.count = 0;
  scene.frame.objects[0].grasps.status = Status::Error(StatusCode::kNotFound, "no grasp: test");
  draw::OverlayRenderer renderer(scene.capacities, GripperOptions{});
  ASSERT_TRUE(renderer.Render(scene.cloud, scene.frame, scene.intrinsics, {}).ok());
  const draw::Image& image = renderer.image();
  int solid = 0;
  int light = 0;
  for (int v = 150; v < 350; ++v) {
    for (int u = 230; u < 430; ++u) {
      solid += image.at(u, v) == draw::ObjectColor(0) ? 1 : 0;
      light += image.at(u, v) == Lighter(draw::ObjectColor(0)) ? 1 : 0;
    }
  }
  EXPECT_EQ(solid, 0);
  EXPECT_GT(light, 40);
}

TEST(OverlayTest, SameFrameGivesTheSameBytes) {
  KnownScene scene(/*wall_z=*/1.2);
  draw::OverlayRenderer renderer(scene.capacities, GripperOptions{});
  io::PngWriter writer(640, 480);
  ASSERT_TRUE(renderer.Render(scene.cloud, scene.frame, scene.intrinsics, {}).ok());
  ASSERT_TRUE(writer.Encode(640, 480, renderer.image().data()).ok());
  const std::string first(writer.bytes());
  draw::OverlayRenderer other(scene.capacities, GripperOptions{});
  ASSERT_TRUE(other.Render(scene.cloud, scene.frame, scene.intrinsics, {}).ok());
  ASSERT_TRUE(writer.Encode(640, 480, other.image().data()).ok());
  EXPECT_EQ(std::string(writer.bytes()), first);
  // The arena writer gives EncodePngRgb's bytes, and they decode to the image.
  const std::vector<Rgb> pixels(other.image().data(), other.image().data() + 640 * 480);
  EXPECT_EQ(io::EncodePngRgb(640, 480, pixels), first);
  const io::PngImage decoded = io::DecodePng(first, "overlay");
  EXPECT_EQ(decoded.width, 640);
  EXPECT_EQ(decoded.height, 480);
  EXPECT_EQ(decoded.channels, 3);
  EXPECT_EQ(decoded.at(330, 250, 1), pixels[250 * 640 + 330].g);
}

TEST(OverlayTest, RecoversTheIntrinsicsOfAnOrganizedCloud) {
  KnownScene scene(/*wall_z=*/1.0);
  Intrinsics k;
  ASSERT_TRUE(draw::RecoverIntrinsics(scene.cloud, &k).ok());
  EXPECT_NEAR(k.fx, 580.0, 1e-3);
  EXPECT_NEAR(k.fy, 560.0, 1e-3);
  EXPECT_NEAR(k.cx, 330.0, 1e-3);
  EXPECT_NEAR(k.cy, 250.0, 1e-3);
  OrganizedCloud line(100, 1, false);
  EXPECT_EQ(draw::RecoverIntrinsics(line, &k).code(), StatusCode::kDegenerate);
}

TEST(OverlayTest, RecoversTheDifferentIntrinsicsOfTheSharedRealClouds) {
  Intrinsics k;
  const io::PcdData milk = io::ReadPcdFile(SharedData("milk_cartoon_all_small_clorox.pcd"));
  ASSERT_TRUE(draw::RecoverIntrinsics(milk.cloud, &k).ok());
  EXPECT_NEAR(k.fx, 525.0, 1.0);
  EXPECT_NEAR(k.fy, 525.0, 1.0);
  EXPECT_NEAR(k.cx, 319.5, 1.0);
  EXPECT_NEAR(k.cy, 239.5, 1.0);
  const io::PcdData mug = io::ReadPcdFile(SharedData("table_scene_mug_stereo_textured.pcd"));
  ASSERT_TRUE(draw::RecoverIntrinsics(mug.cloud, &k).ok());
  EXPECT_NEAR(k.fx, 964.0, 10.0);
  EXPECT_NEAR(k.cx, 320.0, 5.0);
  EXPECT_NEAR(k.cy, 223.0, 5.0);
}

TEST(OverlayTest, SnapshotOfAPipelineFrameAllocatesNothing) {
  SceneOptions so;
  so.objects = 5;
  Scene scene;
  ASSERT_TRUE(MakeScene(so, CameraPose{}, 3, &scene).ok());
  SceneRenderer scene_renderer(static_cast<int>(scene.objects.size()));
  SensorFrame sensor(scene.intrinsics, static_cast<int>(scene.objects.size()));
  ASSERT_TRUE(scene_renderer.Render(scene, SensorOptions{}, 3, &sensor).ok());
  PipelineOptions po;
  po.camera.has_extrinsics = true;
  po.camera.X_WC = scene.X_WC;
  Pipeline pipeline(po);
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(sensor.cloud, &frame).ok()) << frame.status.reason();
  ASSERT_GE(frame.best_object, 0);
  const std::vector<draw::RejectedGrasp> rejected = draw::ReplanRejected(po, frame);
  EXPECT_FALSE(rejected.empty());

  draw::OverlayRenderer renderer(po.capacities, po.gripper);
  io::PngWriter writer(po.capacities.frame_width, po.capacities.frame_height);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("sqgrasp_snapshot_" + std::to_string(::getpid()) + ".png"))
                               .string();
  draw::OverlayOptions options;
  options.rejected = true;
  options.timing = true;
  const draw::Image& image = renderer.image();
  // Twice: the first snapshot is the measured one too (nothing is warmed up).
  for (int round = 0; round < 2; ++round) {
    AllocationScope scope;
    ASSERT_TRUE(renderer
                    .Render(sensor.cloud, frame, scene.intrinsics, options, rejected.data(),
                            static_cast<int>(rejected.size()))
                    .ok());
    const Status written =
        writer.WriteFile(path.c_str(), image.width(), image.height(), image.data());
    EXPECT_EQ(scope.count(), 0u) << "round " << round;
    ASSERT_TRUE(written.ok()) << written.reason();
  }
  EXPECT_LT(writer.arena_high_water(), writer.arena_capacity());
  const io::PngImage read = io::ReadPngFile(path);
  EXPECT_EQ(read.width, 640);
  EXPECT_EQ(read.height, 480);
  std::filesystem::remove(path);
  // A path that cannot be written is a Status, not a crash.
  EXPECT_FALSE(writer.WriteFile("/nonexistent/dir/x.png", 640, 480, image.data()).ok());
}

}  // namespace
}  // namespace sqgrasp::testing
