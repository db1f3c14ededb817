// `sqgrasp scene`: renders a synthetic Kinect frame of a cluttered table and writes it
// with its exact ground truth: scene.pcd, rgb.png, labels.png and
// ground_truth.json in one folder. Same arguments, same bytes. Without flags it writes
// the built-in demo scene. Files and fields are documented in docs/output.md.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/sim/ground_truth.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp scene --out DIR [--seed N] [--objects K] [--kinds LIST] [--placement P]\n"
    "                     [--distance M] [--elevation DEG] [--yaw DEG] [--noise on|off]\n"
    "                     [--noise-seed N]\n"
    "                     [--preview] [--config FILE]\n"
    "\n"
    "Renders a 640x480 synthetic Kinect v1 frame of K objects resting in clutter on a table\n"
    "and writes into DIR (created if missing):\n"
    "  scene.pcd          organized binary cloud, camera frame (m), NaN = no reading, rgb\n"
    "  rgb.png            8-bit RGB, objects in distinct colours, shaded\n"
    "  labels.png         16-bit grey: 0 = table/floor/nothing, k+1 = object k\n"
    "  ground_truth.json  intrinsics, X_WC, table plane, objects (kind, parameters, poses,\n"
    "                     visible pixels); see docs/output.md\n"
    "  depth_preview.png  with --preview: false-colour depth, red at the nearest reading to\n"
    "                     blue 1 m further, black = no reading\n"
    "Prints one JSON line (schema sqgrasp/1) naming the files.\n"
    "\n"
    "  --seed N          scene seed (default 7, the built-in demo scene)\n"
    "  --objects K       objects on the table, 0..30 (default 5)\n"
    "  --kinds LIST      comma-separated from sphere, box, cylinder, superellipsoid, cone,\n"
    "                    mug, banana, screwdriver, or all (default all)\n"
    "  --placement P     upright (standing, random yaw; the default), lying (on a side or\n"
    "                    face), stacked (boxes on boxes), touching (slid against each\n"
    "                    other), occluded (in front of each other as the camera sees them)\n"
    "  --distance M      camera centre to the table centre, metres (default 0.9)\n"
    "  --elevation DEG   above the table plane, 90 = straight down (default 50)\n"
    "  --yaw DEG         azimuth about world z; 0 looks along world +y (default 0)\n"
    "  --noise on|off    the Kinect's defects (disparity noise, steps, lateral jitter,\n"
    "                    grazing dropout, projector shadow, 0.5 m minimum range); off gives\n"
    "                    the exact depth through each pixel centre (default on)\n"
    "  --noise-seed N    seed of the sensor noise (default: the scene seed)\n"
    "  --config FILE     defaults of these flags, the table, the clutter area and each sensor\n"
    "                    defect from the sections camera, scene and sensor (default: the\n"
    "                    built-in values, equal to config/sqgrasp.yaml)\n";

std::uint32_t ParseKinds(const std::string& list) {
  if (list == "all") return kAllObjectKinds;
  std::uint32_t kinds = 0;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    ObjectKind kind{};
    if (!ParseObjectKind(item, &kind)) {
      throw UsageError("--kinds: unknown kind '" + item +
                       "' (sphere, box, cylinder, superellipsoid, cone, mug, banana, "
                       "screwdriver, all)");
    }
    kinds |= KindBit(kind);
  }
  if (kinds == 0) throw UsageError("--kinds: empty list");
  return kinds;
}

// False-colour depth: red at the nearest reading through green to blue 1 m further, in
// 64 bands (smooth to the eye, and a small file); no reading black.
std::vector<Rgb> DepthPreview(const SensorFrame& frame) {
  float nearest = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) {
    if (IsFinite(frame.cloud[i])) nearest = std::min(nearest, frame.cloud[i].z());
  }
  std::vector<Rgb> out(frame.cloud.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Point3f& p = frame.cloud[i];
    if (!IsFinite(p)) continue;
    const double s = std::floor(std::clamp(p.z() - nearest, 0.0f, 1.0f) * 63.0) / 63.0;
    const double r = std::clamp(1.5 - 3.0 * s, 0.0, 1.0);
    const double g = std::clamp(1.5 - std::abs(3.0 * s - 1.5), 0.0, 1.0);
    const double b = std::clamp(3.0 * s - 1.5, 0.0, 1.0);
    out[i] = Rgb{static_cast<std::uint8_t>(std::lround(255 * r)),
                 static_cast<std::uint8_t>(std::lround(255 * g)),
                 static_cast<std::uint8_t>(std::lround(255 * b))};
  }
  return out;
}

}  // namespace

int RunScene(Args& args) {
  if (!args.Parse({"--out", "--seed", "--objects", "--kinds", "--placement", "--distance",
                   "--elevation", "--yaw", "--noise", "--noise-seed", "--config"},
                  {"--preview"})) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  const std::string out = args.Require("--out");
  const Config config = LoadConfigOrDefault(args);
  io::SceneProvenance provenance;
  provenance.seed = static_cast<std::uint64_t>(
      args.GetInt("--seed", static_cast<long>(kDemoSeed), 0, 0x7fffffffffffffffL));
  SceneOptions options = config.scene;
  options.objects = static_cast<int>(args.GetInt("--objects", options.objects, 0, 30));
  if (const auto kinds = args.Get("--kinds")) options.kinds = ParseKinds(*kinds);
  provenance.kinds = options.kinds;
  if (const auto placement = args.Get("--placement")) {
    if (!ParsePlacement(*placement, &options.placement)) {
      throw UsageError("--placement: unknown placement '" + *placement +
                       "' (upright, lying, stacked, touching, occluded)");
    }
  }
  provenance.placement = options.placement;
  CameraPose& pose = provenance.camera;
  pose = config.scene_camera;
  pose.distance = args.GetDouble("--distance", pose.distance, 0.3, 5.0);
  pose.elevation_deg = args.GetDouble("--elevation", pose.elevation_deg, 5.0, 90.0);
  pose.yaw_deg = args.GetDouble("--yaw", pose.yaw_deg, -360.0, 360.0);
  provenance.noise = args.GetOnOff("--noise", true);
  provenance.noise_seed = static_cast<std::uint64_t>(
      args.GetInt("--noise-seed", static_cast<long>(provenance.seed), 0, 0x7fffffffffffffffL));
  const SensorOptions sensor = provenance.noise ? config.sensor : SensorOptions::Ideal();

  Scene scene;
  if (const Status s = MakeScene(options, pose, provenance.seed, &scene); !s.ok()) {
    throw UsageError(s.reason());
  }
  scene.intrinsics = config.pipeline.camera.intrinsics;
  const int max_objects = std::max(32, options.objects);
  SensorFrame frame(scene.intrinsics, max_objects);
  SceneRenderer renderer(max_objects);
  if (const Status s = renderer.Render(scene, sensor, provenance.noise_seed, &frame); !s.ok()) {
    throw UsageError(s.reason());
  }

  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec || !std::filesystem::is_directory(out)) {
    throw InputError(out + ": cannot create the output folder (" + ec.message() + ")");
  }
  const std::string dir = out + "/";
  const int w = scene.intrinsics.width;
  const int h = scene.intrinsics.height;
  std::vector<std::string> files;
  for (const char* f : {"scene.pcd", "rgb.png", "labels.png", "ground_truth.json"})
    files.emplace_back(f);
  try {
    io::WritePcdFile(dir + "scene.pcd", frame.cloud, io::PcdEncoding::kBinary);
    io::WritePngRgb(dir + "rgb.png", w, h, frame.rgb);
    io::WritePngGray16(dir + "labels.png", w, h, frame.labels);
    io::WriteGroundTruthFile(dir + "ground_truth.json", scene, frame, sensor, provenance);
    if (args.Has("--preview")) {
      io::WritePngRgb(dir + "depth_preview.png", w, h, DepthPreview(frame));
      files.emplace_back("depth_preview.png");
    }
  } catch (const io::FormatError& e) {
    throw InputError(e.what());
  }

  io::JsonWriter j;
  j.BeginObject().Field("schema", io::kSchema).Field("out", out);
  j.Key("files").BeginArray();
  for (const std::string& f : files) j.Value(f);
  j.EndArray();
  j.Field("objects", static_cast<int>(scene.objects.size()));
  j.Field("finite_points", frame.cloud.CountFinite());
  j.EndObject();
  std::puts(j.str().c_str());
  return kExitOk;
}

}  // namespace sqgrasp::cli
