// Completing the hidden side of an object by symmetry (paper, "Creating a mirrored
// surface", Algorithm 1 "Generate Mirrored Cloud").
//
// kPointReflection is the paper's: every visible point p gives m = 2c - p, a reflection
// through the object centre c (it also flips heights: the mirrored top lands below c).
// kHalfTurn rotates the visible points by 180 degrees about the vertical axis (the object
// z axis, the support normal) through c: in object coordinates (x, y, z) -> (-x, -y, z),
// which keeps every point's height above the table. Only the centre estimate decides where
// the hidden half lands (see pose.hpp for the two centres).
//
// The mirrored points are appended to the same fixed buffer as the visible ones:
// visible + mirrored <= capacity. When there is not room for all, an evenly spaced subset
// of the visible points is mirrored (reported). No allocation, no workspace needed.
#pragma once

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {

enum class MirrorMethod {
  kPointReflection,  // m = 2c - p (the paper)
  kHalfTurn,         // 180 degrees about the object z axis through c
  kNone,             // leave the visible points alone
};

// "point" | "half_turn" | "none" (inline: the configuration reader uses it too).
inline const char* ToString(MirrorMethod method) {
  switch (method) {
    case MirrorMethod::kPointReflection:
      return "point";
    case MirrorMethod::kHalfTurn:
      return "half_turn";
    case MirrorMethod::kNone:
      return "none";
  }
  return "unknown";
}

struct MirrorOptions {
  MirrorMethod method{MirrorMethod::kPointReflection};
};

struct MirrorInput {
  RigidTransform X_CO{RigidTransform::Identity()};  // object pose: centre and axes
};

struct MirrorResult {
  Status status;
  int mirrored{0};
  int skipped{0};  // visible points without a mirror image for lack of room
};

// Appends the mirrored points of object->points[0, visible) after them; sets total.
Status RunMirror(const MirrorOptions& options, const MirrorInput& input, ObjectCloud* object,
                 MirrorResult* result);

}  // namespace sqgrasp
