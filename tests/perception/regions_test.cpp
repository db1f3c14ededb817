// The region pass after segmentation, on the synthetic Kinect: a box on a box splits into
// two (it is one segment without the pass), also yawed against the lower box with the
// lower box whole; a tall box touching a lower one splits, also behind it; one box (in
// two colours), a mug seen from above, a cylinder and a lying cylinder beside a low box
// stay whole; pieces of a cylinder split by a box in front are one object after the pass, two
// objects behind one occluder stay two; the pieces of a book that a box standing across it
// cuts apart are one object (no allocation, the same output again), two boxes beside a tall
// box on the table stay apart; disabled, nothing changes; no allocation, the same output
// every run; bad options are refused.
#include "sqgrasp/perception/regions.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "alloc_counter.hpp"
#include "kinect_scene.hpp"

namespace sqgrasp {
namespace {

// The stages up to segmentation, then the region pass, each workspace built once.
struct Stages : testing::SegmentStages {
  RegionOptions region_options;
  RegionWorkspace region_ws{640, 480, 32};
  int segmented{0};  // objects before the region pass
  RegionResult regions;

  Status Run(const OrganizedCloud& cloud) {
    const Status s = SegmentStages::Run(cloud);
    if (!s.ok()) return s;
    segmented = segment.object_count;
    return RunRegions(region_options, RegionInput{&cloud, &normals, &plane.plane}, region_ws,
                      &segment, &regions);
  }
  // After Run(): segments `cloud` again (then `segments` objects, when given) and runs the
  // region pass on it once more, expecting no allocation in the pass.
  Status RegionsAgainCountingAllocations(const OrganizedCloud& cloud, int segments = -1) {
    EXPECT_TRUE(RunSegment(segment_options, Input(cloud), segment_ws, &segment).ok());
    if (segments >= 0) {
      EXPECT_EQ(segment.object_count, segments);
    }
    testing::AllocationScope scope;
    const Status s = RunRegions(region_options, RegionInput{&cloud, &normals, &plane.plane},
                                region_ws, &segment, &regions);
    EXPECT_EQ(scope.count(), 0u);
    return s;
  }
};

// A table with objects seen by the synthetic Kinect (calibrated defaults), ground truth.
struct KinectScene : testing::KinectScene {
  Status Render(double distance, double elevation_deg, double yaw_deg, std::uint64_t seed = 1) {
    return testing::KinectScene::Render(distance, elevation_deg, yaw_deg, SensorOptions{}, seed);
  }
  // Every object's pixels in the first object's colour (shading kept as the chromaticity
  // of that colour): the region pass must decide from the geometry.
  void OneColour() {
    OrganizedCloud& c = frame.cloud;
    const Rgb to{180, 150, 90};
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (frame.labels[i] < 1) continue;
      const Rgb& was = c.rgb(i);
      const double shade = (was.r + was.g + was.b) / (3.0 * 255.0);
      c.rgb(i) =
          Rgb{static_cast<std::uint8_t>(to.r * shade), static_cast<std::uint8_t>(to.g * shade),
              static_cast<std::uint8_t>(to.b * shade)};
    }
  }
};

// A box of half extents `lower` on the table at the centre, turned by `yaw`, with a box of
// half extents `upper` standing on its top, turned the same.
KinectScene BoxOnABox(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper, double yaw) {
  KinectScene ks;
  ks.AddBox(lower, 0.0, 0.0, yaw);
  ks.AddBox(upper, 0.0, 0.0, yaw, 2.0 * lower.z());
  return ks;
}

// A 10 x 10 x 8 cm box with an 11.6 x 6 x 5 cm box on it: the upper overhangs the lower's
// left and right faces by 8 mm (no depth step, parallel normals: region growing crosses).
KinectScene StackedBoxes() {
  return BoxOnABox(Eigen::Vector3d(0.05, 0.05, 0.04), Eigen::Vector3d(0.058, 0.03, 0.025), 0.3);
}

TEST(RegionsTest, BoxOnABoxSplits) {
  int merged = 0;  // views where segmentation alone gives one object
  for (const double elevation : {40.0, 55.0, 70.0}) {
    for (const double yaw : {-20.0, 30.0}) {
      KinectScene ks = StackedBoxes();
      ASSERT_TRUE(ks.Render(0.8, elevation, yaw).ok());
      ks.OneColour();
      Stages st;
      ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
      merged += st.segmented == 1;
      EXPECT_EQ(st.segment.object_count, 2) << elevation << " " << yaw;
      EXPECT_EQ(st.regions.splits, st.segmented == 1 ? 1 : 0) << elevation << " " << yaw;
      EXPECT_GT(ks.BestIoU(st.segment, 0), 0.8) << elevation << " " << yaw;
      EXPECT_GT(ks.BestIoU(st.segment, 1), 0.8) << elevation << " " << yaw;
      // Off: the segmentation as it was.
      Stages off;
      off.region_options.enabled = false;
      ASSERT_TRUE(off.Run(ks.frame.cloud).ok());
      EXPECT_EQ(off.segment.object_count, st.segmented);
      EXPECT_FALSE(off.regions.changed);
    }
  }
  EXPECT_GE(merged, 4);
}

TEST(RegionsTest, BoxOnARotatedBoxLeavesTheLowerWhole) {
  // The upper box yawed against the lower one and off its centre: its footprint's edge
  // crosses the lower box's sides, which stay the lower box's, as does the rim of its top.
  int merged = 0;
  for (const double elevation : {40.0, 55.0, 70.0}) {
    for (const double yaw : {-20.0, 30.0, 150.0}) {
      KinectScene ks;
      ks.AddBox(Eigen::Vector3d(0.06, 0.05, 0.04), 0.0, 0.0, 0.0);
      ks.AddBox(Eigen::Vector3d(0.05, 0.035, 0.03), 0.02, 0.01, 0.7, 0.08);
      ASSERT_TRUE(ks.Render(0.8, elevation, yaw).ok());
      ks.OneColour();
      Stages st;
      ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
      if (st.segmented != 1) continue;
      ++merged;
      EXPECT_EQ(st.segment.object_count, 2) << elevation << " " << yaw;
      EXPECT_GT(ks.BestIoU(st.segment, 0), 0.8) << elevation << " " << yaw;
      EXPECT_GT(ks.BestIoU(st.segment, 1), 0.8) << elevation << " " << yaw;
    }
  }
  EXPECT_GE(merged, 4);
}

TEST(RegionsTest, TallBoxTouchingALowerOneSplits) {
  // Face to face, fronts flush: no depth step and no concave seam seen from the front.
  KinectScene ks;
  ks.AddBox(Eigen::Vector3d(0.04, 0.04, 0.07), -0.04, 0.0, 0.0);
  ks.AddBox(Eigen::Vector3d(0.04, 0.04, 0.035), 0.04, 0.0, 0.0);
  ASSERT_TRUE(ks.Render(0.8, 50.0, 0.0).ok());
  ks.OneColour();
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
  EXPECT_EQ(st.segmented, 1);
  EXPECT_EQ(st.segment.object_count, 2);
  EXPECT_GT(ks.BestIoU(st.segment, 0), 0.8);
  EXPECT_GT(ks.BestIoU(st.segment, 1), 0.8);
}

TEST(RegionsTest, TallBoxBehindALowerOneSplits) {
  // The lower box in front hides the tall one's lower sides: what shows of them, along
  // its footprint's edge, is still the tall box's.
  for (const double yaw : {-30.0, 0.0, 30.0}) {
    KinectScene ks;
    ks.AddBox(Eigen::Vector3d(0.05, 0.04, 0.07), 0.0, 0.04, 0.0);
    ks.AddBox(Eigen::Vector3d(0.05, 0.04, 0.035), 0.0, -0.04, 0.0);
    ASSERT_TRUE(ks.Render(0.8, 45.0, yaw).ok());
    ks.OneColour();
    Stages st;
    ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.segment.object_count, 2) << yaw;
    EXPECT_GT(ks.BestIoU(st.segment, 0), 0.8) << yaw;
    EXPECT_GT(ks.BestIoU(st.segment, 1), 0.8) << yaw;
  }
}

TEST(RegionsTest, OneBoxInTwoColoursStaysOne) {
  KinectScene ks;
  ks.AddBox(Eigen::Vector3d(0.06, 0.04, 0.05), 0.0, 0.0, 0.4);
  ASSERT_TRUE(ks.Render(0.8, 50.0, 10.0).ok());
  OrganizedCloud& c = ks.frame.cloud;
  ASSERT_TRUE(c.has_rgb());
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (ks.frame.labels[i] != 1) continue;
    const bool left = static_cast<int>(i % c.width()) < 320;
    c.rgb(i) = left ? Rgb{200, 40, 40} : Rgb{40, 80, 200};
  }
  Stages st;
  ASSERT_TRUE(st.Run(c).ok()) << st.segment.status.reason();
  EXPECT_EQ(st.segment.object_count, 1);
  EXPECT_EQ(st.regions.splits, 0);
  EXPECT_GT(ks.BestIoU(st.segment, 0), 0.9);
}

TEST(RegionsTest, SingleObjectsStayOne) {
  const MugShape mug = testing::TestMug();
  struct Case {
    ObjectKind kind;
    Shape shape;
    double elevation;
  };
  const Case cases[] = {
      {ObjectKind::kMug, Shape::Mug(mug), 85.0},
      {ObjectKind::kMug, Shape::Mug(mug), 60.0},
      {ObjectKind::kCylinder,
       Shape::Superellipsoid({Eigen::Vector3d(0.035, 0.035, 0.06), 0.1, 1.0}), 60.0},
      {ObjectKind::kCone, Shape::Cone(ConeShape{}), 50.0},
  };
  for (const Case& c : cases) {
    KinectScene ks;
    ks.Add(c.kind, c.shape, 0.0, 0.0, 0.4);
    ASSERT_TRUE(ks.Render(0.8, c.elevation, 0.0).ok());
    Stages st;
    ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.regions.splits, 0) << static_cast<int>(c.kind) << " " << c.elevation;
    EXPECT_EQ(st.segment.object_count, st.segmented);
  }
}

TEST(RegionsTest, LyingCylinderBesideALowBoxStaysWhole) {
  // A cylinder on its side (its top a curved strip) touching a flat box lower than it.
  for (const double elevation : {35.0, 55.0, 75.0}) {
    KinectScene ks;
    ks.Add(ObjectKind::kCylinder,
           Shape::Superellipsoid({Eigen::Vector3d(0.04, 0.04, 0.08), 0.1, 1.0}), 0.0, 0.0, 0.0);
    SceneObject& lying = ks.scene.objects.back();
    lying.X_WO.linear() = Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    lying.X_WO.translation().z() = ks.scene.table.height + 0.04;
    ks.AddBox(Eigen::Vector3d(0.05, 0.04, 0.015), 0.0, 0.08, 0.0);
    ASSERT_TRUE(ks.Render(0.8, elevation, 20.0).ok());
    ks.OneColour();
    Stages st;
    ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
    EXPECT_GT(ks.BestIoU(st.segment, 0), 0.8) << elevation;
    EXPECT_GT(ks.BestIoU(st.segment, 1), 0.8) << elevation;
    EXPECT_EQ(st.segment.object_count, 2) << elevation;
  }
}

TEST(RegionsTest, CylinderOccludedByABoxInFrontIsOne) {
  KinectScene ks;
  ks.Add(ObjectKind::kCylinder,
         Shape::Superellipsoid({Eigen::Vector3d(0.08, 0.08, 0.07), 0.1, 1.0}), 0.0, 0.12, 0.0);
  ks.AddBox(Eigen::Vector3d(0.015, 0.015, 0.15), 0.0, -0.08, 0.0);  // a post in front
  ASSERT_TRUE(ks.Render(0.9, 30.0, 0.0).ok());
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
  EXPECT_GT(ks.BestIoU(st.segment, 0), 0.9);
  EXPECT_GT(ks.BestIoU(st.segment, 1), 0.8);
  EXPECT_EQ(st.regions.splits, 0);
}

TEST(RegionsTest, TwoObjectsBehindOneOccluderStayTwo) {
  KinectScene ks;
  ks.AddBox(Eigen::Vector3d(0.06, 0.03, 0.06), -0.07, 0.04, 0.0);
  ks.AddBox(Eigen::Vector3d(0.06, 0.03, 0.06), 0.07, 0.12, 0.0);
  ks.AddBox(Eigen::Vector3d(0.015, 0.015, 0.15), 0.0, -0.1, 0.0);
  ASSERT_TRUE(ks.Render(0.9, 35.0, 0.0).ok());
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
  EXPECT_GT(ks.BestIoU(st.segment, 0), 0.85);
  EXPECT_GT(ks.BestIoU(st.segment, 1), 0.85);
}

// A flat box (a book, 24 x 16 x 3 cm) with a box standing across its middle and beyond
// its front and back: the concave line where the upper box meets it cuts the book's top
// on both sides, so segmentation sees the book in two pieces, one either side.
KinectScene BoxAcrossABook() {
  return BoxOnABox(Eigen::Vector3d(0.12, 0.08, 0.015), Eigen::Vector3d(0.04, 0.11, 0.04), 0.0);
}

TEST(RegionsTest, PiecesOfABookUnderABoxJoin) {
  int pieces = 0, joined = 0;  // views with the book in pieces without the join; joined
  for (const double elevation : {35.0, 50.0, 65.0}) {
    for (const double yaw : {0.0, 25.0, 90.0}) {
      KinectScene ks = BoxAcrossABook();
      ASSERT_TRUE(ks.Render(0.8, elevation, yaw).ok());
      Stages st;
      ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
      Stages off;
      off.region_options.join = false;
      ASSERT_TRUE(off.Run(ks.frame.cloud).ok());
      const double book_off = ks.BestIoU(off.segment, 0), book = ks.BestIoU(st.segment, 0);
      if (book_off < 0.8) {
        ++pieces;
        joined += book > 0.9 && st.regions.joins > 0;
      } else {
        EXPECT_EQ(st.regions.joins, 0) << elevation << " " << yaw;
        EXPECT_EQ(st.segment.object_count, off.segment.object_count) << elevation << " " << yaw;
      }
      EXPECT_GE(book, book_off) << elevation << " " << yaw;
      EXPECT_GT(ks.BestIoU(st.segment, 1), 0.9) << elevation << " " << yaw;  // the upper box
    }
  }
  EXPECT_GE(pieces, 6);
  EXPECT_GE(joined, pieces - 1);
}

TEST(RegionsTest, JoinIsAllocationFreeAndRepeatable) {
  KinectScene ks = BoxAcrossABook();
  ASSERT_TRUE(ks.Render(0.8, 50.0, 0.0).ok());
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok());
  ASSERT_EQ(st.regions.joins, 1);
  ASSERT_EQ(st.segment.object_count, 2);
  std::vector<std::int32_t> first(st.segment.labels, st.segment.labels + 640 * 480);
  ASSERT_TRUE(st.RegionsAgainCountingAllocations(ks.frame.cloud, 3).ok());
  EXPECT_EQ(st.regions.joins, 1);
  EXPECT_EQ(std::memcmp(first.data(), st.segment.labels, first.size() * sizeof(std::int32_t)), 0);
  // The joined object's pixels in raster order, labelled with it.
  const ObjectSpan& book = st.segment.objects[0];
  for (int j = 0; j < book.count; ++j) {
    EXPECT_EQ(st.segment.labels[st.segment.pixel_indices[book.offset + j]], 0);
    if (j > 0) {
      EXPECT_LT(st.segment.pixel_indices[book.offset + j - 1],
                st.segment.pixel_indices[book.offset + j]);
    }
  }
}

TEST(RegionsTest, BoxesBesideATallBoxOnTheTableStayApart) {
  // Two boxes of one height either side of a tall box that stands on the table, touching
  // it: their tops are not at the tall box's bottom, nothing rests on them.
  for (const double elevation : {40.0, 60.0}) {
    KinectScene ks;
    ks.AddBox(Eigen::Vector3d(0.04, 0.04, 0.1), 0.0, 0.0, 0.0);
    ks.AddBox(Eigen::Vector3d(0.04, 0.05, 0.03), -0.08, 0.0, 0.0);
    ks.AddBox(Eigen::Vector3d(0.04, 0.05, 0.03), 0.08, 0.0, 0.0);
    ASSERT_TRUE(ks.Render(0.8, elevation, 0.0).ok());
    Stages st;
    ASSERT_TRUE(st.Run(ks.frame.cloud).ok()) << st.segment.status.reason();
    EXPECT_EQ(st.regions.joins, 0) << elevation;
    for (int k = 0; k < 3; ++k) EXPECT_GT(ks.BestIoU(st.segment, k), 0.8) << elevation << " " << k;
  }
}

TEST(RegionsTest, DeterministicAndAllocationFree) {
  KinectScene ks = StackedBoxes();
  ks.Add(ObjectKind::kCylinder,
         Shape::Superellipsoid({Eigen::Vector3d(0.03, 0.03, 0.05), 0.1, 1.0}), -0.15, 0.05, 0.0);
  ASSERT_TRUE(ks.Render(0.8, 55.0, 30.0).ok());
  ks.OneColour();
  Stages st;
  ASSERT_TRUE(st.Run(ks.frame.cloud).ok());
  ASSERT_TRUE(st.regions.changed);
  const int objects = st.segment.object_count;
  std::vector<std::int32_t> first(st.segment.labels, st.segment.labels + 640 * 480);
  ASSERT_TRUE(st.RegionsAgainCountingAllocations(ks.frame.cloud).ok());
  EXPECT_EQ(st.segment.object_count, objects);
  EXPECT_EQ(std::memcmp(first.data(), st.segment.labels, first.size() * sizeof(std::int32_t)), 0);
  // Spans: decreasing size, pixels labelled with their object, bounds around them.
  for (int k = 0; k < st.segment.object_count; ++k) {
    const ObjectSpan& o = st.segment.objects[k];
    if (k > 0) {
      EXPECT_LE(o.count, st.segment.objects[k - 1].count);
    }
    for (int j = 0; j < o.count; ++j) {
      const int i = st.segment.pixel_indices[o.offset + j];
      EXPECT_EQ(st.segment.labels[i], k);
      if (j > 0) {
        EXPECT_LT(st.segment.pixel_indices[o.offset + j - 1], i);
      }
      const int u = i % 640, v = i / 640;
      EXPECT_TRUE(u >= o.bbox_px[0] && u <= o.bbox_px[2] && v >= o.bbox_px[1] && v <= o.bbox_px[3]);
    }
  }
}

TEST(RegionsTest, BadOptionsAreRefused) {
  RegionOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.min_step = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = RegionOptions{};
  o.top_angle_deg = 95.0;
  EXPECT_FALSE(o.Validate().ok());
  o = RegionOptions{};
  o.max_splits = 9;
  EXPECT_FALSE(o.Validate().ok());
  o = RegionOptions{};
  o.outside_share = 1.5;
  EXPECT_FALSE(o.Validate().ok());
  o = RegionOptions{};
  o.join_tolerance = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = RegionOptions{};
  o.join_cover = -0.1;
  EXPECT_FALSE(o.Validate().ok());
  o = RegionOptions{};
  o.join_colour = 2.0;
  EXPECT_FALSE(o.Validate().ok());
  RegionWorkspace ws(640, 480, 32);
  SegmentResult seg;
  RegionResult r;
  EXPECT_FALSE(RunRegions(RegionOptions{}, RegionInput{}, ws, &seg, &r).ok());
}

}  // namespace
}  // namespace sqgrasp
