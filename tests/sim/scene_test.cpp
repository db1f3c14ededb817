// The synthetic Kinect: exact depth without noise, ground-truth table plane and labels,
// the noise model's spread and steps, projector shadows, dropouts, placement without
// interpenetration, determinism and no allocation per frame.
#include "sqgrasp/sim/scene.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <optional>
#include <vector>

#include "alloc_counter.hpp"

namespace sqgrasp {
namespace {

constexpr double kDeg = kPi / 180.0;

// One object resting on the table at world (x, y) with yaw.
Scene SingleObjectScene(const Shape& shape, ObjectKind kind, double yaw, const CameraPose& pose,
                        Eigen::Vector2d xy = Eigen::Vector2d::Zero()) {
  Scene scene;
  SceneObject object;
  object.kind = kind;
  object.shape = shape;
  object.X_WO.translation() =
      Eigen::Vector3d(xy.x(), xy.y(), scene.table.height + BoundingBox(shape).half_extents.z());
  object.X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  scene.objects.push_back(object);
  scene.X_WC = CameraLookingAt(scene.table.TopCenter(), pose);
  return scene;
}

Eigen::Vector3d PixelRay(const Intrinsics& in, int u, int v) {
  return Eigen::Vector3d((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0).normalized();
}

SensorFrame RenderFrame(const Scene& scene, const SensorOptions& options, std::uint64_t seed = 1) {
  SensorFrame frame(scene.intrinsics, 32);
  SceneRenderer renderer(32);
  const Status s = renderer.Render(scene, options, seed, &frame);
  EXPECT_TRUE(s.ok()) << s.reason();
  return frame;
}

// Analytic first hit of a ray (in O) with the box |x_i| <= a_i; the hit's position on its
// face must be inside `inner` of the face's half sizes, else nullopt (near an edge, where
// the e = 0.1 superellipsoid rounds off).
std::optional<double> BoxHit(const Eigen::Vector3d& a, const Eigen::Vector3d& o,
                             const Eigen::Vector3d& d, double inner) {
  double t0 = -1e9, t1 = 1e9;
  int axis = -1;
  for (int k = 0; k < 3; ++k) {
    double ta = (-a[k] - o[k]) / d[k], tb = (a[k] - o[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) {
      t0 = ta;
      axis = k;
    }
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t0 < 0.0) return std::nullopt;
  const Eigen::Vector3d p = o + t0 * d;
  for (int k = 0; k < 3; ++k) {
    if (k != axis && std::abs(p[k]) > inner * a[k]) return std::nullopt;
  }
  return t0;
}

// Analytic first hit with the cylinder x^2 + y^2 <= r^2, |z| <= h, away from the rims.
std::optional<double> CylinderHit(double r, double h, const Eigen::Vector3d& o,
                                  const Eigen::Vector3d& d, double inner) {
  std::optional<double> best;
  const double A = d.x() * d.x() + d.y() * d.y();
  const double B = o.x() * d.x() + o.y() * d.y();
  const double C = o.x() * o.x() + o.y() * o.y() - r * r;
  const double disc = B * B - A * C;
  bool side_blocked = false;
  if (A > 0.0 && disc > 0.0) {
    const double t = (-B - std::sqrt(disc)) / A;
    const double z = o.z() + t * d.z();
    if (std::abs(z) <= h) {
      if (std::abs(z) <= inner * h) best = t;
      side_blocked = true;
    }
  }
  if (!side_blocked && std::abs(d.z()) > 0.0) {
    const double t = (std::copysign(h, -d.z()) - o.z()) / d.z();
    const Eigen::Vector3d p = o + t * d;
    if (p.head<2>().norm() <= inner * r) best = t;
  }
  return best;
}

// ---- noise off: exact depth ----

TEST(SceneRender, NoiseOffSphereDepthMatchesAnalytic) {
  const double r = 0.04;
  const Scene scene = SingleObjectScene(Shape::Superellipsoid({Eigen::Vector3d(r, r, r), 1, 1}),
                                        ObjectKind::kSphere, 0.0, {0.9, 50.0, 20.0});
  const SensorFrame frame = RenderFrame(scene, SensorOptions::Ideal());
  const Eigen::Vector3d c = (scene.X_WC.inverse() * scene.objects[0].X_WO).translation();
  int checked = 0;
  double worst = 0.0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = frame.cloud.Index(u, v);
      if (frame.labels[i] != 1) continue;
      const Eigen::Vector3d d = PixelRay(scene.intrinsics, u, v);
      const double b = d.dot(c);
      const double disc = b * b - (c.squaredNorm() - r * r);
      ASSERT_GT(disc, 0.0) << u << "," << v;
      const double z = (b - std::sqrt(disc)) * d.z();
      worst = std::max(worst, std::abs(frame.cloud[i].z() - z));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(worst, 1e-6);  // in fact float rounding only
}

TEST(SceneRender, NoiseOffBoxDepthMatchesAnalytic) {
  const Eigen::Vector3d a(0.05, 0.03, 0.04);
  const Scene scene = SingleObjectScene(Shape::Superellipsoid({a, 0.1, 0.1}), ObjectKind::kBox,
                                        30 * kDeg, {0.9, 50.0, 0.0});
  const SensorFrame frame = RenderFrame(scene, SensorOptions::Ideal());
  const RigidTransform X_OC = scene.objects[0].X_WO.inverse() * scene.X_WC;
  int checked = 0;
  double worst = 0.0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = frame.cloud.Index(u, v);
      const Eigen::Vector3d d_C = PixelRay(scene.intrinsics, u, v);
      const auto t = BoxHit(a, X_OC.translation(), X_OC.linear() * d_C, 0.75);
      if (!t) continue;
      ASSERT_EQ(frame.labels[i], 1) << u << "," << v;
      worst = std::max(worst, std::abs(frame.cloud[i].z() - *t * d_C.z()));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_LT(worst, 1e-4);
}

TEST(SceneRender, NoiseOffCylinderDepthMatchesAnalytic) {
  const double r = 0.03, h = 0.05;
  const Scene scene = SingleObjectScene(Shape::Superellipsoid({Eigen::Vector3d(r, r, h), 0.1, 1.0}),
                                        ObjectKind::kCylinder, 0.0, {0.8, 60.0, -30.0});
  const SensorFrame frame = RenderFrame(scene, SensorOptions::Ideal());
  const RigidTransform X_OC = scene.objects[0].X_WO.inverse() * scene.X_WC;
  int checked = 0;
  double worst = 0.0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = frame.cloud.Index(u, v);
      const Eigen::Vector3d d_C = PixelRay(scene.intrinsics, u, v);
      const auto t = CylinderHit(r, h, X_OC.translation(), X_OC.linear() * d_C, 0.75);
      if (!t) continue;
      ASSERT_EQ(frame.labels[i], 1) << u << "," << v;
      worst = std::max(worst, std::abs(frame.cloud[i].z() - *t * d_C.z()));
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_LT(worst, 1e-4);
}

// ---- ground truth: table plane and labels ----

TEST(SceneRender, GroundTruthTablePlaneMatchesTablePixels) {
  const Scene scene = DemoScene();
  const SensorFrame frame = RenderFrame(scene, SensorOptions::Ideal());
  const Plane plane = scene.TablePlaneInCamera();
  EXPECT_NEAR(plane.n.norm(), 1.0, 1e-12);
  EXPECT_GT(plane.d, 0.0);  // n points towards the camera
  int on_plane = 0, background = 0;
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
    const Point3f& p = frame.cloud[i];
    if (!IsFinite(p)) continue;
    const double dist = plane.SignedDistance(p.cast<double>());
    if (frame.labels[i] == 0) {
      ++background;
      // Table top, or below it (table edge, floor): never above.
      EXPECT_LT(dist, 1e-5) << i;
      if (std::abs(dist) < 1e-5) {
        ++on_plane;
        const Eigen::Vector3d p_W = scene.X_WC * p.cast<double>();
        EXPECT_NEAR(p_W.z(), scene.table.height, 1e-5);
      }
    } else {
      EXPECT_GT(dist, -1e-5) << "object point below the table at " << i;
    }
  }
  EXPECT_GT(on_plane, background / 2);
}

TEST(SceneRender, LabelsMatchTheObjectsTheRaysHit) {
  const Scene scene = DemoScene();
  ASSERT_EQ(scene.objects.size(), 5u);
  const SensorFrame frame = RenderFrame(scene, SensorOptions::Ideal());
  int labelled = 0;
  for (int v = 0; v < 480; v += 2) {
    for (int u = 0; u < 640; u += 2) {
      const std::size_t i = frame.cloud.Index(u, v);
      const Eigen::Vector3d d_C = PixelRay(scene.intrinsics, u, v);
      int nearest = -1;
      double t_nearest = 1e9;
      for (int k = 0; k < static_cast<int>(scene.objects.size()); ++k) {
        const RigidTransform X_OC = scene.objects[k].X_WO.inverse() * scene.X_WC;
        double t = 0.0;
        if (IntersectRay(scene.objects[k].shape, X_OC.translation(), X_OC.linear() * d_C, 0.0, 10.0,
                         &t) &&
            t < t_nearest) {
          nearest = k;
          t_nearest = t;
        }
      }
      const Point3f& p = frame.cloud[i];
      ASSERT_TRUE(IsFinite(p)) << u << "," << v;
      const double range = p.cast<double>().norm();
      if (frame.labels[i] > 0) {
        ++labelled;
        ASSERT_EQ(frame.labels[i], nearest + 1) << u << "," << v;
        EXPECT_NEAR(range, t_nearest, 1e-5);
      } else if (nearest >= 0) {
        EXPECT_LT(range, t_nearest) << "object " << nearest << " hidden behind the table?";
      }
    }
  }
  EXPECT_GT(labelled, 1500);
  // Visible pixel counts are the labelled pixels with depth (all of them without noise).
  int total = 0;
  for (int k = 0; k < frame.object_count; ++k) {
    const int count = static_cast<int>(std::count(frame.labels.begin(), frame.labels.end(), k + 1));
    EXPECT_EQ(frame.visible_pixels[k], count);
    EXPECT_GT(count, 100) << k;
    total += count;
  }
  // Every second pixel in both directions was checked above.
  EXPECT_NEAR(total, 4 * labelled, 0.02 * total);
}

// ---- noise on ----

// An empty table seen straight down from `distance`: every table pixel is at z = distance.
Scene EmptyTableFromAbove(double distance) {
  Scene scene;
  SceneOptions options;
  options.objects = 0;
  EXPECT_TRUE(MakeScene(options, {distance, 90.0, 0.0}, 1, &scene).ok());
  return scene;
}

TEST(SceneNoise, DepthSpreadMatchesTheModelAt08_12_16m) {
  for (double distance : {0.8, 1.2, 1.6}) {
    SCOPED_TRACE(distance);
    const Scene scene = EmptyTableFromAbove(distance);
    SensorOptions white = SensorOptions{};
    white.correlated_noise = false;
    white.depth_sigma_coefficient = kinect::kDepthSigmaCoefficient;
    const SensorFrame frame = RenderFrame(scene, white, 42);
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
      if (std::abs(frame.true_depth[i] - distance) > 1e-4 || !IsFinite(frame.cloud[i])) continue;
      const double e = frame.cloud[i].z() - distance;
      sum += e;
      sum2 += e * e;
      ++n;
    }
    ASSERT_GT(n, 50000);
    const double mean = sum / n;
    const double sigma = std::sqrt(sum2 / n - mean * mean);
    const double model = kinect::kDepthSigmaCoefficient * distance * distance;
    EXPECT_NEAR(sigma / model, 1.0, 0.2) << "sigma " << sigma << " model " << model;
    EXPECT_LT(std::abs(mean), 0.2 * model);
  }
}

// The default model: white noise of depth_sigma_coefficient z^2 from pixel to pixel, and
// in all the correlated error of sigma floor + coefficient z^2 on top (in quadrature).
TEST(SceneNoise, CorrelatedNoiseAddsSpreadButNotPixelToPixel) {
  const SensorOptions options;
  ASSERT_TRUE(options.correlated_noise);
  for (double distance : {0.8, 1.2}) {
    SCOPED_TRACE(distance);
    const Scene scene = EmptyTableFromAbove(distance);
    const SensorFrame frame = RenderFrame(scene, options, 43);
    double sum = 0.0, sum2 = 0.0, diff2 = 0.0;
    int n = 0, pairs = 0;
    for (int v = 0; v < 480; ++v) {
      for (int u = 0; u + 1 < 640; ++u) {
        const std::size_t i = frame.cloud.Index(u, v), j = frame.cloud.Index(u + 1, v);
        if (std::abs(frame.true_depth[i] - distance) > 1e-4 || !IsFinite(frame.cloud[i])) continue;
        const double e = frame.cloud[i].z() - distance;
        sum += e;
        sum2 += e * e;
        ++n;
        if (std::abs(frame.true_depth[j] - distance) > 1e-4 || !IsFinite(frame.cloud[j])) continue;
        const double d = frame.cloud[j].z() - frame.cloud[i].z();
        diff2 += d * d;
        ++pairs;
      }
    }
    ASSERT_GT(pairs, 50000);
    const double mean = sum / n;
    const double sigma = std::sqrt(sum2 / n - mean * mean);
    const double white = options.depth_sigma_coefficient * distance * distance;
    const double correlated =
        options.correlated_sigma_floor + options.correlated_sigma_coefficient * distance * distance;
    // One frame holds only (640 / 16) x (480 / 16) independent field nodes: 30 %.
    EXPECT_NEAR(sigma / std::hypot(white, correlated), 1.0, 0.3)
        << "sigma " << sigma << " white " << white << " correlated " << correlated;
    // Neighbours share the field: their difference holds the white part only (at most its
    // sqrt(2) white; less here, where rounding a flat, level table errs alike nearby).
    const double neighbour = std::sqrt(diff2 / pairs / 2.0);
    EXPECT_LT(neighbour, 1.3 * white) << "neighbour " << neighbour;
    EXPECT_LT(neighbour, 0.7 * sigma) << "neighbour " << neighbour;
  }
}

TEST(SceneNoise, DepthValuesSitOnDisparitySteps) {
  const Scene scene = DemoScene();
  const SensorFrame frame = RenderFrame(scene, SensorOptions{}, 9);
  int n = 0;
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
    if (!IsFinite(frame.cloud[i])) {
      EXPECT_EQ(frame.raw_disparity[i], kinect::kNoReading);
      continue;
    }
    const double z = frame.cloud[i].z();
    const std::uint16_t raw = frame.raw_disparity[i];
    ASSERT_NE(raw, kinect::kNoReading);
    // z is float: 1e-6 m is far below a step (about 2.5 mm at 0.9 m).
    ASSERT_NEAR(z, kinect::DepthFromRaw(raw), 1e-6) << i;
    const double continuous = kinect::RawFromDepthContinuous(z);
    ASSERT_NEAR(continuous, std::nearbyint(continuous), 1e-3) << i;
    ++n;
  }
  EXPECT_GT(n, 200000);
}

// For each shadowed pixel of the table top (true depth on the top, no reading), is the
// nearest object pixel in its row to the right (+u) of it? (The table's own shadow on the
// floor is left out.)
void CountShadowSides(const Scene& scene, const SensorFrame& frame, int* shadowed,
                      int* object_right, int* object_left) {
  *shadowed = *object_right = *object_left = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = frame.cloud.Index(u, v);
      if (frame.labels[i] != 0 || !std::isfinite(frame.true_depth[i]) || IsFinite(frame.cloud[i]))
        continue;
      const Eigen::Vector3d p_W =
          scene.X_WC * scene.intrinsics.Unproject(u, v, frame.true_depth[i]);
      if (std::abs(p_W.z() - scene.table.height) > 2e-3) continue;
      ++*shadowed;
      int right = 1000, left = 1000;
      for (int k = 1; k < 80; ++k) {
        if (u + k < 640 && frame.labels[frame.cloud.Index(u + k, v)] != 0)
          right = std::min(right, k);
        if (u - k >= 0 && frame.labels[frame.cloud.Index(u - k, v)] != 0) left = std::min(left, k);
      }
      if (right < left) ++*object_right;
      if (left < right) ++*object_left;
    }
  }
}

TEST(SceneNoise, ShadowsLieOnTheSideAwayFromTheProjector) {
  const Scene scene =
      SingleObjectScene(Shape::Superellipsoid({Eigen::Vector3d(0.03, 0.03, 0.08), 0.1, 0.1}),
                        ObjectKind::kBox, 0.3, {0.9, 35.0, 0.0});
  SensorOptions options = SensorOptions::Ideal();
  options.projector_shadow = true;
  options.projector_baseline = 0.075;
  int shadowed = 0, right = 0, left = 0;
  CountShadowSides(scene, RenderFrame(scene, options), &shadowed, &right, &left);
  // The projector is at +x (image right): the band left of the box gets no pattern.
  EXPECT_GT(shadowed, 150);
  EXPECT_GE(right, shadowed * 95 / 100);
  EXPECT_LE(left, shadowed / 100);

  // The same with the whole uncalibrated model, and mirrored with the projector at -x.
  CountShadowSides(scene, RenderFrame(scene, SensorOptions::KinectV1Uncalibrated()), &shadowed,
                   &right, &left);
  EXPECT_GT(shadowed, 150);
  EXPECT_GE(right, shadowed * 9 / 10);
  options.projector_baseline = -0.075;
  CountShadowSides(scene, RenderFrame(scene, options), &shadowed, &right, &left);
  EXPECT_GT(shadowed, 150);
  EXPECT_GE(left, shadowed * 95 / 100);

  // A second viewpoint at -x (camera occlusion) alone leaves its band on the right side.
  options = SensorOptions::Ideal();
  options.camera_occlusion = true;
  options.occlusion_baseline = -0.075;
  CountShadowSides(scene, RenderFrame(scene, options), &shadowed, &right, &left);
  EXPECT_GT(shadowed, 150);
  EXPECT_GE(left, shadowed * 95 / 100);

  // The default (fitted to real frames): bands on both sides, each narrower.
  int shadowed_default = 0;
  CountShadowSides(scene, RenderFrame(scene, SensorOptions{}), &shadowed_default, &right, &left);
  EXPECT_GT(right, shadowed_default / 4);
  EXPECT_GT(left, shadowed_default / 4);
}

TEST(SceneNoise, GrazingDropoutFollowsTheIncidenceAngle) {
  const double r = 0.05;
  const Scene scene = SingleObjectScene(Shape::Superellipsoid({Eigen::Vector3d(r, r, r), 1, 1}),
                                        ObjectKind::kSphere, 0.0, {0.9, 50.0, 0.0});
  SensorOptions options = SensorOptions::Ideal();
  options.grazing_dropout = true;
  options.grazing_start_deg = 75.0;
  options.grazing_full_deg = 80.0;
  const SensorFrame frame = RenderFrame(scene, options);
  const Eigen::Vector3d c = (scene.X_WC.inverse() * scene.objects[0].X_WO).translation();
  int dropped = 0, kept_beyond = 0, dropped_below = 0, grazing = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = frame.cloud.Index(u, v);
      if (frame.labels[i] != 1) continue;
      const Eigen::Vector3d d = PixelRay(scene.intrinsics, u, v);
      const double t = frame.true_depth[i] / d.z();
      const Eigen::Vector3d n = (t * d - c).normalized();
      const double angle = std::acos(std::clamp(-n.dot(d), -1.0, 1.0)) / kDeg;
      const bool has = IsFinite(frame.cloud[i]);
      dropped += has ? 0 : 1;
      if (angle > 80.5) {
        ++grazing;
        kept_beyond += has ? 1 : 0;
      }
      if (angle < 74.5) dropped_below += has ? 0 : 1;
    }
  }
  EXPECT_GT(grazing, 20);
  EXPECT_EQ(kept_beyond, 0);
  EXPECT_EQ(dropped_below, 0);
  EXPECT_GT(dropped, grazing);
}

TEST(SceneNoise, NothingNearerThanTheMinimumRange) {
  const Scene scene = EmptyTableFromAbove(0.45);
  SensorOptions options = SensorOptions::Ideal();
  EXPECT_GT(RenderFrame(scene, options).cloud.CountFinite(), 300000u);
  options.min_range = 0.5;
  EXPECT_EQ(RenderFrame(scene, options).cloud.CountFinite(), 0u);
  // The default sensor has the 0.5 m limit on.
  EXPECT_EQ(RenderFrame(scene, SensorOptions{}).cloud.CountFinite(), 0u);
}

TEST(SceneNoise, OptionsAreValidated) {
  SensorOptions options;
  options.disparity = false;
  EXPECT_FALSE(options.Validate().ok());  // noise needs the disparity path
  options = SensorOptions{};
  options.grazing_start_deg = options.grazing_full_deg + 1.0;
  EXPECT_FALSE(options.Validate().ok());
  options = SensorOptions{};
  options.correlated_sigma_floor = -0.001;
  EXPECT_FALSE(options.Validate().ok());
  options = SensorOptions{};
  options.correlated_cell_px = 0.5;
  EXPECT_FALSE(options.Validate().ok());
  options = SensorOptions{};
  options.max_range = 0.4;
  EXPECT_FALSE(options.Validate().ok());
  EXPECT_TRUE(SensorOptions{}.Validate().ok());
  EXPECT_TRUE(SensorOptions::Ideal().Validate().ok());
  EXPECT_TRUE(SensorOptions::KinectV1Uncalibrated().Validate().ok());
}

// ---- placement ----

// World-frame AABB of a placed object.
void WorldBox(const SceneObject& o, Eigen::Vector3d* lo, Eigen::Vector3d* hi) {
  const Aabb box = BoundingBox(o.shape);
  *lo = Eigen::Vector3d::Constant(1e9);
  *hi = -*lo;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d s((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
    const Eigen::Vector3d p = o.X_WO * (box.center + s.cwiseProduct(box.half_extents));
    *lo = lo->cwiseMin(p);
    *hi = hi->cwiseMax(p);
  }
}

TEST(ScenePlacement, NoInterpenetrationOver500Scenes) {
  int pairs_checked = 0;
  long points_checked = 0;
  int kinds_seen = 0;
  for (std::uint64_t seed = 1; seed <= 500; ++seed) {
    SceneOptions options;
    options.objects = 3 + static_cast<int>(seed % 4);
    Scene scene;
    const Status s = PlaceObjects(options, seed, &scene);
    ASSERT_TRUE(s.ok()) << "seed " << seed << ": " << s.reason();
    ASSERT_EQ(static_cast<int>(scene.objects.size()), options.objects);
    for (std::size_t a = 0; a < scene.objects.size(); ++a) {
      const SceneObject& A = scene.objects[a];
      kinds_seen |= static_cast<int>(KindBit(A.kind));
      ASSERT_TRUE(ValidateShape(A.shape).ok());
      // Resting on the table: the bottom of the bounding box is the table top.
      EXPECT_NEAR(A.X_WO.translation().z() - BoundingBox(A.shape).half_extents.z(),
                  scene.table.height, 1e-12);
      for (std::size_t b = a + 1; b < scene.objects.size(); ++b) {
        const SceneObject& B = scene.objects[b];
        Eigen::Vector3d lo_a, hi_a, lo_b, hi_b;
        WorldBox(A, &lo_a, &hi_a);
        WorldBox(B, &lo_b, &hi_b);
        const Eigen::Vector3d lo = lo_a.cwiseMax(lo_b), hi = hi_a.cwiseMin(hi_b);
        if ((hi - lo).minCoeff() <= 0.0) continue;
        ++pairs_checked;
        // A grid over the overlap of the boxes: no point may be inside both solids.
        const Eigen::Vector3d step = ((hi - lo) / 24.0).cwiseMax(Eigen::Vector3d::Constant(1e-3));
        const RigidTransform X_AW = A.X_WO.inverse(), X_BW = B.X_WO.inverse();
        for (double x = lo.x() + step.x() / 2; x < hi.x(); x += step.x())
          for (double y = lo.y() + step.y() / 2; y < hi.y(); y += step.y())
            for (double z = lo.z() + step.z() / 2; z < hi.z(); z += step.z()) {
              const Eigen::Vector3d p(x, y, z);
              ++points_checked;
              ASSERT_FALSE(Inside(A.shape, X_AW * p) && Inside(B.shape, X_BW * p))
                  << "seed " << seed << ": objects " << a << " and " << b << " share "
                  << p.transpose();
            }
      }
    }
  }
  EXPECT_GT(pairs_checked, 100);
  EXPECT_GT(points_checked, 100000);
  EXPECT_EQ(kinds_seen, static_cast<int>(kAllObjectKinds));
}

TEST(ScenePlacement, KindsAreRespectedAndImpossibleRequestsFail) {
  SceneOptions options;
  options.objects = 6;
  options.kinds = KindBit(ObjectKind::kMug) | KindBit(ObjectKind::kCone);
  Scene scene;
  ASSERT_TRUE(PlaceObjects(options, 3, &scene).ok());
  for (const SceneObject& o : scene.objects)
    EXPECT_TRUE(o.kind == ObjectKind::kMug || o.kind == ObjectKind::kCone);
  options.objects = 60;
  options.max_attempts = 50;
  const Status s = PlaceObjects(options, 3, &scene);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.reason()).find("could not place"), std::string::npos);
  options.kinds = 0;
  EXPECT_FALSE(PlaceObjects(options, 3, &scene).ok());
}

TEST(ScenePlacement, KindNamesRoundTrip) {
  for (int k = 0; k < kObjectKindCount; ++k) {
    ObjectKind kind{};
    ASSERT_TRUE(ParseObjectKind(ToString(static_cast<ObjectKind>(k)), &kind));
    EXPECT_EQ(static_cast<int>(kind), k);
  }
  ObjectKind kind{};
  EXPECT_FALSE(ParseObjectKind("teapot", &kind));
}

// ---- camera ----

TEST(SceneCamera, PlacedByDistanceElevationAndYaw) {
  const Eigen::Vector3d target(0.1, -0.2, 0.75);
  for (double elevation : {20.0, 50.0, 90.0}) {
    for (double yaw : {0.0, 45.0, -120.0}) {
      const RigidTransform X_WC = CameraLookingAt(target, {1.1, elevation, yaw});
      EXPECT_TRUE(IsRotation(X_WC.linear()));
      EXPECT_NEAR((X_WC.translation() - target).norm(), 1.1, 1e-12);
      const Eigen::Vector3d z = X_WC.linear().col(2);
      EXPECT_NEAR(std::asin(-z.z()) / kDeg, elevation, 1e-9);
      EXPECT_NEAR(X_WC.linear().col(0).z(), 0.0, 1e-12);  // no roll
      EXPECT_LT(X_WC.linear().col(1).z(), 1e-12);         // image down is world down-ish
      const Eigen::Vector3d p_C = X_WC.inverse() * target;
      EXPECT_NEAR(p_C.x(), 0.0, 1e-12);
      EXPECT_NEAR(p_C.y(), 0.0, 1e-12);
    }
  }
}

// ---- determinism and allocation ----

TEST(SceneDeterminism, SameSeedSameSceneAndFrame) {
  Scene a, b;
  ASSERT_TRUE(MakeScene(SceneOptions{}, CameraPose{}, 77, &a).ok());
  ASSERT_TRUE(MakeScene(SceneOptions{}, CameraPose{}, 77, &b).ok());
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (std::size_t k = 0; k < a.objects.size(); ++k) {
    EXPECT_EQ(a.objects[k].kind, b.objects[k].kind);
    EXPECT_TRUE(a.objects[k].X_WO.matrix() == b.objects[k].X_WO.matrix());
  }
  const SensorFrame fa = RenderFrame(a, SensorOptions{}, 5);
  const SensorFrame fb = RenderFrame(b, SensorOptions{}, 5);
  EXPECT_EQ(std::memcmp(fa.cloud.data(), fb.cloud.data(), fa.cloud.size() * sizeof(Point3f)), 0);
  EXPECT_EQ(fa.labels, fb.labels);
  EXPECT_EQ(fa.raw_disparity, fb.raw_disparity);
  EXPECT_TRUE(fa.rgb == fb.rgb);
  const SensorFrame fc = RenderFrame(a, SensorOptions{}, 6);
  EXPECT_NE(fa.raw_disparity, fc.raw_disparity);
  Scene c;
  ASSERT_TRUE(MakeScene(SceneOptions{}, CameraPose{}, 78, &c).ok());
  EXPECT_FALSE(c.objects[0].X_WO.matrix() == a.objects[0].X_WO.matrix());
}

TEST(SceneDeterminism, RenderAllocatesNothing) {
  const Scene scene = DemoScene();
  SensorFrame frame(scene.intrinsics, 32);
  SceneRenderer renderer(32);
  ASSERT_TRUE(renderer.Render(scene, SensorOptions{}, 1, &frame).ok());
  testing::AllocationScope scope;
  const Status s = renderer.Render(scene, SensorOptions{}, 2, &frame);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(s.ok());
}

TEST(SceneDeterminism, RenderRefusesTooManyObjects) {
  const Scene scene = DemoScene();
  SensorFrame frame(scene.intrinsics, 2);
  SceneRenderer renderer(32);
  const Status s = renderer.Render(scene, SensorOptions{}, 1, &frame);
  EXPECT_EQ(s.code(), StatusCode::kCapacityExceeded);
}

TEST(SceneDemo, HasFiveMixedVisibleObjects) {
  const Scene scene = DemoScene();
  ASSERT_EQ(scene.objects.size(), 5u);
  int kinds = 0;
  for (const SceneObject& o : scene.objects) kinds |= static_cast<int>(KindBit(o.kind));
  EXPECT_GE(__builtin_popcount(kinds), 4);
  const SensorFrame frame = RenderFrame(scene, SensorOptions{});
  for (int k = 0; k < 5; ++k) EXPECT_GT(frame.visible_pixels[k], 300) << k;
  EXPECT_NEAR((scene.X_WC.translation() - scene.table.TopCenter()).norm(), 0.9, 1e-12);
}

// ---- the clutter families (Placement) ----

// The lowest surface point of an object under a vertical line through (x, y), by an exact
// ray cast from above; NaN when the line misses it.
double SurfaceBelow(const SceneObject& o, double x, double y, bool from_below) {
  const RigidTransform X_OW = o.X_WO.inverse();
  const Eigen::Vector3d origin_W(
      x, y, from_below ? o.X_WO.translation().z() - 1.0 : o.X_WO.translation().z() + 1.0);
  const Eigen::Vector3d dir_W(0.0, 0.0, from_below ? 1.0 : -1.0);
  double t = 0.0;
  if (!IntersectRay(o.shape, X_OW * origin_W, X_OW.linear() * dir_W, 0.0, 2.0, &t))
    return std::nan("");
  return origin_W.z() + t * dir_W.z();
}

// min (or max) z of the object's surface over a grid of vertical rays across its world box,
// refined twice about the best ray.
double ExtremeZ(const SceneObject& o, bool lowest) {
  Eigen::Vector3d lo, hi;
  WorldBox(o, &lo, &hi);
  Eigen::Vector2d centre = 0.5 * (lo + hi).head<2>();
  Eigen::Vector2d half = 0.5 * (hi - lo).head<2>();
  double best = lowest ? 1e9 : -1e9;
  for (int round = 0; round < 5; ++round) {
    constexpr int kGrid = 20;
    Eigen::Vector2d best_xy = centre;
    for (int i = -kGrid; i <= kGrid; ++i) {
      for (int j = -kGrid; j <= kGrid; ++j) {
        const double x = centre.x() + half.x() * i / kGrid;
        const double y = centre.y() + half.y() * j / kGrid;
        const double z = SurfaceBelow(o, x, y, lowest);
        if (!std::isfinite(z)) continue;
        if (lowest ? z < best : z > best) best = z, best_xy = {x, y};
      }
    }
    centre = best_xy;
    half /= 8.0;
  }
  return best;
}

// Points of a grid over the overlap of the two world boxes inside both solids.
long SharedPoints(const SceneObject& A, const SceneObject& B, long* checked) {
  Eigen::Vector3d lo_a, hi_a, lo_b, hi_b;
  WorldBox(A, &lo_a, &hi_a);
  WorldBox(B, &lo_b, &hi_b);
  const Eigen::Vector3d lo = lo_a.cwiseMax(lo_b), hi = hi_a.cwiseMin(hi_b);
  if ((hi - lo).minCoeff() <= 0.0) return 0;
  const Eigen::Vector3d step = ((hi - lo) / 20.0).cwiseMax(Eigen::Vector3d::Constant(5e-4));
  const RigidTransform X_AW = A.X_WO.inverse(), X_BW = B.X_WO.inverse();
  long shared = 0;
  for (double x = lo.x() + step.x() / 2; x < hi.x(); x += step.x())
    for (double y = lo.y() + step.y() / 2; y < hi.y(); y += step.y())
      for (double z = lo.z() + step.z() / 2; z < hi.z(); z += step.z()) {
        const Eigen::Vector3d p(x, y, z);
        ++*checked;
        shared += Inside(A.shape, X_AW * p) && Inside(B.shape, X_BW * p);
      }
  return shared;
}

Scene FamilyScene(Placement family, std::uint64_t seed, int objects) {
  SceneOptions options;
  options.placement = family;
  options.objects = objects;
  Scene scene;
  const Status s = MakeScene(options, {0.9, 50.0, 0.0}, seed, &scene);
  EXPECT_TRUE(s.ok()) << ToString(family) << " seed " << seed << ": " << s.reason();
  return scene;
}

TEST(ScenePlacementFamilies, NoInterpenetrationAndEveryObjectRests) {
  constexpr double kRestTolerance = 2e-4;  // m, the grid of vertical rays' own error
  for (int f = 1; f < kPlacementCount; ++f) {
    const Placement family = static_cast<Placement>(f);
    long checked = 0;
    int stacked = 0, tilted = 0, objects = 0;
    for (std::uint64_t seed = 1; seed <= 12; ++seed) {
      const Scene scene = FamilyScene(family, seed, 4 + static_cast<int>(seed % 4));
      for (std::size_t a = 0; a < scene.objects.size(); ++a) {
        const SceneObject& A = scene.objects[a];
        ++objects;
        ASSERT_TRUE(ValidateShape(A.shape).ok());
        tilted += std::abs(A.X_WO.linear()(2, 2)) < 0.9;
        for (std::size_t b = a + 1; b < scene.objects.size(); ++b) {
          ASSERT_EQ(SharedPoints(A, scene.objects[b], &checked), 0)
              << ToString(family) << " seed " << seed << ": objects " << a << " and " << b;
        }
        // Resting: the lowest surface point is on the table or on the top of the object
        // below it (stacked), never below it.
        const double bottom = ExtremeZ(A, true);
        if (bottom > scene.table.height + 0.005) {
          ++stacked;
          bool on_one = false;
          for (std::size_t b = 0; b < scene.objects.size(); ++b) {
            if (b == a) continue;
            on_one |= std::abs(ExtremeZ(scene.objects[b], false) - bottom) < kRestTolerance;
          }
          EXPECT_TRUE(on_one) << ToString(family) << " seed " << seed << ": object " << a
                              << " floats at " << bottom - scene.table.height;
        } else {
          EXPECT_NEAR(bottom, scene.table.height, kRestTolerance)
              << ToString(family) << " seed " << seed << ": object " << a << " ("
              << ToString(A.kind) << ")";
          EXPECT_GE(bottom, scene.table.height - 1e-6);
        }
      }
    }
    EXPECT_GT(checked, 10000) << ToString(family);
    if (family == Placement::kStacked) {
      EXPECT_GE(stacked, 12) << "a box on a box in every scene";
    } else {
      EXPECT_EQ(stacked, 0) << ToString(family);
    }
    if (family == Placement::kLying) {
      EXPECT_GT(tilted, objects / 2);
    }
  }
}

TEST(ScenePlacementFamilies, LowestPointMatchesRayCastsForEveryKindAndPose) {
  SplitMix64 rng(11);
  for (int k = 0; k < kObjectKindCount; ++k) {
    for (int trial = 0; trial < 6; ++trial) {
      SceneObject o;
      o.kind = static_cast<ObjectKind>(k);
      o.shape = RandomShape(o.kind, rng);
      const Eigen::Vector3d axis = Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(), rng.Gaussian());
      o.X_WO.linear() =
          Eigen::AngleAxisd(rng.Uniform(0.0, kPi), axis.normalized()).toRotationMatrix();
      o.X_WO.translation() = Eigen::Vector3d(0.1, -0.2, 1.0);
      const double predicted = 1.0 + LowestPoint(o.shape, o.X_WO.linear());
      // Rays that pass close by a cone's apex give up before they reach it (sphere
      // tracing's step cap), so the rays see a cone's apex up to 0.5 mm too high.
      const double tolerance = o.kind == ObjectKind::kCone ? 5e-4 : 2e-4;
      EXPECT_NEAR(ExtremeZ(o, true), predicted, tolerance)
          << ToString(o.kind) << " trial " << trial;
      EXPECT_NEAR(ExtremeZ(o, false), 1.0 + HighestPoint(o.shape, o.X_WO.linear()), tolerance)
          << ToString(o.kind) << " trial " << trial;
      EXPECT_GE(ExtremeZ(o, true), predicted - 1e-6);
    }
  }
}

TEST(ScenePlacementFamilies, TouchingRateAndFlushPairs) {
  int touching = 0, objects = 0, upright_touching = 0, upright_objects = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    const Scene scene = FamilyScene(Placement::kTouching, seed, 6);
    std::vector<char> t;
    touching += TouchingObjects(scene, 1e-3, &t);
    objects += static_cast<int>(scene.objects.size());
    SceneOptions options;
    options.objects = 6;
    Scene upright;
    ASSERT_TRUE(PlaceObjects(options, seed, &upright).ok());
    upright_touching += TouchingObjects(upright, 1e-3, &t);
    upright_objects += 6;
  }
  // The family's rate comes from the exact geometry (gaps of at most 1 mm).
  EXPECT_GE(touching, objects / 5) << touching << " of " << objects;
  EXPECT_LT(upright_touching, touching / 2) << upright_touching << " of " << upright_objects;

  // A flush pair: two boxes of one yaw slid together face to face.
  SceneObject a, b;
  a.kind = b.kind = ObjectKind::kBox;
  a.shape = Shape::Superellipsoid({{0.04, 0.03, 0.05}, 0.1, 0.1});
  b.shape = Shape::Superellipsoid({{0.03, 0.03, 0.04}, 0.1, 0.1});
  a.X_WO.translation() = Eigen::Vector3d(0.0, 0.0, 0.8);
  b.X_WO.translation() = Eigen::Vector3d(0.0701, 0.0, 0.79);
  const ObjectGap gap = MeasureGap(a, b);
  EXPECT_NEAR(gap.upper, 1e-4, 2e-5);
  EXPECT_NEAR(gap.lower, 1e-4, 2e-5);
  EXPECT_TRUE(SolidsSeparated(a, b));
  b.X_WO.translation().x() = 0.0699;  // 0.1 mm into a
  EXPECT_FALSE(SolidsSeparated(a, b));
}

TEST(ScenePlacementFamilies, OccludersHideParts) {
  std::vector<double> hidden;
  int partly = 0, objects = 0;
  for (std::uint64_t seed = 1; seed <= 15; ++seed) {
    const Scene scene = FamilyScene(Placement::kOccluded, seed, 5);
    std::vector<double> visible;
    VisibleFractions(scene, 2, &visible);
    for (double v : visible) {
      ++objects;
      partly += v > 0.1 && v < 0.9;
    }
  }
  EXPECT_GE(partly, objects / 8) << partly << " of " << objects << " partly hidden";
  // Nothing hides anything in a scene of one object.
  SceneOptions one;
  one.objects = 1;
  one.placement = Placement::kOccluded;
  Scene scene;
  ASSERT_TRUE(MakeScene(one, {0.9, 50.0, 0.0}, 3, &scene).ok());
  std::vector<double> visible;
  VisibleFractions(scene, 2, &visible);
  EXPECT_DOUBLE_EQ(visible[0], 1.0);
}

TEST(ScenePlacementFamilies, GroundTruthMatchesTheRenderedPixels) {
  // Without sensor defects every labelled pixel's point lies on the surface of the
  // object of its label, in the ground-truth pose; and each object's visible pixel count
  // agrees with its exact visible fraction.
  for (int f = 1; f < kPlacementCount; ++f) {
    const Placement family = static_cast<Placement>(f);
    const Scene scene = FamilyScene(family, 5, 6);
    const SensorFrame frame = RenderFrame(scene, SensorOptions::Ideal());
    int checked = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < frame.labels.size(); ++i) {
      const int label = frame.labels[i];
      if (label == 0 || !IsFinite(frame.cloud[i])) continue;
      const SceneObject& o = scene.objects[static_cast<std::size_t>(label - 1)];
      const Eigen::Vector3d p_O = scene.X_CO(label - 1).inverse() * frame.cloud[i].cast<double>();
      worst = std::max(worst, std::abs(SignedDistanceBound(o.shape, p_O)));
      ++checked;
    }
    EXPECT_GT(checked, 2000) << ToString(family);
    EXPECT_LT(worst, 2e-5) << ToString(family);
    std::vector<double> visible;
    VisibleFractions(scene, 1, &visible);
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      if (std::isfinite(visible[k]) && visible[k] > 0.05) {
        EXPECT_GT(frame.visible_pixels[k], 0) << ToString(family) << " object " << k;
      }
      if (!(visible[k] > 0.0)) {
        EXPECT_EQ(frame.visible_pixels[k], 0);
      }
    }
  }
}

TEST(ScenePlacementFamilies, NamesRoundTripAndBadSharesFail) {
  for (int f = 0; f < kPlacementCount; ++f) {
    Placement p{};
    ASSERT_TRUE(ParsePlacement(ToString(static_cast<Placement>(f)), &p));
    EXPECT_EQ(static_cast<int>(p), f);
  }
  Placement p{};
  EXPECT_FALSE(ParsePlacement("leaning", &p));
  SceneOptions options;
  options.touching_share = 1.5;
  EXPECT_FALSE(options.Validate().ok());
}

}  // namespace
}  // namespace sqgrasp
