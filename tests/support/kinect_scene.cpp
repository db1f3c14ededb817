// The shared segmentation test bed (kinect_scene.hpp).
#include "kinect_scene.hpp"

#include <algorithm>

namespace sqgrasp::testing {

Status SegmentStages::Run(const OrganizedCloud& cloud) {
  Status s = RunPlane(plane_options, PlaneInput{&cloud, nullptr}, plane_ws, &plane);
  if (!s.ok()) return s;
  s = MarkCandidates(workspace_options, cloud, plane, &mask);
  if (!s.ok()) return s;
  s = RunNormals(normals_options, NormalsInput{&cloud, mask.data()}, normals_ws, &normals);
  if (!s.ok()) return s;
  return RunSegment(segment_options, Input(cloud), segment_ws, &segment);
}

SegmentInput SegmentStages::Input(const OrganizedCloud& cloud) const {
  return SegmentInput{&cloud, &mask, &normals, &plane.plane, workspace_options.max_height, &plane};
}

void KinectScene::Add(ObjectKind kind, const Shape& shape, double x, double y, double yaw,
                      double base) {
  SceneObject o;
  o.kind = kind;
  o.shape = shape;
  o.X_WO = RigidTransform::Identity();
  o.X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.X_WO.translation() =
      Eigen::Vector3d(x, y, scene.table.height + base + BoundingBox(shape).half_extents.z());
  scene.objects.push_back(o);
}

void KinectScene::AddBox(const Eigen::Vector3d& half, double x, double y, double yaw, double base) {
  Add(ObjectKind::kBox, Shape::Superellipsoid({half, 0.1, 0.1}), x, y, yaw, base);
}

Status KinectScene::Render(double distance, double elevation_deg, double yaw_deg,
                           const SensorOptions& sensor, std::uint64_t seed) {
  scene.X_WC =
      CameraLookingAt(scene.table.TopCenter(), CameraPose{distance, elevation_deg, yaw_deg});
  SceneRenderer renderer(8);
  return renderer.Render(scene, sensor, seed, &frame);
}

double KinectScene::BestIoU(const SegmentResult& s, int k) const {
  double best = 0.0;
  for (int o = 0; o < s.object_count; ++o) {
    int inter = 0, uni = 0;
    for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
      if (!IsFinite(frame.cloud[i])) continue;
      const bool a = frame.labels[i] == k + 1, b = s.labels[i] == o;
      inter += a && b;
      uni += a || b;
    }
    if (uni > 0) best = std::max(best, static_cast<double>(inter) / uni);
  }
  return best;
}

MugShape TestMug() {
  MugShape m;
  m.radius = 0.04;
  m.height = 0.095;
  m.wall = 0.005;
  m.bottom = 0.008;
  m.handle_tube = 0.006;
  m.handle_radius = 0.03;
  return m;
}

}  // namespace sqgrasp::testing
