// The configuration schema: one reader per section, mirroring config/sqgrasp.yaml.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <vector>

#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/io/file_bytes.hpp"
#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::io {
namespace {

std::string Number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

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
    if (!e.Has("translation"))
      e.Fail("translation", "missing (extrinsics need translation and rotation)");
    if (!e.Has("rotation"))
      e.Fail("rotation", "missing (extrinsics need translation and rotation)");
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
  s.Read("memory_budget_mb", c.memory_budget_mb, 16, 1 << 20);
  s.Finish();
}

// ---- perception sections (plane, normals, segment, regions, workspace, outliers, pose, mirror)
// ----

void ReadPlane(ConfigSection s, PlaneOptions& o) {
  s.Read("distance_threshold", o.distance_threshold, 0.001, 0.2);
  s.Read("max_hypotheses", o.max_hypotheses, 1, 100000);
  s.Read("sample_size", o.sample_size, 10, 1 << 20);
  s.Read("max_planes", o.max_planes, 1, 32);
  s.Read("min_inliers", o.min_inliers, 3, 1 << 24);
  s.Read("refine_stride", o.refine_stride, 1, 16);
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
  s.Read("merge_part_fraction", o.merge_part_fraction, 0.0, 1.0);
  s.Read("merge_min_border_px", o.merge_min_border_px, 1, 100000);
  s.Read("merge_passes", o.merge_passes, 0, 16);
  s.Read("merge_gap_px", o.merge_gap_px, 1, 32);
  s.Read("merge_gap", o.merge_gap, 0.0, 0.5);
  s.Read("fragment_base_height", o.fragment_base_height, 0.0, 5.0);
  s.Read("contained_share", o.contained_share, 0.0, 1.0);
  s.Read("touching_share", o.touching_share, 0.0, 1.0);
  s.Read("min_low_part_pixels", o.min_low_part_pixels, 1, 1 << 24);
  s.Read("thin_part_width", o.thin_part_width, 0.0, 1.0);
  s.Read("thin_min_border_px", o.thin_min_border_px, 1, 100000);
  s.Read("round_min_arc_deg", o.round_min_arc_deg, 0.0, 360.0);
  s.Read("round_min_on_fraction", o.round_min_on_fraction, 0.0, 1.0);
  s.Read("low_part_margin", o.low_part_margin, 0.0, 1.0);
  s.Read("stacked_apart", o.stacked_apart);
  s.Read("stacked_min_height", o.stacked_min_height, 0.0, 1.0);
  s.Read("stacked_colour", o.stacked_colour, 0.0, 1.0);
  s.Read("stacked_quantile", o.stacked_quantile, 0.0, 0.49);
  s.Read("side_seam_deg", o.side_seam_deg, 0.0, 180.0);
  s.Read("occluder_join", o.occluder_join);
  s.Read("colour_edge", o.colour_edge, 0.0, 1.0);
  s.Read("colour_weak_step", o.colour_weak_step, 0.0, 0.5);
  s.Read("colour_weak_bend_deg", o.colour_weak_bend_deg, 0.0, 180.0);
  if (o.max_region_pixels < o.min_region_pixels) {
    s.Fail("max_region_pixels", "must be >= min_region_pixels");
  }
  if (o.touching_share > o.contained_share) s.Fail("touching_share", "must be <= contained_share");
  s.Finish();
}

void ReadRegions(ConfigSection s, RegionOptions& o) {
  s.Read("enabled", o.enabled);
  s.Read("min_step", o.min_step, 0.001, 0.5);
  s.Read("top_angle_deg", o.top_angle_deg, 1.0, 89.0);
  s.Read("min_top_pixels", o.min_top_pixels, 1, 1 << 24);
  s.Read("min_top_width", o.min_top_width, 0.0, 1.0);
  s.Read("outside_share", o.outside_share, 0.0, 1.0);
  s.Read("margin", o.margin, 0.0, 0.1);
  s.Read("min_object_pixels", o.min_object_pixels, 1, 1 << 24);
  s.Read("max_splits", o.max_splits, 0, 8);
  s.Read("join", o.join);
  s.Read("join_tolerance", o.join_tolerance, 0.001, 0.1);
  s.Read("join_cover", o.join_cover, 0.0, 1.0);
  s.Read("join_colour", o.join_colour, 0.0, 1.0);
  s.Finish();
}

void ReadWorkspace(ConfigSection s, WorkspaceOptions& o) {
  s.Read("min_height", o.min_height, 0.0, 5.0);
  s.Read("base_height", o.base_height, 0.0, 5.0);
  s.Read("max_height", o.max_height, 0.001, 10.0);
  s.Read("min_range", o.min_range, 0.0, 100.0);
  s.Read("max_range", o.max_range, 0.01, 100.0);
  s.Read("require_footprint", o.require_footprint);
  s.Read("footprint_margin", o.footprint_margin, 0.0, 1.0);
  if (o.max_height <= o.min_height) s.Fail("max_height", "must be > min_height");
  if (o.max_range <= o.min_range) s.Fail("max_range", "must be > min_range");
  ConfigSection r = s.Child("reach");
  ReachOptions& reach = o.reach;
  if (r.Has("box_min") != r.Has("box_max")) {
    r.Fail(r.Has("box_min") ? "box_max" : "box_min", "give both box_min and box_max");
  }
  if (r.Has("box_min")) {
    reach.box = true;
    r.ReadVector("box_min", reach.box_min_F.data(), 3, -100.0, 100.0);
    r.ReadVector("box_max", reach.box_max_F.data(), 3, -100.0, 100.0);
    for (int i = 0; i < 3; ++i) {
      if (reach.box_min_F[i] >= reach.box_max_F[i])
        r.Fail("box_max", "must exceed box_min in x, y and z");
    }
  }
  r.Read("radius", reach.radius, 0.0, 100.0);
  r.Read("margin", reach.margin, 0.0, 10.0);
  r.Finish();
  s.Finish();
}

void ReadOutliers(ConfigSection s, OutlierOptions& o) {
  s.Read("enabled", o.enabled);
  s.Read("voxel_size", o.voxel_size, 0.001, 0.2);
  s.Read("min_neighbors", o.min_neighbors, 1, 100000);
  s.Read("keep_fraction", o.keep_fraction, 0.0, 1.0);
  s.Read("max_voxels", o.max_voxels, 64, 1 << 22);
  s.Read("max_points", o.max_points, 0, 1 << 22);
  if (const Status st = o.Validate(); !st.ok()) s.Fail("max_points", st.reason());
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

void ReadFit(ConfigSection s, FitOptions& o) {
  std::string mode = ToString(o.mode), residual = ToString(o.residual), loss = ToString(o.loss),
              init = ToString(o.init);
  s.ReadChoice("mode", mode, {"shape", "shape_yaw", "full"});
  o.mode = mode == "shape"       ? FitMode::kShape
           : mode == "shape_yaw" ? FitMode::kShapeYaw
                                 : FitMode::kFull;
  s.ReadChoice("residual", residual, {"radial", "solina", "authors"});
  o.residual = residual == "radial"   ? FitResidual::kRadial
               : residual == "solina" ? FitResidual::kSolina
                                      : FitResidual::kAuthors;
  s.ReadChoice("loss", loss, {"none", "huber", "cauchy"});
  o.loss = loss == "none" ? FitLoss::kNone : loss == "huber" ? FitLoss::kHuber : FitLoss::kCauchy;
  s.Read("loss_scale", o.loss_scale, 1e-6, 1.0);
  s.ReadChoice("init", init, {"extents", "covariance"});
  o.init = init == "extents" ? FitInit::kExtents : FitInit::kCovariance;
  s.Read("point_budget", o.point_budget, 11, 1 << 20);
  s.Read("max_iterations", o.max_iterations, 1, 10000);
  s.Read("exponent_starts", o.exponent_starts, 1, FitOptions::kMaxExponentStarts);
  s.Read("axis_permutations", o.axis_permutations, 1, 3);
  s.Read("start_iterations", o.start_iterations, 1, 10000);
  s.Read("switching", o.switching);
  s.Read("switch_iterations", o.switch_iterations, 1, 10000);
  s.Read("orientation_hypotheses", o.orientation_hypotheses);
  s.Read("hypothesis_misfit", o.hypothesis_misfit, 0.0, 10.0);
  s.Read("hypothesis_completed_misfit", o.hypothesis_completed_misfit, 0.0, 10.0);
  s.Read("hypothesis_noise_floor", o.hypothesis_noise_floor, 0.0, 1.0);
  s.Read("hypothesis_iterations", o.hypothesis_iterations, 1, 10000);
  s.Read("step_tolerance", o.step_tolerance, 0.0, 1.0);
  s.Read("cost_tolerance", o.cost_tolerance, 0.0, 1.0);
  s.Read("gradient_tolerance", o.gradient_tolerance, 0.0, 1.0);
  s.Read("initial_damping", o.initial_damping, 1e-12, 1e6);
  s.Read("min_axis", o.min_axis, 1e-5, 1.0);
  s.Read("max_axis", o.max_axis, 1e-3, 100.0);
  s.Read("max_centre_shift", o.max_centre_shift, 1e-3, 100.0);
  s.Read("support_weight", o.support_weight, 0.0, 1e3);
  s.Read("refine_visible", o.refine_visible);
  s.Read("refine_max_shift", o.refine_max_shift, 0.0, 10.0);
  s.Read("refine_max_axis_change", o.refine_max_axis_change, 0.0, 10.0);
  s.Read("refine_iterations", o.refine_iterations, 1, 10000);
  s.Read("refine_mirrored_weight", o.refine_mirrored_weight, 0.0, 1.0);
  s.Read("refine_coverage", o.refine_coverage);
  s.Read("refine_coverage_margin", o.refine_coverage_margin, 0.0, 1.0);
  s.Read("refine_round", o.refine_round);
  s.Read("round_axis_ratio", o.round_axis_ratio, 0.0, 1.0);
  s.Read("round_max_e2_deviation", o.round_max_e2_deviation, 0.0, 1.8);
  s.Read("round_max_axis_change", o.round_max_axis_change, 0.0, 10.0);
  s.Read("diamond_check", o.diamond_check);
  int work_budget = static_cast<int>(std::min<long>(o.work_budget, 1 << 30));
  s.Read("work_budget", work_budget, 1, 1 << 30);
  o.work_budget = work_budget;
  s.Read("hold_at_bounds", o.hold_at_bounds);
  if (!(o.min_axis < o.max_axis)) s.Fail("max_axis", "must be larger than min_axis");
  s.Finish();
}

constexpr double kDegToRad = kPi / 180.0;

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
  o.reach_rule =
      rule == "paper" ? GraspOptions::ReachRule::kPaper : GraspOptions::ReachRule::kSurface;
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
    w.Read("view", o.weight_view, 0.0, 100.0);
    w.Finish();
  }
  s.Read("max_grasps", o.max_grasps, 1, kMaxGraspsPerObject);
  s.Read("max_cloud_points", o.max_cloud_points, 0, 1 << 20);
  s.Read("min_points_between", o.min_points_between, 0, 100000);
  s.Read("min_normal_points", o.min_normal_points, 0, 100000);
  s.Read("max_fit_rms", o.max_fit_rms, 0.0, 1.0);
  if (Status st = o.Validate(); !st.ok()) s.Fail("weights", st.reason());
  s.Finish();
}

// The hardware section: transport, CANopen nodes and timing, joint and gripper limits.
void ReadHalIds(ConfigSection& s, const char* key, std::array<int, hal::kMaxJoints>& ids,
                int count) {
  double v[hal::kMaxJoints];
  for (int i = 0; i < count; ++i) v[i] = ids[i];
  s.ReadVector(key, v, count, 1.0, 127.0);
  for (int i = 0; i < count; ++i) {
    if (v[i] != static_cast<int>(v[i])) s.Fail(key, "node ids must be whole numbers");
    ids[i] = static_cast<int>(v[i]);
  }
}

void ReadHal(ConfigSection s, hal::HalConfig& c) {
  s.ReadChoice("transport", c.transport, {"socketcan", "udp", "inproc"});
  s.Read("interface", c.interface);
  if (c.interface.empty() || c.interface.size() > 15) {
    s.Fail("interface", "must be a network interface name of 1 to 15 characters");
  }
  s.Read("udp_port", c.udp_port, 0, 65535);
  s.Read("udp_peer_port", c.udp_peer_port, 0, 65535);
  s.Read("master_node_id", c.master_node_id, 1, 127);
  s.Read("min_sync_period_us", c.min_sync_period_us, 500, 100000);
  s.Read("sync_period_us", c.sync_period_us, 500, 100000);
  if (c.sync_period_us < c.min_sync_period_us) {
    s.Fail("sync_period_us", std::to_string(c.sync_period_us) +
                                 " us is below hal.min_sync_period_us (" +
                                 std::to_string(c.min_sync_period_us) +
                                 " us), the shortest period this machine is taken to keep");
  }
  // The drives' interpolation period (0x60C2) is set in 100 us steps up to 25.5 ms, in
  // whole milliseconds above.
  if (c.sync_period_us % 100 != 0 || (c.sync_period_us > 25500 && c.sync_period_us % 1000 != 0)) {
    s.Fail("sync_period_us",
           "must be a whole multiple of 100 us (of 1000 us above 25500 us): "
           "the drives' interpolation period cannot say " +
               std::to_string(c.sync_period_us) + " us");
  }
  s.Read("heartbeat_producer_ms", c.heartbeat_producer_ms, 10, 10000);
  s.Read("heartbeat_consumer_ms", c.heartbeat_consumer_ms, 20, 30000);
  if (c.heartbeat_consumer_ms <= c.heartbeat_producer_ms) {
    s.Fail("heartbeat_consumer_ms", "must be longer than heartbeat_producer_ms (" +
                                        std::to_string(c.heartbeat_producer_ms) + ")");
  }
  s.Read("sdo_timeout_ms", c.sdo_timeout_ms, 5, 10000);
  s.Read("boot_timeout_ms", c.boot_timeout_ms, 100, 60000);
  s.Read("state_timeout_ms", c.state_timeout_ms, 50, 60000);
  s.Read("following_tolerance", c.following_tolerance, 1e-4, 1.0);
  s.Read("frame_log", c.frame_log);
  s.Read("start_simulator", c.start_simulator);
  s.Read("simulator_path", c.simulator_path);
  {
    ConfigSection p = s.Child("pdo");
    p.Read("command_rpdo", c.pdo.command_rpdo, 1, 4);
    p.Read("feedback_tpdo", c.pdo.feedback_tpdo, 1, 4);
    p.Read("velocity_torque_tpdo", c.pdo.velocity_torque_tpdo, 0, 4);
    p.Read("transmission_type", c.pdo.transmission_type, 1, 240);
    if (c.pdo.velocity_torque_tpdo == c.pdo.feedback_tpdo) {
      p.Fail("velocity_torque_tpdo", "must differ from feedback_tpdo");
    }
    p.Finish();
  }
  {
    ConfigSection j = s.Child("joints");
    hal::HalJointLimits& l = c.joints;
    j.Read("count", l.count, 1, hal::kMaxJoints);
    ReadHalIds(j, "node_ids", l.node_ids, l.count);
    j.ReadVector("counts_per_rad", l.counts_per_rad.data(), l.count, 1.0, 1e8);
    j.ReadVector("position_min", l.position_min.data(), l.count, -100.0, 100.0);
    j.ReadVector("position_max", l.position_max.data(), l.count, -100.0, 100.0);
    j.ReadVector("max_velocity", l.max_velocity.data(), l.count, 1e-3, 100.0);
    j.ReadVector("max_acceleration", l.max_acceleration.data(), l.count, 1e-3, 1000.0);
    for (int i = 0; i < l.count; ++i) {
      if (l.position_min[i] >= l.position_max[i]) {
        j.Fail("position_max", "joint " + std::to_string(i + 1) + ": must exceed position_min");
      }
      if (std::abs(l.position_min[i] * l.counts_per_rad[i]) > 2e9 ||
          std::abs(l.position_max[i] * l.counts_per_rad[i]) > 2e9) {
        j.Fail("counts_per_rad", "joint " + std::to_string(i + 1) +
                                     ": limits in counts do not fit a 32-bit position");
      }
    }
    j.Finish();
  }
  {
    ConfigSection g = s.Child("gripper");
    hal::HalGripperLimits& l = c.gripper;
    g.Read("node_id", l.node_id, 0, 127);
    g.Read("counts_per_m", l.counts_per_m, 1.0, 1e9);
    g.Read("max_opening", l.max_opening, 0.001, 0.5);
    g.Read("rated_force", l.rated_force, 1.0, 10000.0);
    g.Read("min_force", l.min_force, 0.0, 10000.0);
    g.Read("max_force", l.max_force, 0.1, 10000.0);
    g.Read("speed", l.speed, 1e-4, 2.0);
    g.Read("acceleration", l.acceleration, 1e-3, 100.0);
    if (l.min_force > l.max_force) g.Fail("max_force", "must be at least min_force");
    if (l.max_force > l.rated_force) g.Fail("max_force", "must not exceed rated_force");
    g.Finish();
  }
  {
    ConfigSection t = s.Child("selftest");
    hal::HalSelftest& l = c.selftest;
    t.Read("joint_step", l.joint_step, 0.0, 0.5);
    t.Read("move_time", l.move_time, 0.05, 30.0);
    t.Read("gripper_open", l.gripper_open, 0.0, 0.5);
    t.Read("gripper_close", l.gripper_close, 0.0, 0.5);
    t.Read("gripper_force", l.gripper_force, 0.0, 10000.0);
    t.Read("position_tolerance", l.position_tolerance, 1e-6, 0.5);
    t.Read("max_missed_sync_share", l.max_missed_sync_share, 0.0, 1.0);
    if (!(l.gripper_open > 0.0)) t.Fail("gripper_open", "must be a positive opening, got 0");
    if (!(l.gripper_open > l.gripper_close)) {
      t.Fail("gripper_open", "must be wider than gripper_close (" + Number(l.gripper_close) + ")");
    }
    if (l.gripper_open > c.gripper.max_opening || l.gripper_close > c.gripper.max_opening) {
      t.Fail("gripper_open", "openings must be within gripper.max_opening");
    }
    if (l.gripper_force < c.gripper.min_force || l.gripper_force > c.gripper.max_force) {
      t.Fail("gripper_force", "must be within [gripper.min_force, gripper.max_force]");
    }
    t.Finish();
  }
  // Every node id once, none equal to sqgrasp's own.
  std::vector<int> ids(c.joints.node_ids.begin(), c.joints.node_ids.begin() + c.joints.count);
  if (c.gripper.node_id != 0) ids.push_back(c.gripper.node_id);
  for (std::size_t a = 0; a < ids.size(); ++a) {
    if (ids[a] == c.master_node_id) {
      s.Fail("master_node_id", "equals the node id of a joint or the gripper");
    }
    for (std::size_t b = a + 1; b < ids.size(); ++b) {
      if (ids[a] == ids[b]) {
        s.Child("joints").Fail("node_ids", "node id " + std::to_string(ids[a]) + " is used twice");
      }
    }
  }
  s.Finish();
}

// The arm, its motion and the pick sequence.
void ReadArm(ConfigSection s, robot::ArmOptions& o, const hal::HalConfig& hal) {
  constexpr int n = robot::kArmJoints;
  s.ReadVector("d", o.d.data(), n, -10.0, 10.0);
  s.ReadVector("a", o.a.data(), n, -10.0, 10.0);
  s.ReadVector("alpha", o.alpha.data(), n, -7.0, 7.0);
  s.ReadVector("theta_offset", o.theta_offset.data(), n, -7.0, 7.0);
  s.ReadVector("position_min", o.position_min.data(), n, -100.0, 100.0);
  s.ReadVector("position_max", o.position_max.data(), n, -100.0, 100.0);
  s.ReadVector("max_velocity", o.max_velocity.data(), n, 1e-3, 100.0);
  s.ReadVector("max_acceleration", o.max_acceleration.data(), n, 1e-3, 1000.0);
  s.ReadVector("tool", o.tool_xyz_rpy.data(), 6, -10.0, 10.0);
  s.ReadVector("base", o.base_xyz_rpy.data(), 6, -100.0, 100.0);
  s.Read("base_on_plane", o.base_on_plane);
  s.Read("base_offset", o.base_offset, 0.0, 2.0);
  s.ReadVector("safety_box_min", o.safety_box_min.data(), 3, -10.0, 10.0);
  s.ReadVector("safety_box_max", o.safety_box_max.data(), 3, -10.0, 10.0);
  s.ReadVector("link_radius", o.link_radius.data(), n, 0.0, 1.0);
  std::string solver = o.solver == robot::ArmOptions::Solver::kUr ? "ur" : "dls";
  s.ReadChoice("solver", solver, {"ur", "dls"});
  o.solver = solver == "ur" ? robot::ArmOptions::Solver::kUr : robot::ArmOptions::Solver::kDls;
  if (const Status st = o.Validate(); !st.ok()) {
    const bool shape = o.solver == robot::ArmOptions::Solver::kUr && !o.HasUrGeometry();
    s.Fail(shape ? "solver" : "d", st.reason());
  }
  // The planner must never plan what the HAL would refuse.
  // (A HAL with another joint count has no arm; `sqgrasp pick` refuses it.)
  for (int j = 0; j < n && hal.joints.count == n; ++j) {
    if (o.position_min[j] < hal.joints.position_min[j] ||
        o.position_max[j] > hal.joints.position_max[j]) {
      s.Fail("position_min", "joint " + std::to_string(j + 1) +
                                 ": limits must lie within hal.joints' position limits");
    }
    if (o.max_velocity[j] > hal.joints.max_velocity[j] ||
        o.max_acceleration[j] > hal.joints.max_acceleration[j]) {
      s.Fail("max_velocity", "joint " + std::to_string(j + 1) +
                                 ": must not exceed hal.joints' velocity and acceleration limits");
    }
  }
  s.Finish();
}

void ReadMotion(ConfigSection s, robot::MotionOptions& o) {
  s.Read("joint_speed_scale", o.joint_speed_scale, 0.01, 1.0);
  s.Read("linear_speed", o.linear_speed, 1e-3, 2.0);
  s.Read("linear_acceleration", o.linear_acceleration, 1e-3, 20.0);
  s.Read("angular_speed", o.angular_speed, 1e-3, 10.0);
  s.Read("max_joint_step", o.max_joint_step, 1e-4, 0.5);
  s.Read("collision_margin", o.collision_margin, 0.0, 0.5);
  s.Read("check_step", o.check_step, 1e-3, 0.5);
  s.Read("max_points", o.max_points, 16, 1000000);
  if (const Status st = o.Validate(); !st.ok()) s.Fail("joint_speed_scale", st.reason());
  s.Finish();
}

void ReadPick(ConfigSection s, robot::PickOptions& o, const robot::ArmOptions& arm,
              const hal::HalConfig& hal) {
  s.Read("max_attempts", o.max_attempts, 1, 100);
  s.Read("grip_force", o.grip_force, 0.1, 10000.0);
  s.Read("lift_height", o.lift_height, 0.0, 1.0);
  s.Read("missed_opening", o.missed_opening, 0.0, 0.5);
  s.Read("width_tolerance", o.width_tolerance, 0.0, 0.5);
  s.Read("settle_tolerance", o.settle_tolerance, 1e-5, 0.5);
  s.Read("motion_timeout_margin", o.motion_timeout_margin, 0.01, 60.0);
  s.Read("gripper_timeout", o.gripper_timeout, 0.01, 60.0);
  s.Read("hal_timeout", o.hal_timeout, 0.1, 600.0);
  s.ReadVector("home_joints", o.home_joints.data(), robot::kArmJoints, -100.0, 100.0);
  s.ReadVector("place_joints", o.place_joints.data(), robot::kArmJoints, -100.0, 100.0);
  if (o.grip_force < hal.gripper.min_force || o.grip_force > hal.gripper.max_force) {
    s.Fail("grip_force", "must be within [hal.gripper.min_force, hal.gripper.max_force]");
  }
  for (int j = 0; j < robot::kArmJoints; ++j) {
    for (const auto* q : {&o.home_joints, &o.place_joints}) {
      if ((*q)[j] < arm.position_min[j] || (*q)[j] > arm.position_max[j]) {
        s.Fail(q == &o.home_joints ? "home_joints" : "place_joints",
               "joint " + std::to_string(j + 1) + " outside arm.position_min/max");
      }
    }
  }
  // The gripper at home and at the place pose must be inside the arm's safety box (the
  // workspace every planned path keeps to).
  const robot::ArmModel model = robot::ArmModel::FromOptions(arm);
  for (const auto* q : {&o.home_joints, &o.place_joints}) {
    robot::JointVector joints;
    for (int j = 0; j < robot::kArmJoints; ++j) joints[j] = (*q)[j];
    const Eigen::Vector3d p_B = robot::GripperPose(model, joints).translation();
    if (!model.InSafetyBox(p_B)) {
      s.Fail(q == &o.home_joints ? "home_joints" : "place_joints",
             "the gripper there is at (" + Number(p_B.x()) + ", " + Number(p_B.y()) + ", " +
                 Number(p_B.z()) + ") m in the base frame, outside arm.safety_box_min/max");
    }
  }
  if (const Status st = o.Validate(); !st.ok()) s.Fail("max_attempts", st.reason());
  s.Finish();
}

void ReadScene(ConfigSection s, SceneOptions& o, CameraPose& camera) {
  s.Read("objects", o.objects, 0, 1000);
  std::string kinds = "all";
  s.Read("kinds", kinds);
  if (kinds != "all") {
    o.kinds = 0;
    std::stringstream list(kinds);
    std::string item;
    while (std::getline(list, item, ',')) {
      ObjectKind kind{};
      if (!ParseObjectKind(item, &kind)) {
        s.Fail("kinds", "unknown kind '" + item +
                            "' (sphere, box, cylinder, superellipsoid, cone, mug, banana, "
                            "screwdriver, or all)");
      }
      o.kinds |= KindBit(kind);
    }
  }
  ConfigSection t = s.Child("table");
  t.Read("length", o.table.length, 0.1, 10.0);
  t.Read("width", o.table.width, 0.1, 10.0);
  t.Read("height", o.table.height, 0.05, 3.0);
  t.Read("thickness", o.table.thickness, 0.005, 0.5);
  t.Finish();
  s.Read("clutter_length", o.clutter_length, 0.05, 10.0);
  s.Read("clutter_width", o.clutter_width, 0.05, 10.0);
  s.Read("max_attempts", o.max_attempts, 1, 100000);
  ConfigSection c = s.Child("camera");
  c.Read("distance", camera.distance, 0.3, 5.0);
  c.Read("elevation_deg", camera.elevation_deg, 5.0, 90.0);
  c.Read("yaw_deg", camera.yaw_deg, -360.0, 360.0);
  c.Finish();
  if (const Status st = o.Validate(); !st.ok()) s.Fail("clutter_length", st.reason());
  s.Finish();
}

void ReadSensor(ConfigSection s, SensorOptions& o) {
  s.Read("disparity", o.disparity);
  s.Read("disparity_noise", o.disparity_noise);
  s.Read("depth_sigma_coefficient", o.depth_sigma_coefficient, 0.0, 0.05);
  s.Read("quantize", o.quantize);
  s.Read("lateral_noise", o.lateral_noise);
  s.Read("lateral_sigma_px", o.lateral_sigma_px, 0.0, 10.0);
  s.Read("grazing_dropout", o.grazing_dropout);
  s.Read("grazing_start_deg", o.grazing_start_deg, 1.0, 90.0);
  s.Read("grazing_full_deg", o.grazing_full_deg, 1.0, 90.0);
  s.Read("projector_shadow", o.projector_shadow);
  s.Read("projector_baseline", o.projector_baseline, -1.0, 1.0);
  s.Read("camera_occlusion", o.camera_occlusion);
  s.Read("occlusion_baseline", o.occlusion_baseline, -1.0, 1.0);
  s.Read("correlated_noise", o.correlated_noise);
  s.Read("correlated_sigma_floor", o.correlated_sigma_floor, 0.0, 0.05);
  s.Read("correlated_sigma_coefficient", o.correlated_sigma_coefficient, 0.0, 0.05);
  s.Read("correlated_cell_px", o.correlated_cell_px, 1.0, 1000.0);
  s.Read("min_range", o.min_range, 0.0, 10.0);
  s.Read("max_range", o.max_range, 0.0, 20.0);
  if ((o.disparity_noise || o.quantize) && !o.disparity)
    s.Fail("disparity", "disparity noise and quantisation act on the raw disparity: keep it on");
  if (o.grazing_start_deg > o.grazing_full_deg)
    s.Fail("grazing_start_deg", "must not exceed grazing_full_deg");
  if (o.max_range > 0.0 && o.max_range <= o.min_range)
    s.Fail("max_range", "must exceed min_range (or be 0, no limit)");
  if (const Status st = o.Validate(); !st.ok()) s.Fail("disparity", st.reason());
  s.Finish();
}

// The capture section: the source and each source's keys (capture/capture_options.hpp).
void ReadCapture(ConfigSection s, capture::CaptureOptions& o) {
  std::string source = capture::ToString(o.source);
  s.ReadChoice("source", source, {"kinect", "pcd", "synthetic"});
  o.source = source == "kinect" ? capture::SourceKind::kKinect
             : source == "pcd"  ? capture::SourceKind::kPcd
                                : capture::SourceKind::kSynthetic;
  {
    ConfigSection k = s.Child("kinect");
    capture::KinectOptions& c = o.kinect;
    k.Read("device_index", c.device_index, 0, 63);
    k.Read("serial", c.serial);
    k.Read("rgb", c.rgb);
    k.Read("set_tilt", c.set_tilt);
    k.Read("tilt_deg", c.tilt_deg, -30.0, 30.0);
    k.Read("led", c.led, -1, 6);
    k.Read("poll_timeout_ms", c.poll_timeout_ms, 1, 1000);
    k.Read("reconnect_min_ms", c.reconnect_min_ms, 1, 60000);
    k.Read("reconnect_max_ms", c.reconnect_max_ms, 1, 600000);
    if (const Status st = c.Validate(); !st.ok()) k.Fail("reconnect_min_ms", st.reason());
    k.Finish();
  }
  {
    ConfigSection p = s.Child("pcd");
    capture::PcdSourceOptions& c = o.pcd;
    std::string files;
    p.Read("files", files);
    std::stringstream list(files);
    std::string item;
    while (std::getline(list, item, ',')) {
      const std::size_t b = item.find_first_not_of(" \t");
      if (b == std::string::npos) continue;
      c.files.push_back(item.substr(b, item.find_last_not_of(" \t") - b + 1));
    }
    p.Read("folder", c.folder);
    p.Read("glob", c.glob);
    p.Read("rate_hz", c.rate_hz, 0.0, 1000.0);
    p.Read("repeat", c.repeat);
    p.Read("memory_budget_mb", c.memory_budget_mb, 0, 1 << 20);
    // A pcd source with no files is valid until it is the source in use.
    if (o.source == capture::SourceKind::kPcd) {
      if (const Status st = c.Validate(); !st.ok()) p.Fail("files", st.reason());
    }
    p.Finish();
  }
  {
    ConfigSection y = s.Child("synthetic");
    capture::SyntheticSourceOptions& c = o.synthetic;
    int seed = static_cast<int>(c.seed);
    y.Read("seed", seed, 0, 2147483647);
    c.seed = static_cast<std::uint64_t>(seed);
    y.Read("frames", c.frames, 1, 1000);
    y.Read("objects", c.objects, 0, 30);
    std::string kinds = "all";
    y.Read("kinds", kinds);
    if (kinds != "all") {
      c.kinds = 0;
      std::stringstream list(kinds);
      std::string item;
      while (std::getline(list, item, ',')) {
        ObjectKind kind{};
        if (!ParseObjectKind(item, &kind)) y.Fail("kinds", "unknown kind '" + item + "'");
        c.kinds |= KindBit(kind);
      }
    }
    double distance[2] = {c.distance_min, c.distance_max};
    y.ReadVector("distance", distance, 2, 0.3, 5.0);
    c.distance_min = distance[0];
    c.distance_max = distance[1];
    double elevation[2] = {c.elevation_min_deg, c.elevation_max_deg};
    y.ReadVector("elevation_deg", elevation, 2, 5.0, 90.0);
    c.elevation_min_deg = elevation[0];
    c.elevation_max_deg = elevation[1];
    if (c.distance_min > c.distance_max) y.Fail("distance", "[min, max]: min exceeds max");
    if (c.elevation_min_deg > c.elevation_max_deg)
      y.Fail("elevation_deg", "[min, max]: min exceeds max");
    y.Read("noise", c.noise);
    y.Read("rate_hz", c.rate_hz, 0.0, 1000.0);
    y.Read("repeat", c.repeat);
    if (const Status st = c.Validate(); !st.ok()) y.Fail("distance", st.reason());
    y.Finish();
  }
  s.Finish();
}

void ReadLoop(ConfigSection s, runtime::LoopOptions& o) {
  s.Read("deadline_ms", o.deadline_ms, 0.0, 10000.0);
  std::string while_moving = o.while_moving == runtime::WhileMoving::kPause ? "pause" : "perceive";
  s.ReadChoice("while_moving", while_moving, {"pause", "perceive"});
  o.while_moving =
      while_moving == "pause" ? runtime::WhileMoving::kPause : runtime::WhileMoving::kPerceive;
  std::string arm = o.arm == runtime::ArmKind::kNone   ? "none"
                    : o.arm == runtime::ArmKind::kMock ? "mock"
                                                       : "sim";
  s.ReadChoice("arm", arm, {"none", "mock", "sim"});
  o.arm = arm == "none"   ? runtime::ArmKind::kNone
          : arm == "mock" ? runtime::ArmKind::kMock
                          : runtime::ArmKind::kSim;
  s.Read("warmup_frames", o.warmup_frames, 0, 1000);
  s.Read("capture_timeout_ms", o.capture_timeout_ms, 1, 60000);
  s.Read("no_frame_timeout_ms", o.no_frame_timeout_ms, 1, 3600000);
  s.Read("trace_records", o.trace_records, 64, 1 << 24);
  s.Read("status_period_s", o.status_period_s, 0.1, 3600.0);
  s.Read("mlockall", o.mlockall);
  s.Read("sched_fifo_priority", o.sched_fifo_priority, 0, 99);
  s.Read("cpu", o.cpu, -1, 1023);
  s.Read("prefault_stack_kb", o.prefault_stack_kb, 0, 65536);
  s.Read("realtime_required", o.realtime_required);
  s.Read("snapshot_every", o.snapshot_every, 0, 1000000000);
  s.Read("snapshot_dir", o.snapshot_dir);
  s.Read("snapshot_max_files", o.snapshot_max_files, 1, 100000);
  if (const Status st = o.Validate(); !st.ok()) s.Fail("no_frame_timeout_ms", st.reason());
  s.Finish();
}

void ReadLog(ConfigSection s, runtime::LogOptions& o) {
  const char* names[] = {"error", "warning", "notice", "info", "debug"};
  std::string level = names[static_cast<int>(o.level) - 3];
  s.ReadChoice("level", level, {"error", "warning", "notice", "info", "debug"});
  for (int i = 0; i < 5; ++i) {
    if (level == names[i]) o.level = static_cast<runtime::LogLevel>(i + 3);
  }
  s.Finish();
}

// Keys of different sections that contradict each other.
void CheckAcrossSections(ConfigSection& root, const Config& c) {
  const double planner_opening = c.pipeline.gripper.max_opening;
  if (c.hal.gripper.node_id != 0 && planner_opening > c.hal.gripper.max_opening) {
    root.Child("gripper").Fail("max_opening", Number(planner_opening) +
                                                  " m is wider than the hardware opens "
                                                  "(hal.gripper.max_opening " +
                                                  Number(c.hal.gripper.max_opening) + " m)");
  }
  if (c.pick.missed_opening >= planner_opening) {
    root.Child("pick").Fail(
        "missed_opening", "must be below gripper.max_opening (" + Number(planner_opening) + " m)");
  }
  // Offsets longer than the safety box is wide would take every grasp's pregrasp or lift
  // out of the workspace.
  double box = 1e9;
  for (int i = 0; i < 3; ++i) {
    box = std::min(box, c.arm.safety_box_max[i] - c.arm.safety_box_min[i]);
  }
  if (c.pipeline.gripper.pregrasp_distance >= box) {
    root.Child("gripper").Fail("pregrasp_distance",
                               Number(c.pipeline.gripper.pregrasp_distance) +
                                   " m is not shorter than the arm's safety box is wide (" +
                                   Number(box) + " m)");
  }
  const double box_height = c.arm.safety_box_max[2] - c.arm.safety_box_min[2];
  if (c.pick.lift_height >= box_height) {
    root.Child("pick").Fail("lift_height", Number(c.pick.lift_height) +
                                               " m is not shorter than the arm's safety box is "
                                               "high (" +
                                               Number(box_height) + " m)");
  }
  // A frame deadline longer than the camera's frame period: the loop could not take every
  // frame and the camera drops the rest (recorded and synthetic sources wait for the loop
  // instead, so any deadline suits them).
  if (c.capture.source == capture::SourceKind::kKinect && c.loop.deadline_ms > 1000.0 / 30.0) {
    root.Child("loop").Fail("deadline_ms",
                            Number(c.loop.deadline_ms) +
                                " ms is longer than the Kinect's frame period (33.3333 ms at 30 "
                                "Hz): the loop could not take every frame");
  }
}

Config ReadRoot(const YAML::Node& root, const std::string& name) {
  Config config;
  ConfigSection s(root, name, "");
  ReadCamera(s.Child("camera"), config.pipeline.camera);
  ReadCapacities(s.Child("capacities"), config.pipeline.capacities);
  ReadPlane(s.Child("plane"), config.pipeline.plane);
  ReadNormals(s.Child("normals"), config.pipeline.normals);
  ReadSegment(s.Child("segment"), config.pipeline.segment);
  ReadRegions(s.Child("regions"), config.pipeline.regions);
  ReadWorkspace(s.Child("workspace"), config.pipeline.workspace);
  ReadOutliers(s.Child("outliers"), config.pipeline.outliers);
  ReadPose(s.Child("pose"), config.pipeline.pose);
  ReadMirror(s.Child("mirror"), config.pipeline.mirror);
  ReadFit(s.Child("fit"), config.pipeline.fit);
  ReadGripper(s.Child("gripper"), config.pipeline.gripper);
  ReadGrasp(s.Child("grasp"), config.pipeline.grasp);
  ReadHal(s.Child("hal"), config.hal);
  ReadArm(s.Child("arm"), config.arm, config.hal);
  ReadMotion(s.Child("motion"), config.motion);
  ReadPick(s.Child("pick"), config.pick, config.arm, config.hal);
  ReadScene(s.Child("scene"), config.scene, config.scene_camera);
  ReadSensor(s.Child("sensor"), config.sensor);
  ReadCapture(s.Child("capture"), config.capture);
  ReadLoop(s.Child("loop"), config.loop);
  ReadLog(s.Child("log"), config.log);
  s.Finish();

  CheckAcrossSections(s, config);
  // The reach's ball is around the arm's base, which arm.base gives in the world frame of
  // camera.extrinsics.
  WorkspaceOptions& workspace = config.pipeline.workspace;
  if (workspace.reach.radius > 0.0) {
    ConfigSection reach = s.Child("workspace").Child("reach");
    if (!config.pipeline.camera.has_extrinsics) {
      reach.Fail("radius", "needs camera.extrinsics (arm.base is given in their world frame)");
    }
    if (config.arm.base_on_plane) {
      reach.Fail("radius", "needs arm.base; arm.base_on_plane places the base per frame");
    }
    workspace.reach.centre_F = Eigen::Vector3d(
        config.arm.base_xyz_rpy[0], config.arm.base_xyz_rpy[1], config.arm.base_xyz_rpy[2]);
  }

  const Intrinsics& k = config.pipeline.camera.intrinsics;
  const Capacities& cap = config.pipeline.capacities;
  if (static_cast<long>(k.width) * k.height >
      static_cast<long>(cap.frame_width) * cap.frame_height) {
    s.Child("capacities")
        .Fail("frame_width", "frame " + std::to_string(cap.frame_width) + "x" +
                                 std::to_string(cap.frame_height) +
                                 " is smaller than the camera's " + std::to_string(k.width) + "x" +
                                 std::to_string(k.height));
  }
  const std::uint64_t need = EstimateMemoryBytes(config.pipeline);
  const std::uint64_t budget = static_cast<std::uint64_t>(cap.memory_budget_mb) << 20;
  if (need > budget) {
    s.Child("capacities")
        .Fail("memory_budget_mb",
              "these capacities need about " + std::to_string((need + (1 << 20) - 1) >> 20) +
                  " MiB (frame " + std::to_string(cap.frame_width) + "x" +
                  std::to_string(cap.frame_height) + ", " + std::to_string(cap.max_objects) +
                  " objects of " + std::to_string(cap.max_points_per_object) +
                  " points), more than the budget of " + std::to_string(cap.memory_budget_mb) +
                  " MiB");
  }
  const std::uint64_t work = FitWorkPerFrame(config.pipeline);
  if (work > kMaxFitWorkPerFrame) {
    s.Child("fit").Fail(
        "point_budget",
        "the fit's work per frame, min(point_budget, capacities.max_points_per_object) x "
        "iterations per object (starts, continuation, switching, refinement) x "
        "capacities.max_objects = " +
            std::to_string(work) + " point-iterations, exceeds the limit of " +
            std::to_string(kMaxFitWorkPerFrame) +
            " (lower point_budget, the iterations or "
            "max_objects)");
  }
  return config;
}

// What yaml-cpp lets through but a configuration must not be: a quoted scalar that is never
// closed (yaml-cpp ends it silently at the end of the file). A lexical scan: a quote opens
// a quoted scalar only where a scalar may start (a line's first token, after "key: ",
// "- ", "? ", "[", "{" or ","); comments and block scalars (| and >) are skipped.
void CheckQuotes(const std::string& text, const std::string& name) {
  const std::size_t n = text.size();
  int line = 1;
  bool at_start = true;
  int indent = 0;
  bool in_indent = true;
  auto spaced = [&](std::size_t i) {
    return i >= n || text[i] == ' ' || text[i] == '\t' || text[i] == '\n' || text[i] == '\r';
  };
  for (std::size_t i = 0; i < n; ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      at_start = true;
      indent = 0;
      in_indent = true;
      continue;
    }
    if (c == ' ' || c == '\t' || c == '\r') {
      if (in_indent && c == ' ') ++indent;
      continue;
    }
    in_indent = false;
    if (c == '#' && (i == 0 || spaced(i - 1))) {
      while (i + 1 < n && text[i + 1] != '\n') ++i;
      continue;
    }
    if (at_start && (c == '"' || c == '\'')) {
      const int start_line = line;
      std::size_t j = i + 1;
      for (; j < n; ++j) {
        if (text[j] == '\n') ++line;
        if (c == '"' && text[j] == '\\') {
          if (j + 1 < n && text[j + 1] == '\n') ++line;
          ++j;
        } else if (text[j] == c) {
          if (c == '\'' && j + 1 < n && text[j + 1] == '\'') {
            ++j;
          } else {
            break;
          }
        }
      }
      if (j >= n) {
        throw ConfigError(name + ":" + std::to_string(start_line) + ": unclosed " +
                          (c == '"' ? "double" : "single") + " quote (the string never ends)");
      }
      i = j;
      at_start = false;
      continue;
    }
    if (at_start && (c == '|' || c == '>')) {
      // A block scalar: its lines are the blank ones and those indented deeper than the
      // line it starts on.
      std::size_t eol = text.find('\n', i);
      while (eol != std::string::npos) {
        std::size_t k = eol + 1;
        int deeper = 0;
        while (k < n && text[k] == ' ') ++k, ++deeper;
        const bool blank = k >= n || text[k] == '\n' || text[k] == '\r';
        if (!blank && deeper <= indent) break;
        if (k >= n) return;
        ++line;
        eol = text.find('\n', k);
      }
      if (eol == std::string::npos) return;  // the block runs to the end of the file
      i = eol - 1;                           // the next turn counts the newline
      at_start = false;
      continue;
    }
    if (c == '[' || c == '{' || c == ',') {
      at_start = true;
      continue;
    }
    if ((c == ':' || c == '-' || c == '?') && spaced(i + 1)) {
      at_start = true;
      continue;
    }
    at_start = false;
  }
}

const char* KindOfNode(const YAML::Node& n) {
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "nothing";
}

// Every mapping's keys are scalars, each given once: yaml-cpp keeps both copies of a
// duplicate and finds the first, so a key repeated further down would be silently ignored.
// Aliases make a tree of shared nodes that can expand exponentially ("billion laughs"):
// the walk gives up after kMaxConfigNodes.
constexpr long kMaxConfigNodes = 100000;

void CheckKeys(const YAML::Node& node, const std::string& name, const std::string& path, int depth,
               long& visited) {
  auto line_of = [](const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; };
  if (++visited > kMaxConfigNodes) {
    throw ConfigError(name + ": more than " + std::to_string(kMaxConfigNodes) +
                      " YAML nodes (aliases included): not a configuration");
  }
  if (depth > 64) {
    throw ConfigError(name + ":" + std::to_string(line_of(node)) + ": " +
                      (path.empty() ? "(top)" : path) + ": nested more than 64 levels deep");
  }
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      CheckKeys(node[i], name, path + "[" + std::to_string(i) + "]", depth + 1, visited);
    }
    return;
  }
  if (!node.IsMap()) return;
  std::map<std::string, int> seen;  // key -> its line
  for (const auto& kv : node) {
    const int line = line_of(kv.first);
    if (!kv.first.IsScalar()) {
      throw ConfigError(name + ":" + std::to_string(line) + ": " + (path.empty() ? "(top)" : path) +
                        ": " + KindOfNode(kv.first) + " cannot be a key");
    }
    const std::string key = kv.first.Scalar();
    const std::string key_path = path.empty() ? key : path + "." + key;
    const auto [first, inserted] = seen.emplace(key, line);
    if (!inserted) {
      throw ConfigError(name + ":" + std::to_string(line) + ": " + key_path +
                        ": given twice (first on line " + std::to_string(first->second) + ")");
    }
    CheckKeys(kv.second, name, key_path, depth + 1, visited);
  }
}

}  // namespace

std::uint64_t FitWorkPerFrame(const PipelineOptions& o) {
  const FitOptions& f = o.fit;
  const std::uint64_t points = static_cast<std::uint64_t>(
      std::max(1, std::min(f.point_budget, o.capacities.max_points_per_object)));
  const std::uint64_t starts = static_cast<std::uint64_t>(f.exponent_starts) * f.axis_permutations;
  const std::uint64_t iterations =
      starts * static_cast<std::uint64_t>(std::min(f.start_iterations, f.max_iterations)) +
      static_cast<std::uint64_t>(f.max_iterations) +
      3 * static_cast<std::uint64_t>(f.switch_iterations) +
      2 * static_cast<std::uint64_t>(f.refine_iterations);
  return points * iterations * static_cast<std::uint64_t>(o.capacities.max_objects);
}

std::uint64_t EstimateMemoryBytes(const PipelineOptions& o) {
  const Capacities& c = o.capacities;
  const std::uint64_t pixels = static_cast<std::uint64_t>(c.frame_width) * c.frame_height;
  const std::uint64_t objects = static_cast<std::uint64_t>(c.max_objects);
  const std::uint64_t object_points = static_cast<std::uint64_t>(c.max_points_per_object);
  // Per pixel: the candidate mask, normals and their summed-area tables, segmentation's
  // labels, queues and per-region arrays (as many regions as pixels at worst), and the
  // region pass's label image, pixel lists, heights and flags.
  const std::uint64_t per_pixel = 214;
  // Per object point: the result's completed cloud; per point of one object: the outlier,
  // pose and fit workspaces.
  const std::uint64_t per_object_point = 16;
  const std::uint64_t per_point = 96;
  // Per object: the grasp planner's surface samples and obstacle cloud.
  const std::uint64_t per_object = static_cast<std::uint64_t>(o.grasp.max_samples_per_object) * 96 +
                                   static_cast<std::uint64_t>(o.grasp.max_cloud_points) * 48 + 4096;
  const std::uint64_t fixed = (std::uint64_t{8} << 20) +
                              static_cast<std::uint64_t>(o.outliers.max_voxels) * 48 +
                              static_cast<std::uint64_t>(c.max_grasp_candidates) * 512;
  return fixed + pixels * per_pixel + objects * object_points * per_object_point +
         object_points * per_point + objects * per_object;
}

Config LoadConfigText(const std::string& text, const std::string& name) {
  if (text.size() > kMaxConfigBytes) {
    throw ConfigError(name + ": " + std::to_string(text.size()) +
                      " bytes, more than the limit of " + std::to_string(kMaxConfigBytes) +
                      " for a configuration");
  }
  if (text.find('\0') != std::string::npos) {
    throw ConfigError(name + ": contains a NUL byte (not a YAML text file)");
  }
  CheckQuotes(text, name);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) +
                      ": YAML syntax error: " + e.msg);
  }
  long visited = 0;
  CheckKeys(root, name, "", 0, visited);
  return ReadRoot(root, name);
}

Config LoadConfigFile(const std::string& path) {
  std::string text;
  try {
    text = internal::ReadFileBytes(path, kMaxConfigBytes, "configuration file");
  } catch (const FormatError& e) {
    throw ConfigError(e.what());
  }
  return LoadConfigText(text, ShownPath(path));
}

}  // namespace sqgrasp::io
