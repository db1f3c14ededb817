// 2-D geometry in a plane's coordinates: convex hull, its extreme-point prefilter, the
// minimum-area enclosing rectangle (rotating calipers), a circle fit to a hull's vertices,
// and the point-in-convex-polygon test. Used by the support-plane footprint, the
// segmentation's footprint rules and the pose stage. Fixed-size Eigen types, no allocation.
#pragma once

#include <Eigen/Core>

namespace sqgrasp {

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

// Thresholds of the round-footprint test (FitCircle's arc and on_fraction, and the pose
// stage's rule in perception/pose.hpp); constants, not options: they are geometric
// (relative to r), not sensor- or scene-dependent.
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

// Whether q lies inside the counter-clockwise convex polygon hull[0..h) grown by `margin`
// (m, or the hull's units; negative shrinks it): within `margin` of the inner side of every
// edge's line. False for h < 3.
bool InsideConvexPolygon(const Eigen::Vector2d* hull, int h, const Eigen::Vector2d& q,
                         double margin);

}  // namespace sqgrasp
