// Outlier removal: stray points and a detached clump go, the object stays; the budget;
// disabled filter; no allocation.
#include "sqgrasp/perception/outliers.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <vector>

#include "alloc_counter.hpp"

namespace sqgrasp {
namespace {

// A dense 10 x 10 cm patch (2 mm grid, 2601 points) at 0.8 m, 8 isolated strays and a
// 3 x 3 mm clump of 16 points 5 cm away.
OrganizedCloud Patch(std::vector<std::int32_t>* indices) {
  OrganizedCloud cloud(3000, 1, false);
  int n = 0;
  for (int i = 0; i <= 50; ++i)
    for (int j = 0; j <= 50; ++j) cloud[n++] = Point3f(0.002f * i, 0.002f * j, 0.8f);
  for (int k = 0; k < 8; ++k) cloud[n++] = Point3f(-0.05f - 0.03f * k, 0.3f, 0.8f + 0.02f * k);
  for (int k = 0; k < 16; ++k) {
    cloud[n++] = Point3f(0.15f + 0.001f * (k % 4), 0.05f + 0.001f * (k / 4), 0.8f);
  }
  indices->clear();
  for (int i = 0; i < n; ++i) indices->push_back(i);
  return cloud;
}

TEST(OutliersTest, StraysAndDetachedClumpRemoved) {
  std::vector<std::int32_t> idx;
  const OrganizedCloud cloud = Patch(&idx);
  const OutlierOptions options;
  OutlierWorkspace ws(options, 4000);
  ObjectCloud object(8000);
  OutlierResult r;
  ASSERT_TRUE(RunOutliers(options,
                          OutlierInput{&cloud, idx.data(), static_cast<int>(idx.size()), 0}, ws,
                          &object, &r)
                  .ok())
      << r.status.reason();
  EXPECT_EQ(r.considered, static_cast<int>(idx.size()));
  EXPECT_EQ(r.removed_sparse, 8);
  EXPECT_EQ(r.removed_detached, 16);
  EXPECT_EQ(r.kept, 51 * 51);
  EXPECT_EQ(object.visible, r.kept);
  EXPECT_EQ(object.total, object.visible);
  for (int i = 0; i < object.visible; ++i) ASSERT_LE(object.points[i].x(), 0.1f + 1e-6f);
}

TEST(OutliersTest, OrderOfThePointsDoesNotChangeWhatIsKept) {
  // Raster order (runs of points in one voxel) and a scattered order (no two consecutive
  // points in one voxel) keep the same points and remove the same counts.
  std::vector<std::int32_t> raster;
  const OrganizedCloud cloud = Patch(&raster);
  std::vector<std::int32_t> scattered;
  const int n = static_cast<int>(raster.size());
  for (int start = 0; start < 7; ++start)
    for (int i = start; i < n; i += 7) scattered.push_back(raster[i]);
  const OutlierOptions options;
  OutlierWorkspace ws(options, 4000);
  auto run = [&](const std::vector<std::int32_t>& idx, OutlierResult* r) {
    ObjectCloud object(8000);
    EXPECT_TRUE(RunOutliers(options, OutlierInput{&cloud, idx.data(), n, 0}, ws, &object, r).ok());
    std::vector<std::array<float, 3>> kept;
    for (int i = 0; i < object.visible; ++i)
      kept.push_back({object.points[i].x(), object.points[i].y(), object.points[i].z()});
    std::sort(kept.begin(), kept.end());
    return kept;
  };
  OutlierResult a, b;
  const auto kept_raster = run(raster, &a);
  const auto kept_scattered = run(scattered, &b);
  EXPECT_EQ(a.removed_sparse, 8);
  EXPECT_EQ(a.removed_detached, 16);
  EXPECT_EQ(b.removed_sparse, a.removed_sparse);
  EXPECT_EQ(b.removed_detached, a.removed_detached);
  EXPECT_EQ(kept_scattered, kept_raster);
}

TEST(OutliersTest, BudgetTakesAnEvenSubset) {
  std::vector<std::int32_t> idx;
  const OrganizedCloud cloud = Patch(&idx);
  OutlierOptions options;
  options.enabled = false;
  OutlierWorkspace ws(options, 4000);
  ObjectCloud object(1000);  // budget: half the capacity
  OutlierResult r;
  ASSERT_TRUE(RunOutliers(options,
                          OutlierInput{&cloud, idx.data(), static_cast<int>(idx.size()), 0}, ws,
                          &object, &r)
                  .ok());
  EXPECT_EQ(r.considered, 500);
  EXPECT_EQ(object.visible, 500);
  EXPECT_EQ(object.points[0], cloud[0]);
}

TEST(OutliersTest, BoundedSubsetRemovesWhatTheWholeObjectWould) {
  // The patch's 2,625 points on a subset of 1,000 (and the silhouette): the strays and the detached
  // clump still go (the density test scales with the subset), at most 1,000 points are kept, evenly
  // over the patch (its centroid and extent within 2 mm of the whole run's), every run the
  // same.
  std::vector<std::int32_t> idx;
  const OrganizedCloud cloud = Patch(&idx);
  const int n = static_cast<int>(idx.size());
  OutlierOptions whole;
  whole.max_points = 0;
  OutlierOptions bounded;
  bounded.max_points = 1000;
  ASSERT_TRUE(bounded.Validate().ok());
  OutlierWorkspace ws_whole(whole, 4000), ws(bounded, 4000);
  ObjectCloud a(8000), b(8000), c(8000);
  OutlierResult ra, rb, rc;
  ASSERT_TRUE(RunOutliers(whole, OutlierInput{&cloud, idx.data(), n, 0}, ws_whole, &a, &ra).ok());
  ASSERT_TRUE(RunOutliers(bounded, OutlierInput{&cloud, idx.data(), n, 0}, ws, &b, &rb).ok());
  ASSERT_TRUE(RunOutliers(bounded, OutlierInput{&cloud, idx.data(), n, 0}, ws, &c, &rc).ok());
  EXPECT_EQ(ra.kept, 51 * 51);
  // 1,000 evenly spaced and the silhouette (one row: its first and last point).
  EXPECT_GE(rb.considered, 1000);
  EXPECT_LE(rb.considered, 1002);
  EXPECT_LE(rb.kept, 1000);  // the even picks; the silhouette aside
  EXPECT_LE(rb.silhouette_count, 2);
  EXPECT_LE(rb.kept + rb.silhouette_count, rb.considered);
  EXPECT_GE(rb.kept, 1000 - 8 - 16);
  EXPECT_EQ(ra.silhouette_count, 0);
  for (int i = 0; i < b.visible; ++i) {
    ASSERT_LE(b.points[i].x(), 0.1f + 1e-6f);  // no clump point (x >= 0.15)
    ASSERT_GE(b.points[i].x(), -1e-6f);        // no stray (x <= -0.05)
  }
  auto centroid = [](const ObjectCloud& o) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (int i = 0; i < o.visible; ++i) s += o.points[i].cast<double>();
    return Eigen::Vector3d(s / o.visible);
  };
  auto extent = [](const ObjectCloud& o) {
    Eigen::Vector3f lo = o.points[0], hi = o.points[0];
    for (int i = 1; i < o.visible; ++i) {
      lo = lo.cwiseMin(o.points[i]);
      hi = hi.cwiseMax(o.points[i]);
    }
    return Eigen::Vector3f(hi - lo);
  };
  EXPECT_LT((centroid(a) - centroid(b)).norm(), 0.002);
  EXPECT_LT((extent(a) - extent(b)).norm(), 0.002f);
  ASSERT_EQ(b.visible, c.visible);
  for (int i = 0; i < b.visible; ++i) ASSERT_EQ(b.points[i], c.points[i]);
  bounded.max_points = 10;
  EXPECT_FALSE(bounded.Validate().ok());
}

TEST(OutliersTest, VoxelOverflowKeepsPointsAndSaysSo) {
  std::vector<std::int32_t> idx;
  const OrganizedCloud cloud = Patch(&idx);
  OutlierOptions options;
  options.max_voxels = 64;  // the patch spans 121 voxels of 1 cm
  OutlierWorkspace ws(options, 4000);
  ObjectCloud object(8000);
  OutlierResult r;
  const Status s = RunOutliers(
      options, OutlierInput{&cloud, idx.data(), static_cast<int>(idx.size()), 0}, ws, &object, &r);
  EXPECT_EQ(s.code(), StatusCode::kCapacityExceeded);
  EXPECT_EQ(object.visible, static_cast<int>(idx.size()));
}

TEST(OutliersTest, RepeatedRunsAreIdenticalAndDoNotAllocate) {
  std::vector<std::int32_t> idx;
  const OrganizedCloud cloud = Patch(&idx);
  const OutlierOptions options;
  OutlierWorkspace ws(options, 4000);
  ObjectCloud a(8000), b(8000);
  OutlierResult ra, rb;
  ASSERT_TRUE(RunOutliers(options,
                          OutlierInput{&cloud, idx.data(), static_cast<int>(idx.size()), 0}, ws, &a,
                          &ra)
                  .ok());
  testing::AllocationScope scope;
  const Status s = RunOutliers(
      options, OutlierInput{&cloud, idx.data(), static_cast<int>(idx.size()), 0}, ws, &b, &rb);
  EXPECT_EQ(scope.count(), 0u);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(a.visible, b.visible);
  for (int i = 0; i < a.visible; ++i) ASSERT_EQ(a.points[i], b.points[i]);
}

}  // namespace
}  // namespace sqgrasp
