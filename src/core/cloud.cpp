// OrganizedCloud storage and the small geometry helpers of geometry.hpp.
#include "sqgrasp/core/cloud.hpp"

#include <algorithm>
#include <cassert>

namespace sqgrasp {

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm();
  const double nb = b.norm();
  if (na == 0.0 || nb == 0.0) return 0.0;
  // atan2 of |a x b| and a.b is accurate near 0 and pi, unlike acos.
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Matrix3d FrameFromZX(const Eigen::Vector3d& z, const Eigen::Vector3d& x_hint) {
  const Eigen::Vector3d zn = z.normalized();
  Eigen::Vector3d x = x_hint - x_hint.dot(zn) * zn;
  if (x.norm() < 1e-9) {
    // Any perpendicular: the axis least aligned with z, made orthogonal.
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    Eigen::Index k = 0;
    zn.cwiseAbs().minCoeff(&k);
    e[k] = 1.0;
    x = e - e.dot(zn) * zn;
  }
  x.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = zn.cross(x);
  R.col(2) = zn;
  return R;
}

bool IsRotation(const Eigen::Matrix3d& R, double tolerance) {
  if (!R.allFinite()) return false;
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tolerance &&
         std::abs(R.determinant() - 1.0) <= tolerance;
}

OrganizedCloud::OrganizedCloud(int width, int height, bool with_rgb, std::size_t capacity) {
  assert(width >= 0 && height >= 0);
  const std::size_t n = static_cast<std::size_t>(width) * height;
  const std::size_t cap = std::max(capacity, n);
  xyz_.assign(cap, NanPoint());
  if (with_rgb) rgb_.assign(cap, Rgb{});
  width_ = width;
  height_ = height;
}

bool OrganizedCloud::Reset(int width, int height) {
  if (width < 0 || height < 0) return false;
  if (static_cast<std::size_t>(width) * height > capacity()) return false;
  width_ = width;
  height_ = height;
  Clear();
  return true;
}

void OrganizedCloud::Clear() {
  std::fill_n(xyz_.begin(), size(), NanPoint());
  if (has_rgb()) std::fill_n(rgb_.begin(), size(), Rgb{});
}

std::size_t OrganizedCloud::CountFinite() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < size(); ++i) n += IsFinite(xyz_[i]) ? 1 : 0;
  return n;
}

}  // namespace sqgrasp
