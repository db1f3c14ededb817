// 2-D geometry: convex hull, rotating calipers, circle fit, point in convex polygon.
#include "sqgrasp/core/geometry2d.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {
namespace {

TEST(Geometry2dTest, HullOfSquareWithInteriorAndCollinearPoints) {
  std::vector<Eigen::Vector2d> pts = {{0, 0},   {1, 0},     {1, 1},   {0, 1}, {0.5, 0.5},
                                      {0.5, 0}, {0.2, 0.7}, {1, 0.5}, {0, 0}};
  std::vector<Eigen::Vector2d> hull(pts.size() + 1);
  const int h = ConvexHull2d(pts.data(), static_cast<int>(pts.size()), hull.data());
  ASSERT_EQ(h, 4);  // duplicates, interior and collinear points removed
  double area = 0.0;
  for (int i = 0; i < h; ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % h];
    area += a.x() * b.y() - b.x() * a.y();
  }
  EXPECT_NEAR(0.5 * area, 1.0, 1e-12);  // positive: counter-clockwise
}

TEST(Geometry2dTest, CalipersFindRotatedRectangle) {
  for (double angle_deg : {0.0, 17.0, 30.0, 45.0, 80.0, 135.0}) {
    const double a = angle_deg * kPi / 180.0;
    const Eigen::Rotation2Dd rot(a);
    std::vector<Eigen::Vector2d> pts;
    for (int i = 0; i <= 20; ++i) {
      for (int j = 0; j <= 10; ++j) {
        pts.push_back(Eigen::Vector2d(0.3, -0.2) +
                      rot * Eigen::Vector2d(0.1 * i / 20.0 - 0.05, 0.04 * j / 10.0 - 0.02));
      }
    }
    std::vector<Eigen::Vector2d> hull(pts.size() + 1);
    const int h = ConvexHull2d(pts.data(), static_cast<int>(pts.size()), hull.data());
    const Rectangle2d r = MinAreaRectangle(hull.data(), h);
    EXPECT_NEAR(r.length, 0.1, 1e-9) << angle_deg;
    EXPECT_NEAR(r.width, 0.04, 1e-9) << angle_deg;
    EXPECT_NEAR((r.centre - Eigen::Vector2d(0.3, -0.2)).norm(), 0.0, 1e-9);
    // The axis is the long side, as a line (either sign).
    EXPECT_NEAR(std::abs(r.axis.dot(rot * Eigen::Vector2d::UnitX())), 1.0, 1e-9) << angle_deg;
  }
}

TEST(Geometry2dTest, CalipersDegenerateInputs) {
  Eigen::Vector2d one[1] = {{1, 2}};
  EXPECT_EQ(MinAreaRectangle(one, 1).length, 0.0);
  Eigen::Vector2d two[2] = {{0, 0}, {0, 0.3}};
  const Rectangle2d r = MinAreaRectangle(two, 2);
  EXPECT_NEAR(r.length, 0.3, 1e-12);
  EXPECT_NEAR(std::abs(r.axis.y()), 1.0, 1e-12);
}

TEST(Geometry2dTest, FitCircleToArcAndChord) {
  // 150 degrees of arc, then the chord back: Kasa + Gauss-Newton recover the centre; the
  // chord is not counted as arc.
  const Eigen::Vector2d centre(0.31, -0.12);
  const double radius = 0.04;
  std::vector<Eigen::Vector2d> hull;
  for (int i = 0; i <= 30; ++i) {
    const double t = (-75.0 + 5.0 * i) * kPi / 180.0;
    hull.push_back(centre + radius * Eigen::Vector2d(std::cos(t), std::sin(t)));
  }
  const Circle2d c = FitCircle(hull.data(), static_cast<int>(hull.size()));
  EXPECT_LT((c.centre - centre).norm(), 1e-9);
  EXPECT_NEAR(c.radius, radius, 1e-9);
  EXPECT_NEAR(c.arc, 150.0 * kPi / 180.0, 1e-9);
  EXPECT_NEAR(c.on_fraction, 1.0, 1e-12);  // the chord is the longest edge
  EXPECT_EQ(FitCircle(hull.data(), 2).radius, 0.0);
  Eigen::Vector2d line[3] = {{0, 0}, {1, 0}, {2, 0}};
  EXPECT_EQ(FitCircle(line, 3).radius, 0.0);  // collinear: no circle
}

TEST(Geometry2dTest, InsideConvexPolygonWithMargin) {
  // The unit square, counter-clockwise.
  const Eigen::Vector2d square[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  EXPECT_TRUE(InsideConvexPolygon(square, 4, {0.5, 0.5}, 0.0));
  EXPECT_TRUE(InsideConvexPolygon(square, 4, {1.0, 0.5}, 0.0));  // on an edge
  EXPECT_FALSE(InsideConvexPolygon(square, 4, {1.05, 0.5}, 0.0));
  EXPECT_TRUE(InsideConvexPolygon(square, 4, {1.05, 0.5}, 0.1));    // grown by the margin
  EXPECT_FALSE(InsideConvexPolygon(square, 4, {0.95, 0.5}, -0.1));  // shrunk
  // The margin is a distance to every edge's line: beyond a corner it reaches further.
  EXPECT_TRUE(InsideConvexPolygon(square, 4, {1.09, 1.09}, 0.1));
  EXPECT_FALSE(InsideConvexPolygon(square, 2, {0.5, 0.0}, 1.0));  // fewer than 3 vertices
}

}  // namespace
}  // namespace sqgrasp
