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

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// An angle kept in radians but written in degrees in the file (keys ending in _deg).
void ReadDegrees(ConfigSection& s, const char* key, double& radians, double lo_deg, double hi_deg) {
  double deg = radians / kDegToRad;
  s.Read(key, deg, lo_deg, hi_deg);
  radians = deg * kDegToRad;
}

void ReadGripper(ConfigSection s, GripperOptions& o) {
  s.Read("max_opening", o.max_opening, 0.005, 0.5);
  s.Read("finger_depth", o.finger_depth, 0.005, 0.3);
  s.Read("finger_width", o.finger_width, 0.001, 0.2);
  s.Read("finger_thickness", o.finger_thickness, 0.001, 0.1);
  s.Read("palm_length", o.palm_length, 0.01, 1.0);
  s.Read("palm_width", o.palm_width, 0.005, 1.0);
  s.Read("palm_height", o.palm_height, 0.005, 1.0);
  s.Read("clearance", o.clearance, 0.0, 0.1);
  s.Read("pregrasp_distance", o.pregrasp_distance, 0.0, 1.0);
  ReadDegrees(s, "max_approach_angle_deg", o.max_approach_angle_rad, 0.0, 90.0);
  if (Status st = o.Validate(); !st.ok()) s.Fail("palm_length", st.reason());
  s.Finish();
}

void ReadGrasp(ConfigSection s, GraspOptions& o) {
  std::string rule = o.reach_rule == GraspOptions::ReachRule::kPaper ? "paper" : "surface";
  s.ReadChoice("reach_rule", rule, {"surface", "paper"});
  o.reach_rule = rule == "paper" ? GraspOptions::ReachRule::kPaper : GraspOptions::ReachRule::kSurface;
  ReadDegrees(s, "tilt_step_deg", o.tilt_step_rad, 1.0, 90.0);
  ReadDegrees(s, "max_tilt_deg", o.max_tilt_rad, 0.0, 90.0);
  ReadDegrees(s, "circle_step_deg", o.contacts.circle_step_rad, 5.0, 90.0);
  s.Read("exponent_tolerance", o.contacts.exponent_tolerance, 0.0, 0.5);
  s.Read("axis_equal_tolerance", o.contacts.axis_equal_tolerance, 0.0, 0.5);
  s.Read("longer_axis", o.contacts.longer_axis);
  s.Read("fingertip_margin", o.fingertip_margin, 0.0, 0.1);
  s.Read("palm_clearance", o.palm_clearance, 0.0, 0.1);
  s.Read("table_clearance", o.table_clearance, 0.0, 0.1);
  s.Read("collision_margin", o.collision_margin, 0.0, 0.1);
  s.Read("target_margin", o.target_margin, 0.0, 0.05);
  s.Read("sample_spacing", o.sample_spacing, 0.0005, 0.05);
  s.Read("max_samples_per_object", o.max_samples_per_object, 64, 1 << 20);
  ReadDegrees(s, "max_contact_normal_deg", o.max_contact_normal_rad, 0.0, 90.0);
  s.Read("clearance_reference", o.clearance_reference, 0.001, 0.5);
  {
    ConfigSection w = s.Child("weights");
    w.Read("centre", o.weight_centre, 0.0, 100.0);
    w.Read("curvature", o.weight_curvature, 0.0, 100.0);
    w.Read("clearance", o.weight_clearance, 0.0, 100.0);
    w.Read("vertical", o.weight_vertical, 0.0, 100.0);
    w.Finish();
  }
  s.Read("max_grasps", o.max_grasps, 1, kMaxGraspsPerObject);
  if (Status st = o.Validate(); !st.ok()) s.Fail("weights", st.reason());
  s.Finish();
}

// ---- perception sections (plane, normals, segment, workspace, outliers, pose, mirror) ----

void ReadPlane(ConfigSection s, PlaneOptions& o) {
  s.Read("distance_threshold", o.distance_threshold, 0.001, 0.2);
  s.Read("max_hypotheses", o.max_hypotheses, 1, 100000);
  s.Read("sample_size", o.sample_size, 10, 1 << 20);
  s.Read("max_planes", o.max_planes, 1, 32);
  s.Read("min_inliers", o.min_inliers, 3, 1 << 24);
  s.Read("max_tilt_deg", o.max_tilt_deg, 0.1, 90.0);
  double prior[3] = {o.prior_normal_C.x(), o.prior_normal_C.y(), o.prior_normal_C.z()};
  s.ReadVector("prior_normal", prior, 3, -1.0, 1.0);
  o.prior_normal_C = Eigen::Vector3d(prior[0], prior[1], prior[2]);
  if (o.prior_normal_C.norm() < 1e-3) s.Fail("prior_normal", "must not be the zero vector");
  s.Read("above_band", o.above_band, 0.0, 5.0);
  int seed = static_cast<int>(o.seed);
  s.Read("seed", seed, 0, 2147483647);
  o.seed = static_cast<std::uint64_t>(seed);
  s.Finish();
}

void ReadNormals(ConfigSection s, NormalsOptions& o) {
  s.Read("smoothing_radius", o.smoothing_radius, 0, 32);
  s.Read("tangent_offset", o.tangent_offset, 1, 32);
  s.Read("max_depth_step", o.max_depth_step, 0.001, 0.5);
  s.Finish();
}

void ReadSegment(ConfigSection s, SegmentOptions& o) {
  s.Read("max_depth_step", o.max_depth_step, 0.001, 0.5);
  s.Read("max_normal_angle_deg", o.max_normal_angle_deg, 1.0, 180.0);
  s.Read("concavity_tolerance_deg", o.concavity_tolerance_deg, 0.0, 180.0);
  s.Read("convexity_offset_px", o.convexity_offset_px, 1, 32);
  s.Read("min_region_pixels", o.min_region_pixels, 1, 1 << 24);
  s.Read("max_region_pixels", o.max_region_pixels, 1, 1 << 24);
  if (o.max_region_pixels < o.min_region_pixels) {
    s.Fail("max_region_pixels", "must be >= min_region_pixels");
  }
  s.Finish();
}

void ReadWorkspace(ConfigSection s, WorkspaceOptions& o) {
  s.Read("min_height", o.min_height, 0.0, 5.0);
  s.Read("max_height", o.max_height, 0.001, 10.0);
  s.Read("min_range", o.min_range, 0.0, 100.0);
  s.Read("max_range", o.max_range, 0.01, 100.0);
  s.Read("require_footprint", o.require_footprint);
  s.Read("footprint_margin", o.footprint_margin, 0.0, 1.0);
  if (o.max_height <= o.min_height) s.Fail("max_height", "must be > min_height");
  if (o.max_range <= o.min_range) s.Fail("max_range", "must be > min_range");
  s.Finish();
}

void ReadOutliers(ConfigSection s, OutlierOptions& o) {
  s.Read("enabled", o.enabled);
  s.Read("voxel_size", o.voxel_size, 0.001, 0.2);
  s.Read("min_neighbors", o.min_neighbors, 1, 100000);
  s.Read("keep_fraction", o.keep_fraction, 0.0, 1.0);
  s.Read("max_voxels", o.max_voxels, 64, 1 << 22);
  s.Finish();
}

void ReadPose(ConfigSection s, PoseOptions& o) {
  std::string centre = ToString(o.centre);
  s.ReadChoice("centre", centre, {"paper", "footprint"});
  o.centre = centre == "paper" ? CentreMethod::kPaper : CentreMethod::kFootprint;
  s.Read("hull_bins", o.hull_bins, 4, 4096);
  s.Read("min_points", o.min_points, 3, 1 << 20);
  s.Finish();
}

void ReadMirror(ConfigSection s, MirrorOptions& o) {
  std::string method = ToString(o.method);
  s.ReadChoice("method", method, {"point", "half_turn", "none"});
  o.method = method == "point"       ? MirrorMethod::kPointReflection
             : method == "half_turn" ? MirrorMethod::kHalfTurn
                                     : MirrorMethod::kNone;
  s.Finish();
}

Config ReadRoot(const YAML::Node& root, const std::string& name) {
  Config config;
  ConfigSection s(root, name, "");
  ReadCamera(s.Child("camera"), config.camera);
  ReadCapacities(s.Child("capacities"), config.capacities);
  ReadPlane(s.Child("plane"), config.plane);
  ReadNormals(s.Child("normals"), config.normals);
  ReadSegment(s.Child("segment"), config.segment);
  ReadWorkspace(s.Child("workspace"), config.workspace);
  ReadOutliers(s.Child("outliers"), config.outliers);
  ReadPose(s.Child("pose"), config.pose);
  ReadMirror(s.Child("mirror"), config.mirror);
  ReadGripper(s.Child("gripper"), config.gripper);
  ReadGrasp(s.Child("grasp"), config.grasp);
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
