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

// The circle through a counter-clockwise convex polygon's vertices, and how round it is.
struct Circle2d {
  Eigen::Vector2d centre{Eigen::Vector2d::Zero()};
  double radius{0.0};       // 0: fewer than 3 vertices or a degenerate (collinear) fit
  double arc{0.0};          // angle swept by the edges lying on the circle, rad
  double on_fraction{0.0};  // their length over the perimeter without its longest edge
};

// Thresholds of the round-footprint rule (see the file comment); constants, not options:
// they are geometric (relative to r), not sensor- or scene-dependent.
inline constexpr double kCircleTolerance = 0.08;             // x r, residual of an edge's points
inline constexpr double kCircleMinArc = 2.0943951023931953;  // 120 degrees
inline constexpr double kCircleMinOnFraction = 0.8;
inline constexpr double kCircleMinWidth = 0.8;  // x r, the rectangle's shorter side
inline constexpr double kCircleMinRatio = 0.4;
inline constexpr double kCircleMaxRatio = 0.7;

// Least-squares circle to hull[0..h): Kasa's algebraic fit, then Gauss-Newton on the
// geometric distance over the vertices within 2.5 kCircleTolerance r of the first fit;
// `arc` sums the angles of the edges whose ends and midpoint are within kCircleTolerance r,
// `on_fraction` their length over the perimeter without its longest edge.
Circle2d FitCircle(const Eigen::Vector2d* hull, int h);

}  // namespace sqgrasp
