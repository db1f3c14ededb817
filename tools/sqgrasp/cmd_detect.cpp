// `sqgrasp detect --input FILE.pcd`: runs the perception pipeline (support plane,
// segmentation, outliers, pose, mirroring) on one recorded frame and prints one JSON object
// with the plane, the objects and per-stage timing. Fields are documented in
// docs/output.md ("sqgrasp detect").
#include <cstdint>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "frame_output.hpp"
#include "grasp_output.hpp"
#include "picture_output.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "superquadric_output.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp detect --input FILE.pcd [--config FILE.yaml] [--json] [--ply FILE]\n"
    "                      [--png FILE [--png-rejected] [--png-timing] [--png-small]]\n"
    "                      [--labels FILE.png]\n"
    "\n"
    "Finds the support plane and the objects standing on it in one point cloud (camera\n"
    "frame, metres; organized clouds are segmented, an unorganized one is taken as one\n"
    "object) and prints one JSON object: the plane, per object its pixel count, pixel\n"
    "bounds, pose (centre and axes: x along the longer footprint side, z = plane normal),\n"
    "extent and point counts, and the time of each stage. With camera extrinsics in the\n"
    "configuration everything is in the world frame, else in the camera frame. A frame\n"
    "without a plane or objects is a valid answer (\"reason\" says why). JSON is the only\n"
    "output format; --json is accepted for symmetry with other commands. Each object also gets\n"
    "its fitted superquadric (semi-axes, exponents, its own pose, cost, iterations).\n"
    "\n"
    "  --ply FILE  write the scene points (their colour, else grey), the mirrored points\n"
    "              (magenta), each fitted superquadric as a mesh, and the grippers: the best\n"
    "              grasp at the grasp and its pre-grasp, the approach, the other grasps thin\n"
    "  --labels FILE.png  write the segmentation as a 16-bit grey image of the cloud's\n"
    "              width x height: 0 = no object, k+1 = object k (as `sqgrasp scene`)\n";

}  // namespace

int RunDetect(Args& args) {
  if (!args.Parse({"--input", "--config", "--ply", "--png", "--labels"},
                  {"--json", "--png-rejected", "--png-timing", "--png-small"})) {
    std::fputs(kUsage, stdout);
    std::fputs(kPictureUsage, stdout);
    return kExitOk;
  }
  const std::string input = args.Require("--input");
  const Config config = LoadConfigOrDefault(args);
  const io::PcdData pcd = ReadPcd(input, FramePoints(config.pipeline.capacities),
                                  "capacities.frame_width x frame_height");
  const OrganizedCloud& cloud = pcd.cloud;
  const Capacities& cap = config.pipeline.capacities;
  if (cloud.organized()
          ? (cloud.width() > cap.frame_width || cloud.height() > cap.frame_height)
          : cloud.size() > static_cast<std::size_t>(cap.frame_width) * cap.frame_height) {
    throw InputError(
        input + ": " + std::to_string(cloud.width()) + "x" + std::to_string(cloud.height()) +
        " points exceed capacities.frame_width x "
        "frame_height (" +
        std::to_string(cap.frame_width) + "x" + std::to_string(cap.frame_height) + ")");
  }
  const std::unique_ptr<Pipeline> pipeline = MakePipeline(config.pipeline);
  FrameResult frame = pipeline->MakeResult();
  const Status status = pipeline->ProcessFrame(cloud, &frame);
  if (status.code() == StatusCode::kInvalidArgument ||
      status.code() == StatusCode::kCapacityExceeded) {
    throw InputError(input + ": " + status.reason());
  }

  io::JsonWriter w;
  w.BeginObject()
      .Field("schema", io::kSchema)
      .Field("input", input)
      .Field("frame", frame.output_in_world ? "world" : "camera")
      .Field("width", cloud.width())
      .Field("height", cloud.height());
  if (frame.plane.found) {
    w.Key("table").BeginObject();
    w.Field("normal", frame.plane_F.n).Field("d", frame.plane_F.d);
    w.Field("inliers", frame.plane.inliers);
    w.EndObject();
  } else {
    w.NullField("table");
  }
  w.Key("objects").BeginArray();
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    w.BeginObject();
    w.Field("id", o.id);
    w.Field("points", o.cloud.visible);
    w.Field("pixels", o.pixel_count);
    if (o.has_bbox) {
      w.Key("bbox_px").BeginArray();
      for (int b : o.bbox_px) w.Value(b);
      w.EndArray();
    }
    if (o.status.ok() || o.status.code() == StatusCode::kCapacityExceeded) {
      w.Field("pose", o.X_FO);
      w.Field("extent", o.pose.extent);
      w.Field("centre", ToString(config.pipeline.pose.centre));
    } else {
      w.NullField("pose").NullField("extent").NullField("centre");
    }
    w.Field("outliers_removed", o.outliers.removed_sparse + o.outliers.removed_detached);
    w.Field("mirrored", o.mirror.mirrored);
    w.Field("mirror", ToString(config.pipeline.mirror.method));
    WriteSuperquadricJson(w, o.fit, o.sq_F);
    WriteGraspsJson(w, o.grasps);
    w.Field("in_reach", o.in_reach);
    if (o.status.ok() && !o.in_reach) {
      w.Field("reason", o.grasps.status.reason());
    } else if (o.status.ok()) {
      w.NullField("reason");
    } else {
      w.Field("reason", o.status.reason());
    }
    w.EndObject();
  }
  w.EndArray();
  // Objects the segmentation found but could not keep: never dropped silently.
  const int over_cap = frame.segment.dropped_over_cap;
  w.Key("dropped_objects").BeginObject().Field("count", over_cap);
  if (over_cap > 0) {
    w.Field("reason", std::to_string(over_cap) + " more object" + (over_cap == 1 ? "" : "s") +
                          " than capacities.max_objects = " + std::to_string(cap.max_objects) +
                          " (the largest are kept)");
  } else {
    w.NullField("reason");
  }
  w.EndObject();
  WriteBestJson(w, frame);
  if (status.ok()) {
    w.NullField("reason");
  } else {
    w.Field("reason", status.reason());
  }
  WriteTimingJson(w, frame.timing);
  w.EndObject();
  if (const auto path = args.Get("--ply")) {
    io::PlyData ply;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (!IsFinite(cloud[i])) continue;
      ply.vertices.push_back((frame.X_FC * cloud[i].cast<double>()).cast<float>());
      ply.colors.push_back(cloud.has_rgb() ? cloud.rgb(i) : kSceneColor);
    }
    for (int k = 0; k < frame.object_count; ++k) {
      const DetectedObject& o = frame.objects[k];
      for (int i = o.cloud.visible; i < o.cloud.total; ++i) {
        ply.vertices.push_back((frame.X_FC * o.cloud.points[i].cast<double>()).cast<float>());
        ply.colors.push_back(kMirroredColor);
      }
      if (o.fit.status.ok()) AppendSuperquadricMesh(o.sq_F, MeshColor(k), 0.003, &ply);
    }
    AppendGraspMeshes(frame, config.pipeline.gripper, &ply);
    WritePly(*path, ply);
  }
  WritePictureIfAsked(args, cloud, frame, config.pipeline);
  if (const auto path = args.Get("--labels")) {
    // Object k's pixels (the segmentation, before the outlier filter) get k + 1.
    std::vector<std::uint16_t> labels(cloud.size(), 0);
    for (int k = 0; k < frame.object_count && k < 65535; ++k) {
      const DetectedObject& o = frame.objects[k];
      for (int i = 0; i < o.pixel_count; ++i) {
        labels[static_cast<std::size_t>(o.pixels[i])] = static_cast<std::uint16_t>(k + 1);
      }
    }
    try {
      io::WritePngGray16(*path, cloud.width(), cloud.height(), labels);
    } catch (const io::FormatError& e) {
      throw InputError(e.what());
    }
  }
  std::puts(w.str().c_str());
  return kExitOk;
}

}  // namespace sqgrasp::cli
