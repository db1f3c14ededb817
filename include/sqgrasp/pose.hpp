// Object pose from its visible points, as the paper's section "Pose estimation" describes.
//
// z axis = the support-plane normal (objects are assumed to stand upright). The points are
// projected on the plane, their 2-D convex hull is taken, and the yaw comes from the
// minimum-area enclosing rectangle of the hull found by rotating calipers: with the height
// fixed this is the paper's "minimise the bounding-box volume" (its eq. min_volume). The
// object x axis runs along the rectangle's longer side (its sign towards the camera's +x,
// a convention: the rectangle is symmetric), y = z x x. Height = the highest point above
// the plane. Extent = (long side, short side, height).
//
// The centre is selectable: kPaper is the mean of the visible points (biased towards the
// camera, since only the near half is seen); kFootprint is the rectangle's centre in the
// plane lifted to half the height. Both are always computed so benchmarks can compare.
//
// The hull is built from the per-column extremes of the projected points (`hull_bins`
// slabs along e1), which bounds the hull error by the slab width and keeps the sort small.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sqgrasp/cloud.hpp"
#include "sqgrasp/geometry.hpp"
#include "sqgrasp/status.hpp"

namespace sqgrasp {

enum class CentreMethod {
  kPaper,      // mean of the visible points
  kFootprint,  // centre of the min-area rectangle in the plane, at half the height
};

// "paper" | "footprint" (inline: the configuration reader uses it without this library).
inline const char* ToString(CentreMethod method) {
  return method == CentreMethod::kPaper ? "paper" : "footprint";
}

struct PoseOptions {
  CentreMethod centre{CentreMethod::kFootprint};
  int hull_bins{128};  // slabs for the hull's extreme-point prefilter
  int min_points{10};  // fewer visible points: kDegenerate

  Status Validate() const;
};

struct PoseInput {
  const Point3f* points_C{nullptr};  // visible points, camera frame
  int count{0};
  Plane plane;  // support plane, n towards the camera ("up")
};

struct PoseResult {
  Status status;
  RigidTransform X_CO{RigidTransform::Identity()};  // object frame O in the camera frame
  Eigen::Vector3d extent{Eigen::Vector3d::Zero()};  // full size along O's x, y, z, m
  double height{0.0};                               // highest point above the plane, m
  Eigen::Vector3d centre_paper_C{Eigen::Vector3d::Zero()};
  Eigen::Vector3d centre_footprint_C{Eigen::Vector3d::Zero()};
  int hull_vertices{0};
};

class PoseWorkspace {
 public:
  PoseWorkspace() = default;
  // `max_points`: the largest visible point count Run will see.
  PoseWorkspace(const PoseOptions& options, int max_points);

 private:
  friend Status RunPose(const PoseOptions&, const PoseInput&, PoseWorkspace&, PoseResult*);
  std::vector<Eigen::Vector2d> projected_;
  std::vector<Eigen::Vector2d> extremes_;
  std::vector<Eigen::Vector2d> hull_;
  int max_points_{0};
};

Status RunPose(const PoseOptions& options, const PoseInput& input, PoseWorkspace& workspace,
               PoseResult* result);

// ---- 2-D helpers (also used by the plane stage for the support footprint) ----

// The minimum-area rectangle enclosing a convex polygon.
struct Rectangle2d {
  Eigen::Vector2d centre{Eigen::Vector2d::Zero()};
  Eigen::Vector2d axis{1.0, 0.0};  // unit, along the longer side
  double length{0.0};              // longer side
  double width{0.0};               // shorter side
};

// Convex hull of points[0..n) by Andrew's monotone chain, counter-clockwise without
// collinear vertices. Sorts `points` in place (std::sort: no allocation); `hull` must hold
// n + 1 points. Returns the vertex count (n for n < 3 after removing duplicates).
int ConvexHull2d(Eigen::Vector2d* points, int n, Eigen::Vector2d* hull);

// Writes into `out` (capacity 2 * bins + 2) the points of in[0..n) with the smallest and
// largest v in each of `bins` equal slabs of u, plus the points of smallest and largest u.
// The hull of these is within one slab width of the hull of all points. Returns the count.
int ColumnExtremes2d(const Eigen::Vector2d* in, int n, int bins, Eigen::Vector2d* out);

// Rotating calipers over a counter-clockwise convex polygon hull[0..h).
Rectangle2d MinAreaRectangle(const Eigen::Vector2d* hull, int h);

}  // namespace sqgrasp
