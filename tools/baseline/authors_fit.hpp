// The superquadric fit of the authors' released code (sq_grasp, sq_fitting/fitting.cpp),
// written again for the baseline: Eigen's unsupported LevenbergMarquardt over numeric
// (forward) differences, 11 parameters (a1, a2, a3, e1, e2, then a translation and three
// rotation angles applied to the pre-aligned points), the residual of the authors'
// sq_function: |p| (F(p)^(e1/2) - 1) (a1 a2 a3)^(1/4) with e1, e2 clamped to [0.1, 1.9]
// inside F, on every point given. Unlike the released code, the semi-axes are clamped to
// [2 mm, 2 m] inside F and the volume factor as the exponents are (sqgrasp's own bounds):
// unclamped, the volume factor lets one axis shrink to zero, where every residual vanishes. Three
// starts, one per pre-alignment (the cloud's centroid at the origin and its principal axes, with
// axis 0 and axis k swapped, for k = 0, 1, 2); each starts at a_i = 3 sqrt(eigenvalue_i), e1 = e2 =
// 1, no pose change, and runs with the library's default parameters (at most 400 function
// evaluations, tolerances sqrt(machine epsilon)). The start with the lowest mean squared residual
// is kept (the released code meant to; its loop resets the minimum and keeps the last start).
//
// Allocates freely: this is the baseline, not the per-frame path of sqgrasp.
#pragma once

#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/fit/superquadric.hpp"

namespace sqgrasp::baseline {

struct AuthorsFit {
  bool ok{false};      // false for fewer than 11 points or a non-finite result
  Superquadric sq;     // in the frame of the input points (e1, e2 clamped as the code does)
  double mse{0.0};     // the authors' sq_error: mean squared residual at the kept start
  double rms_m{0.0};   // rms radial distance of the points to the surface, metres
  int evaluations{0};  // residual-vector evaluations over all three starts
};

AuthorsFit FitAuthorsLm(const std::vector<Point3f>& points);

}  // namespace sqgrasp::baseline
