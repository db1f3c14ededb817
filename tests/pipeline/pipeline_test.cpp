// The perception pipeline end to end: synthetic tables with known objects, frames with no
// plane or no points, unorganized input, determinism, no allocation per frame, and the
// real clouds of ../shared/data (support plane and objects as their README describes).
#include "sqgrasp/pipeline/pipeline.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>

#include "alloc_counter.hpp"
#include "perceived_scene.hpp"
#include "perception_fixtures.hpp"
#include "shared_data.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/io/pcd.hpp"

namespace sqgrasp::testing {
namespace {

// Three objects standing apart: a box, a cylinder and a sphere.
Rendered ThreeObjects(double noise = 1.4e-3) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(-0.15, 0.0, 0.4, Eigen::Vector3d(0.10, 0.06, 0.16), 1);
  scene.AddCylinder(0.05, 0.05, 0.035, 0.12, 2);
  scene.AddSphere(0.2, -0.05, 0.04, 3);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 45.0), noise);
  return r;
}

TEST(PipelineTest, FindsThreeObjectsWithPoses) {
  const Rendered r = ThreeObjects();
  FrameResult frame;
  const auto pipeline = PerceiveFromCamera(r.cloud, r.X_WC, &frame);
  ASSERT_TRUE(frame.output_in_world);
  EXPECT_LT(AngleBetween(frame.plane_F.n, Eigen::Vector3d::UnitZ()), 0.005);
  EXPECT_NEAR(frame.plane_F.d, 0.0, 3e-3);
  ASSERT_EQ(frame.object_count, 3);
  // Footprint centres in the world: box (-0.15, 0, 0.08), cylinder (0.05, 0.05, 0.06),
  // sphere (0.2, -0.05, 0.04).
  const Eigen::Vector3d truth[3] = {{-0.15, 0.0, 0.08}, {0.05, 0.05, 0.06}, {0.2, -0.05, 0.04}};
  for (int t = 0; t < 3; ++t) {
    double best = 1e9;
    int k_best = -1;
    for (int k = 0; k < frame.object_count; ++k) {
      const double e = (frame.objects[k].X_FO.translation() - truth[t]).norm();
      if (e < best) best = e, k_best = k;
    }
    EXPECT_LT(best, 0.02) << "object " << t;
    const DetectedObject& o = frame.objects[k_best];
    EXPECT_TRUE(o.status.ok()) << o.status.reason();
    EXPECT_EQ(o.cloud.total, o.cloud.visible + o.mirror.mirrored);
    EXPECT_GT(o.mirror.mirrored, 0);
    EXPECT_TRUE(IsRotation(o.X_FO.linear(), 1e-6));
    EXPECT_LT(AngleBetween(o.X_FO.linear().col(2), Eigen::Vector3d::UnitZ()), 0.005);
    const double iou = testing::IoU(frame.segment.labels, k_best, r.labels, t + 1);
    EXPECT_GT(iou, 0.85) << "object " << t;
  }
  // The box's height and footprint.
  double best = 1e9;
  int box = 0;
  for (int k = 0; k < frame.object_count; ++k) {
    const double e = (frame.objects[k].X_FO.translation() - truth[0]).norm();
    if (e < best) best = e, box = k;
  }
  EXPECT_NEAR(frame.objects[box].pose.extent.z(), 0.16, 0.006);
  EXPECT_NEAR(frame.objects[box].pose.extent.x(), 0.10, 0.01);
}

TEST(PipelineTest, AllNanFrameGivesReason) {
  OrganizedCloud cloud(640, 480, false);
  Pipeline pipeline{PipelineOptions{}};
  FrameResult frame = pipeline.MakeResult();
  const Status s = pipeline.ProcessFrame(cloud, &frame);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(frame.plane.found);
  EXPECT_EQ(frame.object_count, 0);
  EXPECT_NE(std::string(s.reason()).find("no support plane"), std::string::npos) << s.reason();
}

TEST(PipelineTest, EmptyTableGivesNoObjectsReason) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 45.0), 1.4e-3);
  Pipeline pipeline{PipelineOptions{}};
  FrameResult frame = pipeline.MakeResult();
  const Status s = pipeline.ProcessFrame(r.cloud, &frame);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(frame.plane.found);
  EXPECT_EQ(frame.object_count, 0);
  EXPECT_NE(std::string(s.reason()).find("no objects"), std::string::npos) << s.reason();
}

TEST(PipelineTest, DeterministicAndAllocationFree) {
  const Rendered r = ThreeObjects();
  Pipeline pipeline{PipelineOptions{}};
  FrameResult a = pipeline.MakeResult();
  FrameResult b = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(r.cloud, &a).ok());
  {
    testing::AllocationScope scope;
    const Status s = pipeline.ProcessFrame(r.cloud, &b);
    EXPECT_EQ(scope.count(), 0u);
    ASSERT_TRUE(s.ok());
  }
  ASSERT_EQ(a.object_count, b.object_count);
  EXPECT_EQ(a.plane.plane.d, b.plane.plane.d);
  EXPECT_EQ(std::memcmp(a.segment.labels, b.segment.labels, sizeof(std::int32_t) * r.cloud.size()),
            0);
  for (int k = 0; k < a.object_count; ++k) {
    EXPECT_EQ(a.objects[k].pixel_count, b.objects[k].pixel_count);
    EXPECT_EQ(a.objects[k].cloud.total, b.objects[k].cloud.total);
    EXPECT_TRUE(a.objects[k].pose.X_CO.matrix() == b.objects[k].pose.X_CO.matrix());
    EXPECT_EQ(std::memcmp(a.objects[k].cloud.points.data(), b.objects[k].cloud.points.data(),
                          sizeof(Point3f) * a.objects[k].cloud.total),
              0);
  }
}

TEST(PipelineTest, UnorganizedInputIsOneObject) {
  TestScene scene;
  scene.AddTable(0.6, 0.4);
  scene.AddBox(0.0, 0.0, 0.3, Eigen::Vector3d(0.1, 0.06, 0.15), 1);
  Rendered r = RenderFrom(scene, Orbit(Eigen::Vector3d::Zero(), 0.9, 45.0), 1.4e-3);
  OrganizedCloud flat(static_cast<int>(r.cloud.size()), 1, false);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) flat[i] = r.cloud[i];
  Config config;
  config.pipeline.camera.has_extrinsics = true;
  config.pipeline.camera.X_WC = r.X_WC;
  Pipeline pipeline(config.pipeline);
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(flat, &frame).ok()) << frame.status.reason();
  ASSERT_EQ(frame.object_count, 1);
  EXPECT_FALSE(frame.objects[0].has_bbox);
  EXPECT_NE(std::string(frame.segment.status.reason()).find("unorganized"), std::string::npos);
  EXPECT_LT((frame.objects[0].X_FO.translation() - Eigen::Vector3d(0, 0, 0.075)).norm(), 0.01);
  EXPECT_NEAR(frame.objects[0].pose.extent.z(), 0.15, 0.006);
}

TEST(PipelineTest, FrameLargerThanCapacitiesIsRejected) {
  Config config;
  config.pipeline.capacities.frame_width = 320;
  config.pipeline.capacities.frame_height = 240;
  Pipeline pipeline(config.pipeline);
  FrameResult frame = pipeline.MakeResult();
  OrganizedCloud cloud(640, 480, false);
  EXPECT_EQ(pipeline.ProcessFrame(cloud, &frame).code(), StatusCode::kCapacityExceeded);
}

TEST(PipelineTest, ShippedConfigHasThePerceptionDefaults) {
  const Config file = io::LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml");
  const Config def;
  EXPECT_EQ(file.pipeline.plane.distance_threshold, def.pipeline.plane.distance_threshold);
  EXPECT_EQ(file.pipeline.plane.min_inliers, def.pipeline.plane.min_inliers);
  EXPECT_EQ(file.pipeline.plane.max_tilt_deg, def.pipeline.plane.max_tilt_deg);
  EXPECT_LT((file.pipeline.plane.prior_normal_C - def.pipeline.plane.prior_normal_C).norm(), 1e-12);
  EXPECT_EQ(file.pipeline.plane.seed, def.pipeline.plane.seed);
  EXPECT_EQ(file.pipeline.normals.smoothing_radius, def.pipeline.normals.smoothing_radius);
  EXPECT_EQ(file.pipeline.normals.max_depth_step, def.pipeline.normals.max_depth_step);
  EXPECT_EQ(file.pipeline.segment.max_depth_step, def.pipeline.segment.max_depth_step);
  EXPECT_EQ(file.pipeline.segment.concavity_tolerance_deg,
            def.pipeline.segment.concavity_tolerance_deg);
  EXPECT_EQ(file.pipeline.segment.min_region_pixels, def.pipeline.segment.min_region_pixels);
  EXPECT_EQ(file.pipeline.segment.merge_part_fraction, def.pipeline.segment.merge_part_fraction);
  EXPECT_EQ(file.pipeline.segment.merge_gap, def.pipeline.segment.merge_gap);
  EXPECT_EQ(file.pipeline.segment.fragment_base_height, def.pipeline.segment.fragment_base_height);
  EXPECT_EQ(file.pipeline.workspace.min_height, def.pipeline.workspace.min_height);
  EXPECT_EQ(file.pipeline.workspace.base_height, def.pipeline.workspace.base_height);
  EXPECT_EQ(file.pipeline.workspace.max_range, def.pipeline.workspace.max_range);
  EXPECT_EQ(file.pipeline.workspace.footprint_margin, def.pipeline.workspace.footprint_margin);
  EXPECT_EQ(file.pipeline.outliers.voxel_size, def.pipeline.outliers.voxel_size);
  EXPECT_EQ(file.pipeline.outliers.min_neighbors, def.pipeline.outliers.min_neighbors);
  EXPECT_EQ(file.pipeline.outliers.max_points, def.pipeline.outliers.max_points);
  EXPECT_EQ(file.pipeline.plane.refine_stride, def.pipeline.plane.refine_stride);
  EXPECT_EQ(file.pipeline.pose.centre, def.pipeline.pose.centre);
  EXPECT_EQ(file.pipeline.mirror.method, def.pipeline.mirror.method);
  // And a bad value names its key.
  try {
    (void)io::LoadConfigText("segment:\n  min_region_pixels: 0\n", "t.yaml");
    FAIL();
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("segment.min_region_pixels"), std::string::npos);
  }
}

TEST(PipelineTest, ReachCropsFarPointsAndLeavesObjectsOutsideUngrasped) {
  const Rendered r = ThreeObjects();
  // World frame: box at x = -0.15 (its footprint spans x -0.2 to -0.1), cylinder at 0.05,
  // sphere at 0.2. The reach starts at x = -0.05.
  PipelineOptions po;
  po.camera.has_extrinsics = true;
  po.camera.X_WC = r.X_WC;
  po.workspace.reach.box = true;
  po.workspace.reach.box_min_F = Eigen::Vector3d(-0.05, -0.5, -0.1);
  po.workspace.reach.box_max_F = Eigen::Vector3d(0.5, 0.5, 0.5);
  // A small margin crops the box's points before segmentation: two objects.
  po.workspace.reach.margin = 0.02;
  {
    Pipeline pipeline(po);
    FrameResult frame = pipeline.MakeResult();
    ASSERT_TRUE(pipeline.ProcessFrame(r.cloud, &frame).ok()) << frame.status.reason();
    ASSERT_EQ(frame.object_count, 2);
    for (int k = 0; k < 2; ++k) {
      EXPECT_TRUE(frame.objects[k].in_reach);
      EXPECT_GT(frame.objects[k].X_FO.translation().x(), 0.0);
    }
    EXPECT_GE(frame.best_object, 0);
  }
  // A margin beyond the box keeps it: segmented, fitted, reported out of reach, no grasp.
  po.workspace.reach.margin = 0.3;
  Pipeline pipeline(po);
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(r.cloud, &frame).ok()) << frame.status.reason();
  ASSERT_EQ(frame.object_count, 3);
  int outside = 0;
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    const bool is_box = o.X_FO.translation().x() < -0.1;
    EXPECT_EQ(o.in_reach, !is_box) << k;
    if (is_box) {
      ++outside;
      EXPECT_TRUE(o.fit.status.ok());
      EXPECT_EQ(o.grasps.count, 0);
      EXPECT_EQ(std::string(o.grasps.status.reason()).rfind("out_of_reach: centre (", 0), 0u)
          << o.grasps.status.reason();
      EXPECT_NE(frame.best_object, k);
    }
  }
  EXPECT_EQ(outside, 1);
  ASSERT_GE(frame.best_object, 0);
  EXPECT_TRUE(frame.objects[frame.best_object].in_reach);
  // And a ball around a base beside the sphere: only the sphere (at 0.2, -0.05) is in reach.
  po.workspace.reach.box = false;
  po.workspace.reach.radius = 0.1;
  po.workspace.reach.centre_F = Eigen::Vector3d(0.25, -0.05, 0.0);
  po.workspace.reach.margin = 0.5;
  Pipeline ball(po);
  frame = ball.MakeResult();
  ASSERT_TRUE(ball.ProcessFrame(r.cloud, &frame).ok());
  ASSERT_EQ(frame.object_count, 3);
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    EXPECT_EQ(o.in_reach, o.X_FO.translation().x() > 0.15) << k;
  }
}

// ---- real clouds ----

io::PcdData ReadData(const char* name) { return io::ReadPcdFile(testing::SharedData(name)); }

TEST(PipelineRealData, MilkSceneFloorAndThreeObjects) {
  const io::PcdData pcd = ReadData("milk_cartoon_all_small_clorox.pcd");
  Pipeline pipeline{PipelineOptions{}};
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(pcd.cloud, &frame).ok()) << frame.status.reason();
  // README: n = (0.008, -0.823, -0.569), d = 0.463, about 195,000 inliers.
  EXPECT_LT(AngleBetween(frame.plane.plane.n, Eigen::Vector3d(0.008, -0.823, -0.569)), 0.01);
  EXPECT_NEAR(frame.plane.plane.d, 0.463, 0.005);
  EXPECT_NEAR(frame.plane.inliers, 195000, 10000);
  int large = 0, small = 0;
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    if (o.pose.X_CO.translation().norm() > 1.2) continue;
    if (o.pixel_count >= 5000) {
      ++large;
      // 0.21 to 0.26 m tall, footprints about 0.05 to 0.13 m.
      EXPECT_GT(o.pose.extent.z(), 0.19);
      EXPECT_LT(o.pose.extent.z(), 0.28);
      EXPECT_LT(o.pose.extent.x(), 0.16);
    } else {
      ++small;  // the Clorox handle, separated from its bottle by a depth gap
      EXPECT_LT(o.pixel_count, 1500);
    }
  }
  EXPECT_EQ(large, 3);
  EXPECT_LE(small, 1);
}

TEST(PipelineRealData, MugSceneTableNotWallAndOneMug) {
  const io::PcdData pcd = ReadData("table_scene_mug_stereo_textured.pcd");
  Pipeline pipeline{PipelineOptions{}};
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(pcd.cloud, &frame).ok()) << frame.status.reason();
  // README: n = (0.016, -0.838, -0.546), d = 0.529.
  EXPECT_LT(AngleBetween(frame.plane.plane.n, Eigen::Vector3d(0.016, -0.838, -0.546)), 0.01);
  EXPECT_NEAR(frame.plane.plane.d, 0.529, 0.005);
  ASSERT_EQ(frame.object_count, 1);
  const DetectedObject& mug = frame.objects[0];
  // About 15,700 points, 0.11 m tall, footprint about 0.12 x 0.09 m with the handle.
  EXPECT_GT(mug.pixel_count, 12000);
  EXPECT_LT(mug.pixel_count, 17000);
  EXPECT_NEAR(mug.pose.extent.z(), 0.11, 0.015);
  EXPECT_NEAR(mug.pose.extent.x(), 0.12, 0.02);
}

TEST(PipelineRealData, MugSceneBoundedSubsetKeepsThePoseOfTheWholeCloud) {
  // The mug's 16,000 pixels: the default looks at an even 8,192 of them (and its silhouette
  // for the hull); the pose is that of the whole cloud within a few millimetres and, the
  // footprint being nearly round (the yaw of its rectangle is poorly conditioned: 2.4
  // degrees apart here), within 3 degrees of yaw.
  const io::PcdData pcd = ReadData("table_scene_mug_stereo_textured.pcd");
  PipelineOptions whole_options;
  whole_options.outliers.max_points = 0;
  Pipeline bounded{PipelineOptions{}}, whole{whole_options};
  FrameResult a = bounded.MakeResult(), b = whole.MakeResult();
  ASSERT_TRUE(bounded.ProcessFrame(pcd.cloud, &a).ok()) << a.status.reason();
  ASSERT_TRUE(whole.ProcessFrame(pcd.cloud, &b).ok()) << b.status.reason();
  ASSERT_EQ(a.object_count, 1);
  ASSERT_EQ(b.object_count, 1);
  const DetectedObject& mug = a.objects[0];
  const DetectedObject& ref = b.objects[0];
  EXPECT_LE(mug.cloud.visible, PipelineOptions{}.outliers.max_points);
  EXPECT_GT(ref.cloud.visible, 12000);
  EXPECT_GT(mug.outliers.silhouette_count, 0);
  EXPECT_LT((mug.pose.extent - ref.pose.extent).cwiseAbs().maxCoeff(), 0.004);
  EXPECT_LT((mug.pose.X_CO.translation() - ref.pose.X_CO.translation()).norm(), 0.004);
  EXPECT_LT(AngleBetween(mug.pose.X_CO.linear().col(0), ref.pose.X_CO.linear().col(0)),
            3.0 * kPi / 180);
}

TEST(PipelineRealData, ShippedReachCountsEveryLabelledMosdObjectInReach) {
  const Config config = io::LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml");
  Pipeline pipeline(config.pipeline);
  FrameResult frame = pipeline.MakeResult();
  for (const char* scene : {"mosd/learn0.pcd", "mosd/test57.pcd"}) {
    const io::PcdData pcd = ReadData(scene);
    ASSERT_TRUE(pipeline.ProcessFrame(pcd.cloud, &frame).ok()) << scene;
    int labelled = 0;
    for (int k = 0; k < frame.object_count; ++k) {
      const DetectedObject& o = frame.objects[k];
      int on_object = 0;
      for (int i = 0; i < o.pixel_count; ++i) on_object += pcd.labels[o.pixels[i]] >= 20;
      if (2 * on_object < o.pixel_count) continue;
      ++labelled;
      EXPECT_TRUE(o.in_reach) << scene << " object " << k;
    }
    EXPECT_GE(labelled, 2) << scene;
  }
}

TEST(PipelineRealData, ReachInTheCameraFrameKeepsTheMilkSceneBestGraspNear) {
  // Without extrinsics the reach is in the camera frame: a box up to 1.3 m ahead crops the
  // floor clutter beyond 1.5 m (margin 0.2), reports what is left of it out of reach and
  // keeps the three objects at 0.7-0.8 m.
  const io::PcdData pcd = ReadData("milk_cartoon_all_small_clorox.pcd");
  PipelineOptions po;
  po.workspace.reach.box = true;
  po.workspace.reach.box_min_F = Eigen::Vector3d(-1.0, -1.0, 0.0);
  po.workspace.reach.box_max_F = Eigen::Vector3d(1.0, 1.0, 1.3);
  po.workspace.reach.margin = 0.2;
  Pipeline pipeline(po);
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(pcd.cloud, &frame).ok());
  int large = 0;
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    const double z = o.pose.X_CO.translation().z();
    EXPECT_LT(z, 1.5) << k;  // nothing beyond the margin
    EXPECT_EQ(o.in_reach, z <= 1.3) << k;
    large += o.pixel_count >= 5000;
  }
  EXPECT_EQ(large, 3);
  // The best grasp is on one of the three (the "all" bottle), not on the floor clutter.
  ASSERT_GE(frame.best_object, 0);
  EXPECT_GE(frame.objects[frame.best_object].pixel_count, 5000);
}

TEST(PipelineRealData, RealFrameDoesNotAllocate) {
  const io::PcdData pcd = ReadData("milk_cartoon_all_small_clorox.pcd");
  Pipeline pipeline{PipelineOptions{}};
  FrameResult frame = pipeline.MakeResult();
  ASSERT_TRUE(pipeline.ProcessFrame(pcd.cloud, &frame).ok());
  testing::AllocationScope scope;
  const Status s = pipeline.ProcessFrame(pcd.cloud, &frame);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
}

}  // namespace
}  // namespace sqgrasp::testing
