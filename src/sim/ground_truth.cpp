// ground_truth.json of a synthetic scene (see io/ground_truth.hpp and docs/output.md).
#include "sqgrasp/sim/ground_truth.hpp"

#include <algorithm>

#include "sqgrasp/io/file_bytes.hpp"
#include "sqgrasp/io/json.hpp"

namespace sqgrasp::io {
namespace {

// Where O's origin is, per kind (the same words as shapes.hpp).
const char* OriginDescription(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::kSuperellipsoid:
      return "superquadric centre; axes along a1, a2, a3";
    case ShapeKind::kCone:
      return "on the axis at half height; z towards the apex";
    case ShapeKind::kMug:
      return "on the body's axis at half height; z up, handle towards +x";
    case ShapeKind::kBanana:
      return "bounding-box centre; tube axis in the x-y plane, x along the chord, bulge "
             "towards +y";
    case ShapeKind::kScrewdriver:
      return "on the axis at mid length; x from the handle to the shaft tip";
  }
  return "";
}

void WriteParameters(JsonWriter& w, const Shape& s) {
  w.Key("parameters").BeginObject();
  switch (s.kind) {
    case ShapeKind::kSuperellipsoid:
      w.Field("a", s.superquadric.a).Field("e1", s.superquadric.e1).Field("e2", s.superquadric.e2);
      break;
    case ShapeKind::kCone:
      w.Field("radius", s.cone.radius).Field("height", s.cone.height);
      break;
    case ShapeKind::kMug:
      w.Field("radius", s.mug.radius)
          .Field("height", s.mug.height)
          .Field("wall", s.mug.wall)
          .Field("bottom", s.mug.bottom)
          .Field("handle_radius", s.mug.handle_radius)
          .Field("handle_tube", s.mug.handle_tube);
      break;
    case ShapeKind::kBanana:
      w.Field("bend_radius", s.banana.bend_radius)
          .Field("arc_angle", s.banana.arc_angle)
          .Field("tube_radius", s.banana.tube_radius);
      break;
    case ShapeKind::kScrewdriver:
      w.Field("handle_radius", s.screwdriver.handle_radius)
          .Field("handle_length", s.screwdriver.handle_length)
          .Field("shaft_radius", s.screwdriver.shaft_radius)
          .Field("shaft_length", s.screwdriver.shaft_length);
      break;
  }
  w.EndObject();
}

}  // namespace

std::string GroundTruthJson(const Scene& scene, const SensorFrame& frame,
                            const SensorOptions& sensor, const SceneProvenance& provenance) {
  JsonWriter w(2);
  w.BeginObject();
  w.Field("schema", kSchema);
  w.Field("generator", "sqgrasp scene");

  w.Key("scene").BeginObject();
  w.Field("seed", static_cast<unsigned long long>(provenance.seed));
  w.Key("kinds").BeginArray();
  for (int k = 0; k < kObjectKindCount; ++k) {
    if (provenance.kinds & (1u << k)) w.Value(ToString(static_cast<ObjectKind>(k)));
  }
  w.EndArray();
  w.Field("placement", ToString(provenance.placement));
  w.Field("distance", provenance.camera.distance)
      .Field("elevation_deg", provenance.camera.elevation_deg)
      .Field("yaw_deg", provenance.camera.yaw_deg)
      .Field("noise", provenance.noise)
      .Field("noise_seed", static_cast<unsigned long long>(provenance.noise_seed));
  w.EndObject();

  const Intrinsics& in = scene.intrinsics;
  w.Key("intrinsics").BeginObject();
  w.Field("fx", in.fx).Field("fy", in.fy).Field("cx", in.cx).Field("cy", in.cy);
  w.Field("width", in.width).Field("height", in.height);
  w.EndObject();

  w.Key("sensor").BeginObject();
  w.Field("disparity", sensor.disparity)
      .Field("disparity_noise", sensor.disparity_noise)
      .Field("depth_sigma_coefficient", sensor.depth_sigma_coefficient)
      .Field("quantize", sensor.quantize)
      .Field("lateral_noise", sensor.lateral_noise)
      .Field("lateral_sigma_px", sensor.lateral_sigma_px)
      .Field("grazing_dropout", sensor.grazing_dropout)
      .Field("grazing_start_deg", sensor.grazing_start_deg)
      .Field("grazing_full_deg", sensor.grazing_full_deg)
      .Field("projector_shadow", sensor.projector_shadow)
      .Field("projector_baseline", sensor.projector_baseline)
      .Field("camera_occlusion", sensor.camera_occlusion)
      .Field("occlusion_baseline", sensor.occlusion_baseline)
      .Field("correlated_noise", sensor.correlated_noise)
      .Field("correlated_sigma_floor", sensor.correlated_sigma_floor)
      .Field("correlated_sigma_coefficient", sensor.correlated_sigma_coefficient)
      .Field("correlated_cell_px", sensor.correlated_cell_px)
      .Field("min_range", sensor.min_range)
      .Field("max_range", sensor.max_range);
  w.EndObject();

  w.Field("X_WC", Eigen::Matrix4d(scene.X_WC.matrix()));

  const Plane plane = scene.TablePlaneInCamera();
  w.Key("table").BeginObject();
  w.Field("height", scene.table.height)
      .Field("length", scene.table.length)
      .Field("width", scene.table.width)
      .Field("thickness", scene.table.thickness)
      .Field("center_world", scene.table.TopCenter());
  w.Key("plane_camera").BeginObject();
  w.Field("n", plane.n).Field("d", plane.d);
  w.EndObject();
  w.EndObject();

  w.Key("objects").BeginArray();
  for (int k = 0; k < static_cast<int>(scene.objects.size()); ++k) {
    const SceneObject& o = scene.objects[k];
    const Aabb box = BoundingBox(o.shape);
    w.BeginObject();
    w.Field("id", k).Field("label", k + 1);
    w.Field("kind", ToString(o.kind)).Field("shape", ToString(o.shape.kind));
    WriteParameters(w, o.shape);
    w.Field("origin", OriginDescription(o.shape.kind));
    w.Key("bounding_box").BeginObject();
    w.Field("center", box.center).Field("half_extents", box.half_extents);
    w.EndObject();
    w.Field("pose_camera", scene.X_CO(k));
    w.Field("pose_world", o.X_WO);
    const int labelled = k < frame.object_count
                             ? static_cast<int>(std::count(frame.labels.begin(), frame.labels.end(),
                                                           static_cast<std::uint16_t>(k + 1)))
                             : 0;
    w.Field("visible_pixels", k < frame.object_count ? frame.visible_pixels[k] : 0);
    w.Field("labelled_pixels", labelled);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  return w.str();
}

void WriteGroundTruthFile(const std::string& path, const Scene& scene, const SensorFrame& frame,
                          const SensorOptions& sensor, const SceneProvenance& provenance) {
  internal::WriteFileBytes(path, GroundTruthJson(scene, frame, sensor, provenance) + "\n");
}

}  // namespace sqgrasp::io
