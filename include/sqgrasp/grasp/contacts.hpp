// Antipodal contact points on a superquadric: the paper's section "Superquadric Grasp
// Synthesis", subsection "Minimum curvature contact points", its Table I, the curvature
// k(eta) and the antipodal equation.
//
// A grasp plane is a coordinate plane of the superquadric frame S, perpendicular to the
// approach axis. Its cross-section through the centre is a superellipse
//   (|u| / A)^(2/e) + (|v| / B)^(2/e) = 1,   (u, v) = (A C(t)^e, B S(t)^e),
// with (A, B, e) = (a1, a2, e2) in the x-y plane, (a1, a3, e1) in x-z, (a2, a3, e1) in y-z.
// Table I's "a1, a2" are A, B here and its exponent is this plane's e. The superquadric is
// point-symmetric, so every contact pair here is {p, -p}: the closing line passes through
// the centre, which is the paper's "grasping closer to the centroid".
#pragma once

#include <Eigen/Core>

#include "sqgrasp/fit/superquadric.hpp"

namespace sqgrasp {

// Which Table I row produced a contact pair.
enum class ContactRule {
  kShorterAxis,  // e <= 1, unequal axes: the ends of the shorter in-plane axis
  kEitherAxis,   // e < 1, equal axes: either axis end
  kCircle,       // e = 1, equal axes: any direction (sampled in steps)
  kDiagonal,     // e > 1, equal axes: the 45 degree points
  kAntipodal,    // e > 1, unequal axes: the interior pair whose normal passes the centre
  kLongerAxis,   // beyond Table I: the longer axis, a fallback for clutter
};

const char* ToString(ContactRule rule);

struct ContactOptions {
  // |e - 1| below this counts as "e = 1" of Table I.
  double exponent_tolerance{0.05};
  // Semi-axes whose relative difference is below this count as equal.
  double axis_equal_tolerance{0.05};
  // Direction step for the e = 1, equal-axes row (the circle has no preferred direction).
  double circle_step_rad{0.785398163397448};  // 45 degrees
  // Also emit the longer in-plane axis as a lower-priority pair (not in the paper; a
  // second chance when neighbours block the Table I pair).
  bool longer_axis{true};
  // Half width of the finger pad patch over which patch_curvature averages (m).
  double patch_half_width{0.011};
};

// One antipodal pair in S: p_S[1] = -p_S[0], both on the surface.
struct ContactPair {
  Eigen::Vector3d p_S[2]{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d closing_S{Eigen::Vector3d::UnitX()};  // unit, from p_S[0] to p_S[1]
  double curvature{0.0};  // curvature of the plane's cross-section at the contacts, 1/m
  // The section's mean curvature over the pad patch around the contact (turning of the
  // normal over +-patch_half_width along the tangent, divided by the arc): finite at a
  // vertex, where the pointwise k is unbounded, and near-elliptic for e just above 1.
  double patch_curvature{0.0};
  ContactRule rule{ContactRule::kShorterAxis};
};

// The paper's k(eta) for the superellipse (A C(t)^e, B S(t)^e), t in (0, pi/2). The paper's
// expression is the signed curvature (negative on a convex curve); this returns its
// magnitude. t is clamped to [1e-6, pi/2 - 1e-6]: at the axes the curvature is 0 for e < 1
// (flat face) and unbounded for e > 1 (the vertex); the clamp keeps it finite.
double SuperellipseCurvature(double A, double B, double e, double t);

// PatchCurvature: the mean curvature of the section (semi-axes A, B, exponent e) over the
// arc from p - delta tangent to p + delta tangent (both projected radially onto the
// curve), p = (u, v) a point of the curve: the angle between the normals there over the
// arc length between the two points.
double PatchCurvature(double A, double B, double e, double u, double v, double delta);

// The superellipse parameter t in [0, pi/2] of the first-quadrant point (|u|, |v|) of the
// curve (inverse of the parametrisation above).
double SuperellipseParameter(double A, double B, double e, double u, double v);

// The in-plane axes (i, j) and exponent of the grasp plane perpendicular to S axis k.
struct GraspPlane {
  int i{0};
  int j{1};
  double A{0.0};
  double B{0.0};
  double e{1.0};
};
GraspPlane PlaneNormalTo(const SuperquadricShape& s, int approach_axis);

// The antipodal equation, solved by a bounded 1-D search: in t in (0, pi/2) the signed
// distance of the normal line at r(t) from the centre, g(t) = (u n_v - v n_u) / |n|, is
// zero at both axis ends and, for e > 1 and A != B, changes sign exactly once inside, at
// the pair where the normal passes through the centre (the paper's "normal line passes
// close enough to the origin"). A grid of `grid` samples brackets the sign change away from
// the ends, bisection refines it. Returns false when no interior sign change exists (e <= 1
// or equal axes).
bool AntipodalParameter(double A, double B, double e, double* t_out, int grid = 32);

// Table I contacts for the grasp plane perpendicular to S axis `approach_axis`, in the
// paper's priority order (the Table I row first, then the fallback). Writes at most
// `capacity` pairs and returns how many were written.
int PlaneContacts(const SuperquadricShape& s, int approach_axis, const ContactOptions& options,
                  ContactPair* out, int capacity);

// Support distance h(u) = max over the surface of u . p (u unit, in S): how far the surface
// reaches along u from the centre. Closed form from the dual (conjugate exponent) norm:
//   h = ((|a1 u1|^q2 + |a2 u2|^q2)^(q1/q2) + |a3 u3|^q1)^(1/q1), q_k = 2 / (2 - e_k).
double SupportDistance(const SuperquadricShape& s, const Eigen::Vector3d& u_S);

// Where the line o + lambda d (d unit) leaves the surface for lambda > 0, when o is inside
// (F(o) < 1). Bisection on F to under a micrometre; false when o is not inside.
bool LineExit(const SuperquadricShape& s, const Eigen::Vector3d& o_S, const Eigen::Vector3d& d_S,
              Eigen::Vector3d* exit_S);

}  // namespace sqgrasp
