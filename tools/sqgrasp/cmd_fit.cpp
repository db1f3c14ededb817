// `sqgrasp fit --input FILE.pcd [--split-by-rgb] [--up X,Y,Z]`: fits a superquadric to a
// cloud segmented elsewhere (or to each colour segment of it) without the plane and
// segmentation stages: pose (hull + calipers about the given up direction), mirroring and
// the fit, with the configured options. Prints one JSON object (docs/output.md, "sqgrasp
// fit"); --ply writes the points, the mirrored points and the fitted meshes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "commands.hpp"
#include "sqgrasp/fit/fitter.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/ply.hpp"
#include "sqgrasp/perception/mirror.hpp"
#include "sqgrasp/perception/outliers.hpp"
#include "sqgrasp/perception/pose.hpp"
#include "superquadric_output.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp fit --input FILE.pcd [--split-by-rgb] [--up X,Y,Z] [--ply FILE]\n"
    "                   [--config FILE.yaml]\n"
    "\n"
    "Fits a superquadric to the points of a PCD file that holds one object already segmented\n"
    "(or, with --split-by-rgb, one object per distinct rgb colour, as label-coloured\n"
    "segmentations are stored). Each object gets the pose stage (z = the up direction,\n"
    "yaw from the footprint's minimum-area rectangle; the support plane is taken through\n"
    "the lowest point of the whole cloud), mirroring and the fit of the configuration's\n"
    "`pose`, `mirror` and `fit` sections. No support contact is imposed: the plane here is\n"
    "a guess, not a measured table. Prints one JSON object; coordinates are the file's.\n"
    "\n"
    "  --up X,Y,Z      the up direction in the file's frame (default 0,-1,0: camera y down)\n"
    "  --split-by-rgb  one object per colour (needs an rgb or rgba field)\n"
    "  --ply FILE      write the object points (their colour), the mirrored points (magenta)\n"
    "                  and each fitted superquadric as a mesh (binary PLY)\n";

std::string Hex(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

struct Segment {
  Rgb color;
  bool has_color{false};
  std::vector<Point3f> points;
};

}  // namespace

int RunFit(Args& args) {
  if (!args.Parse({"--input", "--up", "--ply", "--config"}, {"--split-by-rgb"})) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  const std::string input = args.Require("--input");
  const Config config = LoadConfigOrDefault(args);
  Eigen::Vector3d up(0.0, -1.0, 0.0);
  if (args.Has("--up")) {
    const std::vector<double> u = args.GetList("--up", 3, -1e6, 1e6);
    up = Eigen::Vector3d(u[0], u[1], u[2]);
    if (!(up.norm() > 1e-9)) throw UsageError("--up: the direction must not be zero");
    up.normalize();
  }
  const bool split = args.Has("--split-by-rgb");
  if (Status v = config.pipeline.fit.Validate(); !v.ok())
    throw UsageError(std::string("configuration: ") + v.reason());
  if (Status v = config.pipeline.pose.Validate(); !v.ok())
    throw UsageError(std::string("configuration: ") + v.reason());

  const io::PcdData pcd = ReadPcd(input, FramePoints(config.pipeline.capacities),
                                  "capacities.frame_width x frame_height");
  const OrganizedCloud& cloud = pcd.cloud;
  if (split && !cloud.has_rgb())
    throw InputError(input + ": --split-by-rgb needs an rgb or rgba field");

  // Segments in order of first appearance (deterministic); the support plane through the
  // lowest point of the whole cloud along `up`.
  std::vector<Segment> segments;
  std::map<std::uint32_t, std::size_t> by_color;
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Point3f& p = cloud[i];
    if (!IsFinite(p)) continue;
    lowest = std::min(lowest, up.dot(p.cast<double>()));
    std::size_t s = 0;
    if (split) {
      const Rgb c = cloud.rgb(i);
      const std::uint32_t key = (std::uint32_t{c.r} << 16) | (std::uint32_t{c.g} << 8) | c.b;
      auto it = by_color.find(key);
      if (it == by_color.end()) {
        it = by_color.emplace(key, segments.size()).first;
        segments.push_back(Segment{c, true, {}});
      }
      s = it->second;
    } else if (segments.empty()) {
      segments.push_back(Segment{});
    }
    segments[s].points.push_back(p);
  }
  if (segments.empty()) throw InputError(input + ": no finite points");
  Plane plane;
  plane.n = up;
  plane.d = -lowest;

  std::size_t largest = 0;
  for (const Segment& s : segments) largest = std::max(largest, s.points.size());
  const int capacity = static_cast<int>(2 * largest);
  PoseWorkspace pose_ws(config.pipeline.pose, capacity);
  SuperquadricFitter fitter(config.pipeline.fit, capacity);
  ObjectCloud object(capacity);
  io::PlyData ply;

  io::JsonWriter w;
  w.BeginObject().Field("schema", io::kSchema).Field("input", input).Field("frame", "input");
  w.Field("up", up);
  w.Key("support").BeginObject().Field("normal", plane.n).Field("d", plane.d).EndObject();
  w.Field("mirror", ToString(config.pipeline.mirror.method));
  w.Field("mode", ToString(config.pipeline.fit.mode));
  w.Field("residual", ToString(config.pipeline.fit.residual));
  w.Key("objects").BeginArray();
  int fitted = 0;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const Segment& seg = segments[k];
    const int n = static_cast<int>(seg.points.size());
    std::copy(seg.points.begin(), seg.points.end(), object.points.begin());
    object.visible = object.total = n;
    w.BeginObject();
    w.Field("id", static_cast<int>(k));
    if (seg.has_color) {
      w.Field("color", Hex(seg.color));
    } else {
      w.NullField("color");
    }
    w.Field("points", n);

    PoseResult pose;
    MirrorResult mirror;
    FitResult fit;
    Status st =
        RunPose(config.pipeline.pose, PoseInput{object.points.data(), n, plane}, pose_ws, &pose);
    if (st.ok()) st = RunMirror(config.pipeline.mirror, MirrorInput{pose.X_CO}, &object, &mirror);
    if (st.ok()) {
      st = fitter.Fit(object.points.data(), object.total, pose.X_CO, &fit, nullptr, object.visible);
    } else {
      fit.status = st;
    }
    if (pose.status.ok()) {
      w.Field("pose", pose.X_CO);
      w.Field("extent", pose.extent);
    } else {
      w.NullField("pose").NullField("extent");
    }
    w.Field("mirrored", mirror.mirrored);
    WriteSuperquadricJson(w, fit, fit.sq);
    w.EndObject();
    if (fit.status.ok()) ++fitted;

    if (args.Has("--ply")) {
      for (int i = 0; i < object.total; ++i) {
        ply.vertices.push_back(object.points[static_cast<std::size_t>(i)]);
        ply.colors.push_back(i < object.visible ? (seg.has_color ? seg.color : kSceneColor)
                                                : kMirroredColor);
      }
      if (fit.status.ok())
        AppendSuperquadricMesh(fit.sq, MeshColor(static_cast<int>(k)), 0.003, &ply);
    }
  }
  w.EndArray();
  w.Field("fitted", fitted);
  w.EndObject();
  if (const auto path = args.Get("--ply")) {
    WritePly(*path, ply);
  }
  std::puts(w.str().c_str());
  return kExitOk;
}

}  // namespace sqgrasp::cli
