// Point-cloud types with fixed capacity, and the pinhole camera model.
//
// An OrganizedCloud is sized once at start (its capacity); Reset() reshapes it to any
// width x height within that capacity without allocating, so a frame loop reuses one
// cloud forever. Points are float32 metres in the camera frame (x right, y down,
// z forward); a pixel without a reading holds NaN in x, y and z. An unorganized cloud
// is stored with height 1.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {

// Pinhole intrinsics of a depth camera, pixels. Pixel (u, v) has its centre at (u, v):
// p = z * ((u - cx) / fx, (v - cy) / fy, 1).
struct Intrinsics {
  double fx{594.214};
  double fy{591.041};
  double cx{339.308};
  double cy{242.739};
  int width{640};
  int height{480};

  // Kinect v1 depth camera (N. Burrus' calibration), the project's default.
  static Intrinsics KinectV1Depth() { return Intrinsics{}; }

  Eigen::Vector3d Unproject(double u, double v, double z) const {
    return {(u - cx) * z / fx, (v - cy) * z / fy, z};
  }
  // Pixel coordinates of a point in front of the camera (z > 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_C) const {
    return {fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy};
  }
};

struct Rgb {
  std::uint8_t r{0};
  std::uint8_t g{0};
  std::uint8_t b{0};
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

using Point3f = Eigen::Vector3f;

inline bool IsFinite(const Point3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

inline Point3f NanPoint() {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  return {nan, nan, nan};
}

class OrganizedCloud {
 public:
  OrganizedCloud() = default;
  // Allocates storage for `capacity` points (and colours when with_rgb) once, and
  // shapes the cloud as width x height (which must fit), all points NaN.
  OrganizedCloud(int width, int height, bool with_rgb, std::size_t capacity = 0);

  // Reshapes within capacity without allocating; all points NaN, colours black.
  // Returns false (and leaves the cloud unchanged) when width * height exceeds capacity.
  [[nodiscard]] bool Reset(int width, int height);
  // Marks every point as "no reading" without changing the shape.
  void Clear();

  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t size() const { return static_cast<std::size_t>(width_) * height_; }
  std::size_t capacity() const { return xyz_.size(); }
  bool organized() const { return height_ > 1; }
  bool has_rgb() const { return !rgb_.empty(); }

  Point3f& at(int u, int v) { return xyz_[Index(u, v)]; }
  const Point3f& at(int u, int v) const { return xyz_[Index(u, v)]; }
  Point3f& operator[](std::size_t i) { return xyz_[i]; }
  const Point3f& operator[](std::size_t i) const { return xyz_[i]; }
  // Colour access; only valid when has_rgb().
  Rgb& rgb(std::size_t i) { return rgb_[i]; }
  const Rgb& rgb(std::size_t i) const { return rgb_[i]; }

  Point3f* data() { return xyz_.data(); }
  const Point3f* data() const { return xyz_.data(); }

  std::size_t Index(int u, int v) const { return static_cast<std::size_t>(v) * width_ + u; }
  std::size_t CountFinite() const;

 private:
  std::vector<Point3f> xyz_;  // sized at construction, never resized afterwards
  std::vector<Rgb> rgb_;
  int width_{0};
  int height_{0};
};

// One object's points in the camera frame: [0, visible) seen, [visible, total) mirrored.
// Storage is allocated once (capacity = Capacities::max_points_per_object,
// core/capacities.hpp) and never resized.
struct ObjectCloud {
  ObjectCloud() = default;
  explicit ObjectCloud(int capacity) : points(static_cast<std::size_t>(capacity)) {}
  int capacity() const { return static_cast<int>(points.size()); }

  std::vector<Point3f> points;  // never resized after construction
  int visible{0};
  int total{0};
};

}  // namespace sqgrasp
