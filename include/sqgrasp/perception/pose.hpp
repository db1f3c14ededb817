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
// camera, since only the near half is seen); kFootprint is the footprint's centre in the
// plane lifted to half the height. Both are always computed so benchmarks can compare.
//
// The footprint centre is the min-area rectangle's centre, unless the footprint is round:
// only the near half of a cylinder's or ball's footprint is seen, so its rectangle is the
// near half-disc's (diameter x radius) and its centre sits towards the camera by about
// r / 2. A circle fitted to the camera-facing half of the hull's vertices (Kasa, then
// Gauss-Newton on the geometric distance; the far half is a top face's far rim, which
// loses pixels at the depth edge) finds the true centre from the seen arc. It is used
// when that half-hull is round: its edges on the circle (both ends and the midpoint within
// kCircleTolerance x r) sweep at least kCircleMinArc about its centre and make at least
// kCircleMinOnFraction of its perimeter without its longest edge (the closing chord), and
// r / (rectangle's longer side) is within [kCircleMinRatio, kCircleMaxRatio] (0.5 for a
// half or whole disc, larger when less of the arc is seen) and the rectangle's shorter side
// is at least kCircleMinWidth x r (r for a half disc, 2 r for a whole one; a banana's outer
// curve is an arc too, but of a thin crescent). A box's hull is straight
// edges, mostly off any circle, so it keeps its rectangle (its corners do lie on one
// circle: the edge tests, not the vertex residual, reject it).
//
// The hull is built from the per-column extremes of the projected points (`hull_bins`
// slabs along e1), which bounds the hull error by the slab width and keeps the sort small.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/core/geometry2d.hpp"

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
  // More points for the hull and the height only, not the mean (the silhouette that the
  // outlier stage keeps beside a large object's subset, OutlierResult::silhouette); those
  // beyond the workspace's room after `count` are left out.
  const Point3f* hull_points_C{nullptr};
  int hull_count{0};
};

struct PoseResult {
  Status status;
  RigidTransform X_CO{RigidTransform::Identity()};  // object frame O in the camera frame
  Eigen::Vector3d extent{Eigen::Vector3d::Zero()};  // full size along O's x, y, z, m
  double height{0.0};                               // highest point above the plane, m
  Eigen::Vector3d centre_paper_C{Eigen::Vector3d::Zero()};
  Eigen::Vector3d centre_footprint_C{Eigen::Vector3d::Zero()};  // circle's or rectangle's
  Eigen::Vector3d centre_rectangle_C{Eigen::Vector3d::Zero()};  // the rectangle's, always
  bool footprint_round{false};     // centre_footprint_C is the circle's
  double circle_radius{0.0};       // the circle fitted to the near half-hull (0: none), m
  double circle_arc{0.0};          // angle swept by hull edges on the circle, rad
  double circle_on_fraction{0.0};  // Circle2d::on_fraction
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

}  // namespace sqgrasp
