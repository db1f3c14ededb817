// The true shapes: ray hits lie on the surface and are the first transition of the exact
// inside test along the ray, normals point out and agree with the signed measure's
// gradient, bounding volumes and footprints contain the solid, volumes match Monte Carlo.
#include "sqgrasp/sim/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {
namespace {

std::vector<Shape> Shapes() {
  std::vector<Shape> shapes;
  shapes.push_back(Shape::Superellipsoid({Eigen::Vector3d(0.04, 0.04, 0.04), 1.0, 1.0}));
  shapes.push_back(Shape::Superellipsoid({Eigen::Vector3d(0.05, 0.03, 0.02), 0.1, 0.1}));
  shapes.push_back(Shape::Superellipsoid({Eigen::Vector3d(0.03, 0.03, 0.06), 0.1, 1.0}));
  shapes.push_back(Shape::Superellipsoid({Eigen::Vector3d(0.03, 0.05, 0.04), 1.9, 0.4}));
  shapes.push_back(Shape::Superellipsoid({Eigen::Vector3d(0.06, 0.03, 0.03), 0.5, 1.9}));
  shapes.push_back(Shape::Cone({0.04, 0.12}));
  shapes.push_back(Shape::Mug(MugShape{}));
  shapes.push_back(Shape::Banana(BananaShape{}));
  shapes.push_back(Shape::Screwdriver(ScrewdriverShape{}));
  return shapes;
}

std::string Name(const Shape& s) {
  std::string n = ToString(s.kind);
  if (s.kind == ShapeKind::kSuperellipsoid) {
    n += " e1=" + std::to_string(s.superquadric.e1) + " e2=" + std::to_string(s.superquadric.e2);
  }
  return n;
}

Eigen::Vector3d RandomUnit(SplitMix64& rng) {
  for (;;) {
    const Eigen::Vector3d v(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    if (v.norm() > 0.1 && v.norm() <= 1.0) return v.normalized();
  }
}

Eigen::Vector3d RandomInBox(const Aabb& box, double scale, SplitMix64& rng) {
  return box.center + scale * Eigen::Vector3d(rng.Uniform(-1, 1) * box.half_extents.x(),
                                              rng.Uniform(-1, 1) * box.half_extents.y(),
                                              rng.Uniform(-1, 1) * box.half_extents.z());
}

TEST(Shapes, AllDefaultsAreValid) {
  for (const Shape& s : Shapes()) EXPECT_TRUE(ValidateShape(s).ok()) << Name(s);
}

TEST(Shapes, ValidateRejectsBadParameters) {
  EXPECT_FALSE(ValidateShape(Shape::Superellipsoid({Eigen::Vector3d(0.0, 0.1, 0.1), 1, 1})).ok());
  EXPECT_FALSE(
      ValidateShape(Shape::Superellipsoid({Eigen::Vector3d(0.1, 0.1, 0.1), 0.05, 1})).ok());
  EXPECT_FALSE(ValidateShape(Shape::Cone({-0.01, 0.1})).ok());
  MugShape mug;
  mug.wall = mug.radius;
  EXPECT_FALSE(ValidateShape(Shape::Mug(mug)).ok());
  mug = MugShape{};
  mug.handle_radius = mug.height;
  const Status s = ValidateShape(Shape::Mug(mug));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.reason()).find("handle"), std::string::npos) << s.reason();
  BananaShape banana;
  banana.arc_angle = 4.0;
  EXPECT_FALSE(ValidateShape(Shape::Banana(banana)).ok());
  ScrewdriverShape sd;
  sd.shaft_radius = sd.handle_radius * 2;
  EXPECT_FALSE(ValidateShape(Shape::Screwdriver(sd)).ok());
}

TEST(Shapes, SphereHitMatchesAnalyticIntersection) {
  const double r = 0.04;
  const Shape sphere = Shape::Superellipsoid({Eigen::Vector3d(r, r, r), 1.0, 1.0});
  SplitMix64 rng(3);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d o = 0.3 * RandomUnit(rng);
    const Eigen::Vector3d d = (RandomInBox(BoundingBox(sphere), 1.2, rng) - o).normalized();
    const double b = o.dot(d);
    const double disc = b * b - (o.squaredNorm() - r * r);
    double t = 0.0;
    const bool hit = IntersectRay(sphere, o, d, 0.0, 10.0, &t);
    if (disc < 1e-10) continue;  // tangent rays may go either way
    ASSERT_EQ(hit, disc > 0.0) << i;
    if (!hit) continue;
    ++hits;
    EXPECT_NEAR(t, -b - std::sqrt(disc), 1e-7) << i;
  }
  EXPECT_GT(hits, 1000);
}

// Casts rays from outside; every hit must be on the surface with no inside point before
// it, and missed rays must not pass through the solid.
TEST(Shapes, RayHitsAreTheFirstInsideTransition) {
  for (const Shape& shape : Shapes()) {
    SCOPED_TRACE(Name(shape));
    const Aabb box = BoundingBox(shape);
    SplitMix64 rng(11);
    int hits = 0;
    int missed_through = 0;
    int facing = 0;
    const int kRays = 1500;
    for (int i = 0; i < kRays; ++i) {
      const Eigen::Vector3d o = box.center + 2.5 * BoundingRadius(shape) * RandomUnit(rng);
      const Eigen::Vector3d d = (RandomInBox(box, 1.0, rng) - o).normalized();
      double t = 0.0;
      const bool hit = IntersectRay(shape, o, d, 0.0, 10.0, &t);
      const double t_end = hit ? t - 1e-6 : 10.0 * BoundingRadius(shape);
      bool inside_before = false;
      for (double s = 0.0; s < t_end; s += 2e-4) inside_before |= Inside(shape, o + s * d);
      if (!hit) {
        missed_through += inside_before ? 1 : 0;
        continue;
      }
      ++hits;
      EXPECT_FALSE(inside_before) << "ray " << i << " passed inside before its hit at " << t;
      const Eigen::Vector3d p = o + t * d;
      EXPECT_FALSE(Inside(shape, o + (t - 1e-6) * d)) << i;
      if (shape.kind == ShapeKind::kSuperellipsoid) {
        EXPECT_NEAR(InsideOutside(shape.superquadric, p), 1.0, 1e-4) << i;
      } else {
        EXPECT_NEAR(SignedDistanceBound(shape, p), 0.0, 1e-6) << i;
      }
      facing += Normal(shape, p).dot(d) < 0.0 ? 1 : 0;
    }
    EXPECT_GT(hits, kRays / 5);
    // Rays that skim an edge between two samples of the bisection-free solvers.
    EXPECT_LE(missed_through, kRays / 200);
    EXPECT_GE(facing, hits * 99 / 100);
  }
}

TEST(Shapes, NormalsPointOutAndMatchTheGradient) {
  for (const Shape& shape : Shapes()) {
    SCOPED_TRACE(Name(shape));
    const Aabb box = BoundingBox(shape);
    SplitMix64 rng(5);
    int checked = 0;
    int consistent = 0;
    int gradient_ok = 0;
    for (int i = 0; i < 1000; ++i) {
      const Eigen::Vector3d o = box.center + 2.5 * BoundingRadius(shape) * RandomUnit(rng);
      const Eigen::Vector3d d = (RandomInBox(box, 1.0, rng) - o).normalized();
      double t = 0.0;
      if (!IntersectRay(shape, o, d, 0.0, 10.0, &t)) continue;
      const Eigen::Vector3d p = o + t * d;
      const Eigen::Vector3d n = Normal(shape, p);
      ASSERT_NEAR(n.norm(), 1.0, 1e-9);
      ++checked;
      // Stepping out along the normal leaves the solid, stepping in enters it (the
      // thinnest parts here are 2.5 mm, far above the step).
      const double h = 2e-5;
      consistent += (!Inside(shape, p + h * n) && Inside(shape, p - h * n)) ? 1 : 0;
      // Numeric gradient of the signed measure.
      Eigen::Vector3d g;
      const double e = 1e-7;
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d a = p, b = p;
        a[k] += e;
        b[k] -= e;
        g[k] = SignedDistanceBound(shape, a) - SignedDistanceBound(shape, b);
      }
      gradient_ok += g.norm() > 0.0 && g.normalized().dot(n) > 0.999 ? 1 : 0;
    }
    EXPECT_GT(checked, 100);
    // Edges and rims (a box's, the mug's rim) are where the two tests may disagree.
    EXPECT_GE(consistent, checked * 95 / 100);
    EXPECT_GE(gradient_ok, checked * 95 / 100);
  }
}

TEST(Shapes, BoundsAndFootprintContainTheSolid) {
  for (const Shape& shape : Shapes()) {
    SCOPED_TRACE(Name(shape));
    const Aabb box = BoundingBox(shape);
    const double radius = BoundingRadius(shape);
    const Footprint footprint = ShapeFootprint(shape);
    ASSERT_GT(footprint.count, 0);
    SplitMix64 rng(17);
    int inside = 0;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int i = 0; i < 40000; ++i) {
      const Eigen::Vector3d p = RandomInBox(box, 1.3, rng);
      if (!Inside(shape, p)) continue;
      ++inside;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      ASSERT_LE(p.norm(), radius + 1e-12);
      ASSERT_TRUE(((p - box.center).cwiseAbs() - box.half_extents).maxCoeff() <= 1e-12);
      bool in_piece = false;
      for (int k = 0; k < footprint.count && !in_piece; ++k) {
        bool all = true;
        for (int j = 0; j < 64 && all; ++j) {
          const double a = 2.0 * kPi * j / 64;
          const Eigen::Vector2d u(std::cos(a), std::sin(a));
          all = u.dot(p.head<2>()) <= footprint.pieces[k].Support(u) + 1e-12;
        }
        in_piece = all;
      }
      ASSERT_TRUE(in_piece) << p.transpose();
    }
    EXPECT_GT(inside, 1000);
    // The box is tight: the solid reaches near every face.
    const Eigen::Vector3d span = hi - lo;
    for (int k = 0; k < 3; ++k) EXPECT_GT(span[k], 1.7 * box.half_extents[k]) << k;
  }
}

TEST(Shapes, VolumeMatchesMonteCarlo) {
  for (const Shape& shape : Shapes()) {
    SCOPED_TRACE(Name(shape));
    const Aabb box = BoundingBox(shape);
    SplitMix64 rng(23);
    const int n = 200000;
    int inside = 0;
    for (int i = 0; i < n; ++i) inside += Inside(shape, RandomInBox(box, 1.0, rng)) ? 1 : 0;
    const double box_volume = 8.0 * box.half_extents.prod();
    const double estimate = box_volume * inside / n;
    // The mug's handle volume is the half-torus approximation (the part inside the wall).
    const double tolerance = shape.kind == ShapeKind::kMug ? 0.04 : 0.02;
    EXPECT_NEAR(estimate / ShapeVolume(shape), 1.0, tolerance);
  }
}

TEST(Shapes, ConeAndScrewdriverFramesAreAsDocumented) {
  const Shape cone = Shape::Cone({0.04, 0.12});
  EXPECT_TRUE(Inside(cone, {0.0, 0.0, 0.0599}));
  EXPECT_FALSE(Inside(cone, {0.0, 0.0, 0.0601}));
  EXPECT_TRUE(Inside(cone, {0.0399, 0.0, -0.0599}));
  EXPECT_FALSE(Inside(cone, {0.0, 0.0, -0.0601}));
  EXPECT_NEAR(Normal(cone, {0.0, 0.01, -0.06}).z(), -1.0, 1e-6);

  const Shape sd = Shape::Screwdriver(ScrewdriverShape{});  // handle 0.1 m at -x, shaft 0.1 m
  EXPECT_TRUE(Inside(sd, {-0.05, 0.0, 0.0149}));
  EXPECT_FALSE(Inside(sd, {0.05, 0.0, 0.0149}));  // the shaft is thin
  EXPECT_TRUE(Inside(sd, {0.0999, 0.0, 0.0}));
  EXPECT_FALSE(Inside(sd, {0.1001, 0.0, 0.0}));

  const Shape mug = Shape::Mug(MugShape{});      // radius 0.04, height 0.1, hole from z = -0.042
  EXPECT_FALSE(Inside(mug, {0.0, 0.0, 0.0}));    // the hole
  EXPECT_TRUE(Inside(mug, {0.0, 0.0, -0.045}));  // the floor
  EXPECT_TRUE(Inside(mug, {0.0375, 0.0, 0.0}));  // the wall
  EXPECT_TRUE(Inside(mug, {0.04 + 0.025, 0.0, 0.0}));  // the handle's far end
  EXPECT_FALSE(Inside(mug, {0.05, 0.0, 0.0}));         // inside the handle's loop
}

}  // namespace
}  // namespace sqgrasp
