// The superellipsoid model: surface points satisfy F = 1, normals match the gradient,
// the radial distance matches its definition, the volume matches known solids.
#include "sqgrasp/fit/superquadric.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace sqgrasp {
namespace {

const SuperquadricShape kShapes[] = {
    {{0.05, 0.03, 0.08}, 1.0, 1.0},    {{0.07, 0.045, 0.0225}, 0.1, 0.1},
    {{0.023, 0.023, 0.075}, 0.1, 1.0}, {{0.04, 0.06, 0.05}, 1.9, 1.9},
    {{0.04, 0.06, 0.05}, 0.5, 1.5},
};

TEST(SuperquadricTest, ParametricPointsAreOnTheSurface) {
  for (const auto& s : kShapes) {
    for (double eta = -1.5; eta <= 1.5; eta += 0.25) {
      for (double omega = -3.1; omega <= 3.1; omega += 0.3) {
        const Eigen::Vector3d p = SurfacePoint(s, eta, omega);
        EXPECT_NEAR(InsideOutside(s, p), 1.0, 1e-9) << eta << " " << omega;
        EXPECT_NEAR(RadialDistance(s, p), 0.0, 1e-9);
      }
    }
  }
}

TEST(SuperquadricTest, ParametricNormalMatchesGradient) {
  for (const auto& s : kShapes) {
    for (double eta = -1.3; eta <= 1.3; eta += 0.37) {
      for (double omega = -3.0; omega <= 3.0; omega += 0.41) {
        const Eigen::Vector3d p = SurfacePoint(s, eta, omega);
        EXPECT_NEAR(ParametricNormal(s, eta, omega).dot(SurfaceNormal(s, p)), 1.0, 1e-9);
      }
    }
  }
}

TEST(SuperquadricTest, GradientMatchesCentralDifferences) {
  const double h = 1e-7;
  for (const auto& s : kShapes) {
    const Eigen::Vector3d p(0.021, -0.013, 0.034);
    const Eigen::Vector3d g = InsideOutsideGradient(s, p);
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      const double numeric = (InsideOutside(s, p + dp) - InsideOutside(s, p - dp)) / (2 * h);
      EXPECT_NEAR(g[k], numeric, 1e-5 * std::max(1.0, std::abs(numeric)));
    }
  }
}

TEST(SuperquadricTest, FiniteEverywhere) {
  for (const auto& s : kShapes) {
    for (const Eigen::Vector3d& p : {Eigen::Vector3d::Zero().eval(), Eigen::Vector3d(0, 0, 0.1),
                                     Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, 1e-300, 0)}) {
      EXPECT_TRUE(std::isfinite(InsideOutside(s, p)));
      EXPECT_TRUE(InsideOutsideGradient(s, p).allFinite());
      EXPECT_TRUE(SurfaceNormal(s, p).allFinite());
      EXPECT_TRUE(std::isfinite(RadialDistance(s, p)));
    }
  }
}

TEST(SuperquadricTest, RadialDistanceOfScaledPoint) {
  const SuperquadricShape s{{0.05, 0.03, 0.08}, 0.7, 1.3};
  const Eigen::Vector3d q = SurfacePoint(s, 0.4, 1.1);
  EXPECT_NEAR(RadialDistance(s, 1.5 * q), 0.5 * q.norm(), 1e-9);
  EXPECT_NEAR(RadialDistance(s, 0.5 * q), 0.5 * q.norm(), 1e-9);
  EXPECT_LT(InsideOutside(s, 0.5 * q), 1.0);
  EXPECT_GT(InsideOutside(s, 1.5 * q), 1.0);
}

TEST(SuperquadricTest, VolumeOfKnownSolids) {
  const double a = 0.05;
  EXPECT_NEAR(Volume({{a, a, a}, 1.0, 1.0}), 4.0 / 3.0 * kPi * a * a * a, 1e-12);
  // e -> 0 is a box of 8 a1 a2 a3; e = 0.1 is within a few percent of it.
  EXPECT_NEAR(Volume({{a, a, a}, 0.1, 0.1}) / (8 * a * a * a), 1.0, 0.05);
  // e1 -> 0, e2 = 1: a cylinder 2 pi a^2 a3.
  EXPECT_NEAR(Volume({{a, a, a}, 0.1, 1.0}) / (2 * kPi * a * a * a), 1.0, 0.05);
}

TEST(SuperquadricTest, SuperellipseAnglesStepByTheArcLength) {
  for (double e : {0.1, 0.5, 1.0, 1.5, 1.9}) {
    const double a = 0.06, b = 0.03, arc = 0.002;
    const std::vector<double> t = SuperellipseAngles(a, b, e, arc);
    ASSERT_GT(t.size(), 10u);
    EXPECT_EQ(t.front(), 0.0);
    EXPECT_NEAR(t.back(), kPi / 2.0, 1e-12);
    double total = 0.0, longest = 0.0;
    for (std::size_t i = 1; i < t.size(); ++i) {
      EXPECT_GT(t[i], t[i - 1]);
      const Eigen::Vector2d p(a * SignedPow(std::cos(t[i]), e), b * SignedPow(std::sin(t[i]), e));
      const Eigen::Vector2d q(a * SignedPow(std::cos(t[i - 1]), e),
                              b * SignedPow(std::sin(t[i - 1]), e));
      total += (p - q).norm();
      longest = std::max(longest, (p - q).norm());
    }
    // Steps are close to `arc`: none much longer, and their number matches the length.
    EXPECT_LT(longest, 2.0 * arc) << e;
    EXPECT_NEAR(static_cast<double>(t.size() - 1), total / arc, 0.4 * total / arc + 2) << e;
  }
}

TEST(SuperquadricTest, SurfaceSamplesAreOnTheSurfaceAndEvenlySpread) {
  for (const auto& s : kShapes) {
    const double spacing = 0.004;
    const std::vector<Eigen::Vector3d> pts = SampleSurface(s, spacing);
    ASSERT_GT(pts.size(), 100u);
    for (const Eigen::Vector3d& p : pts) EXPECT_NEAR(InsideOutside(s, p), 1.0, 1e-6);
    // Even spread: the nearest neighbour of a sample is rarely more than 2.5 spacings away,
    // and the count per area is within a factor of the ideal square grid.
    int far = 0;
    for (std::size_t i = 0; i < pts.size(); i += 7) {
      double best = 1e9;
      for (std::size_t j = 0; j < pts.size(); ++j)
        if (j != i) best = std::min(best, (pts[i] - pts[j]).norm());
      far += best > 2.5 * spacing ? 1 : 0;
    }
    EXPECT_LT(far, static_cast<int>(pts.size() / 7 / 20 + 1));
  }
  // A sphere: the sample count is close to its area over spacing^2.
  const SuperquadricShape ball{{0.05, 0.05, 0.05}, 1.0, 1.0};
  const double n = static_cast<double>(SampleSurface(ball, 0.004).size());
  const double ideal = 4.0 * kPi * 0.05 * 0.05 / (0.004 * 0.004);
  EXPECT_GT(n, 0.6 * ideal);
  EXPECT_LT(n, 1.6 * ideal);
}

TEST(SuperquadricTest, MeshIsClosedOutwardAndEnclosesTheVolume) {
  for (const auto& s : kShapes) {
    const SurfaceMesh mesh = MeshSurface(s, 0.002);
    ASSERT_GT(mesh.triangles.size(), 100u);
    std::map<std::pair<int, int>, int> edges;  // directed edge -> count
    double volume = 0.0;
    for (const auto& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) edges[{t[k], t[(k + 1) % 3]}] += 1;
      const Eigen::Vector3d& a = mesh.vertices[t[0]];
      volume += a.dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6.0;
    }
    // Closed and consistently oriented: every directed edge once, its reverse once.
    for (const auto& [e, count] : edges) {
      EXPECT_EQ(count, 1);
      EXPECT_EQ(edges.count({e.second, e.first}), 1u);
    }
    EXPECT_NEAR(volume / Volume(s), 1.0, 0.03) << s.e1 << "," << s.e2;  // positive: outward
  }
}

// The PLY scene's meshes: e2 shapes the x-y cross-section, e1 the vertical profile. A
// cylinder-like shape (e1 0.1: flat top and bottom, e2 1: round section) has its mesh on
// F = 1, its mid-height ring round, and its top flat out to the rim.
TEST(SuperquadricTest, MeshFollowsTheExponentConvention) {
  const SuperquadricShape cylinder{{0.04, 0.04, 0.06}, 0.1, 1.0};
  const SurfaceMesh mesh = MeshSurface(cylinder, 0.003);
  double worst = 0.0;
  int mid_ring = 0;
  int rim_top = 0;
  for (const Eigen::Vector3d& v : mesh.vertices) {
    worst = std::max(worst, std::abs(InsideOutside(cylinder, v) - 1.0));
    const double radius = std::hypot(v.x(), v.y());
    if (std::abs(v.z()) < 0.005) {
      ++mid_ring;
      EXPECT_NEAR(radius, 0.04, 1e-3);  // round: e2 = 1
    }
    if (v.z() > 0.055 && radius > 0.035) ++rim_top;  // flat top reaching the rim: e1 = 0.1
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(mid_ring, 10);
  EXPECT_GT(rim_top, 10);
}

TEST(SuperquadricTest, RadialErrorRatioIsZeroForTheSameShapeAndScalesWithSize) {
  Superquadric truth;
  truth.shape = {{0.05, 0.03, 0.04}, 0.5, 1.5};
  truth.X_FS.translation() = Eigen::Vector3d(0.1, 0.2, 0.9);
  EXPECT_NEAR(MeanRadialErrorRatio(truth, truth, 0.003), 0.0, 1e-9);
  Superquadric bigger = truth;
  bigger.shape.a *= 1.05;
  EXPECT_NEAR(MeanRadialErrorRatio(truth, bigger, 0.003), 0.05,
              1e-6);  // the ray meets it at 1.05 |p|
}

}  // namespace
}  // namespace sqgrasp
