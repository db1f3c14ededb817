// The ground-truth grasp evaluator: executes a grasp with the modelled gripper against the
// TRUE shapes of a synthetic scene (shapes.hpp: exact inside tests, normals and ray
// intersections), not against the superquadrics the grasp was planned on.
//
// What it does, in the world frame W of the scene (z up, table top at table.height):
//  1. Approach: the gripper (gripper.hpp boxes, fingers open at `opening`) moves in a
//     straight line from the pre-grasp to the grasp in steps of `approach_step`; at every
//     step points sampled on every box surface (spacing `finger_spacing` on the fingers,
//     `palm_spacing` on the palm) must be above the table plane and outside every object.
//  2. Closing: each finger moves from its open position towards the other along the
//     closing line until its pad first touches something (a ray from each pad sample, exact
//     intersections with the true shapes). Fingers close independently, as if the object
//     were centred by the first touch: the evaluator does not move objects.
//  3. Checks: both pads touch the target (not a neighbour; neither closes on air), the
//     object width between the contacts is within the maximum opening, each contact
//     normal (true shape, averaged over the touching pad points) lies inside the friction
//     cone (half-angle atan(mu)) about the closing line, and each contact lies within the
//     finger depth from the fingertip.
// What it does not model: dynamics (slip under gravity, torque about the contact line,
// objects pushed by a finger or the palm, toppling), contact compliance and deformation,
// the arm (reachability, joint limits, the wrist and arm behind the palm), lifting, and
// touches shallower than the sample spacing.
#pragma once

#include <Eigen/Core>

#include "sqgrasp/grasp/gripper.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::eval {

struct EvalOptions {
  double friction_coefficient{0.5};  // mu; friction cone half-angle atan(mu)
  double approach_step{0.002};       // m between checked poses on the approach
  double finger_spacing{0.002};      // surface sample spacing on the fingers, m
  double palm_spacing{0.004};        // ... on the palm, m
  double pad_spacing{0.001};         // pad samples for closing, m
  double contact_band{0.0005};  // pad points within this of the first touch form the contact, m
};

enum class Failure : int {
  kNone = 0,
  kApproachTable,   // the gripper meets the table between pre-grasp and grasp
  kApproachObject,  // ... or an object (target or neighbour)
  kFingerMissed,    // a finger closed without touching anything
  kTouchesOther,    // a finger touched a neighbour first
  kTooWide,         // width at the contacts above the maximum opening
  kFriction,        // a contact normal outside the friction cone
  kContactDepth,    // a contact outside the finger depth
  kCount,
};
inline constexpr int kFailureCount = static_cast<int>(Failure::kCount);
const char* ToString(Failure failure);

struct EvalResult {
  bool success{false};
  Failure failure{Failure::kNone};
  Eigen::Vector3d contacts_W[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d normals_W[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  double width{0.0};
  double normal_angle_rad[2]{0.0, 0.0};  // contact normal to the closing line
  int touched[2]{-1, -1};                // object index each finger touched, -1 none
  // For approach failures: the gripper part (GripperPart), the object (-1: the table) and
  // how far before the grasp pose (m) the first touch happened.
  int hit_part{-1};
  int hit_object{-1};
  double hit_distance{0.0};
};

// Executes `grasp_W` (a grasp expressed in W) on object `target` of `scene`.
EvalResult EvaluateGrasp(const Scene& scene, int target, const GripperOptions& gripper,
                         const Grasp& grasp_W, const EvalOptions& options = EvalOptions{});

// A grasp from frame F into W: p_W = X_WF p_F, directions rotated.
Grasp TransformGrasp(const RigidTransform& X_WF, const Grasp& grasp_F);

}  // namespace sqgrasp::eval
