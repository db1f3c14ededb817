// The raw-disparity-to-cloud table: every pixel as Burrus and the pinhole model say, NaN
// without a reading, no allocation per frame.
#include "sqgrasp/capture/raw_to_cloud.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.hpp"
#include "sqgrasp/capture/kinect_depth.hpp"

namespace sqgrasp::capture {
namespace {

TEST(RawToCloud, EveryPixelMatchesTheFormula) {
  const Intrinsics k = Intrinsics::KinectV1Depth();
  const RawToCloudTable table(k);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(k.width) * k.height);
  for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<std::uint16_t>((i * 7) % 2100);
  OrganizedCloud cloud(k.width, k.height, false);
  const long finite = table.Convert(raw.data(), cloud);
  long expected_finite = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const std::uint16_t r = raw[cloud.Index(u, v)];
      const double z = r < 2048 ? kinect::DepthFromRaw(r) : 0.0;
      const Point3f& p = cloud.at(u, v);
      if (z > 0.0) {
        ++expected_finite;
        const Eigen::Vector3d q = k.Unproject(u, v, z);
        ASSERT_EQ(p.z(), static_cast<float>(z)) << u << "," << v;
        ASSERT_NEAR(p.x(), q.x(), 1e-6 * std::abs(q.z()) + 1e-7);
        ASSERT_NEAR(p.y(), q.y(), 1e-6 * std::abs(q.z()) + 1e-7);
      } else {
        ASSERT_FALSE(IsFinite(p)) << u << "," << v << " raw " << r;
      }
    }
  }
  EXPECT_EQ(finite, expected_finite);
  EXPECT_GT(finite, 0);
}

TEST(RawToCloud, RangeLimitsAndTooSmallCloud) {
  const Intrinsics k = Intrinsics::KinectV1Depth();
  const RawToCloudTable table(k, 0.5, 4.0);
  EXPECT_EQ(table.DepthOf(0), 0.0f);  // 0.30 m: nearer than 0.5
  EXPECT_GT(table.DepthOf(600), 0.0f);
  EXPECT_EQ(table.DepthOf(1050), 0.0f);  // beyond 4 m
  EXPECT_EQ(table.DepthOf(kinect::kNoReading), 0.0f);
  EXPECT_EQ(table.DepthOf(4000), 0.0f);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(k.width) * k.height, 600);
  OrganizedCloud small(320, 240, false);
  EXPECT_EQ(table.Convert(raw.data(), small), -1);
}

TEST(RawToCloud, ConvertAllocatesNothing) {
  const Intrinsics k = Intrinsics::KinectV1Depth();
  const RawToCloudTable table(k);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(k.width) * k.height, 700);
  OrganizedCloud cloud(k.width, k.height, true);
  testing::AllocationScope scope;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(table.Convert(raw.data(), cloud), 640 * 480);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace sqgrasp::capture
