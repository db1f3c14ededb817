// A program that links the installed pipeline (tests/install/install_test.sh builds it
// with CMake's find_package and with pkg-config): it renders one synthetic Kinect frame of
// a sphere on a table, runs Pipeline::ProcessFrame and checks what it finds. Exit 0 and
// one line "consumer: ..." when the sphere is found where it stands, with its radius and a
// grasp; 1 with the reason otherwise.
#include <cmath>
#include <cstdio>

#include "sqgrasp/pipeline/pipeline.hpp"

namespace {

constexpr double kTableHalfX = 0.30;  // m, the table's half sizes about the world origin
constexpr double kTableHalfY = 0.20;
constexpr double kRadius = 0.03;  // the sphere's (m), standing on the table at the origin

// The camera 0.9 m from the origin, 45 degrees above the table, looking at it.
sqgrasp::RigidTransform CameraPose() {
  const Eigen::Vector3d eye(0.0, -0.9 * std::cos(M_PI / 4), 0.9 * std::sin(M_PI / 4));
  const Eigen::Vector3d z = (Eigen::Vector3d(0.0, 0.0, kRadius) - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  sqgrasp::RigidTransform X_WC = sqgrasp::RigidTransform::Identity();
  X_WC.linear().col(0) = x;
  X_WC.linear().col(1) = z.cross(x);
  X_WC.linear().col(2) = z;
  X_WC.translation() = eye;
  return X_WC;
}

// Ray casting: the nearest of the sphere and the table along each pixel's ray, with a
// small deterministic ripple for the sensor's noise.
void Render(const sqgrasp::Intrinsics& K, const sqgrasp::RigidTransform& X_WC,
            sqgrasp::OrganizedCloud* cloud) {
  const Eigen::Vector3d centre_W(0.0, 0.0, kRadius);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray_C = K.Unproject(u, v, 1.0);
      const Eigen::Vector3d o = X_WC.translation();
      const Eigen::Vector3d d = X_WC.linear() * ray_C;
      double t = INFINITY;
      const Eigen::Vector3d oc = o - centre_W;
      const double b = oc.dot(d), a = d.squaredNorm(), c = oc.squaredNorm() - kRadius * kRadius;
      const double disc = b * b - a * c;
      if (disc >= 0.0) t = (-b - std::sqrt(disc)) / a;
      if (!(t > 0.0) && d.z() < 0.0) t = INFINITY;
      const double t_table = d.z() < 0.0 ? -o.z() / d.z() : INFINITY;
      const Eigen::Vector3d hit = o + t_table * d;
      if (std::isfinite(t_table) && std::abs(hit.x()) <= kTableHalfX &&
          std::abs(hit.y()) <= kTableHalfY && t_table < t) {
        t = t_table;
      }
      if (!std::isfinite(t)) continue;
      const double z = t * (1.0 + 1e-3 * std::sin(0.7 * u + 1.3 * v));
      cloud->at(u, v) = (ray_C * z).cast<float>();
    }
  }
}

}  // namespace

int main() {
  sqgrasp::PipelineOptions options;
  options.camera.has_extrinsics = true;
  options.camera.X_WC = CameraPose();
  const sqgrasp::Intrinsics& K = options.camera.intrinsics;
  sqgrasp::OrganizedCloud cloud(K.width, K.height, false);
  Render(K, options.camera.X_WC, &cloud);

  sqgrasp::Pipeline pipeline(options);
  sqgrasp::FrameResult frame = pipeline.MakeResult();
  const sqgrasp::Status status = pipeline.ProcessFrame(cloud, &frame);
  if (!status.ok()) {
    std::printf("consumer: no objects: %s\n", status.reason());
    return 1;
  }
  if (frame.object_count != 1) {
    std::printf("consumer: %d objects, expected the one sphere\n", frame.object_count);
    return 1;
  }
  const sqgrasp::DetectedObject& o = frame.objects[0];
  if (!o.fit.status.ok()) {
    std::printf("consumer: fit failed: %s\n", o.fit.status.reason());
    return 1;
  }
  const double error = (o.sq_F.X_FS.translation() - Eigen::Vector3d(0.0, 0.0, kRadius)).norm();
  if (!(error < 0.01)) {
    std::printf("consumer: superquadric centre %.4f m from the sphere's\n", error);
    return 1;
  }
  const Eigen::Vector3d& a = o.sq_F.shape.a;
  if (!((a.array() - kRadius).abs() < 0.002).all()) {
    std::printf("consumer: semi-axes %.4f %.4f %.4f m for a sphere of radius %.3f m\n", a.x(),
                a.y(), a.z(), kRadius);
    return 1;
  }
  if (frame.best_object != 0 || frame.best_grasp < 0) {
    std::printf("consumer: no grasp: %s\n", frame.best_status.reason());
    return 1;
  }
  std::printf(
      "consumer: 1 object, superquadric centre within %.1f mm of the sphere's, semi-axes "
      "%.1f %.1f %.1f mm, %d grasps\n",
      error * 1e3, a.x() * 1e3, a.y() * 1e3, a.z() * 1e3, o.grasps.count);
  return 0;
}
