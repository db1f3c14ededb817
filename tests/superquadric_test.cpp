// The superellipsoid model: surface points satisfy F = 1, normals match the gradient,
// the radial distance matches its definition, the volume matches known solids.
#include <gtest/gtest.h>

#include <cmath>

#include "sqgrasp/superquadric.hpp"

namespace sqgrasp {
namespace {

const SuperquadricShape kShapes[] = {
    {{0.05, 0.03, 0.08}, 1.0, 1.0}, {{0.07, 0.045, 0.0225}, 0.1, 0.1},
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
  EXPECT_NEAR(Volume({{a, a, a}, 1.0, 1.0}), 4.0 / 3.0 * M_PI * a * a * a, 1e-12);
  // e -> 0 is a box of 8 a1 a2 a3; e = 0.1 is within a few percent of it.
  EXPECT_NEAR(Volume({{a, a, a}, 0.1, 0.1}) / (8 * a * a * a), 1.0, 0.05);
  // e1 -> 0, e2 = 1: a cylinder 2 pi a^2 a3.
  EXPECT_NEAR(Volume({{a, a, a}, 0.1, 1.0}) / (2 * M_PI * a * a * a), 1.0, 0.05);
}

}  // namespace
}  // namespace sqgrasp
