// Grasp synthesis on superquadrics: the paper's Algorithm 1 ("Grasp synthesis") with its
// Table I contacts (contacts.hpp), plus what a robot in clutter needs beyond the paper:
// collision checks of the gripper boxes (gripper.hpp) against the support plane and the
// neighbouring superquadrics, at the grasp and along the straight approach from the
// pre-grasp, and a ranking of the survivors. Config section `grasp`.
//
// Conventions (docs/output.md, section "Grasps"), all in the output frame F (world when
// extrinsics are configured, else camera): `up` is world z or the support-plane normal;
// `approach_F` is the unit direction the gripper moves in (a top grasp has approach = -up);
// `position_F` is the midpoint of the two contacts (the TCP); `closing_F` is the unit vector
// from finger 0 to finger 1; `width` is the contact distance; `opening` = width +
// clearance, at most the maximum opening; `pregrasp` = position - pregrasp_distance *
// approach; the fingertips lie `tip_offset` beyond position along the approach.
//
// Candidates, in the paper's order: approach axes of S sorted by semi-axis (the min(a_i)
// direction first), for each axis both signs (the one nearer to -up first), for each
// Table I contact pair of the plane perpendicular to it, the untilted approach and then
// approaches tilted about the closing line by +-step, +-2 step, ... up to max_tilt (the
// paper's "varying angles at the same direction"; the contacts stay on the closing line
// through the centre, so tilting changes only the approach).
//
// Filters, each recording its reason: approach more than alpha from -up; contact width
// above the maximum opening; finger reach (kSurface, the default: the contact line is moved
// towards the gripper until the contacts lie within the finger depth of the first surface
// met along the approach, the support plane of the superquadric in that direction or, with
// measured points (SetObjectPoints), of the points under the palm when farther; kPaper:
// the extent along the approach must not exceed the finger depth, contacts at the centre);
// contact normals more than max_contact_normal from the closing line (on the superquadric
// only moved contact lines can fail it: the centred Table I pairs are antipodal); no
// fingertip position keeps the gripper above the table; open fingers or palm hitting the
// target on the way in; with measured points (SetObjectPoints): too few of them between
// the pads (kEmpty), or the seen surface under a pad slanted beyond max_contact_normal;
// gripper boxes hitting a neighbour (its superquadric's surface samples and its points) at
// the grasp, or on the approach.
//
// Score in [0, 1], a weighted mean of five terms (weights in config):
//   centre     1 - min(1, |position - object centre| / max(a))
//   curvature  1 / (1 + k rho): k the cross-section's curvature at the contacts averaged over
//              the pad (ContactPair::patch_curvature; the paper's pointwise k(eta) is
//              unbounded at any vertex of an e > 1 section, however mild), rho the mean
//              in-plane semi-axis: flat face 1, circle about 0.5, sharp vertex -> 0
//   clearance  min(1, c / clearance_reference), c the smallest distance from the gripper
//              boxes at the grasp to a neighbour's surface samples
//   vertical   max(0, cos(angle(approach, -up))): top grasps 1, side grasps 0
//   view       0.5 (1 - |closing . s|) + 0.5 max(0, approach . s), s the unit line of sight
//              from the camera to the grasp (SetViewpoint; 1 without one). A single view
//              measures an object's extent across the line of sight (its silhouette) but
//              only infers it along the line (mirroring about a centre biased towards the
//              camera), so closing across the line of sight trusts a measured width; and
//              approach . s > 0 means the palm faces a surface the camera saw, not a
//              mirrored guess (beyond the paper)
// Grasps are returned best first; ties keep the candidate order.
//
// Per frame: SetScene() sets the objects, whose surfaces are sampled once each (for the
// collision checks) when a gripper box first comes near them; Plan(target) synthesises one
// object's grasps. Neither allocates: storage is sized by the constructor from the
// capacities. The samples are a cache filled by const calls too (sample_count, sample):
// one planner serves one thread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/capacities.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/fit/superquadric.hpp"
#include "sqgrasp/grasp/contacts.hpp"
#include "sqgrasp/grasp/gripper.hpp"

namespace sqgrasp {

inline constexpr int kMaxGraspsPerObject = 8;

enum class RejectReason : int {
  kApproachAngle = 0,    // approach more than alpha from -up (or from below)
  kTooWide,              // contact width above the maximum opening
  kFingerReach,          // the fingers cannot reach the contacts
  kContactNormal,        // contact normal outside the allowed angle to the closing line
  kTable,                // no fingertip position keeps the gripper above the table
  kTarget,               // open fingers or palm hit the target on the way in
  kEmpty,                // too few of the target's points between the fingers
  kNeighbourAtGrasp,     // gripper boxes intersect a neighbour at the grasp
  kNeighbourOnApproach,  // ... between the pre-grasp and the grasp
  kCapacity,             // candidate storage full (max_grasp_candidates)
};
// How many reasons there are (kCapacity is the last).
inline constexpr int kRejectReasonCount = static_cast<int>(RejectReason::kCapacity) + 1;
// Stable snake_case names, used as JSON keys ("approach_angle", "too_wide", ...).
const char* ToString(RejectReason reason);

struct GraspOptions {
  ContactOptions contacts;
  enum class ReachRule { kSurface, kPaper };
  ReachRule reach_rule{ReachRule::kSurface};
  double tilt_step_rad{0.2617993877991494};  // 15 degrees
  double max_tilt_rad{0.5235987755982988};   // 30 degrees
  double fingertip_margin{0.005};    // least distance from the contacts to the fingertips, m
  double palm_clearance{0.010};      // palm stays this far from the first surface, m
  double table_clearance{0.003};     // gripper stays this far above the support plane, m
  double collision_margin{0.004};    // boxes grown by this against neighbours, m
  double target_margin{0.001};       // ... and against the target itself, m
  double sample_spacing{0.004};      // surface sample spacing for collision checks, m
  int max_samples_per_object{3000};  // spacing grows for large objects to stay within this
  double max_contact_normal_rad{0.3490658503988659};  // 20 degrees (mu 0.5 allows 26.6)
  double clearance_reference{0.03};  // clearance at which its score term saturates, m
  double weight_centre{1.0};
  double weight_curvature{1.0};
  double weight_clearance{1.0};
  double weight_vertical{1.0};
  double weight_view{1.0};
  int max_grasps{5};  // grasps kept per object, <= kMaxGraspsPerObject
  // Object points (SetObjectPoints) kept per object for the checks, evenly strided.
  int max_cloud_points{800};
  // With object points given: at least this many of the target's points must lie between
  // the finger pads at the grasp (0: no check).
  int min_points_between{10};
  // With object points given: the surface the pad meets, fitted to the seen points near each
  // contact (the outermost ones along the closing line within the pad), must face the
  // closing line within max_contact_normal; needs at least this many points (0: no check).
  // It catches what a superquadric cannot describe, such as a cone's slanted side.
  int min_normal_points{8};
  // The frame's best grasp (Pipeline) prefers objects whose superquadric explains their
  // points: fit rms residual at most this (m). Objects beyond it (shapes a superquadric
  // does not describe: bent, hollow, conical) are chosen only when no other has a grasp.
  double max_fit_rms{0.008};

  Status Validate() const;
};

// Points and directions are in the planner's frame F (the frame of SetScene: world when
// extrinsics are configured, else camera), as their _F suffix says.
struct Grasp {
  Eigen::Vector3d position_F{Eigen::Vector3d::Zero()};
  Eigen::Vector3d approach_F{Eigen::Vector3d::UnitZ()};  // unit, palm towards the fingers
  Eigen::Vector3d closing_F{Eigen::Vector3d::UnitX()};   // unit, from finger 0 to finger 1
  Eigen::Vector3d pregrasp_F{Eigen::Vector3d::Zero()};
  Eigen::Vector3d contacts_F[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d normals_F[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};  // outward
  double width{0.0};
  double opening{0.0};
  double tip_offset{0.0};  // fingertips beyond position along the approach, m
  double score{0.0};
  double centre_term{0.0};
  double curvature_term{0.0};
  double clearance_term{0.0};
  double vertical_term{0.0};
  double view_term{0.0};
  double clearance{0.0};  // to the nearest neighbour, capped at clearance_reference, m
  ContactRule rule{ContactRule::kShorterAxis};
  int axis{2};           // S axis the untilted approach runs along
  int sign{-1};          // approach_S = sign * e_axis before tilting
  double tilt_rad{0.0};  // rotation of the approach about the closing line
};

// Every candidate of the last Plan(), kept for debugging and pictures.
struct GraspCandidate {
  Grasp grasp;
  std::optional<RejectReason> rejection;  // why it was rejected; empty when accepted
  bool accepted() const { return !rejection.has_value(); }
};

// One object's result: the best grasps, and why the others were rejected.
struct GraspSet {
  int count{0};
  std::array<Grasp, kMaxGraspsPerObject> grasps{};
  std::array<int, kRejectReasonCount> rejected{};
  int candidates{0};
  Status status;  // kNotFound with counts by reason when count == 0
};

class GraspPlanner {
 public:
  // Storage for max_objects objects' surface samples and max_grasp_candidates candidates.
  GraspPlanner(const GripperOptions& gripper, const GraspOptions& options,
               const Capacities& capacities);

  // Valid options (gripper and grasp) and storage.
  Status Check() const;

  // Sets the frame's objects (superquadrics in F), the support plane (n = up side) and
  // up, all in F. `enabled` (may be null) marks the objects that exist; the others are
  // ignored as targets and obstacles. Samples each object's surface for collision checks.
  Status SetScene(const Superquadric* objects, int count, const Plane& support_F,
                  const Eigen::Vector3d& up_F, const bool* enabled = nullptr);

  // Optional, after SetScene: the measured points of object k (visible and mirrored, in
  // frame P; p_F = X_FP p_P). A superquadric is an approximation; the points are the
  // evidence. They join the surface samples in every collision check (the target's points
  // too, so the open fingers clear what was seen, not only the fit), and the grasp region
  // between the pads must hold at least min_points_between of the target's points.
  // Points [0, visible) were seen by the camera, the rest completed (mirrored); the contact
  // normal check (min_normal_points) uses the seen ones only. visible < 0: all seen.
  Status SetObjectPoints(int object, const Point3f* points_P, int n, const RigidTransform& X_FP,
                         int visible = -1);

  // Optional: where the camera is (frame F), for the score's view term. Kept until changed.
  void SetViewpoint(const Eigen::Vector3d& camera_F) {
    camera_F_ = camera_F;
    has_viewpoint_ = true;
  }

  // Grasps for object `target` of the scene, best first, into *out.
  Status Plan(int target, GraspSet* out);

  int candidate_count() const { return candidate_count_; }
  const GraspCandidate& candidate(int i) const { return candidates_[i]; }
  // The surface samples of an enabled object of the scene (taken on first use).
  int sample_count(int object) const {
    EnsureSamples(object);
    return sample_count_[object];
  }
  const Eigen::Vector3d& sample(int object, int i) const {
    EnsureSamples(object);
    return samples_[static_cast<std::size_t>(object) * options_.max_samples_per_object + i];
  }
  const GripperOptions& gripper() const { return gripper_; }
  const GraspOptions& options() const { return options_; }

 private:
  void Evaluate(int target, const Eigen::Vector3d& s_S, const ContactPair& pair, double rho,
                GraspCandidate* c) const;
  // How far the target's measured points under the palm (within half the palm's length
  // along closing_F and half its width across) reach along u_F from its centre, m; -inf
  // without points.
  double PointSupport(int target, const Eigen::Vector3d& u_F,
                      const Eigen::Vector3d& closing_F) const;
  bool HitsObject(int object, const OrientedBox* boxes, int box_count, double margin,
                  double* clearance) const;
  // Samples object k's surface if this frame has not yet: an object no gripper box comes
  // near is never sampled. The samples are a function of the scene only, whenever taken.
  void EnsureSamples(int object) const;
  // The collision checks' view of the same samples, taken lazily: EnsureTiles lays out
  // object k's face grids and tiles with their bounding spheres (no sample yet),
  // EnsureTile computes tile t's samples, the same to the bit as EnsureSamples'.
  void EnsureTiles(int object) const;
  void EnsureTile(int object, int tile) const;

  GripperOptions gripper_;
  GraspOptions options_;
  int max_objects_{0};
  int max_candidates_{0};
  // Scene of the current frame.
  std::vector<Superquadric> objects_;
  std::vector<char> enabled_;
  std::vector<double> bound_radius_;
  int object_count_{0};
  Plane support_;
  Eigen::Vector3d up_{Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d camera_F_{Eigen::Vector3d::Zero()};
  bool has_viewpoint_{false};
  // Surface samples, max_objects x max_samples_per_object, filled on first use (a cache of
  // the scene, hence mutable); sampled_[k] says whether object k's are there.
  mutable std::vector<Eigen::Vector3d> samples_;
  mutable std::vector<int> sample_count_;
  mutable std::vector<char> sampled_;
  std::vector<Eigen::Vector3d> cloud_;  // max_objects x max_cloud_points
  std::vector<int> cloud_count_;
  std::vector<int> cloud_visible_;  // the first cloud_visible_[k] stored points were seen
  // Bounding spheres (centre, radius) of consecutive runs of kBlock points, so a check
  // skips whole runs far from the gripper: cloud_blocks_ over cloud_ in its stored order
  // (the pad-normal fit, whose sums follow that order).
  static constexpr int kBlock = 16;
  std::vector<Eigen::Vector4d> cloud_blocks_;
  // The same samples and points again, spatially grouped for the checks whose outcome does
  // not depend on the order (collisions, the palm's support, the points between the pads):
  // the samples by tiles of kTile x kTile grid points of one face (computed when a check
  // first comes near the tile), the points sorted along a Morton curve in runs of kBlock.
  static constexpr int kTile = 4;
  struct FaceGrid {
    int axis{0}, side{1};
    int start{0}, end{0};  // its samples' indices in the public order
    int ni{0}, nj{0};      // grid lines
    int u{0}, v{0};        // where its line terms start in line_u_, line_v_
    double fixed{0.0};     // the fixed coordinate's term
  };
  struct SampleTile {
    int face{0}, u0{0}, v0{0};
    int begin{0}, end{0};  // its samples in tiled_samples_
    char ready{0};
  };
  mutable std::vector<FaceGrid> faces_;                 // max_objects x 6
  mutable std::vector<int> face_count_;                 // max_objects
  mutable std::vector<double> line_u_, line_v_;         // max_objects x max_samples_per_object
  mutable std::vector<SampleTile> tiles_;               // same layout
  mutable std::vector<Eigen::Vector4d> sample_tiles_;   // the tiles' bounding spheres
  mutable std::vector<Eigen::Vector3d> tiled_samples_;  // same layout
  mutable std::vector<int> sample_tile_count_;          // max_objects
  mutable std::vector<char> tiled_;                     // max_objects: EnsureTiles done
  std::vector<Eigen::Vector3d> sorted_cloud_;           // max_objects x max_cloud_points
  std::vector<Eigen::Vector4d> sorted_blocks_;          // spheres of its runs of kBlock
  static constexpr int kMortonKeys = 4096;              // 16 cells per axis
  static constexpr double kMortonCells = 16.0;
  std::vector<std::uint16_t> morton_key_;  // max_cloud_points
  std::vector<int> morton_count_;          // kMortonKeys + 1
  // The seen points under the pads of the candidate being evaluated, max_cloud_points.
  mutable std::vector<Eigen::Vector3d> pad_points_;
  std::vector<GraspCandidate> candidates_;
  int candidate_count_{0};
};

}  // namespace sqgrasp
