// The synthetic FrameSource: the ring is rendered at start, frames equal the synthetic
// Kinect's own, the ground truth is at hand, and Next() allocates nothing.
#include "sqgrasp/sim/synthetic_source.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "sanitizer.hpp"
#include "sqgrasp/io/config_file.hpp"

namespace sqgrasp {
namespace {

TEST(SyntheticSource, DeliversTheRingWithGroundTruth) {
  capture::SyntheticSourceOptions o;
  o.frames = 3;
  o.objects = 3;
  o.rate_hz = 0.0;
  o.repeat = false;
  SyntheticSource source(o, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth());
  ASSERT_TRUE(source.Start().ok());
  ASSERT_EQ(source.ring().size(), 3u);
  OrganizedCloud cloud(640, 480, true);
  capture::FrameInfo info;
  testing::AllocationScope scope;
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(source.Next(cloud, info, 100), capture::FrameStatus::kFrame);
    ASSERT_EQ(info.source_index, static_cast<std::size_t>(k));
    const SyntheticFrame& truth = source.ring()[info.source_index];
    ASSERT_EQ(truth.scene.objects.size(), 3u);
    EXPECT_EQ(truth.provenance.seed, o.seed + k);
    EXPECT_EQ(info.finite, truth.frame.cloud.CountFinite());
    EXPECT_FALSE(info.mostly_missing);
    for (std::size_t i = 0; i < cloud.size(); i += 97) {
      if (IsFinite(truth.frame.cloud[i])) {
        ASSERT_EQ(cloud[i], truth.frame.cloud[i]);
      } else {
        ASSERT_FALSE(IsFinite(cloud[i]));
      }
    }
  }
  EXPECT_EQ(source.Next(cloud, info, 100), capture::FrameStatus::kEndOfStream);
  EXPECT_EQ(scope.count(), 0u);
}

TEST(SyntheticSource, SameOptionsSameFramesAndRangesAreKept) {
  capture::SyntheticSourceOptions o;
  o.frames = testing::UnderSanitizer() ? 2 : 4;  // a frame costs seconds of CPU under ASan
  o.objects = 2;
  o.distance_min = 0.7;
  o.distance_max = 0.9;
  SyntheticFrame a, b;
  for (int k = 0; k < o.frames; ++k) {
    ASSERT_TRUE(
        RenderSyntheticFrame(o, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth(), k, &a)
            .ok());
    ASSERT_TRUE(
        RenderSyntheticFrame(o, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth(), k, &b)
            .ok());
    EXPECT_EQ(a.frame.raw_disparity, b.frame.raw_disparity);
    EXPECT_GE(a.provenance.camera.distance, 0.7);
    EXPECT_LE(a.provenance.camera.distance, 0.9);
    EXPECT_GE(a.provenance.camera.elevation_deg, o.elevation_min_deg);
    EXPECT_LE(a.provenance.camera.elevation_deg, o.elevation_max_deg);
  }
}

TEST(CaptureConfig, SectionIsReadAndValidated) {
  const Config defaults = io::LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml");
  EXPECT_EQ(defaults.capture.source, capture::SourceKind::kSynthetic);
  EXPECT_EQ(defaults.capture.synthetic.frames, capture::SyntheticSourceOptions{}.frames);
  EXPECT_EQ(defaults.capture.synthetic.distance_max,
            capture::SyntheticSourceOptions{}.distance_max);
  EXPECT_EQ(defaults.capture.kinect.poll_timeout_ms, capture::KinectOptions{}.poll_timeout_ms);
  const Config c = io::LoadConfigText(
      "capture:\n  source: pcd\n  pcd:\n    files: a.pcd, b.pcd\n    repeat: true\n", "t.yaml");
  EXPECT_EQ(c.capture.source, capture::SourceKind::kPcd);
  ASSERT_EQ(c.capture.pcd.files.size(), 2u);
  EXPECT_EQ(c.capture.pcd.files[1], "b.pcd");
  const auto fails = [](const char* text, const char* key) {
    try {
      (void)io::LoadConfigText(text, "t.yaml");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const io::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  fails("capture:\n  source: webcam\n", "capture.source");
  fails("capture:\n  source: pcd\n", "capture.pcd.files");
  fails("capture:\n  synthetic:\n    distance: [1.0, 0.8]\n", "capture.synthetic.distance");
  fails("capture:\n  synthetic:\n    elevation_deg: [60, 40]\n", "capture.synthetic.elevation_deg");
  fails("capture:\n  kinect:\n    led: 9\n", "capture.kinect.led");
  fails("capture:\n  kinect:\n    reconnect_min_ms: 500\n    reconnect_max_ms: 100\n",
        "capture.kinect.reconnect_min_ms");
  fails("capture:\n  kinect:\n    colour: true\n", "capture.kinect.colour");
}

}  // namespace
}  // namespace sqgrasp
