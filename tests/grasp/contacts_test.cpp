// Table I contacts, the curvature k(eta), the antipodal search and the support distance,
// each checked against the surface equation or a numeric computation on sampled points.
#include "sqgrasp/grasp/contacts.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sqgrasp {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / kPi;
}

int Contacts(const SuperquadricShape& s, int axis, ContactPair* out, bool longer = false) {
  ContactOptions o;
  o.longer_axis = longer;
  return PlaneContacts(s, axis, o, out, 8);
}

void ExpectOnSurface(const SuperquadricShape& s, const ContactPair& p) {
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(InsideOutside(s, p.p_S[k]), 1.0, 1e-9);
  EXPECT_NEAR((p.p_S[0] + p.p_S[1]).norm(), 0.0, 1e-12);  // through the centre
  EXPECT_NEAR(p.closing_S.norm(), 1.0, 1e-12);
}

void ExpectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-12) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << a.transpose() << " vs " << b.transpose();
}

// Table I, e < 1 rows, in the x-y plane (approach along z; the exponent is e2).
TEST(ContactsTest, TableIExponentBelowOne) {
  ContactPair p[8];
  const SuperquadricShape wide{{0.05, 0.03, 0.04}, 0.7, 0.5};  // a1 > a2: (0, a2, 0)
  ASSERT_EQ(Contacts(wide, 2, p), 1);
  EXPECT_EQ(p[0].rule, ContactRule::kShorterAxis);
  ExpectOnSurface(wide, p[0]);
  ExpectNear(p[0].p_S[1], {0.0, 0.03, 0.0});

  const SuperquadricShape narrow{{0.02, 0.03, 0.04}, 0.7, 0.5};  // a1 < a2: (a1, 0, 0)
  ASSERT_EQ(Contacts(narrow, 2, p), 1);
  ExpectOnSurface(narrow, p[0]);
  ExpectNear(p[0].p_S[1], {0.02, 0.0, 0.0});

  const SuperquadricShape square{{0.03, 0.03, 0.04}, 0.7, 0.5};  // a1 = a2: either
  ASSERT_EQ(Contacts(square, 2, p), 2);
  EXPECT_EQ(p[0].rule, ContactRule::kEitherAxis);
  ExpectNear(p[0].p_S[1], {0.03, 0.0, 0.0});
  ExpectNear(p[1].p_S[1], {0.0, 0.03, 0.0});
  ExpectOnSurface(square, p[0]);
  ExpectOnSurface(square, p[1]);

  // With the longer-axis fallback the shorter pair stays first.
  ASSERT_EQ(Contacts(wide, 2, p, true), 2);
  EXPECT_EQ(p[0].rule, ContactRule::kShorterAxis);
  EXPECT_EQ(p[1].rule, ContactRule::kLongerAxis);
  ExpectNear(p[1].p_S[1], {0.05, 0.0, 0.0});
}

TEST(ContactsTest, TableIExponentOne) {
  ContactPair p[8];
  const SuperquadricShape wide{{0.05, 0.03, 0.04}, 0.5, 1.0};
  ASSERT_EQ(Contacts(wide, 2, p), 1);
  ExpectNear(p[0].p_S[1], {0.0, 0.03, 0.0});
  const SuperquadricShape narrow{{0.02, 0.03, 0.04}, 0.5, 1.0};
  ASSERT_EQ(Contacts(narrow, 2, p), 1);
  ExpectNear(p[0].p_S[1], {0.02, 0.0, 0.0});

  // a1 = a2: (a1 cos w, a1 sin w, 0) for all w, sampled every 45 degrees.
  const SuperquadricShape round{{0.03, 0.03, 0.04}, 0.5, 1.0};
  const int n = Contacts(round, 2, p);
  ASSERT_EQ(n, 4);
  for (int k = 0; k < n; ++k) {
    EXPECT_EQ(p[k].rule, ContactRule::kCircle);
    ExpectOnSurface(round, p[k]);
    const double w = k * kPi / 4.0;
    ExpectNear(p[k].p_S[1], {0.03 * std::cos(w), 0.03 * std::sin(w), 0.0}, 1e-12);
  }
}

TEST(ContactsTest, TableIExponentAboveOneEqualAxesUsesTheCorrectedDiagonal) {
  ContactPair p[8];
  const double e = 1.6, a = 0.04;
  const SuperquadricShape s{{a, a, 0.05}, 0.5, e};
  ASSERT_EQ(Contacts(s, 2, p), 2);
  EXPECT_EQ(p[0].rule, ContactRule::kDiagonal);
  ExpectOnSurface(s, p[0]);
  ExpectOnSurface(s, p[1]);
  const double d = a * std::pow(2.0, -e / 2.0);
  ExpectNear(p[0].p_S[1], {d, d, 0.0}, 1e-12);
  ExpectNear(p[1].p_S[1], {d, -d, 0.0}, 1e-12);
  // The paper's printed point (a1/sqrt2, a1/sqrt2, 0) is off the surface for e != 1.
  EXPECT_GT(std::abs(InsideOutside(s, {a / std::sqrt(2.0), a / std::sqrt(2.0), 0.0}) - 1.0), 0.1);
  // The diagonal contacts are antipodal: the normal is along the closing line.
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT(AngleDeg(SurfaceNormal(s, p[k].p_S[1]), p[k].closing_S), 1e-6);
  }
}

TEST(ContactsTest, AntipodalSearchOnUnequalAxesAboveOne) {
  // e > 1, a1 != a2, in all three planes (x-y uses e2; x-z and y-z use e1).
  const SuperquadricShape shapes[] = {
      {{0.05, 0.025, 0.04}, 0.6, 1.5},
      {{0.03, 0.06, 0.04}, 1.3, 1.8},
      {{0.025, 0.03, 0.09}, 1.5, 1.2},  // paper's figure: a1 = 0.5 a3, e1 = 1.5 (x-z)
      {{0.05, 0.025, 0.04}, 1.2, 1.05}};
  for (const SuperquadricShape& s : shapes) {
    for (int axis = 0; axis < 3; ++axis) {
      const GraspPlane g = PlaneNormalTo(s, axis);
      if (!(g.e > 1.05) || std::abs(g.A - g.B) < 0.05 * std::max(g.A, g.B)) continue;
      ContactPair p[8];
      const int n = Contacts(s, axis, p);
      ASSERT_GE(n, 3);
      for (int k = 0; k < 2; ++k) {
        SCOPED_TRACE(::testing::Message() << "axis " << axis << " pair " << k);
        EXPECT_EQ(p[k].rule, ContactRule::kAntipodal);
        ExpectOnSurface(s, p[k]);
        // At each contact the surface normal lies within 2 degrees of the closing line.
        EXPECT_LT(AngleDeg(SurfaceNormal(s, p[k].p_S[1]), p[k].closing_S), 2.0);
        EXPECT_LT(AngleDeg(SurfaceNormal(s, p[k].p_S[0]), -p[k].closing_S), 2.0);
        // Interior of the quadrant (not an axis end).
        EXPECT_GT(std::abs(p[k].p_S[1][g.i]), 1e-4);
        EXPECT_GT(std::abs(p[k].p_S[1][g.j]), 1e-4);
      }
      EXPECT_EQ(p[2].rule, ContactRule::kShorterAxis);  // the axis ends follow
      // The search agrees with the closed form of the same condition:
      // A^2 C^(2e-2) = B^2 S^(2e-2), i.e. tan t = (A/B)^(1/(e-1)).
      double t = 0.0;
      ASSERT_TRUE(AntipodalParameter(g.A, g.B, g.e, &t));
      EXPECT_NEAR(std::tan(t), std::pow(g.A / g.B, 1.0 / (g.e - 1.0)),
                  1e-6 * std::max(1.0, std::tan(t)));
    }
  }
  double t = 0.0;
  EXPECT_FALSE(AntipodalParameter(0.05, 0.03, 1.0, &t));
  EXPECT_FALSE(AntipodalParameter(0.05, 0.03, 0.5, &t));
}

TEST(ContactsTest, SideGraspPlanesUseTheVerticalExponent) {
  // Approach along x: y-z plane, exponent e1. A box-like profile (e1 < 1) with a2 < a3
  // gives the y axis ends.
  const SuperquadricShape can{{0.023, 0.023, 0.075}, 0.1, 1.0};
  ContactPair p[8];
  ASSERT_EQ(Contacts(can, 0, p), 1);
  ExpectNear(p[0].p_S[1], {0.0, 0.023, 0.0});
  ASSERT_EQ(Contacts(can, 1, p), 1);
  ExpectNear(p[0].p_S[1], {0.023, 0.0, 0.0});
}

// Curvature of the circle through three nearby points of the sampled surface.
double NumericCurvature(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                        const Eigen::Vector3d& p2) {
  const double a = (p1 - p0).norm(), b = (p2 - p1).norm(), c = (p2 - p0).norm();
  return 2.0 * (p1 - p0).cross(p2 - p0).norm() / (a * b * c);
}

TEST(ContactsTest, PaperCurvatureMatchesNumericCurvatureOfTheSurface) {
  for (double e : {0.3, 0.6, 1.0, 1.4, 1.8}) {
    const SuperquadricShape s{{0.05, 0.03, 0.07}, e, 1.0};
    for (double t = 0.15; t < 1.45; t += 0.1) {
      // The x-z plane at omega = 0, as in the paper: (a1 C^e1, 0, a3 S^e1).
      const double h = 1e-4;
      const double numeric = NumericCurvature(SurfacePoint(s, t - h, 0.0), SurfacePoint(s, t, 0.0),
                                              SurfacePoint(s, t + h, 0.0));
      const double k = SuperellipseCurvature(0.05, 0.07, e, t);
      EXPECT_NEAR(k, numeric, 1e-4 * numeric + 1e-6) << "e " << e << " t " << t;
    }
  }
  // Constant for a circle.
  EXPECT_NEAR(SuperellipseCurvature(0.04, 0.04, 1.0, 0.3), 25.0, 1e-9);
  EXPECT_NEAR(SuperellipseCurvature(0.04, 0.04, 1.0, 1.1), 25.0, 1e-9);
}

TEST(ContactsTest, MinimumCurvatureAtAxesBelowOneAndAt45DegreesAboveOne) {
  // The reason for Table I's rows: for e < 1 the axis ends are the flattest points, for
  // e > 1 the middle of the quadrant is.
  const double A = 0.04, B = 0.04;
  EXPECT_LT(SuperellipseCurvature(A, B, 0.5, 0.01), SuperellipseCurvature(A, B, 0.5, kPi / 4));
  EXPECT_GT(SuperellipseCurvature(A, B, 1.5, 0.01), SuperellipseCurvature(A, B, 1.5, kPi / 4));
  double best_t = 0.0, best_k = 1e300;
  for (double t = 0.01; t < kPi / 2; t += 0.001) {
    const double k = SuperellipseCurvature(A, B, 1.5, t);
    if (k < best_k) best_k = k, best_t = t;
  }
  EXPECT_NEAR(best_t, kPi / 4, 0.01);
  // Finite at and next to the axis for both kinds.
  EXPECT_TRUE(std::isfinite(SuperellipseCurvature(A, B, 1.9, 0.0)));
  EXPECT_TRUE(std::isfinite(SuperellipseCurvature(A, B, 0.1, 0.0)));
}

TEST(ContactsTest, PatchCurvatureIsFiniteAtVerticesAndExactOnCirclesAndFaces) {
  // A circle: 1/r whatever the patch; a box face: 0; a mild e > 1 vertex stays near the
  // ellipse's value where the pointwise k(eta) is unbounded.
  EXPECT_NEAR(PatchCurvature(0.04, 0.04, 1.0, 0.04, 0.0, 0.01), 25.0, 0.2);
  EXPECT_NEAR(PatchCurvature(0.04, 0.04, 1.0, 0.04 / std::sqrt(2.0), 0.04 / std::sqrt(2.0), 0.005),
              25.0, 0.2);
  EXPECT_LT(PatchCurvature(0.05, 0.03, 0.1, 0.05, 0.0, 0.01), 0.5);
  const double mild = PatchCurvature(0.04, 0.03, 1.1, 0.04, 0.0, 0.01);
  const double ellipse = PatchCurvature(0.04, 0.03, 1.0, 0.04, 0.0, 0.01);
  EXPECT_TRUE(std::isfinite(mild));
  EXPECT_NEAR(mild, ellipse, 0.5 * ellipse);
  EXPECT_GT(SuperellipseCurvature(0.04, 0.03, 1.1, 0.0), 10.0 * mild);
  // A sharp vertex (e = 1.9) turns the normal far more than the circle of the same size.
  EXPECT_GT(PatchCurvature(0.04, 0.04, 1.9, 0.04, 0.0, 0.01), 2.5 * 25.0);
}

TEST(ContactsTest, SupportDistanceMatchesSampledSurface) {
  const SuperquadricShape shapes[] = {{{0.05, 0.03, 0.08}, 1.0, 1.0},
                                      {{0.07, 0.045, 0.0225}, 0.2, 0.2},
                                      {{0.023, 0.023, 0.075}, 0.1, 1.0},
                                      {{0.04, 0.06, 0.05}, 1.8, 1.5}};
  const Eigen::Vector3d dirs[] = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 1, 0).normalized(),
                                  Eigen::Vector3d(0.3, -0.5, 0.8).normalized(),
                                  Eigen::Vector3d(-0.9, 0.1, -0.2).normalized()};
  for (const auto& s : shapes) {
    for (const auto& u : dirs) {
      double best = 0.0;
      for (double eta = -kPi / 2; eta <= kPi / 2; eta += 0.008) {
        for (double w = -kPi; w <= kPi; w += 0.008)
          best = std::max(best, u.dot(SurfacePoint(s, eta, w)));
      }
      EXPECT_NEAR(SupportDistance(s, u), best, 5e-4 * s.a.maxCoeff());
      EXPECT_GE(SupportDistance(s, u), best - 1e-12);
    }
  }
}

TEST(ContactsTest, LineExitIsOnTheSurface) {
  const SuperquadricShape s{{0.03, 0.04, 0.07}, 0.3, 0.8};
  const Eigen::Vector3d d = Eigen::Vector3d(1, 0.3, 0).normalized();
  Eigen::Vector3d p;
  ASSERT_TRUE(LineExit(s, Eigen::Vector3d(0, 0, 0.05), d, &p));
  EXPECT_NEAR(InsideOutside(s, p), 1.0, 1e-6);
  EXPECT_NEAR((p - Eigen::Vector3d(0, 0, 0.05)).normalized().dot(d), 1.0, 1e-9);
  ASSERT_TRUE(LineExit(s, Eigen::Vector3d::Zero(), d, &p));
  EXPECT_NEAR(InsideOutside(s, p), 1.0, 1e-12);
  EXPECT_FALSE(LineExit(s, Eigen::Vector3d(0, 0, 0.08), d, &p));  // starts outside
}

}  // namespace
}  // namespace sqgrasp
