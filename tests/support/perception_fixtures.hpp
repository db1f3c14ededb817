// Small ray-cast scenes for the perception tests: a table, walls, boxes, cylinders and
// spheres seen by a pinhole camera, with the label of the primitive behind every pixel.
// Exact geometry (no sensor model) unless noise is asked for; the synthetic Kinect
// (scene.hpp) is the realistic test bed, used by the benchmark.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/core/random.hpp"

namespace sqgrasp::testing {

// The camera's pose looking from `eye` at `target` in a z-up world (x right, y down).
inline RigidTransform LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  RigidTransform X_WC = RigidTransform::Identity();
  X_WC.linear().col(0) = x;
  X_WC.linear().col(1) = y;
  X_WC.linear().col(2) = z;
  X_WC.translation() = eye;
  return X_WC;
}

// Camera `distance` from `target`, `elevation_deg` above the horizon, azimuth about z.
inline RigidTransform Orbit(const Eigen::Vector3d& target, double distance, double elevation_deg,
                            double azimuth_deg = -90.0) {
  const double el = elevation_deg * kPi / 180.0, az = azimuth_deg * kPi / 180.0;
  const Eigen::Vector3d eye =
      target + distance * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                          std::sin(el));
  return LookAt(eye, target);
}

struct Primitive {
  enum Kind { kRectangle, kBox, kCylinder, kSphere } kind{kBox};
  // kRectangle: centre, unit normal (axis z of `R`), half sizes along R's x and y.
  // kBox: centre, R (yaw), half sizes. kCylinder: centre, radius = half.x, half height =
  // half.z, axis = world z. kSphere: centre, radius = half.x.
  Eigen::Vector3d centre{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d R{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d half{Eigen::Vector3d::Zero()};
  int label{0};
};

class TestScene {
 public:
  // A table top: a rectangle at z = 0 with the given half sizes.
  void AddTable(double half_x, double half_y, int label = 0) {
    Primitive p;
    p.kind = Primitive::kRectangle;
    p.half = Eigen::Vector3d(half_x, half_y, 0.0);
    p.label = label;
    prims_.push_back(p);
  }
  // A vertical wall: rectangle through `centre` facing -y... along `normal`.
  void AddWall(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, double half_w,
               double half_h, int label) {
    Primitive p;
    p.kind = Primitive::kRectangle;
    p.centre = centre;
    p.R = FrameFromZX(normal.normalized(), Eigen::Vector3d::UnitZ());
    p.half = Eigen::Vector3d(half_h, half_w, 0.0);
    p.label = label;
    prims_.push_back(p);
  }
  // A box standing on the table: footprint centre (x, y), yaw, full sizes.
  void AddBox(double x, double y, double yaw, const Eigen::Vector3d& size, int label) {
    Primitive p;
    p.kind = Primitive::kBox;
    p.centre = Eigen::Vector3d(x, y, 0.5 * size.z());
    p.R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    p.half = 0.5 * size;
    p.label = label;
    prims_.push_back(p);
  }
  void AddCylinder(double x, double y, double radius, double height, int label) {
    Primitive p;
    p.kind = Primitive::kCylinder;
    p.centre = Eigen::Vector3d(x, y, 0.5 * height);
    p.half = Eigen::Vector3d(radius, radius, 0.5 * height);
    p.label = label;
    prims_.push_back(p);
  }
  void AddSphere(double x, double y, double radius, int label) {
    Primitive p;
    p.kind = Primitive::kSphere;
    p.centre = Eigen::Vector3d(x, y, radius);
    p.half = Eigen::Vector3d(radius, radius, radius);
    p.label = label;
    prims_.push_back(p);
  }

  // Renders into `cloud` (shaped to the intrinsics); `labels` gets the primitive label per
  // pixel or -1. `noise_sigma_rel`: Gaussian depth noise sigma as a fraction of z squared.
  void Render(const Intrinsics& k, const RigidTransform& X_WC, OrganizedCloud* cloud,
              std::vector<int>* labels, double noise_sigma = 0.0, std::uint64_t seed = 7) const {
    *cloud = OrganizedCloud(k.width, k.height, false);
    labels->assign(static_cast<std::size_t>(k.width) * k.height, -1);
    SplitMix64 rng(seed);
    auto next = [&rng]() { return rng.Uniform(); };
    const Eigen::Matrix3d R = X_WC.linear();
    const Eigen::Vector3d o = X_WC.translation();
    for (int v = 0; v < k.height; ++v) {
      for (int u = 0; u < k.width; ++u) {
        const Eigen::Vector3d dir_C((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        const Eigen::Vector3d dir_W = R * dir_C;
        double best = std::numeric_limits<double>::infinity();
        int label = -1;
        for (const Primitive& p : prims_) {
          const double t = Intersect(p, o, dir_W);
          if (t > 0.0 && t < best) {
            best = t;
            label = p.label;
          }
        }
        if (label < 0) continue;
        double z = best;  // dir_C.z == 1, so the ray parameter is the depth
        if (noise_sigma > 0.0) {
          const double g =
              std::sqrt(-2.0 * std::log(std::max(next(), 1e-300))) * std::cos(2.0 * kPi * next());
          z += noise_sigma * z * z * g;
        }
        cloud->at(u, v) = (dir_C * z).cast<float>();
        (*labels)[static_cast<std::size_t>(v) * k.width + u] = label;
      }
    }
  }

 private:
  static double Intersect(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    constexpr double kInf = std::numeric_limits<double>::infinity();
    switch (p.kind) {
      case Primitive::kRectangle: {
        const Eigen::Vector3d n = p.R.col(2);
        const double den = n.dot(d);
        if (std::abs(den) < 1e-12) return kInf;
        const double t = n.dot(p.centre - o) / den;
        const Eigen::Vector3d q = o + t * d - p.centre;
        if (std::abs(q.dot(p.R.col(0))) > p.half.x() || std::abs(q.dot(p.R.col(1))) > p.half.y())
          return kInf;
        return t;
      }
      case Primitive::kBox: {
        const Eigen::Vector3d ol = p.R.transpose() * (o - p.centre);
        const Eigen::Vector3d dl = p.R.transpose() * d;
        double t0 = -kInf, t1 = kInf;
        for (int i = 0; i < 3; ++i) {
          if (std::abs(dl[i]) < 1e-12) {
            if (std::abs(ol[i]) > p.half[i]) return kInf;
            continue;
          }
          double a = (-p.half[i] - ol[i]) / dl[i], b = (p.half[i] - ol[i]) / dl[i];
          if (a > b) std::swap(a, b);
          t0 = std::max(t0, a);
          t1 = std::min(t1, b);
        }
        return t0 <= t1 && t0 > 0.0 ? t0 : kInf;
      }
      case Primitive::kCylinder: {
        const Eigen::Vector3d ol = o - p.centre;
        double best = kInf;
        const double a = d.x() * d.x() + d.y() * d.y();
        const double b = 2.0 * (ol.x() * d.x() + ol.y() * d.y());
        const double c = ol.x() * ol.x() + ol.y() * ol.y() - p.half.x() * p.half.x();
        const double disc = b * b - 4 * a * c;
        if (a > 1e-12 && disc >= 0.0) {
          const double t = (-b - std::sqrt(disc)) / (2 * a);
          if (t > 0.0 && std::abs(ol.z() + t * d.z()) <= p.half.z()) best = t;
        }
        if (std::abs(d.z()) > 1e-12) {  // caps
          for (double zc : {p.half.z(), -p.half.z()}) {
            const double t = (zc - ol.z()) / d.z();
            const Eigen::Vector3d q = ol + t * d;
            if (t > 0.0 && q.x() * q.x() + q.y() * q.y() <= p.half.x() * p.half.x())
              best = std::min(best, t);
          }
        }
        return best;
      }
      case Primitive::kSphere: {
        const Eigen::Vector3d ol = o - p.centre;
        const double b = ol.dot(d), c = ol.squaredNorm() - p.half.x() * p.half.x();
        const double a = d.squaredNorm();
        const double disc = b * b - a * c;
        if (disc < 0.0) return kInf;
        const double t = (-b - std::sqrt(disc)) / a;
        return t > 0.0 ? t : kInf;
      }
    }
    return kInf;
  }

  std::vector<Primitive> prims_;
};

// Intersection over union of predicted label `pred` against ground-truth label `truth`.
inline double IoU(const std::int32_t* pred_labels, int pred, const std::vector<int>& truth_labels,
                  int truth) {
  long inter = 0, uni = 0;
  for (std::size_t i = 0; i < truth_labels.size(); ++i) {
    const bool a = pred_labels[i] == pred, b = truth_labels[i] == truth;
    inter += a && b;
    uni += a || b;
  }
  return uni > 0 ? static_cast<double>(inter) / uni : 0.0;
}

// A rendered frame: the cloud, the primitive label per pixel (-1: none) and the camera.
struct Rendered {
  OrganizedCloud cloud;
  std::vector<int> labels;
  RigidTransform X_WC;
};

// The scene seen by a Kinect v1 (default intrinsics) from X_WC, with depth noise sigma
// `noise_sigma` z^2.
inline Rendered RenderFrom(const TestScene& scene, const RigidTransform& X_WC,
                           double noise_sigma = 0.0) {
  Rendered r;
  r.X_WC = X_WC;
  scene.Render(Intrinsics{}, r.X_WC, &r.cloud, &r.labels, noise_sigma);
  return r;
}

}  // namespace sqgrasp::testing
