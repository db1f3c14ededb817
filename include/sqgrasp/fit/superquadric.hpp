// The superellipsoid model of the paper's section "Superquadric Representation".
//
// In its own frame S the surface is (paper eq. 1, 2)
//   r(eta, omega) = (a1 C(eta)^e1 C(omega)^e2, a2 C(eta)^e1 S(omega)^e2, a3 S(eta)^e1),
// eta in [-pi/2, pi/2], omega in [-pi, pi), with C(t)^e = sign(cos t)|cos t|^e, and the
// inside-outside function is
//   F(x, y, z) = ((|x|/a1)^(2/e2) + (|y|/a2)^(2/e2))^(e2/e1) + (|z|/a3)^(2/e1),
// F < 1 inside, F = 1 on the surface, F > 1 outside. e2 shapes the x-y cross-section,
// e1 the vertical profile. Absolute values inside the powers keep every function here
// finite for any finite input (the paper's bounds e in [0.1, 1.9] are assumed).
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {

inline constexpr double kMinExponent = 0.1;
inline constexpr double kMaxExponent = 1.9;

struct SuperquadricShape {
  Eigen::Vector3d a{0.05, 0.05, 0.05};  // semi-axes a1, a2, a3 (metres), all > 0
  double e1{1.0};                       // vertical profile exponent
  double e2{1.0};                       // horizontal cross-section exponent
};

// A superquadric placed in a frame F: p_F = X_FS * p_S.
struct Superquadric {
  SuperquadricShape shape;
  RigidTransform X_FS{RigidTransform::Identity()};
};

// sign(v) |v|^e, with 0 for v = 0.
double SignedPow(double v, double e);

// F(p_S) as above.
double InsideOutside(const SuperquadricShape& s, const Eigen::Vector3d& p_S);
// dF/dp_S; zero where F is flat (the centre).
Eigen::Vector3d InsideOutsideGradient(const SuperquadricShape& s, const Eigen::Vector3d& p_S);
// Outward unit normal of the level surface of F through p_S (the surface normal when p_S
// is on the surface); +z at the centre, where it is undefined.
Eigen::Vector3d SurfaceNormal(const SuperquadricShape& s, const Eigen::Vector3d& p_S);

// The surface point r(eta, omega) and its outward unit normal
// n ~ (C(eta)^(2-e1) C(omega)^(2-e2) / a1, C(eta)^(2-e1) S(omega)^(2-e2) / a2, S(eta)^(2-e1) / a3).
Eigen::Vector3d SurfacePoint(const SuperquadricShape& s, double eta, double omega);
Eigen::Vector3d ParametricNormal(const SuperquadricShape& s, double eta, double omega);

// Radial Euclidean distance from p_S to the surface along the ray from the centre:
// |p| |1 - F(p)^(-e1/2)| (Jaklic et al. 2000). The point of the surface on that ray is
// p F(p)^(-e1/2). At the centre the ray is undefined; min(a) is returned there.
double RadialDistance(const SuperquadricShape& s, const Eigen::Vector3d& p_S);

// Enclosed volume (Jaklic et al.): 2 a1 a2 a3 e1 e2 B(e1/2 + 1, e1) B(e2/2, e2/2).
double Volume(const SuperquadricShape& s);

// Uniform arc-length sampling after Pilu & Fisher (1995), the paper's equations in
// "Superquadric Representation". These allocate: they are for drawing, error measurement
// and tests, not for the per-frame path.
//
// Angles t in [0, pi/2], ascending, from 0 to pi/2 inclusive, that step the quarter
// superellipse (a cos^e t, b sin^e t) by about `arc` (same unit as a, b) each: the first-
// order update dt = arc / e sqrt(cos^2 sin^2 / (a^2 cos^2e sin^4 + b^2 sin^2e cos^4)) away
// from the ends and its closed form near t = 0 (and, with a and b swapped, near pi/2).
std::vector<double> SuperellipseAngles(double a, double b, double e, double arc);

// Points of the whole surface about `spacing` apart (metres), in S: rings of constant eta
// from the profile curve (exponent e1), each ring sampled along its own cross-section
// (exponent e2) with the arc scaled to the ring's size, so the density is roughly uniform
// per area (the plain spherical product crowds the poles).
std::vector<Eigen::Vector3d> SampleSurface(const SuperquadricShape& s, double spacing);

// A closed triangle mesh of the surface for viewers: a grid over the Pilu-Fisher angles
// (eta from the profile, exponent e1; omega from the cross-section, exponent e2), so the
// x-y cross-section is shaped by e2 and the vertical profile by e1. Triangles index
// `vertices`, counter-clockwise seen from outside.
struct SurfaceMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
};
SurfaceMesh MeshSurface(const SuperquadricShape& s, double spacing);

// The accuracy figure of the paper's Table II: points sampled on `truth`'s surface (about
// `spacing` apart), their radial distance to `fitted`'s surface over their distance from
// fitted's centre, averaged. Both superquadrics in one frame; 0.01 = 1 %. Allocates.
double MeanRadialErrorRatio(const Superquadric& truth, const Superquadric& fitted, double spacing);

}  // namespace sqgrasp
