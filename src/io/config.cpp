// The configuration schema: one reader per section, mirroring config/sqgrasp.yaml.
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "sqgrasp/io/config_file.hpp"

namespace sqgrasp::io {
namespace {

void ReadCamera(ConfigSection s, CameraConfig& c) {
  Intrinsics& k = c.intrinsics;
  s.Read("fx", k.fx, 1.0, 1e5);
  s.Read("fy", k.fy, 1.0, 1e5);
  s.Read("cx", k.cx, -1e5, 1e5);
  s.Read("cy", k.cy, -1e5, 1e5);
  s.Read("width", k.width, 1, 8192);
  s.Read("height", k.height, 1, 8192);
  if (s.Has("extrinsics")) {
    ConfigSection e = s.Child("extrinsics");
    double t[3] = {0.0, 0.0, 0.0};
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (!e.Has("translation")) e.Fail("translation", "missing (extrinsics need translation and rotation)");
    if (!e.Has("rotation")) e.Fail("rotation", "missing (extrinsics need translation and rotation)");
    e.ReadVector("translation", t, 3, -100.0, 100.0);
    e.ReadRotation("rotation", R);
    e.Finish();
    c.has_extrinsics = true;
    c.X_WC = RigidTransform::Identity();
    c.X_WC.linear() = R;
    c.X_WC.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  } else {
    (void)s.Child("extrinsics");  // mark as known even when written as null
  }
  s.Finish();
}

void ReadCapacities(ConfigSection s, Capacities& c) {
  s.Read("frame_width", c.frame_width, 1, 8192);
  s.Read("frame_height", c.frame_height, 1, 8192);
  s.Read("max_objects", c.max_objects, 1, 1024);
  s.Read("max_points_per_object", c.max_points_per_object, 16, 1 << 22);
  s.Read("max_grasp_candidates", c.max_grasp_candidates, 1, 1 << 16);
  s.Finish();
}

Config ReadRoot(const YAML::Node& root, const std::string& name) {
  Config config;
  ConfigSection s(root, name, "");
  ReadCamera(s.Child("camera"), config.camera);
  ReadCapacities(s.Child("capacities"), config.capacities);
  s.Finish();

  const Intrinsics& k = config.camera.intrinsics;
  const Capacities& cap = config.capacities;
  if (static_cast<long>(k.width) * k.height > static_cast<long>(cap.frame_width) * cap.frame_height) {
    s.Child("capacities").Fail("frame_width", "frame " + std::to_string(cap.frame_width) + "x" +
                                                  std::to_string(cap.frame_height) +
                                                  " is smaller than the camera's " +
                                                  std::to_string(k.width) + "x" +
                                                  std::to_string(k.height));
  }
  return config;
}

}  // namespace

Config LoadConfigText(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  return ReadRoot(root, name);
}

Config LoadConfigFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open configuration file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read configuration file");
  return LoadConfigText(text.str(), path);
}

}  // namespace sqgrasp::io
