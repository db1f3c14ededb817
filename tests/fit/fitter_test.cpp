// The Levenberg-Marquardt superquadric fitter: analytic Jacobian against central
// differences, exact recovery of known superellipsoids, frame invariance, degenerate
// inputs, determinism and no heap allocation in Fit().
#include "sqgrasp/fit/fitter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sqgrasp/core/random.hpp"

namespace sqgrasp {
namespace {

// splitmix64 and a Box-Muller normal, so the test clouds are the same on any library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  double Uniform() { return state_.Uniform(); }
  double Normal() {
    const double u = std::max(Uniform(), 1e-300), v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * kPi * v);
  }

 private:
  SplitMix64 state_;
};

RigidTransform Pose(double yaw, const Eigen::Vector3d& t, double roll = 0.0) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = t;
  return X;
}

// A camera-like frame F: O's up is F's (0, -0.6, -0.8), the object 0.9 m away.
RigidTransform X_FW() {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = FrameFromZX(Eigen::Vector3d(0.0, -0.6, -0.8), Eigen::Vector3d::UnitX());
  X.translation() = Eigen::Vector3d(0.05, 0.1, 0.9);
  return X;
}

std::vector<Point3f> SurfaceCloud(const Superquadric& sq, double spacing) {
  std::vector<Point3f> cloud;
  for (const Eigen::Vector3d& p : SampleSurface(sq.shape, spacing))
    cloud.push_back((sq.X_FS * p).cast<float>());
  return cloud;
}

// The visible half (normals facing the camera at the origin of F) with Gaussian noise,
// plus its point reflection through `centre_F`.
std::vector<Point3f> MirroredCloud(const Superquadric& sq, double spacing, double sigma,
                                   const Eigen::Vector3d& centre_F, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Point3f> visible;
  for (const Eigen::Vector3d& p_S : SampleSurface(sq.shape, spacing)) {
    const Eigen::Vector3d p = sq.X_FS * p_S;
    const Eigen::Vector3d n = sq.X_FS.linear() * SurfaceNormal(sq.shape, p_S);
    if (n.dot(-p) <= 0.0) continue;
    const Eigen::Vector3d noisy =
        p + sigma * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    visible.push_back(noisy.cast<float>());
  }
  std::vector<Point3f> cloud = visible;
  for (const Point3f& p : visible)
    cloud.push_back((2.0 * centre_F - p.cast<double>()).cast<float>());
  return cloud;
}

Superquadric Placed(const SuperquadricShape& shape, double yaw, double roll = 0.0) {
  Superquadric sq;
  sq.shape = shape;
  sq.X_FS = X_FW() * Pose(yaw, Eigen::Vector3d(0.0, 0.0, shape.a.z()), roll);
  return sq;
}

const SuperquadricShape kBox{{0.07, 0.045, 0.0225}, 0.1, 0.1};
const SuperquadricShape kCylinder{{0.023, 0.023, 0.075}, 0.1, 1.0};
const SuperquadricShape kSphere{{0.035, 0.035, 0.035}, 1.0, 1.0};
const SuperquadricShape kPinched{{0.04, 0.06, 0.05}, 1.9, 1.9};
const SuperquadricShape kMixed{{0.05, 0.03, 0.04}, 0.5, 1.5};

// --- Jacobian ---------------------------------------------------------------------------

double Perturbed(FitResidual kind, SuperquadricShape s, Eigen::Vector3d p, int k, double h) {
  if (k < 3)
    s.a(k) += h;
  else if (k == 3)
    s.e1 += h;
  else if (k == 4)
    s.e2 += h;
  else if (k < 8)
    p(k - 5) -= h;  // translation step dt: p_S = p - dt
  else
    p = Eigen::AngleAxisd(h, Eigen::Vector3d::Unit(k - 8)).toRotationMatrix().transpose() * p;
  return FitPointResidual(kind, s, p, nullptr);
}

TEST(FitTest, AnalyticJacobianMatchesCentralDifferences) {
  // The whole exponent range: both exponents at the bounds, in each class of bench_fit
  // ([0.1, 0.5), [0.5, 1), [1, 1.5), [1.5, 1.9]) and mixed across them.
  const SuperquadricShape shapes[] = {kBox,
                                      kCylinder,
                                      kSphere,
                                      kPinched,
                                      kMixed,
                                      {{0.05, 0.04, 0.03}, 0.15, 1.85},
                                      {{0.015, 0.12, 0.06}, 1.85, 0.15},
                                      {{0.03, 0.05, 0.02}, 1.7, 0.3},
                                      {{0.09, 0.02, 0.1}, 1.2, 1.4},
                                      {{0.06, 0.06, 0.06}, 0.7, 1.6},
                                      {{0.02, 0.08, 0.04}, 1.9, 0.1},
                                      {{0.04, 0.03, 0.11}, 1.3, 0.6}};
  // Points inside, on and outside, on the axes (the log-domain path) and just off them
  // (the batched path next to its limit).
  const Eigen::Vector3d points[] = {
      {0.021, -0.013, 0.034}, {-0.06, 0.02, -0.01}, {0.01, 0.0, 0.05},   {0.0, 0.0, -0.04},
      {0.08, 0.05, 0.06},     {0.0, -0.03, 0.0},    {1e-4, 0.02, -0.03}, {0.012, -2e-4, 3e-4},
      {0.005, 0.004, 0.003},  {-0.11, 0.09, 0.13}};
  // Every mode's Jacobian is a column subset of these 11 (mode a: 0-4; b: + 5-7, 10; c: all).
  for (FitResidual kind : {FitResidual::kRadial, FitResidual::kSolina, FitResidual::kAuthors}) {
    for (const SuperquadricShape& s : shapes) {
      for (const Eigen::Vector3d& p : points) {
        FitJacobianRow J;
        const double r = FitPointResidual(kind, s, p, &J);
        ASSERT_TRUE(std::isfinite(r));
        ASSERT_TRUE(J.allFinite());
        EXPECT_NEAR(r, FitPointResidual(kind, s, p, nullptr), 1e-15);
        for (int k = 0; k < 11; ++k) {
          const double h = 1e-6;
          const double numeric =
              (Perturbed(kind, s, p, k, h) - Perturbed(kind, s, p, k, -h)) / (2 * h);
          EXPECT_NEAR(J(k), numeric, 1e-5 * std::max(1.0, std::abs(numeric)))
              << "residual " << static_cast<int>(kind) << " param " << k << " e " << s.e1 << ","
              << s.e2 << " p " << p.transpose();
        }
      }
    }
  }
}

TEST(FitTest, ResidualIsTheRadialDistance) {
  const SuperquadricShape s = kMixed;
  const Eigen::Vector3d q = SurfacePoint(s, 0.3, 0.9);
  EXPECT_NEAR(FitPointResidual(FitResidual::kRadial, s, q, nullptr), 0.0, 1e-12);
  EXPECT_NEAR(FitPointResidual(FitResidual::kRadial, s, 1.4 * q, nullptr), 0.4 * q.norm(), 1e-12);
  EXPECT_NEAR(FitPointResidual(FitResidual::kRadial, s, 0.7 * q, nullptr), -0.3 * q.norm(), 1e-12);
}

TEST(FitTest, ResidualIsFiniteEverywhere) {
  FitJacobianRow J;
  for (FitResidual kind : {FitResidual::kRadial, FitResidual::kSolina, FitResidual::kAuthors}) {
    for (const SuperquadricShape& s : {kBox, kPinched, kMixed}) {
      for (const Eigen::Vector3d& p :
           {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1e-200, 0, 0), Eigen::Vector3d(0, 0, 1e-30),
            Eigen::Vector3d(5.0, -5.0, 5.0), Eigen::Vector3d(0, 0.04, 0),
            Eigen::Vector3d(1e-9, 1e-9, 1e-9)}) {
        EXPECT_TRUE(std::isfinite(FitPointResidual(kind, s, p, &J))) << p.transpose();
        EXPECT_TRUE(J.allFinite()) << p.transpose();
      }
    }
  }
}

// --- Recovery ---------------------------------------------------------------------------

void ExpectShapeNear(const SuperquadricShape& got, const SuperquadricShape& want, double a_tol,
                     double e_tol) {
  EXPECT_NEAR(got.a.x(), want.a.x(), a_tol);
  EXPECT_NEAR(got.a.y(), want.a.y(), a_tol);
  EXPECT_NEAR(got.a.z(), want.a.z(), a_tol);
  EXPECT_NEAR(got.e1, want.e1, e_tol);
  EXPECT_NEAR(got.e2, want.e2, e_tol);
}

TEST(FitTest, RecoversKnownShapesExactlyFromNoiseFreeSamples) {
  for (FitMode mode : {FitMode::kShape, FitMode::kShapeYaw, FitMode::kFull}) {
    FitOptions options;
    options.mode = mode;
    options.max_iterations = 100;
    options.point_budget = 1500;
    SuperquadricFitter fitter(options, 20000);
    for (const SuperquadricShape& shape : {kBox, kCylinder, kSphere, kPinched, kMixed}) {
      const Superquadric truth = Placed(shape, 0.4);
      const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.003);
      // Mode a is given the true pose; b and c start 4 mm and 6 degrees off.
      RigidTransform X_FO = truth.X_FS;
      if (mode != FitMode::kShape)
        X_FO = truth.X_FS * Pose(0.1, Eigen::Vector3d(0.004, -0.003, 0.002));
      FitResult result;
      ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result).ok());
      SCOPED_TRACE(::testing::Message()
                   << "mode " << static_cast<int>(mode) << " e " << shape.e1 << "," << shape.e2);
      ExpectShapeNear(result.sq.shape, shape, 2e-4, 0.02);
      EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.003), 1e-3);
      EXPECT_LT((result.sq.X_FS.translation() - truth.X_FS.translation()).norm(), 5e-4);
      EXPECT_LT(result.rms_residual, 1e-4);
    }
  }
}

TEST(FitTest, MirroredNoisyHalfIsRecoveredToAFewPercent) {
  FitOptions options;
  SuperquadricFitter fitter(options, 20000);
  int seed = 1;
  for (const SuperquadricShape& shape : {kBox, kCylinder, kSphere, kMixed}) {
    const Superquadric truth = Placed(shape, 0.7);
    const std::vector<Point3f> cloud = MirroredCloud(truth, 0.003, 0.0015, truth.X_FS.translation(),
                                                     static_cast<std::uint64_t>(seed++));
    FitResult result;
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
    EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.003), 0.02) << shape.e1 << "," << shape.e2;
    EXPECT_EQ(result.points_used, options.point_budget);
  }
}

TEST(FitTest, FullModeRecoversATiltedObject) {
  FitOptions options;
  options.mode = FitMode::kFull;
  options.point_budget = 1000;
  SuperquadricFitter fitter(options, 20000);
  const Superquadric truth = Placed(kMixed, 0.3, 0.25);  // rolled 14 degrees off upright
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.003);
  FitResult result;
  ASSERT_TRUE(
      fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), Placed(kMixed, 0.3).X_FS, &result)
          .ok());
  ExpectShapeNear(result.sq.shape, kMixed, 5e-4, 0.03);
  EXPECT_LT(AngleBetween(result.sq.X_FS.linear().col(2), truth.X_FS.linear().col(2)), 0.01);
}

TEST(FitTest, ModeBTurnsALyingObjectAboutTheVertical) {
  // A cylinder on its side (S's z horizontal), its initial pose 8 degrees off in yaw about
  // the support normal: from the start with S's z along O's x, mode b's rotation is the yaw
  // about the vertical (the S axis closest to O's z), so the fit turns into the object.
  const SuperquadricShape shape{{0.03, 0.03, 0.07}, 0.1, 1.0};
  Superquadric truth;
  truth.shape = shape;
  truth.X_FS = X_FW() * Pose(0.5, Eigen::Vector3d(0.0, 0.0, shape.a.x())) *
               RigidTransform(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()));
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.003);
  // O: z up, x along the cylinder's axis but 8 degrees off.
  const RigidTransform X_FO = X_FW() * Pose(0.5 + 0.14, Eigen::Vector3d(0.0, 0.0, shape.a.x()));
  FitOptions options;
  options.axis_permutations = 2;  // S = O, and S's z along O's x
  options.point_budget = 1000;
  options.max_iterations = 60;
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result).ok());
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.003), 0.01);
  EXPECT_LT(AngleBetween(result.sq.X_FS.linear().col(2), truth.X_FS.linear().col(2)), 0.02);
}

// --- The whole exponent range (issue 17): orientation hypotheses ------------------------

// A superquadric resting on the table of X_FW(): `up` names the S axis that is vertical
// (2: upright; 0 or 1: lying on its side, S's z horizontal), turned `yaw` about the vertical.
Superquadric Resting(const SuperquadricShape& shape, double yaw, int up) {
  Superquadric sq;
  sq.shape = shape;
  RigidTransform X_OS = Pose(yaw, Eigen::Vector3d(0.0, 0.0, shape.a(up)));
  if (up == 0) X_OS = X_OS * RigidTransform(Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitY()));
  if (up == 1) X_OS = X_OS * RigidTransform(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()));
  sq.X_FS = X_FW() * X_OS;
  return sq;
}

TEST(FitTest, PinchedShapeIsFittedWithinTolerance) {
  // Both exponents 1.8 (a pinched, octahedron-like shape), the initial pose 10 degrees off
  // in yaw: the default options recover it to a few percent.
  const SuperquadricShape pinched{{0.045, 0.03, 0.05}, 1.8, 1.8};
  const Superquadric truth = Resting(pinched, 0.3, 2);
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.002);
  const RigidTransform X_FO = truth.X_FS * Pose(10.0 * kPi / 180.0, Eigen::Vector3d::Zero());
  SuperquadricFitter fitter(FitOptions{}, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result).ok());
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.002), 0.02);
  EXPECT_GT(result.sq.shape.e1, 1.5);
  EXPECT_GT(result.sq.shape.e2, 1.5);
}

TEST(FitTest, PinchedShapeStartedFortyFiveDegreesOffIsRecovered) {
  // Pinched cross-section and profile (e1, e2 > 1), the initial yaw 45 degrees off (what a
  // footprint rectangle can give for a diamond), a noisy seen half and its mirror image:
  // the fit recovers the surface, as the shape or as its 45-degree-turned description
  // (e2 -> 2 - e2), whichever explains the points better.
  const SuperquadricShape shape{{0.04, 0.04, 0.05}, 1.6, 1.7};
  const Superquadric truth = Resting(shape, 0.2, 2);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.002, 0.001, truth.X_FS.translation(), 45);
  const RigidTransform X_FO = truth.X_FS * Pose(kPi / 4, Eigen::Vector3d::Zero());
  FitOptions options;
  options.orientation_hypotheses = true;
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result).ok());
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.002), 0.03);
  EXPECT_GT(result.sq.shape.e1, 1.3);
}

TEST(FitTest, LyingCylindersAxisIsRecovered) {
  // A cylinder on its side, O as the pose stage gives it (z up, the cylinder's axis 5
  // degrees off O's y, then off O's x): the default's one upright start cannot describe
  // it (rms radial residual 7 % of its mean semi-axis), a lying hypothesis does, and the
  // fit's axis is the cylinder's. The default trigger (12 %) is set by the benchmark's
  // noisy completed clouds, which a good fit explains to 2-13 %; here, noise-free, 5 %.
  const SuperquadricShape cylinder{{0.03, 0.03, 0.08}, 0.1, 1.0};
  for (int up : {0, 1}) {
    const Superquadric truth = Resting(cylinder, 0.5, up);
    const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.002);
    const RigidTransform X_FO =
        X_FW() * Pose(0.5 + 5.0 * kPi / 180.0 + kPi / 2, Eigen::Vector3d(0.0, 0.0, cylinder.a.x()));
    FitOptions options;
    options.orientation_hypotheses = true;
    options.hypothesis_misfit = 0.05;
    SuperquadricFitter fitter(options, 20000);
    FitResult result;
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result).ok());
    SCOPED_TRACE(::testing::Message() << "up " << up);
    EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.002), 0.02);
    const double cos_axis =
        std::abs(result.sq.X_FS.linear().col(2).dot(truth.X_FS.linear().col(2)));
    EXPECT_GT(cos_axis, std::cos(0.03));  // the axis, whichever its sign
    EXPECT_EQ(result.final_solve.solve, FitSolve::kHypothesis);
  }
}

TEST(FitTest, AModeratelyExplainedLyingCylinderIsTurnedOnTheCompletedCloud) {
  // A cylinder on its side, its noisy seen half mirrored about the true centre, O as the
  // pose stage gives it (z up, the axis 5 degrees off O's y): the upright start explains
  // the completed cloud only moderately (between hypothesis_completed_misfit and
  // hypothesis_misfit), so the hypotheses are fitted to that cloud, and the lying one,
  // which explains it better, stands. Default options with the hypotheses on.
  const SuperquadricShape cylinder{{0.03, 0.03, 0.08}, 0.1, 1.0};
  const Superquadric truth = Resting(cylinder, 0.5, 1);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.002, 0.001, truth.X_FS.translation(), 11);
  const RigidTransform X_FO =
      X_FW() * Pose(0.5 + 5.0 * kPi / 180.0 + kPi / 2, Eigen::Vector3d(0.0, 0.0, cylinder.a.x()));
  // The first half of the cloud is the seen one (visible), the rest its mirror.
  auto fit = [&](bool hypotheses, FitResult* out) {
    FitOptions options;
    options.orientation_hypotheses = hypotheses;
    SuperquadricFitter fitter(options, 20000);
    return fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, out, nullptr,
                      static_cast<int>(cloud.size()) / 2);
  };
  FitResult result;
  ASSERT_TRUE(fit(true, &result).ok());
  FitResult upright_fit;
  ASSERT_TRUE(fit(false, &upright_fit).ok());
  EXPECT_GT(result.starts, 1);
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.002), 0.02);
  EXPECT_GT(MeanRadialErrorRatio(truth, upright_fit.sq, 0.002), 0.05);  // upright it cannot
  const double cos_axis = std::abs(result.sq.X_FS.linear().col(2).dot(truth.X_FS.linear().col(2)));
  EXPECT_GT(cos_axis, std::cos(0.05));
}

TEST(FitTest, ALyingCylinderIsRecoveredWithTheCheapHypotheses) {
  // With the orientation hypotheses (their cheap solves: the 1e-3 tolerance and the early
  // abandon), the lying cylinder of the test above, its noisy seen half mirrored, is
  // recovered with the other options at their defaults, also with the camera given (the
  // winner's free-space check: the lying cylinder stands where the camera saw it).
  FitOptions options;
  options.orientation_hypotheses = true;
  const SuperquadricShape cylinder{{0.03, 0.03, 0.08}, 0.1, 1.0};
  for (std::uint64_t seed : {11u, 12u, 13u, 111u, 112u, 113u}) {
    const bool with_camera = seed > 100;
    const Superquadric truth = Resting(cylinder, 0.5, 1);
    const std::vector<Point3f> cloud =
        MirroredCloud(truth, 0.002, 0.001, truth.X_FS.translation(), seed);
    const RigidTransform X_FO =
        X_FW() * Pose(0.5 + 5.0 * kPi / 180.0 + kPi / 2, Eigen::Vector3d(0.0, 0.0, cylinder.a.x()));
    SuperquadricFitter fitter(options, 20000);
    if (with_camera) fitter.SetViewpoint(Eigen::Vector3d::Zero());
    FitResult result;
    ASSERT_TRUE(fitter
                    .Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result, nullptr,
                         static_cast<int>(cloud.size()) / 2)
                    .ok());
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.002), 0.02);
    const double cos_axis =
        std::abs(result.sq.X_FS.linear().col(2).dot(truth.X_FS.linear().col(2)));
    EXPECT_GT(cos_axis, std::cos(0.05));
  }
}

TEST(FitTest, ASeenShapeNoHypothesisExplainsKeepsTheCompletedFit) {
  // A screwdriver-like object lying on the table (a thick handle and a thin shaft on one
  // axis: no superquadric describes it), seen from the camera side, mirrored: the
  // completed-cloud fit explains it badly, the hypotheses are fitted to the seen points,
  // none explains them well, and the completed-cloud fit stands.
  const Superquadric handle = Resting(SuperquadricShape{{0.016, 0.016, 0.05}, 0.1, 1.0}, 0.4, 1);
  Superquadric shaft = Resting(SuperquadricShape{{0.004, 0.004, 0.06}, 0.1, 1.0}, 0.4, 1);
  shaft.X_FS.translation() += handle.X_FS.linear().col(2) * 0.11;
  std::vector<Point3f> seen;
  for (const Superquadric* part : {&handle, static_cast<const Superquadric*>(&shaft)}) {
    const std::vector<Point3f> half =
        MirroredCloud(*part, 0.002, 0.0005, part->X_FS.translation(), 13);
    seen.insert(seen.end(), half.begin(), half.begin() + static_cast<long>(half.size() / 2));
  }
  const Eigen::Vector3d centre = handle.X_FS.translation() + handle.X_FS.linear().col(2) * 0.055;
  std::vector<Point3f> cloud = seen;
  for (const Point3f& p : seen) cloud.push_back((2.0 * centre - p.cast<double>()).cast<float>());
  RigidTransform X_FO = X_FW() * Pose(0.4, Eigen::Vector3d::Zero());
  X_FO.translation() = centre;
  FitOptions options;
  options.orientation_hypotheses = true;
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter
                  .Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result, nullptr,
                       static_cast<int>(seen.size()))
                  .ok());
  options.orientation_hypotheses = false;
  SuperquadricFitter without(options, 20000);
  FitResult completed;
  ASSERT_TRUE(without
                  .Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &completed, nullptr,
                       static_cast<int>(seen.size()))
                  .ok());
  EXPECT_GT(result.starts, completed.starts);  // tried
  EXPECT_NE(result.final_solve.solve, FitSolve::kHypothesis);
  EXPECT_EQ(result.sq.shape.a, completed.sq.shape.a);
}

TEST(FitTest, AWellExplainedFitTriesNoHypothesis) {
  // The hypotheses are decided by the residual: a box that the upright fit explains runs
  // one start only.
  const Superquadric truth = Placed(kBox, 0.4);
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.003);
  FitOptions options;
  options.orientation_hypotheses = true;
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter
                  .Fit(cloud.data(), static_cast<int>(cloud.size()),
                       truth.X_FS * Pose(0.05, Eigen::Vector3d::Zero()), &result)
                  .ok());
  EXPECT_EQ(result.starts, 1);
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.003), 0.01);
}

TEST(FitTest, RobustLossResistsOutliers) {
  const Superquadric truth = Placed(kCylinder, 0.2);
  std::vector<Point3f> cloud = SurfaceCloud(truth, 0.004);
  Rng rng(7);
  const std::size_t n = cloud.size();
  for (std::size_t i = 0; i < n / 10; ++i) {  // 10 % of points 2 to 5 cm off the surface
    const std::size_t k = static_cast<std::size_t>(rng.Uniform() * static_cast<double>(n));
    const Eigen::Vector3d c = truth.X_FS.translation();
    const Eigen::Vector3d p = cloud[k].cast<double>();
    cloud[k] = (p + (p - c).normalized() * (0.02 + 0.03 * rng.Uniform())).cast<float>();
  }
  double error[2] = {0.0, 0.0};
  int i = 0;
  for (FitLoss loss : {FitLoss::kNone, FitLoss::kCauchy}) {
    FitOptions options;
    options.loss = loss;
    options.point_budget = 1000;
    SuperquadricFitter fitter(options, 20000);
    FitResult result;
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
    error[i++] = MeanRadialErrorRatio(truth, result.sq, 0.003);
  }
  EXPECT_LT(error[1], 0.02);
  EXPECT_LT(error[1], 0.5 * error[0]);
}

TEST(FitTest, SwitchingAndMultiStartNeverDoWorse) {
  const Superquadric truth = Placed(kBox, 0.9);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.003, 0.001, truth.X_FS.translation(), 3);
  FitOptions plain;
  FitOptions more = plain;
  more.exponent_starts = 4;
  more.axis_permutations = 3;
  more.switching = true;
  FitResult a, b;
  SuperquadricFitter fa(plain, 20000), fb(more, 20000);
  ASSERT_TRUE(fa.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &a).ok());
  ASSERT_TRUE(fb.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &b).ok());
  EXPECT_LE(b.cost, a.cost * (1.0 + 1e-12));
  EXPECT_GE(b.starts, 12);
  EXPECT_EQ(a.starts, 1);
}

// The plane the superquadric stands on (its lowest point), n = its z axis, in F.
Plane TableUnder(const Superquadric& sq) {
  Plane p;
  p.n = sq.X_FS.linear().col(2);
  p.d = -p.n.dot(sq.X_FS.translation() - sq.shape.a.z() * p.n);
  return p;
}

TEST(FitTest, VisibleRefinementCorrectsABiasedCentre) {
  // A ball whose completed cloud was mirrored about a centre 6 mm towards the camera (what
  // the footprint centre of a half-seen round object does).
  const Superquadric truth = Placed(kSphere, 0.0);
  const Eigen::Vector3d c = truth.X_FS.translation();
  const Eigen::Vector3d towards =
      -(c - c.dot(truth.X_FS.linear().col(2)) * truth.X_FS.linear().col(2)).normalized();
  const Eigen::Vector3d biased = c + 0.006 * towards;
  const std::vector<Point3f> cloud = MirroredCloud(truth, 0.003, 0.001, biased, 21);
  RigidTransform X_FO = truth.X_FS;
  X_FO.translation() = biased;
  const Plane table = TableUnder(truth);
  double error[2] = {0.0, 0.0};
  bool refined[2] = {false, false};
  for (int k = 0; k < 2; ++k) {
    FitOptions options;
    options.refine_visible = k == 1;
    SuperquadricFitter fitter(options, 20000);
    FitResult result;
    ASSERT_TRUE(fitter
                    .Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result, &table,
                         static_cast<int>(cloud.size() / 2))
                    .ok());
    error[k] = MeanRadialErrorRatio(truth, result.sq, 0.003);
    refined[k] = result.refined;
  }
  EXPECT_FALSE(refined[0]);
  EXPECT_TRUE(refined[1]);
  EXPECT_GT(error[0], 0.03);
  EXPECT_LT(error[1], 0.015);
}

TEST(FitTest, RoundRefinementFindsAHalfSeenCylindersCentre) {
  // A cylinder mirrored about a centre 5 mm towards the camera. A free refinement on the
  // seen half can stretch one axis behind it (and is then rejected); kept round, the front
  // arc fixes the centre and the radius.
  const Superquadric truth = Placed(kCylinder, 0.3);
  const Eigen::Vector3d c = truth.X_FS.translation();
  const Eigen::Vector3d up = truth.X_FS.linear().col(2);
  const Eigen::Vector3d towards = -(c - c.dot(up) * up).normalized();
  const Eigen::Vector3d biased = c + 0.005 * towards;
  const std::vector<Point3f> cloud = MirroredCloud(truth, 0.002, 0.001, biased, 29);
  RigidTransform X_FO = truth.X_FS;
  X_FO.translation() = biased;
  const Plane table = TableUnder(truth);
  double error[3] = {0.0, 0.0, 0.0};
  double centre_error[3] = {0.0, 0.0, 0.0};
  FitResult result[3];
  for (int k = 0; k < 3; ++k) {
    FitOptions options;
    // Tight plausibility limits, under which the free refinement that stretches behind the
    // seen half is rejected.
    options.refine_max_shift = 0.35;
    options.refine_max_axis_change = 0.2;
    options.refine_round = k >= 1;
    // 2: the round refinement may not change any axis, so it fails its plausibility test
    // and the free refinement is tried instead.
    if (k == 2) options.round_max_axis_change = 0.0;
    SuperquadricFitter fitter(options, 20000);
    ASSERT_TRUE(fitter
                    .Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result[k], &table,
                         static_cast<int>(cloud.size() / 2))
                    .ok());
    error[k] = MeanRadialErrorRatio(truth, result[k].sq, 0.003);
    centre_error[k] = (result[k].sq.X_FS.translation() - c).norm();
  }
  EXPECT_TRUE(result[1].refined);
  EXPECT_EQ(result[1].sq.shape.a.x(), result[1].sq.shape.a.y());
  EXPECT_EQ(result[1].sq.shape.e2, 1.0);
  EXPECT_LT(centre_error[1], 1e-3);
  EXPECT_LT(error[1], 0.015);
  EXPECT_LT(error[1], 0.5 * error[0]);
  // The fallback is the free refinement's (or the completed-cloud fit's) answer.
  EXPECT_EQ(result[2].sq.shape.a, result[0].sq.shape.a);
  EXPECT_EQ(centre_error[2], centre_error[0]);
}

// One cloud fitted three ways: with `options` and the camera at F's origin, with `options`
// and no viewpoint, with `other` and the camera.
void FitThreeWays(const std::vector<Point3f>& cloud, const RigidTransform& X_FO, const Plane& table,
                  int visible, const FitOptions& options, const FitOptions& other,
                  FitResult* with_viewpoint, FitResult* without_viewpoint,
                  FitResult* other_result) {
  SuperquadricFitter fitter(options, 20000), plain(options, 20000), variant(other, 20000);
  fitter.SetViewpoint(Eigen::Vector3d::Zero());
  variant.SetViewpoint(Eigen::Vector3d::Zero());
  const int n = static_cast<int>(cloud.size());
  EXPECT_TRUE(fitter.Fit(cloud.data(), n, X_FO, with_viewpoint, &table, visible).ok());
  EXPECT_TRUE(plain.Fit(cloud.data(), n, X_FO, without_viewpoint, &table, visible).ok());
  EXPECT_TRUE(variant.Fit(cloud.data(), n, X_FO, other_result, &table, visible).ok());
}

// The free-space evidence (FitOptions::refine_coverage, SetViewpoint): the fits of a
// half-seen cylinder (its seen half mirrored about its centre), with the camera at F's
// origin (where MirroredCloud saw it from), without a viewpoint, and with the check off.
struct CoverageFits {
  Superquadric truth;
  FitResult with_viewpoint, without_viewpoint, check_off;
};
CoverageFits FitHalfSeenCylinder(bool refine_round) {
  CoverageFits f;
  f.truth = Placed(kCylinder, 0.0);
  const std::vector<Point3f> cloud =
      MirroredCloud(f.truth, 0.002, 0.001, f.truth.X_FS.translation(), 7);
  const Plane table = TableUnder(f.truth);
  FitOptions options;
  options.refine_round = refine_round;
  FitOptions off = options;
  off.refine_coverage = false;
  const int n = static_cast<int>(cloud.size());
  FitThreeWays(cloud, f.truth.X_FS, table, n / 2, options, off, &f.with_viewpoint,
               &f.without_viewpoint, &f.check_off);
  return f;
}

TEST(FitTest, ARefinementGrownWhereTheCameraSawPastTheObjectIsNotKept) {
  // Free on the seen half (no round refinement), the refinement stretches the cylinder's
  // cross-section (a1 23 -> 29 mm); the camera, looking down on it, would have seen the
  // stretched top where it saw past the object.
  const CoverageFits f = FitHalfSeenCylinder(false);
  const double stretched = MeanRadialErrorRatio(f.truth, f.without_viewpoint.sq, 0.003);
  const double checked = MeanRadialErrorRatio(f.truth, f.with_viewpoint.sq, 0.003);
  EXPECT_TRUE(f.without_viewpoint.refined);
  EXPECT_GT(stretched, 0.05);
  EXPECT_FALSE(f.with_viewpoint.refined);
  EXPECT_LT(checked, 0.5 * stretched);
  // Without a viewpoint, or with the check off, the fitter is the one before the check.
  EXPECT_EQ(f.check_off.sq.shape.a, f.without_viewpoint.sq.shape.a);
  EXPECT_EQ(f.check_off.sq.X_FS.matrix(), f.without_viewpoint.sq.X_FS.matrix());
}

TEST(FitTest, ARefinementTheCameraSawWhollyIsKept) {
  // The round refinement of the same cylinder stays within what the camera saw: kept.
  const CoverageFits f = FitHalfSeenCylinder(true);
  EXPECT_TRUE(f.with_viewpoint.refined);
  EXPECT_EQ(f.with_viewpoint.sq.shape.a, f.without_viewpoint.sq.shape.a);
  EXPECT_LT(MeanRadialErrorRatio(f.truth, f.with_viewpoint.sq, 0.003), 0.015);
}

// A tall box standing behind an occluder (mOSD's stacked boxes): the camera at F's origin
// sees the upper part of its front face and its top; that seen part is mirrored about a
// centre where the pose stage would put it from those points alone (the middle of the
// seen height, 2 cm towards the camera). The completed cloud is no box: the upright fit
// explains it badly, so the hypotheses are fitted to the seen points.
struct HiddenBoxFits {
  Superquadric truth;
  FitResult with_viewpoint, without_viewpoint, no_hypotheses;
};
HiddenBoxFits FitBoxBehindAnOccluder() {
  HiddenBoxFits f;
  const SuperquadricShape box{{0.11, 0.035, 0.13}, 0.1, 0.1};
  f.truth = Placed(box, 0.0);
  const Plane table = TableUnder(f.truth);
  const std::vector<Point3f> all =
      MirroredCloud(f.truth, 0.003, 0.001, f.truth.X_FS.translation(), 5);
  std::vector<Point3f> seen;
  for (std::size_t i = 0; i < all.size() / 2; ++i)
    if (table.n.dot(all[i].cast<double>()) + table.d > box.a.z()) seen.push_back(all[i]);
  const Eigen::Vector3d up = table.n;
  const Eigen::Vector3d c = f.truth.X_FS.translation();
  Eigen::Vector3d towards = -(c - c.dot(up) * up).normalized();
  const Eigen::Vector3d centre = c + 0.5 * box.a.z() * up + 0.02 * towards;
  std::vector<Point3f> cloud = seen;
  for (const Point3f& p : seen) cloud.push_back((2.0 * centre - p.cast<double>()).cast<float>());
  RigidTransform X_FO = f.truth.X_FS;
  X_FO.translation() = centre;
  FitOptions options;
  options.orientation_hypotheses = true;
  FitOptions off = options;
  off.orientation_hypotheses = false;
  FitThreeWays(cloud, X_FO, table, static_cast<int>(seen.size()), options, off, &f.with_viewpoint,
               &f.without_viewpoint, &f.no_hypotheses);
  return f;
}

TEST(FitTest, AHypothesisGrownWhereTheCameraSawPastTheObjectDoesNotStand) {
  // On the seen points alone nothing holds the box's unseen side: a seen face is
  // explained as well by any larger face containing it. Without the camera the winning
  // hypothesis (refined) describes the box as 260 x 220 mm and 131 mm deep (it is 70 mm
  // deep), what the fitter did to three real mOSD boxes, which then had no grasp; with the
  // camera given, its top and side stand where the camera saw past the box, so it does not
  // stand and the fit is the one without the hypotheses.
  const HiddenBoxFits f = FitBoxBehindAnOccluder();
  EXPECT_GT(f.without_viewpoint.starts, f.no_hypotheses.starts);  // tried
  EXPECT_GT(f.with_viewpoint.starts, f.no_hypotheses.starts);
  const double grown = MeanRadialErrorRatio(f.truth, f.without_viewpoint.sq, 0.003);
  const double kept = MeanRadialErrorRatio(f.truth, f.with_viewpoint.sq, 0.003);
  EXPECT_GT(grown, 0.4);
  EXPECT_LT(kept, 0.5 * grown);
  EXPECT_EQ(f.with_viewpoint.sq.shape.a, f.no_hypotheses.sq.shape.a);
  EXPECT_EQ(f.with_viewpoint.sq.X_FS.matrix(), f.no_hypotheses.sq.X_FS.matrix());
  // The box's depth (its extent along the horizontal towards the camera), half of it.
  auto half_depth = [&](const FitResult& r) {
    const Eigen::Vector3d towards = f.truth.X_FS.linear().col(1);
    double d = 0.0;
    for (int c = 0; c < 3; ++c)
      d += r.sq.shape.a(c) * std::abs(r.sq.X_FS.linear().col(c).dot(towards));
    return d;
  };
  EXPECT_GT(half_depth(f.without_viewpoint), 1.7 * f.truth.shape.a.y());
  EXPECT_LT(half_depth(f.with_viewpoint), 1.5 * f.truth.shape.a.y());
}

TEST(FitTest, DiamondCheckTurnsADiamondFitBackIntoTheSquare) {
  // A cube started 40 degrees off its true yaw: from the round first guess (e2 = 1) the
  // cross-section settles as the 45-degree-turned diamond (e2 near 1.9), a local minimum
  // that describes it worse; the check tries the square and keeps it. (Started on the
  // coarse subsample the fit finds the square itself: the check is the safety net of
  // the fine-only fitter, coarse_points 0.)
  const SuperquadricShape cube{{0.025, 0.025, 0.025}, 0.1, 0.1};
  const Superquadric truth = Placed(cube, 0.2);
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.002);
  const RigidTransform X_FO = truth.X_FS * Pose(40.0 * kPi / 180.0, Eigen::Vector3d::Zero());
  FitResult result[2];
  for (int k = 0; k < 2; ++k) {
    FitOptions options;
    options.diamond_check = k == 1;
    options.point_budget = 1000;
    options.coarse_points = 0;
    SuperquadricFitter fitter(options, 20000);
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result[k]).ok());
  }
  EXPECT_GT(result[0].sq.shape.e2, 1.3);
  EXPECT_LT(result[1].sq.shape.e2, 0.3);
  EXPECT_LT(result[1].cost, result[0].cost);
  EXPECT_LT(MeanRadialErrorRatio(truth, result[1].sq, 0.002), 0.01);
  EXPECT_GT(result[1].starts, result[0].starts);
}

TEST(FitTest, SupportContactFixesTheHeight) {
  // A box mirrored about a centre 2 mm too high: without the table its bottom floats.
  const Superquadric truth = Placed(kBox, 0.3);
  const Eigen::Vector3d up = truth.X_FS.linear().col(2);
  const Eigen::Vector3d high = truth.X_FS.translation() + 0.002 * up;
  const std::vector<Point3f> cloud = MirroredCloud(truth, 0.003, 0.0005, high, 23);
  RigidTransform X_FO = truth.X_FS;
  X_FO.translation() = high;
  const Plane table = TableUnder(truth);
  FitOptions options;
  options.refine_visible = false;
  SuperquadricFitter fitter(options, 20000);
  FitResult with, without;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &with, &table).ok());
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &without).ok());
  EXPECT_NEAR(with.sq.shape.a.z(), kBox.a.z(), 5e-4);
  EXPECT_GT(std::abs(without.sq.shape.a.z() - kBox.a.z()), 1e-3);
  // The contact is one weighted residual against the mirrored top's pull: the bottom comes
  // down most of the way.
  const double bottom = table.SignedDistance(with.sq.X_FS.translation()) - with.sq.shape.a.z();
  const double bottom_without =
      table.SignedDistance(without.sq.X_FS.translation()) - without.sq.shape.a.z();
  EXPECT_LT(std::abs(bottom), 0.5 * std::abs(bottom_without));
}

// --- Solve summary -----------------------------------------------------------------------

TEST(FitTest, SummaryDescribesTheSolveThatProducedTheFit) {
  const Superquadric truth = Placed(kMixed, 0.4);
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.003);
  const RigidTransform X_FO = truth.X_FS * Pose(0.1, Eigen::Vector3d(0.004, -0.003, 0.002));
  FitOptions options;
  options.max_iterations = 100;
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result).ok());
  const FitSolveSummary& solve = result.final_solve;
  EXPECT_EQ(solve.solve, FitSolve::kStart);
  EXPECT_TRUE(Converged(solve.termination)) << ToString(solve.termination);
  EXPECT_EQ(solve.final_cost, result.cost);
  EXPECT_GT(solve.initial_cost, solve.final_cost);
  EXPECT_GE(solve.iterations, 1);
  EXPECT_EQ(solve.iterations, result.iterations);  // one start, nothing after it
}

TEST(FitTest, SummaryReportsTheIterationLimit) {
  const Superquadric truth = Placed(kBox, 0.3);
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.003);
  FitOptions options;
  options.max_iterations = 1;
  options.orientation_hypotheses = false;  // a fit cut off after one step explains badly
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
  EXPECT_EQ(result.final_solve.termination, FitTermination::kMaxIterations);
  EXPECT_FALSE(Converged(result.final_solve.termination));
  EXPECT_EQ(result.final_solve.iterations, 1);
}

// Fits the noisy seen half of `truth` and its mirror image about the true centre
// (MirroredCloud: 3 mm spacing, 1.5 mm noise), the first half marked seen, from the true
// pose, without a support plane.
Status FitMirroredHalf(const FitOptions& options, const Superquadric& truth, std::uint64_t seed,
                       FitResult* result) {
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.003, 0.0015, truth.X_FS.translation(), seed);
  SuperquadricFitter fitter(options, 20000);
  return fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, result, nullptr,
                    static_cast<int>(cloud.size()) / 2);
}

TEST(FitTest, WorkBudgetBoundsTheFitWhateverTheSettings) {
  // Every solve at its most: 12 starts, switching, the hypotheses, no convergence test,
  // 10,000 iterations each. The budget stops them all; the fit is still a fit.
  const Superquadric truth = Placed(kMixed, 0.5);
  FitOptions options;
  options.max_iterations = options.switch_iterations = options.refine_iterations = 10000;
  options.start_iterations = 10000;
  options.exponent_starts = FitOptions::kMaxExponentStarts;
  options.axis_permutations = FitOptions::kMaxAxisPermutations;
  options.switching = true;
  options.orientation_hypotheses = true;
  options.hypothesis_misfit = 0.0;  // always tried
  options.step_tolerance = options.cost_tolerance = options.gradient_tolerance = 0.0;
  options.work_budget = 20000;
  FitResult result;
  ASSERT_TRUE(FitMirroredHalf(options, truth, 7, &result).ok());
  EXPECT_GE(result.point_evaluations, options.work_budget);
  EXPECT_LE(result.point_evaluations, options.work_budget + 30L * options.point_budget);
  EXPECT_TRUE(result.sq.shape.a.allFinite());
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.003), 0.05);
}

TEST(FitTest, WorkBudgetDoesNotBindOnAnOrdinaryFit) {
  const Superquadric truth = Placed(kBox, 0.3);
  FitOptions options;
  FitResult result;
  ASSERT_TRUE(FitMirroredHalf(options, truth, 3, &result).ok());
  // Well under the budget, the hypotheses included (this noisy box tries them).
  EXPECT_LT(2 * result.point_evaluations, options.work_budget);
  options.work_budget = 1L << 40;
  FitResult same;
  ASSERT_TRUE(FitMirroredHalf(options, truth, 3, &same).ok());
  EXPECT_EQ(same.sq.shape.a, result.sq.shape.a);
  EXPECT_EQ(same.sq.X_FS.matrix(), result.sq.X_FS.matrix());
}

// Points on the six faces of a cuboid of half sides `half` (sharp edges, which no
// superquadric has: its best description has both exponents at their lower bound), every
// `spacing` metres, with Gaussian noise `sigma` (m), placed by X_FS.
std::vector<Point3f> CuboidCloud(const Eigen::Vector3d& half, const RigidTransform& X_FS,
                                 double spacing, double sigma, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Point3f> cloud;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const int nu = static_cast<int>(std::ceil(2.0 * half(u) / spacing));
    const int nv = static_cast<int>(std::ceil(2.0 * half(v) / spacing));
    for (int side = -1; side <= 1; side += 2) {
      for (int i = 0; i <= nu; ++i) {
        for (int k = 0; k <= nv; ++k) {
          Eigen::Vector3d p;
          p(axis) = side * half(axis);
          p(u) = -half(u) + 2.0 * half(u) * i / nu;
          p(v) = -half(v) + 2.0 * half(v) * k / nv;
          p += sigma * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
          cloud.push_back((X_FS * p).cast<float>());
        }
      }
    }
  }
  return cloud;
}

TEST(FitTest, AnExponentAtItsBoundIsHeldNotCrawledAlong) {
  // A noisy cuboid's sharp edges pull both exponents below their lower bound 0.1: the fit
  // ends with them at the bound. Projected (hold_at_bounds off), each step computed as if they
  // could move on is cut at the bound, its share for the other parameters is wrong, the
  // gain ratio rejects it, the damping grows: a crawl along the bound. Held there (the
  // active set) while the gradient points out of the box, the exponents stay exactly at
  // the bound and the other parameters converge in a few steps (here 5 against the
  // projected solve's whole budget of 40, with GCC's and clang's rounding alike).
  const Superquadric truth = Placed(kBox, 0.3);
  const std::vector<Point3f> cloud = CuboidCloud(kBox.a, truth.X_FS, 0.003, 0.0015, 5);
  FitOptions options;
  options.refine_visible = false;
  options.diamond_check = false;
  SuperquadricFitter projected_fitter(options, 20000);
  FitResult projected;
  ASSERT_TRUE(
      projected_fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &projected)
          .ok());
  options.hold_at_bounds = true;
  SuperquadricFitter held_fitter(options, 20000);
  FitResult held;
  ASSERT_TRUE(
      held_fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &held).ok());
  EXPECT_TRUE(Converged(held.final_solve.termination)) << ToString(held.final_solve.termination);
  EXPECT_EQ(held.sq.shape.e1, kMinExponent);
  EXPECT_EQ(held.sq.shape.e2, kMinExponent);
  EXPECT_LE(held.final_solve.iterations, 15);
  EXPECT_LE(2 * held.final_solve.iterations, projected.final_solve.iterations);
  EXPECT_LT(MeanRadialErrorRatio(truth, held.sq, 0.003), 0.02);
}

TEST(FitTest, SummaryReportsGivingUpAtTheDampingLimitAsNotConverged) {
  // With every tolerance 0 the solve runs on past the minimum, where no step lowers the
  // cost any more: it is rejected until the damping passes its limit.
  const Superquadric truth = Placed(kSphere, 0.0);
  const std::vector<Point3f> cloud = SurfaceCloud(truth, 0.004);
  FitOptions options;
  options.step_tolerance = 0.0;
  options.cost_tolerance = 0.0;
  options.gradient_tolerance = 0.0;
  options.max_iterations = 500;
  SuperquadricFitter fitter(options, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
  EXPECT_EQ(result.final_solve.termination, FitTermination::kDampingTooLarge);
  EXPECT_FALSE(Converged(result.final_solve.termination));
  EXPECT_LT(result.final_solve.iterations, options.max_iterations);
  EXPECT_STREQ(ToString(result.final_solve.termination), "damping_too_large");
}

TEST(FitTest, SummaryNamesTheRefinementAndTheDiamondCheck) {
  // The half-seen cylinder of RoundRefinementFindsAHalfSeenCylindersCentre: kept round.
  const Superquadric cylinder = Placed(kCylinder, 0.3);
  const Eigen::Vector3d c = cylinder.X_FS.translation();
  const Eigen::Vector3d up = cylinder.X_FS.linear().col(2);
  const Eigen::Vector3d biased = c - 0.005 * (c - c.dot(up) * up).normalized();
  const std::vector<Point3f> cloud = MirroredCloud(cylinder, 0.002, 0.001, biased, 29);
  RigidTransform X_FO = cylinder.X_FS;
  X_FO.translation() = biased;
  const Plane table = TableUnder(cylinder);
  SuperquadricFitter fitter(FitOptions{}, 20000);
  FitResult round;
  ASSERT_TRUE(fitter
                  .Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &round, &table,
                       static_cast<int>(cloud.size() / 2))
                  .ok());
  ASSERT_TRUE(round.refined);
  EXPECT_EQ(round.final_solve.solve, FitSolve::kRoundRefinement);
  EXPECT_EQ(round.final_solve.final_cost, round.cost);
  EXPECT_LE(round.final_solve.iterations, FitOptions{}.refine_iterations);

  // The cube of DiamondCheckTurnsADiamondFitBackIntoTheSquare: the square stands.
  const SuperquadricShape cube{{0.025, 0.025, 0.025}, 0.1, 0.1};
  const Superquadric box = Placed(cube, 0.2);
  const std::vector<Point3f> box_cloud = SurfaceCloud(box, 0.002);
  FitOptions options;
  options.point_budget = 1000;
  options.coarse_points = 0;  // see DiamondCheckTurnsADiamondFitBackIntoTheSquare
  SuperquadricFitter box_fitter(options, 20000);
  FitResult square;
  ASSERT_TRUE(box_fitter
                  .Fit(box_cloud.data(), static_cast<int>(box_cloud.size()),
                       box.X_FS * Pose(40.0 * kPi / 180.0, Eigen::Vector3d::Zero()), &square)
                  .ok());
  EXPECT_EQ(square.final_solve.solve, FitSolve::kDiamondCheck);
}

// --- Invariance, determinism, failures, memory ------------------------------------------

TEST(FitTest, SameCloudMovedRigidlyGivesTheSameShape) {
  const Superquadric truth = Placed(kMixed, 0.5);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.003, 0.001, truth.X_FS.translation(), 11);
  RigidTransform T = RigidTransform::Identity();
  T.linear() =
      Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.4, 0.25, 1.3);
  std::vector<Point3f> moved;
  for (const Point3f& p : cloud) moved.push_back((T * p.cast<double>()).cast<float>());
  for (FitMode mode : {FitMode::kShape, FitMode::kShapeYaw, FitMode::kFull}) {
    FitOptions options;
    options.mode = mode;
    SuperquadricFitter fitter(options, 20000);
    FitResult a, b;
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &a).ok());
    ASSERT_TRUE(fitter.Fit(moved.data(), static_cast<int>(moved.size()), T * truth.X_FS, &b).ok());
    // float rounding of the moved input is the only difference.
    ExpectShapeNear(b.sq.shape, a.sq.shape, 1e-5, 1e-3);
    EXPECT_LT((b.sq.X_FS.matrix() - (T * a.sq.X_FS).matrix()).cwiseAbs().maxCoeff(), 1e-4);
  }
}

TEST(FitTest, IsDeterministic) {
  const Superquadric truth = Placed(kBox, 0.2);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.002, 0.002, truth.X_FS.translation(), 5);
  FitOptions options;
  options.exponent_starts = 2;
  options.switching = true;
  SuperquadricFitter f1(options, 20000), f2(options, 20000);
  FitResult a, b, c;
  ASSERT_TRUE(f1.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &a).ok());
  ASSERT_TRUE(f2.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &b).ok());
  ASSERT_TRUE(f1.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &c).ok());
  for (const FitResult* r : {&b, &c}) {
    EXPECT_EQ(r->sq.shape.a, a.sq.shape.a);
    EXPECT_EQ(r->sq.shape.e1, a.sq.shape.e1);
    EXPECT_EQ(r->sq.shape.e2, a.sq.shape.e2);
    EXPECT_EQ(r->sq.X_FS.matrix(), a.sq.X_FS.matrix());
    EXPECT_EQ(r->cost, a.cost);
    EXPECT_EQ(r->iterations, a.iterations);
  }
}

void ExpectFailure(SuperquadricFitter& fitter, const std::vector<Point3f>& cloud, StatusCode code) {
  FitResult result;
  const Status st = fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FW(), &result);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.code(), code) << st.reason();
  EXPECT_FALSE(result.status.ok());
  EXPECT_GT(std::string(st.reason()).size(), 5u);
  EXPECT_TRUE(result.sq.shape.a.allFinite() && result.sq.X_FS.matrix().allFinite() &&
              std::isfinite(result.cost));
  EXPECT_EQ(result.final_solve.solve, FitSolve::kNone);
  EXPECT_EQ(result.final_solve.termination, FitTermination::kNone);
}

// A shallow cap of a 1 m sphere, 9 cm across: the points alone would take a metre-sized
// superquadric. No semi-axis may exceed the points' largest extent (issue 18's probe saw
// a 1.75 m semi-axis on a 9 cm object).
TEST(FitTest, SemiAxesAreBoundedByTheObjectsExtent) {
  FitOptions options;
  SuperquadricFitter fitter(options, 20000);
  const RigidTransform X_FO = X_FW();
  std::vector<Point3f> cloud;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (double x = -0.045; x <= 0.045; x += 0.003) {
    for (double y = -0.045; y <= 0.045; y += 0.003) {
      if (x * x + y * y > 0.045 * 0.045) continue;
      const Eigen::Vector3d p_O(x, y, 0.02 + std::sqrt(1.0 - x * x - y * y) - 1.0 + 0.001);
      lo = lo.cwiseMin(p_O);
      hi = hi.cwiseMax(p_O);
      cloud.push_back((X_FO * p_O).cast<float>());
    }
  }
  const double extent = (hi - lo).maxCoeff();
  ASSERT_LT(extent, 0.1);
  FitResult result;
  const Status s = fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), X_FO, &result);
  if (s.ok()) {
    EXPECT_LE(result.sq.shape.a.maxCoeff(), extent + 1e-9) << result.sq.shape.a.transpose();
  } else {
    EXPECT_FALSE(std::string(s.reason()).empty());
  }
}

TEST(FitTest, DegenerateInputsFailWithAReason) {
  FitOptions options;
  options.mode = FitMode::kFull;
  SuperquadricFitter fitter(options, 1000);
  const Eigen::Vector3f c = X_FW().translation().cast<float>();
  std::vector<Point3f> few;
  for (int i = 0; i < 11; ++i)
    few.push_back(c + Point3f(0.01f * i, 0.02f * (i % 3), 0.01f * (i % 2)));
  ExpectFailure(fitter, few, StatusCode::kDegenerate);  // 11 points for 11 parameters
  ExpectFailure(fitter, {}, StatusCode::kDegenerate);
  std::vector<Point3f> line, spot, nans;
  for (int i = 0; i < 200; ++i) {
    line.push_back(c + Point3f(0.001f * i, -0.0005f * i, 0.0002f * i));
    spot.push_back(c + Point3f(1e-5f * (i % 3), 0.0f, 0.0f));
    nans.push_back(NanPoint());
  }
  ExpectFailure(fitter, line, StatusCode::kDegenerate);
  ExpectFailure(fitter, spot, StatusCode::kDegenerate);
  ExpectFailure(fitter, nans, StatusCode::kDegenerate);
  std::vector<Point3f> too_many(1001, c);
  ExpectFailure(fitter, too_many, StatusCode::kCapacityExceeded);
}

TEST(FitTest, NaNPointsAreSkippedNotFitted) {
  const Superquadric truth = Placed(kSphere, 0.0);
  std::vector<Point3f> cloud = SurfaceCloud(truth, 0.004);
  for (std::size_t i = 0; i < cloud.size(); i += 5) cloud[i] = NanPoint();
  SuperquadricFitter fitter(FitOptions{}, 20000);
  FitResult result;
  ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
  EXPECT_LT(MeanRadialErrorRatio(truth, result.sq, 0.003), 1e-3);
}

// A cloud with non-finite points (NaN, infinite) in both halves takes the walk over the
// finite points; the same cloud without them, the direct pick of every k-th point. Both
// pick the same points, so the fits are the same to the bit.
TEST(FitTest, NonFinitePointsLeaveTheSameSubsampleAsTheirAbsence) {
  const Superquadric truth = Placed(kMixed, 0.3);
  const std::vector<Point3f> clean =
      MirroredCloud(truth, 0.002, 0.0015, truth.X_FS.translation(), 11);
  const int clean_visible = static_cast<int>(clean.size()) / 2;
  ASSERT_GT(clean.size(), 2u * 400u);  // more than the point budget: a strided subsample
  std::vector<Point3f> dirty;
  int dirty_visible = 0;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    if (i % 7 == 3) dirty.push_back(NanPoint());
    if (i % 11 == 5) dirty.push_back(Point3f(std::numeric_limits<float>::infinity(), 0.0f, 0.0f));
    if (static_cast<int>(i) == clean_visible) dirty_visible = static_cast<int>(dirty.size());
    dirty.push_back(clean[i]);
  }
  SuperquadricFitter fitter(FitOptions{}, 20000);
  FitResult a, b;
  ASSERT_TRUE(
      fitter
          .Fit(clean.data(), static_cast<int>(clean.size()), truth.X_FS, &a, nullptr, clean_visible)
          .ok());
  ASSERT_TRUE(
      fitter
          .Fit(dirty.data(), static_cast<int>(dirty.size()), truth.X_FS, &b, nullptr, dirty_visible)
          .ok());
  EXPECT_EQ(a.points_used, b.points_used);
  EXPECT_EQ(a.sq.shape.a, b.sq.shape.a);
  EXPECT_EQ(a.sq.shape.e1, b.sq.shape.e1);
  EXPECT_EQ(a.sq.shape.e2, b.sq.shape.e2);
  EXPECT_EQ(a.sq.X_FS.matrix(), b.sq.X_FS.matrix());
  EXPECT_EQ(a.cost, b.cost);
  EXPECT_EQ(a.iterations, b.iterations);
}

// The reported cost is the cost of the reported superquadric: 0.5 sum r_i^2 of the
// per-point residual (FitPointResidual) over the points, which the fitter evaluates in
// blocks (the points moved into S by a vector loop, their logarithms at once, a trial
// step's sum cut short once it passes the current cost).
TEST(FitTest, ReportedCostIsTheSumOfThePointResiduals) {
  for (const SuperquadricShape& shape : {kBox, kCylinder, kPinched}) {
    const Superquadric truth = Placed(shape, 0.4);
    const std::vector<Point3f> cloud =
        MirroredCloud(truth, 0.006, 0.002, truth.X_FS.translation(), 17);
    FitOptions options;
    options.point_budget = static_cast<int>(cloud.size());  // every point: no subsample
    options.refine_visible = false;
    options.diamond_check = false;
    SuperquadricFitter fitter(options, 20000);
    FitResult result;
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
    ASSERT_EQ(result.points_used, static_cast<int>(cloud.size()));
    ASSERT_EQ(result.final_solve.solve, FitSolve::kStart);
    const RigidTransform X_SF = result.sq.X_FS.inverse();
    double cost = 0.0;
    for (const Point3f& p : cloud) {
      const double r = FitPointResidual(FitResidual::kAuthors, result.sq.shape,
                                        X_SF * p.cast<double>(), nullptr);
      cost += 0.5 * r * r;
    }
    EXPECT_NEAR(result.cost, cost, 1e-9 * cost + 1e-15);
    EXPECT_GT(result.iterations, 1);
  }
}

TEST(FitTest, InvalidOptionsAreRejected) {
  FitOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.point_budget = 3;
  EXPECT_FALSE(o.Validate().ok());
  o = FitOptions{};
  o.exponent_starts = 9;
  EXPECT_FALSE(o.Validate().ok());
  o = FitOptions{};
  o.min_axis = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = FitOptions{};
  o.refine_coverage_margin = -0.1;
  EXPECT_FALSE(o.Validate().ok());
  o = FitOptions{};
  o.round_axis_ratio = 1.5;
  EXPECT_FALSE(o.Validate().ok());
  o = FitOptions{};
  o.round_max_e2_deviation = -0.1;
  EXPECT_FALSE(o.Validate().ok());
  o = FitOptions{};
  o.round_max_axis_change = NAN;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(FitTest, RmsResidualIsInMetresForEveryResidual) {
  // 1 mm of noise on a ball: whichever residual is minimised, the reported rms is the
  // radial distance in metres (the authors' raw residual is about 20 times smaller here).
  const Superquadric truth = Placed(kSphere, 0.0);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.003, 0.001, truth.X_FS.translation(), 31);
  for (FitResidual kind : {FitResidual::kRadial, FitResidual::kAuthors, FitResidual::kSolina}) {
    FitOptions options;
    options.residual = kind;
    SuperquadricFitter fitter(options, 20000);
    FitResult result;
    ASSERT_TRUE(fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result).ok());
    EXPECT_GT(result.rms_residual, 0.0006) << ToString(kind);
    EXPECT_LT(result.rms_residual, 0.0015) << ToString(kind);
  }
}

TEST(FitTest, FitDoesNotAllocate) {
  const Superquadric truth = Placed(kCylinder, 0.3);
  const std::vector<Point3f> cloud =
      MirroredCloud(truth, 0.002, 0.0015, truth.X_FS.translation(), 9);
  for (FitMode mode : {FitMode::kShape, FitMode::kShapeYaw, FitMode::kFull}) {
    FitOptions options;
    options.mode = mode;
    options.exponent_starts = 4;
    options.axis_permutations = 3;
    options.switching = true;
    options.loss = FitLoss::kHuber;
    SuperquadricFitter fitter(options, 20000);
    FitResult result;
    std::vector<Point3f> bad(3, NanPoint());
    const Plane table = TableUnder(truth);
    testing::AllocationScope scope;
    const Status ok = fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &result,
                                 &table, static_cast<int>(cloud.size() / 2));
    const Status fail = fitter.Fit(bad.data(), 3, truth.X_FS, &result);
    EXPECT_EQ(scope.count(), 0u);
    EXPECT_TRUE(ok.ok()) << ok.reason();
    EXPECT_FALSE(fail.ok());
  }
  // The default options' paths: the round refinement (a half-seen cylinder) and the
  // diamond check (a cube started 40 degrees off), with the authors' residual and a loss.
  FitOptions options;
  options.residual = FitResidual::kAuthors;
  options.loss = FitLoss::kCauchy;
  SuperquadricFitter fitter(options, 20000);
  const SuperquadricShape cube{{0.025, 0.025, 0.025}, 0.1, 0.1};
  const Superquadric box = Placed(cube, 0.2);
  const std::vector<Point3f> box_cloud = SurfaceCloud(box, 0.002);
  const RigidTransform X_FO = box.X_FS * Pose(40.0 * kPi / 180.0, Eigen::Vector3d::Zero());
  const Plane table = TableUnder(truth);
  FitResult round, diamond;
  testing::AllocationScope scope;
  const Status a = fitter.Fit(cloud.data(), static_cast<int>(cloud.size()), truth.X_FS, &round,
                              &table, static_cast<int>(cloud.size() / 2));
  const Status b = fitter.Fit(box_cloud.data(), static_cast<int>(box_cloud.size()), X_FO, &diamond);
  EXPECT_EQ(scope.count(), 0u);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(round.refined);
  EXPECT_EQ(round.sq.shape.e2, 1.0);  // the round refinement ran and was kept
}

}  // namespace
}  // namespace sqgrasp
