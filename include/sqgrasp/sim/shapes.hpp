// The true shapes of the synthetic scenes: exact inside tests, outward normals, ray
// intersection and bounding volumes, all in the object's own frame O.
//
// The grasp evaluator judges grasps against these shapes, so everything here works on
// the exact geometry (no meshes). Frames: p_O is a point in the object frame O. In the
// resting pose O's z axis is the support normal (world up); every kind's bounding box
// is symmetric in z about O's origin, so an object rests with its origin
// BoundingBox(shape).half_extents.z() above the table.
//
// Kinds and their frame O:
//   superellipsoid  the superquadric frame S of superquadric.hpp (centre, axes = a1..a3).
//                   Boxes (e1 = e2 = 0.1), cylinders (e1 = 0.1, e2 = 1) and spheres are
//                   superellipsoids too.
//   cone            apex up: base disc (radius) at z = -height/2, apex at z = +height/2;
//                   origin on the axis at half height.
//   mug             a cylinder (radius, height) with a hole from the top down to the
//                   floor of thickness `bottom`, wall thickness `wall`, and a handle: half
//                   a torus in the x-z plane on the +x side (centre-line radius
//                   handle_radius, tube radius handle_tube). Origin on the body's axis at
//                   half height.
//   banana          a bent cylinder with round ends, lying: its centre-line is an arc of
//                   radius bend_radius and angle arc_angle in the x-y plane, tube radius
//                   tube_radius; the arc bulges towards +y. Origin at the centre of the
//                   bounding box (the tube axis plane is z = 0; x along the chord).
//   screwdriver     lying along x: a handle cylinder (handle_radius, handle_length) at -x
//                   and a thin shaft (shaft_radius, shaft_length) towards +x, on one axis
//                   (y = z = 0). Origin on the axis at the middle of the total length.
//
// For every kind but the superellipsoid the functions use an exact signed distance (or,
// where solids are subtracted, a lower bound of it with the exact sign), so the inside
// test is exact and rays are sphere-traced to within kRayTolerance. Superellipsoids
// (convex for e <= 1.9) are intersected by Newton's method on their gauge function,
// which converges monotonically from outside, also to within kRayTolerance.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string_view>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/fit/superquadric.hpp"

namespace sqgrasp {

enum class ShapeKind : std::uint8_t { kSuperellipsoid, kCone, kMug, kBanana, kScrewdriver };

const char* ToString(ShapeKind kind);

struct ConeShape {
  double radius{0.04};  // base radius (m)
  double height{0.10};
};

struct MugShape {
  double radius{0.04};  // outer radius of the body (m)
  double height{0.10};
  double wall{0.005};
  double bottom{0.008};
  double handle_radius{0.025};  // centre-line radius of the half torus
  double handle_tube{0.006};
};

struct BananaShape {
  double bend_radius{0.12};  // centre-line arc radius (m)
  double arc_angle{1.7};     // radians, <= pi
  double tube_radius{0.018};
};

struct ScrewdriverShape {
  double handle_radius{0.015};
  double handle_length{0.10};
  double shaft_radius{0.003};
  double shaft_length{0.10};
};

// One true shape. Only the member of `kind` is meaningful (plain data, no allocation).
struct Shape {
  ShapeKind kind{ShapeKind::kSuperellipsoid};
  SuperquadricShape superquadric;
  ConeShape cone;
  MugShape mug;
  BananaShape banana;
  ScrewdriverShape screwdriver;

  static Shape Superellipsoid(const SuperquadricShape& s);
  static Shape Cone(const ConeShape& s);
  static Shape Mug(const MugShape& s);
  static Shape Banana(const BananaShape& s);
  static Shape Screwdriver(const ScrewdriverShape& s);
};

// Ray intersections are located to within this distance along the ray (m).
inline constexpr double kRayTolerance = 1e-7;

// Axis-aligned box in O: centre +- half_extents.
struct Aabb {
  Eigen::Vector3d center{Eigen::Vector3d::Zero()};
  Eigen::Vector3d half_extents{Eigen::Vector3d::Zero()};
};

// Parameters in range (positive sizes, exponents in [0.1, 1.9], a mug's hole inside
// its body, a handle within the body's height, ...). Returns a readable reason on error.
Status ValidateShape(const Shape& shape);

// True when p_O is strictly inside the solid.
bool Inside(const Shape& shape, const Eigen::Vector3d& p_O);

// Outward unit surface normal at a surface point p_O (for points off the surface: the
// normal of the nearby level set). Defined everywhere; at edges it is one of the faces'.
Eigen::Vector3d Normal(const Shape& shape, const Eigen::Vector3d& p_O);

// A signed measure of how far p_O is outside: negative inside, zero on the surface. For
// all kinds but the superellipsoid it is the Euclidean signed distance (a lower bound of
// it where solids are subtracted); for superellipsoids it is (G - 1) r_in, with G the
// gauge F^(e1/2) and r_in the radius of a ball the body contains, a lower bound of the
// distance outside.
double SignedDistanceBound(const Shape& shape, const Eigen::Vector3d& p_O);

// First intersection of the ray origin_O + t dir_O (dir unit length) with the surface for
// t in [t_min, t_max]. When the origin is inside, the hit is at t_min. Returns false when
// the ray misses. *t is within kRayTolerance of the true intersection.
bool IntersectRay(const Shape& shape, const Eigen::Vector3d& origin_O, const Eigen::Vector3d& dir_O,
                  double t_min, double t_max, double* t);

// Tight axis-aligned bounding box in O, and the radius of a sphere about O's origin that
// contains the solid.
Aabb BoundingBox(const Shape& shape);
double BoundingRadius(const Shape& shape);

// Enclosed volume (m^3): exact for superellipsoids, cones, bananas and screwdrivers. For
// mugs the cup is exact and the handle counts as a half torus, ignoring the small part
// of it that lies inside the wall (within a few per cent of the true volume).
double ShapeVolume(const Shape& shape);

// The horizontal footprint (projection onto O's x-y plane) as a few convex pieces, each
// described by its support function h(u) = max over the piece of u . (x, y). Two objects
// whose footprints are separated cannot interpenetrate, whatever their heights.
struct FootprintPiece {
  enum class Type : std::uint8_t { kSuperellipse, kCapsule, kRectangle };
  Type type{Type::kRectangle};
  Eigen::Vector2d p0{Eigen::Vector2d::Zero()};    // centre (superellipse, rectangle) or end
  Eigen::Vector2d p1{Eigen::Vector2d::Zero()};    // other end (capsule)
  Eigen::Vector2d half{Eigen::Vector2d::Zero()};  // semi-axes / half sides
  double radius{0.0};                             // capsule radius
  double exponent{1.0};                           // superellipse e2

  // h(u) for a direction u (unit) in O's x-y plane.
  double Support(const Eigen::Vector2d& u) const;
};

struct Footprint {
  static constexpr int kMaxPieces = 6;
  FootprintPiece pieces[kMaxPieces];
  int count{0};
};

Footprint ShapeFootprint(const Shape& shape);

// The solid as the union of a few convex pieces in 3-D (each contains its part of the
// solid), for overlap tests of objects in any orientation. Exact for superellipsoids,
// cones and screwdrivers (two cylinders); a mug is its body cylinder plus a box about the
// handle; a banana is kHullArcPieces capsules about chords of its arc, each widened by the
// chord's sagitta (at most about 0.4 mm for the generator's sizes).
struct HullPiece {
  enum class Type : std::uint8_t { kSuperellipsoid, kCylinder, kCone, kCapsule, kBox };
  Type type{Type::kBox};
  RigidTransform X_OP{RigidTransform::Identity()};  // the piece's frame P in O
  Eigen::Vector3d half{Eigen::Vector3d::Zero()};    // box half sides / superellipsoid a
  double e1{1.0}, e2{1.0};                          // superellipsoid exponents
  // Cylinder, cone and capsule: about P's z axis; half_length is half the cylinder's
  // length, half the cone's height (base at z = -half_length, apex at +half_length) or
  // half the capsule's segment.
  double radius{0.0};
  double half_length{0.0};

  // h(u) = max over the piece of u . p_P, for a unit direction u_P in P.
  double Support(const Eigen::Vector3d& u_P) const;
  // Radius of a ball about P's origin that contains the piece.
  double BoundingRadius() const;
};

inline constexpr int kHullArcPieces = 10;

struct Hull {
  static constexpr int kMaxPieces = kHullArcPieces + 2;
  HullPiece pieces[kMaxPieces];
  int count{0};
};

Hull ShapeHull(const Shape& shape);

// The lowest point of the solid turned by R (a rotation of O): min over the solid of
// (R p_O).z, exact for every kind (<= 0; the object rests on a plane z = c when its
// origin is at c - LowestPoint). HighestPoint is max (R p_O).z.
double LowestPoint(const Shape& shape, const Eigen::Matrix3d& R);
double HighestPoint(const Shape& shape, const Eigen::Matrix3d& R);

}  // namespace sqgrasp
