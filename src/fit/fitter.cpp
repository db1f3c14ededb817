// The Levenberg-Marquardt superquadric fitter (see fit/fitter.hpp for the model and choices).
//
// The inside-outside function and its derivatives are computed in the log domain
// (lx = log|x/a1|, ...): every power becomes exp(k * log), the ratios W/F, Z/F, X/S, Y/S
// that the derivatives need lie in [0, 1], and the few unbounded factors are exponents
// clamped before exp. That keeps every point finite, including points on the axes.
#include "sqgrasp/fit/fitter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace sqgrasp {
namespace {

constexpr double kTiny = 1e-150;          // clamp before log: log(kTiny) = -345
constexpr double kMaxExp = 300.0;         // clamp before exp: e^300 is finite, squares stay finite
constexpr double kMinPointRadius = 1e-9;  // points this close to the centre carry no ray
// A coordinate below this fraction of its semi-axis is near the axis: its derivative is
// taken through the log domain, where the plain ratio would be 0 * inf.
constexpr double kNearAxis = 1e-6;
constexpr double kMinRotationAngle = 1e-12;  // radians: a smaller rotation vector is no turn

// Parameter indices (the order of FitJacobianRow).
constexpr int kA1 = 0, kA2 = 1, kE1 = 3, kE2 = 4, kT = 5, kW = 8;
constexpr int kYaw = kW + 2;  // the rotation about S's z

// Input checks.
constexpr double kRotationTolerance = 1e-4;    // of the initial pose's rotation (IsRotation)
constexpr double kUnitNormalTolerance = 1e-3;  // | |n| - 1 | of the support plane's normal
constexpr double kMinSpread = 1e-3;            // metres: the two largest spreads of the points

// Levenberg-Marquardt (Nielsen's damping update).
constexpr double kDampingGrowth = 2.0;           // the first factor of a rejected step (nu)
constexpr double kMinDampingFactor = 1.0 / 3.0;  // the most an accepted step lowers lambda
constexpr double kMaxDamping = 1e16;             // lambda past this: no descent left, give up
// The damping of a parameter is floored at this fraction of the largest diagonal (plus
// kAbsoluteDampingFloor), so that a parameter the points do not see is still damped.
constexpr double kRelativeDampingFloor = 1e-9;
constexpr double kAbsoluteDampingFloor = 1e-30;

// |R_OS(2, 2)| above this: S's z within 26 degrees of O's z, the fit stands upright.
constexpr double kUprightCos = 0.9;
// |R_OS(2, 2)| below this: S's z within 17 degrees of O's x-y plane, the fit lies.
constexpr double kLyingCos = 0.3;
// |R_OS(2, c)| below this: S's axis c is within 44 degrees of O's x-y plane (horizontal).
constexpr double kHorizontalCos = 0.7;
// A cross-section with e2 above this is diamond-like (see FitOptions::diamond_check).
constexpr double kDiamondE2 = 1.3;
// Horizontal axes within this ratio describe the same cross-section turned 45 degrees
// (switching and the diamond check).
constexpr double kSimilarAxes = 0.7;
constexpr double kDiamondTurn = kPi / 4.0;  // radians, about S's z
// TryHypotheses: a seen-points winner continues only within this factor of its target.
constexpr double kHypothesisContinueFactor = 1.5;
// TryHypotheses' solves stop at this relative cost decrease (the options' cost_tolerance,
// 1e-5, if looser): near a hypothesis' minimum the solve otherwise crawls for up to its
// whole budget (40 iterations on every point for the winner) while its rms radial residual
// stays the same to the printed digit, and the visible refinement follows anyway.
constexpr double kHypothesisCostTolerance = 1e-3;
// On the seen points, a hypothesis whose rms radial residual on the coarse subsample is
// still above kHypothesisAbandonGateFactor times the misfit its winner must reach to
// continue (kHypothesisContinueFactor times hypothesis_completed_misfit of its mean
// semi-axis) after kHypothesisCheckIteration iterations is abandoned there: most such
// shapes are not superquadrics (bench_frames' synthetic clutter: 100 of 214 objects try
// the seen-points tier, 4 winners stand). Pruning against the best so far as well (2 x its
// rms) was measured and not kept: it lost 2 of 100 touching scenes in bench_grasp.
constexpr int kHypothesisCheckIteration = 2;
constexpr double kHypothesisAbandonGateFactor = 3.0;
// TryHypotheses: a winner whose camera-facing surface is uncovered by the seen points on a
// share more than this above the best fit's does not stand (the free-space evidence of
// FitOptions::refine_coverage, whose refine_coverage_margin 0.1 holds the refinement). A
// winner replaces the description (its axes, exponents and orientation) where the
// refinement adjusts it, so the bound is tighter: 0.05 and 0.1 give the same bench_grasp
// and bench_fit figures, 0 lost one lying scene of 100; on the real clouds 0.1 still let
// the milk scene's Clorox bottle grow round and 126 mm wide (uncovered 0.20 -> 0.27).
constexpr double kHypothesisCoverageMargin = 0.05;
// The visible refinement runs in chunks of this many iterations, checked in between.
constexpr int kRefineChunk = 5;

double ClampedExp(double v) { return std::exp(std::min(v, kMaxExp)); }

Eigen::Matrix3d RotationFromVector(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < kMinRotationAngle) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// The cyclic axis assignments of the starts: columns are S's axes in O.
Eigen::Matrix3d Permutation(int k) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
  for (int c = 0; c < 3; ++c) R((c + k) % 3, c) = 1.0;  // S axis c = O axis (c + k) mod 3
  return R;
}

void LossOf(FitLoss loss, double scale, double r, double* cost, double* weight) {
  const double r2 = r * r;
  switch (loss) {
    case FitLoss::kHuber: {
      const double ar = std::abs(r);
      if (ar <= scale) {
        *cost = 0.5 * r2;
        *weight = 1.0;
      } else {
        *cost = scale * ar - 0.5 * scale * scale;
        *weight = scale / ar;
      }
      return;
    }
    case FitLoss::kCauchy: {
      const double q = r2 / (scale * scale);
      *cost = 0.5 * scale * scale * std::log1p(q);
      *weight = 1.0 / (1.0 + q);
      return;
    }
    case FitLoss::kNone:
      break;
  }
  *cost = 0.5 * r2;
  *weight = 1.0;
}

// What one metre of radial distance is in the residual's units, to first order: the
// robust loss scale and the support contact are given in metres for every residual.
// Radial: 1. Authors': |p| (t - 1) K = t d K with d the radial distance, so K. Solina's
// form has no such factor (it varies with the point), so its units are its own.
double MetreInResidualUnits(FitResidual kind, const SuperquadricShape& s) {
  if (kind != FitResidual::kAuthors) return 1.0;
  return std::sqrt(std::sqrt(s.a.x() * s.a.y() * s.a.z()));
}

// A round cross-section's tie a2 = a1: a2's derivative joins a1's (Solve then leaves a2
// out of the step and sets it to a1).
void FoldRound(FitJacobianRow* j) {
  (*j)(kA1) += (*j)(kA2);
  (*j)(kA2) = 0.0;
}

// A solve run in two parts, `first` then `second` from where it stopped, as one.
FitSolveSummary Continued(const FitSolveSummary& first, const FitSolveSummary& second) {
  FitSolveSummary both = second;
  both.solve = first.solve;
  both.initial_cost = first.initial_cost;
  both.iterations = first.iterations + second.iterations;
  return both;
}

// Two similar horizontal axes: a cross-section that may be the 45-degree turn of another.
bool SimilarHorizontal(const SuperquadricShape& s) {
  return std::min(s.a.x(), s.a.y()) > kSimilarAxes * std::max(s.a.x(), s.a.y());
}

// The same cross-section turned 45 degrees about S's z: e2 -> 2 - e2, the horizontal axes
// scaled by 2^((1 - e2)/2) (a square of half side a is a diamond of half diagonal a sqrt 2).
void TurnCrossSection(double min_axis, double max_axis, Eigen::Matrix3d* R_OS,
                      SuperquadricShape* shape) {
  *R_OS = *R_OS * Eigen::AngleAxisd(kDiamondTurn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double scale = std::pow(2.0, 0.5 * (1.0 - shape->e2)) * 0.5 * (shape->a.x() + shape->a.y());
  shape->a.x() = shape->a.y() = std::clamp(scale, min_axis, max_axis);
  shape->e2 = std::clamp(2.0 - shape->e2, kMinExponent, kMaxExponent);
}

}  // namespace

Status FitOptions::Validate() const {
  if (point_budget < kFitParameterCount)
    return Status::Error(StatusCode::kInvalidArgument, "fit.point_budget %d < %d", point_budget,
                         kFitParameterCount);
  if (max_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.max_iterations must be >= 1");
  if (exponent_starts < 1 || exponent_starts > kMaxExponentStarts)
    return Status::Error(StatusCode::kInvalidArgument, "fit.exponent_starts must be 1..%d",
                         kMaxExponentStarts);
  if (axis_permutations < 1 || axis_permutations > kMaxAxisPermutations)
    return Status::Error(StatusCode::kInvalidArgument, "fit.axis_permutations must be 1..%d",
                         kMaxAxisPermutations);
  if (refine_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.refine_iterations must be >= 1");
  if (!(refine_coverage_margin >= 0.0 && refine_coverage_margin <= 1.0))
    return Status::Error(StatusCode::kInvalidArgument,
                         "fit.refine_coverage_margin must be in [0, 1] (got %g)",
                         refine_coverage_margin);
  if (!(refine_max_shift >= 0.0) || !(refine_max_axis_change >= 0.0) ||
      !(round_max_axis_change >= 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit: refine limits must be >= 0");
  if (!(round_axis_ratio >= 0.0 && round_axis_ratio <= 1.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.round_axis_ratio must be in [0, 1]");
  if (!(round_max_e2_deviation >= 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.round_max_e2_deviation must be >= 0");
  if (!(support_weight >= 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.support_weight must be >= 0");
  if (start_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.start_iterations must be >= 1");
  if (switch_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.switch_iterations must be >= 1");
  if (hypothesis_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.hypothesis_iterations must be >= 1");
  if (!(loss_scale > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.loss_scale must be > 0");
  if (!(min_axis > 0.0) || !(max_axis > min_axis))
    return Status::Error(StatusCode::kInvalidArgument, "fit: need 0 < min_axis < max_axis");
  if (!(step_tolerance >= 0.0) || !(cost_tolerance >= 0.0) || !(gradient_tolerance >= 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit: tolerances must be >= 0");
  if (!(initial_damping > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.initial_damping must be > 0");
  if (!(hypothesis_misfit >= 0.0) || !(hypothesis_completed_misfit >= 0.0) ||
      !(hypothesis_noise_floor >= 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit: hypothesis misfits must be >= 0");
  if (work_budget < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.work_budget must be >= 1");
  if (!(max_centre_shift > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.max_centre_shift must be > 0");
  return Status::Ok();
}

namespace {

// The logarithms and powers of the inside-outside function at one point (fitter.cpp's
// header comment): lx = log|x/a1| (clamped), X = (|x|/a1)^(2/e2), ..., lF = log F, and the
// residual kind's power of F (Radial: F^(-e1/2); Solina: F^e1; Authors: F^(e1/2)).
struct PointLogs {
  double lx, ly, lz, X, Y, Z, lS, W, lF, power;
};

// Point b's logs as the batched kernels left them in L.
PointLogs LogsAt(const fit_internal::LogBatch& L, int b) {
  return {L.x[b], L.y[b], L.z[b], L.X[b], L.Y[b], L.Z[b], L.lS[b], L.W[b], L.lF[b], L.power[b]};
}

// The exponent of F in `power`, per residual kind.
double PowerExponent(FitResidual kind, double e1) {
  switch (kind) {
    case FitResidual::kRadial:
      return -0.5 * e1;
    case FitResidual::kSolina:
      return e1;
    case FitResidual::kAuthors:
      break;
  }
  return 0.5 * e1;
}

}  // namespace

// The batch of PointLogs over n points in structure-of-arrays form (LogBatch, in the
// header beside CostBlock, which keeps them between a cost and its Jacobian): the transcendental
// functions, which are most of a point's cost, in loops the compiler vectorises through
// glibc's vector math library (libmvec). target_clones builds the loops twice, for AVX2
// and for the baseline, and the dynamic loader picks one for the CPU at start.
namespace fit_internal {

// The residuals and Jacobian rows of a LogBatch's points, also structure-of-arrays: p_S
// in, r and the 11 columns out (ComputeRows), then J^T W J and J^T W r over the batch
// (Accumulate). `near_axis` marks the points the vector formulas do not cover (a
// coordinate within kNearAxis of its semi-axis from an axis, or the centre): their rows
// are recomputed through the log domain (ResidualFromLogs).
struct RowBatch {
  static constexpr int kSize = LogBatch::kSize;
  alignas(32) double px[kSize], py[kSize], pz[kSize];
  alignas(32) double r[kSize], w[kSize], near_axis[kSize];
  alignas(32) double j[kFitParameterCount][kSize];
  alignas(32) double wj[kFitParameterCount][kSize];
};

// The residual kind as coefficients of one form: with m = |p| (or 1 without the ray term),
// h = sign m K (P - 1), dh/d(ln F) = c e1 m K P, dh/de1 = c ln F m K P, dh/da_i = ha h / a_i,
// and along p the ray term sign K (P - 1) p / |p|; P = F^(power exponent).
struct ResidualForm {
  double sign, unit, c, ha, ray;
};

}  // namespace fit_internal

}  // namespace sqgrasp

// The vector variants of log and exp in glibc's libmvec (what <math.h> declares under
// -ffast-math, which the fitter does not use: it needs NaN and infinity semantics).
// GCC's attribute; clang (the sanitizer and fuzz builds) keeps the scalar calls.
#if defined(__GNUC__) && !defined(__clang__)
extern "C" {
__attribute__((simd("notinbranch"))) double log(double) noexcept;
__attribute__((simd("notinbranch"))) double exp(double) noexcept;
}
#endif

namespace sqgrasp {
namespace fit_internal {

// True when the `count` floats are all finite (a cloud's coordinates, read as one array).
static_assert(sizeof(Point3f) == 3 * sizeof(float), "Point3f is three packed floats");
__attribute__((target_clones("avx2", "default"))) bool AllFinite(const float* f, int count) {
  int bad = 0;
#pragma omp simd reduction(| : bad)
  for (int i = 0; i < count; ++i)
    bad |= std::abs(f[i]) <= std::numeric_limits<float>::max() ? 0 : 1;
  return bad == 0;
}

// The points x, y, z [0, n) in S (p_S = R_SO (p_O - t_OS)) into the block's px, py, pz and
// its logarithms' inputs, with Eigen's operations in Eigen's order for Matrix3d *
// Vector3d (rows 0 and 1 summed left to right, row 2 as c0 + (c1 + c2)), so that the
// points are those of the per-point product. Returns how many lie within kMinPointRadius
// of the centre (they carry no ray: EvaluateCost drops them).
__attribute__((target_clones("avx2", "default"))) int TransformBlock(
    const double* x, const double* y, const double* z, int n, const double* R_SO,
    const double* t_OS, CostBlock* B) {
  const double r00 = R_SO[0], r10 = R_SO[1], r20 = R_SO[2];  // column-major
  const double r01 = R_SO[3], r11 = R_SO[4], r21 = R_SO[5];
  const double r02 = R_SO[6], r12 = R_SO[7], r22 = R_SO[8];
  const double tx = t_OS[0], ty = t_OS[1], tz = t_OS[2];
  int near_centre = 0;
#pragma omp simd reduction(+ : near_centre)
  for (int i = 0; i < n; ++i) {
    const double dx = x[i] - tx, dy = y[i] - ty, dz = z[i] - tz;
    const double qx = (r00 * dx + r01 * dy) + r02 * dz;
    const double qy = (r10 * dx + r11 * dy) + r12 * dz;
    const double qz = r20 * dx + (r21 * dy + r22 * dz);
    B->logs.x[i] = B->px[i] = qx;
    B->logs.y[i] = B->py[i] = qy;
    B->logs.z[i] = B->pz[i] = qz;
    near_centre += (qx * qx + qy * qy) + qz * qz < kMinPointRadius * kMinPointRadius ? 1 : 0;
  }
  return near_centre;
}

__attribute__((target_clones("avx2", "default"))) void ComputeLogs(LogBatch* b, int n, double a1,
                                                                   double a2, double a3, double p2,
                                                                   double q2, double r21,
                                                                   double power_exponent) {
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    const double lx = log(std::max(std::abs(b->x[i]) / a1, kTiny));
    const double ly = log(std::max(std::abs(b->y[i]) / a2, kTiny));
    const double lz = log(std::max(std::abs(b->z[i]) / a3, kTiny));
    const double X = exp(p2 * lx), Y = exp(p2 * ly), Z = exp(q2 * lz);
    const double S = X + Y;
    const double lS = log(std::max(S, kTiny));
    const double W = exp(r21 * lS);
    const double lF = log(std::max(W + Z, kTiny));
    b->x[i] = lx;
    b->y[i] = ly;
    b->z[i] = lz;
    b->X[i] = X;
    b->Y[i] = Y;
    b->Z[i] = Z;
    b->lS[i] = lS;
    b->W[i] = W;
    b->lF[i] = lF;
    b->power[i] = exp(std::min(power_exponent * lF, kMaxExp));
  }
}

// The residuals of a block's points and which are near an axis (the ones ComputeRows'
// formulas do not cover), with the same operations as ComputeRows, so that a cost
// evaluated here is the cost of the rows ComputeRows gives at the same points.
__attribute__((target_clones("avx2", "default"))) void ComputeResiduals(CostBlock* B, int n,
                                                                        const SuperquadricShape& s,
                                                                        const ResidualForm& form) {
  const double near1 = kNearAxis * s.a.x(), near2 = kNearAxis * s.a.y(),
               near3 = kNearAxis * s.a.z();
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    const double x = B->px[i], y = B->py[i], z = B->pz[i];
    const double rn = std::sqrt(x * x + y * y + z * z);
    const double P = B->logs.power[i];
    const double m = form.ray * rn + (1.0 - form.ray);
    const double base = m * form.unit;
    const double h = form.sign * base * (P - 1.0);
    const double ax = std::abs(x), ay = std::abs(y), az = std::abs(z);
    B->near_axis[i] =
        (ax < near1) || (ay < near2) || (az < near3) || (rn < kMinPointRadius) ? 1.0 : 0.0;
    B->r[i] = h;
  }
}

__attribute__((target_clones("avx2", "default"))) void ComputeRows(const LogBatch* L, RowBatch* R,
                                                                   int n,
                                                                   const SuperquadricShape& s,
                                                                   const ResidualForm& form) {
  const double a1 = s.a.x(), a2 = s.a.y(), a3 = s.a.z(), e1 = s.e1, e2 = s.e2;
  const double p2 = 2.0 / e2, q2 = 2.0 / e1, r21 = e2 / e1;
  const double ia1 = 1.0 / a1, ia2 = 1.0 / a2, ia3 = 1.0 / a3, ie1 = 1.0 / e1;
  const double near1 = kNearAxis * a1, near2 = kNearAxis * a2, near3 = kNearAxis * a3;
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    const double x = R->px[i], y = R->py[i], z = R->pz[i];
    const double rn = std::sqrt(x * x + y * y + z * z);
    const double lx = L->x[i], ly = L->y[i], lz = L->z[i];
    const double X = L->X[i], Y = L->Y[i], Z = L->Z[i], lS = L->lS[i], W = L->W[i];
    const double lF = L->lF[i], P = L->power[i];
    const double iF = 1.0 / std::max(W + Z, kTiny), iS = 1.0 / std::max(X + Y, kTiny);
    const double wF = W * iF, zF = Z * iF, xS = X * iS, yS = Y * iS;
    const double m = form.ray * rn + (1.0 - form.ray);
    const double base = m * form.unit;
    const double h = form.sign * base * (P - 1.0);
    const double cF = form.c * e1 * base * P;
    const double he1 = form.c * lF * base * P;
    const double ha = form.ha * h;
    const double hp = form.ray * form.sign * form.unit * (P - 1.0);
    const double ax = std::abs(x), ay = std::abs(y), az = std::abs(z);
    R->near_axis[i] =
        (ax < near1) || (ay < near2) || (az < near3) || (rn < kMinPointRadius) ? 1.0 : 0.0;
    // d(ln F)/dp away from the axes: (2/e1) (W/F) (X/S) / x and (2/e1) (Z/F) / z.
    const double gx = std::copysign(q2 * wF * xS / std::max(ax, kTiny), x);
    const double gy = std::copysign(q2 * wF * yS / std::max(ay, kTiny), y);
    const double gz = std::copysign(q2 * zF / std::max(az, kTiny), z);
    const double ray = hp / std::max(rn, kMinPointRadius);
    const double dx = cF * gx + ray * x, dy = cF * gy + ray * y, dz = cF * gz + ray * z;
    R->r[i] = h;
    R->j[kA1][i] = -cF * q2 * wF * xS * ia1 + ha * ia1;
    R->j[kA2][i] = -cF * q2 * wF * yS * ia2 + ha * ia2;
    R->j[kA1 + 2][i] = -cF * q2 * zF * ia3 + ha * ia3;
    R->j[kE1][i] = -cF * (r21 * wF * lS + q2 * zF * lz) * ie1 + he1;
    R->j[kE2][i] = cF * wF * (lS - p2 * (xS * lx + yS * ly)) * ie1;
    R->j[kT][i] = -dx;
    R->j[kT + 1][i] = -dy;
    R->j[kT + 2][i] = -dz;
    // dh/dw = d x p.
    R->j[kW][i] = dy * z - dz * y;
    R->j[kW + 1][i] = dz * x - dx * z;
    R->j[kW + 2][i] = dx * y - dy * x;
  }
}

// Dot products of `a` with the K columns b[0, K) over [0, n), each added to *out[k], as
// GCC's `omp simd reduction(+)` loop computes one with L lanes (the code this replaces,
// so the same sums to the bit): lane l sums the products of the elements i = l mod L of
// the vector part in order, lane 0 then the remainder in order, and the lanes are added
// to 0 from the first. The K dot products share each load of `a` (a register block).
typedef double Lanes2 __attribute__((vector_size(2 * sizeof(double))));
typedef double Lanes4 __attribute__((vector_size(4 * sizeof(double))));
template <int L>
struct LanesOf {
  using Type = Lanes2;
};
template <>
struct LanesOf<4> {
  using Type = Lanes4;
};

template <int L, int K>
__attribute__((always_inline)) inline void LaneDots(const double* a, const double* const* b, int n,
                                                    double* const* out) {
  using Lanes = typename LanesOf<L>::Type;
  static_assert(sizeof(Lanes) == L * sizeof(double));
  Lanes acc[K];
#pragma GCC unroll 4
  for (int k = 0; k < K; ++k) acc[k] = Lanes{};
  const int vector_end = n - n % L;
  for (int i = 0; i < vector_end; i += L) {
    Lanes va;
    __builtin_memcpy(&va, a + i, sizeof va);
#pragma GCC unroll 4
    for (int k = 0; k < K; ++k) {
      Lanes vb;
      __builtin_memcpy(&vb, b[k] + i, sizeof vb);
      acc[k] += va * vb;
    }
  }
  for (int k = 0; k < K; ++k) {
    double lane0 = acc[k][0];
    for (int i = vector_end; i < n; ++i) lane0 += a[i] * b[k][i];
    double sum = 0.0 + lane0;
    for (int l = 1; l < L; ++l) sum += acc[k][l];
    *out[k] += sum;
  }
}

// J^T W J and J^T W r of the batch over the parameters moving[0, P) only (the others a
// solve does not read), added to JtJ (11 x 11, row-major, entries (c, d) with c listed
// before or with d) and Jtr, L lanes per dot product (LaneDots).
// With `unit_weights` (every w is 1, so w j = j exactly) the rows are their own weighted rows.
template <int L>
__attribute__((always_inline)) inline void AccumulateLanes(RowBatch* R, int n, const int* moving,
                                                           int P, bool unit_weights, double* JtJ,
                                                           double* Jtr) {
  if (!unit_weights) {
    for (int a = 0; a < P; ++a) {
      const int c = moving[a];
      for (int i = 0; i < n; ++i) R->wj[c][i] = R->w[i] * R->j[c][i];
    }
  }
  for (int a = 0; a < P; ++a) {
    const int c = moving[a];
    const double* wj = unit_weights ? R->j[c] : R->wj[c];
    // Row c's columns d = moving[a, P), then J^T r's entry: P - a + 1 dot products.
    const double* columns[kFitParameterCount + 1];
    double* out[kFitParameterCount + 1];
    int count = 0;
    for (int b = a; b < P; ++b) {
      columns[count] = R->j[moving[b]];
      out[count++] = &JtJ[c * kFitParameterCount + moving[b]];
    }
    columns[count] = R->r;
    out[count++] = &Jtr[c];
    int k = 0;
    for (; k + 4 <= count; k += 4) LaneDots<L, 4>(wj, columns + k, n, out + k);
    switch (count - k) {
      case 3:
        LaneDots<L, 3>(wj, columns + k, n, out + k);
        break;
      case 2:
        LaneDots<L, 2>(wj, columns + k, n, out + k);
        break;
      case 1:
        LaneDots<L, 1>(wj, columns + k, n, out + k);
        break;
      default:
        break;
    }
  }
}

// The baseline and the AVX2 build of AccumulateLanes (function multiversioning: the
// dynamic loader picks one for the CPU), with the lane counts of their vectors.
__attribute__((target("default"))) void Accumulate(RowBatch* R, int n, const int* moving, int P,
                                                   bool unit_weights, double* JtJ, double* Jtr) {
  AccumulateLanes<2>(R, n, moving, P, unit_weights, JtJ, Jtr);
}
__attribute__((target("avx2"))) void Accumulate(RowBatch* R, int n, const int* moving, int P,
                                                bool unit_weights, double* JtJ, double* Jtr) {
  AccumulateLanes<4>(R, n, moving, P, unit_weights, JtJ, Jtr);
}

}  // namespace fit_internal

namespace {

// The residual kind as ComputeRows' coefficients; `unit` = MetreInResidualUnits(kind, s).
fit_internal::ResidualForm FormOf(FitResidual kind, const SuperquadricShape& s, double unit) {
  switch (kind) {
    case FitResidual::kRadial:
      return {-1.0, 1.0, 0.5, 0.0, 1.0};
    case FitResidual::kSolina:
      return {1.0, std::sqrt(s.a.x() * s.a.y() * s.a.z()), 1.0, 0.5, 0.0};
    case FitResidual::kAuthors:
      break;
  }
  return {1.0, unit, 0.5, 0.25, 1.0};
}

// The residual of one point and its Jacobian row (FitPointResidual) from its PointLogs;
// `unit` = MetreInResidualUnits(kind, s), the same for every point.
double ResidualFromLogs(FitResidual kind, const SuperquadricShape& s, double unit,
                        const Eigen::Vector3d& p, const PointLogs& L, FitJacobianRow* J) {
  const double a1 = s.a.x(), a2 = s.a.y(), a3 = s.a.z(), e1 = s.e1, e2 = s.e2;
  const double p2 = 2.0 / e2, q2 = 2.0 / e1, r21 = e2 / e1;
  const double lx = L.lx, ly = L.ly, lz = L.lz, X = L.X, Y = L.Y, Z = L.Z;
  const double S = X + Y;
  const double lS = L.lS;
  const double W = L.W;
  const double F = W + Z;
  const double lF = L.lF;
  const double Fs = std::max(F, kTiny), Ss = std::max(S, kTiny);
  const double wF = W / Fs, zF = Z / Fs, xS = X / Ss, yS = Y / Ss;
  const double rn = p.norm();

  // h(|p|, ln F, e1, a): cF = dh/d(ln F); explicit partials in e1, a_i and along p.
  double h = 0.0, cF = 0.0, he1 = 0.0, ha = 0.0, hp = 0.0;  // ha: dh/da_i = ha / a_i
  switch (kind) {
    case FitResidual::kRadial: {
      const double G = L.power;  // F^(-e1/2) = 1 / t, t = radial scale of p
      h = rn * (1.0 - G);
      cF = 0.5 * e1 * rn * G;
      he1 = 0.5 * lF * rn * G;
      hp = 1.0 - G;  // times p / |p|
      break;
    }
    case FitResidual::kSolina: {
      const double V = std::sqrt(a1 * a2 * a3);
      const double T2 = L.power;  // F^e1
      h = V * (T2 - 1.0);
      cF = V * e1 * T2;
      he1 = V * T2 * lF;
      ha = 0.5 * h;
      break;
    }
    case FitResidual::kAuthors: {
      const double K = unit;
      const double t = L.power;  // F^(e1/2)
      h = rn * (t - 1.0) * K;
      cF = 0.5 * e1 * rn * t * K;
      he1 = 0.5 * lF * rn * t * K;
      ha = 0.25 * h;
      hp = (t - 1.0) * K;
      break;
    }
  }
  if (J == nullptr) return h;

  // d(ln F)/d(shape).
  const double dA1 = -q2 * wF * xS / a1;
  const double dA2 = -q2 * wF * yS / a2;
  const double dA3 = -q2 * zF / a3;
  const double dE1 = -(r21 * wF * lS + q2 * zF * lz) / e1;
  const double dE2 = wF * (lS - p2 * (xS * lx + yS * ly)) / e1;
  // d(ln F)/dp: (2/e1) (W/F) (X/S) / x, evaluated as one exponent so that the limits on
  // the axes (0, not 0 * inf) come out right.
  const double lWF = r21 * lS - lF;
  // Away from the axes (u >= kNearAxis) the plain ratios are safe and save an exp each.
  auto axis_term = [&](double l, double coord, double a, double ratio) {
    if (coord == 0.0) return 0.0;
    const double u = std::abs(coord) / a;
    const double mag = u >= kNearAxis ? q2 * wF * ratio / std::abs(coord)
                                      : q2 / a * ClampedExp(lWF + (p2 - 1.0) * l - lS);
    return coord > 0.0 ? mag : -mag;
  };
  Eigen::Vector3d grad_lnF(axis_term(lx, p.x(), a1, xS), axis_term(ly, p.y(), a2, yS), 0.0);
  if (p.z() != 0.0) {
    const double u = std::abs(p.z()) / a3;
    const double mag = u >= kNearAxis
                           ? q2 * zF / std::abs(p.z())
                           : q2 / a3 * ClampedExp((q2 - 1.0) * lz - lF);  // (2/e1) (Z/F) / z
    grad_lnF.z() = p.z() > 0.0 ? mag : -mag;
  }

  (*J)(kA1 + 0) = cF * dA1 + ha / a1;
  (*J)(kA1 + 1) = cF * dA2 + ha / a2;
  (*J)(kA1 + 2) = cF * dA3 + ha / a3;
  (*J)(kE1) = cF * dE1 + he1;
  (*J)(kE2) = cF * dE2;
  Eigen::Vector3d d = cF * grad_lnF;  // dh/dp_S
  if (hp != 0.0 && rn > 0.0) d += (hp / rn) * p;
  // p_S = Exp(-w) (p_S - dt): dp/d(dt) = -I, dp/dw_k = p x e_k, so dh/dw = d x p.
  J->segment<3>(kT) = -d;
  J->segment<3>(kW) = d.cross(p);
  return h;
}

}  // namespace

double FitPointResidual(FitResidual kind, const SuperquadricShape& s, const Eigen::Vector3d& p,
                        FitJacobianRow* J) {
  // The fitter's own path: the batched logarithms and rows (a batch of one point), and the
  // log-domain form for the points near an axis.
  fit_internal::LogBatch batch;
  fit_internal::RowBatch rows;
  batch.x[0] = rows.px[0] = p.x();
  batch.y[0] = rows.py[0] = p.y();
  batch.z[0] = rows.pz[0] = p.z();
  const double unit = MetreInResidualUnits(kind, s);
  fit_internal::ComputeLogs(&batch, 1, s.a.x(), s.a.y(), s.a.z(), 2.0 / s.e2, 2.0 / s.e1,
                            s.e2 / s.e1, PowerExponent(kind, s.e1));
  const PointLogs L{batch.x[0], batch.y[0],  batch.z[0], batch.X[0],  batch.Y[0],
                    batch.Z[0], batch.lS[0], batch.W[0], batch.lF[0], batch.power[0]};
  if (J == nullptr) return ResidualFromLogs(kind, s, unit, p, L, nullptr);
  fit_internal::ComputeRows(&batch, &rows, 1, s, FormOf(kind, s, unit));
  if (rows.near_axis[0] != 0.0) return ResidualFromLogs(kind, s, unit, p, L, J);
  for (int c = 0; c < kFitParameterCount; ++c) (*J)(c) = rows.j[c][0];
  return rows.r[0];
}

SuperquadricFitter::SuperquadricFitter(const FitOptions& options, int max_points)
    : options_(options), max_points_(std::max(max_points, 0)) {
  const int n = std::max(1, std::min(options_.point_budget, std::max(max_points_, 1)));
  p_O_.resize(static_cast<std::size_t>(n));
  cost_blocks_.resize(static_cast<std::size_t>((n + fit_internal::LogBatch::kSize - 1) /
                                               fit_internal::LogBatch::kSize));
  p_coarse_.resize(static_cast<std::size_t>(std::clamp(options_.coarse_points, 1, n)));
  soa_O_.resize(3 * p_O_.size());
  soa_coarse_.resize(3 * p_coarse_.size());
  for (int k = 0; k < kFitShapeParameterCount; ++k) mode_parameters_[num_mode_parameters_++] = k;
  if (options_.mode == FitMode::kShapeYaw) {
    for (int k = kT; k < kT + 3; ++k) mode_parameters_[num_mode_parameters_++] = k;
    mode_parameters_[num_mode_parameters_++] = kYaw;
  } else if (options_.mode == FitMode::kFull) {
    for (int k = kT; k < kT + 6; ++k) mode_parameters_[num_mode_parameters_++] = k;
  }
}

Status SuperquadricFitter::Fit(const Point3f* points_F, int n, const RigidTransform& X_FO,
                               FitResult* result, const Plane* support_F, int visible) {
  if (result == nullptr) return Status::Error(StatusCode::kInvalidArgument, "fit: result is null");
  *result = FitResult{};
  work_used_ = 0;
  Eigen::Vector3d a_O;
  Status status = CheckInput(points_F, n, X_FO, support_F);
  if (status.ok()) status = PreparePoints(points_F, n, X_FO, support_F, visible);
  if (status.ok()) status = InitialAxes(&a_O);
  if (!status.ok()) {
    result->status = status;
    return status;
  }
  centre_limit_ = options_.max_centre_shift * a_O.maxCoeff();
  // No semi-axis longer than the object's largest measured extent (a semi-axis is half a
  // width, so this leaves a factor of two for what the camera did not see).
  {
    Eigen::Vector3d lo = p_O_[0], hi = p_O_[0];
    for (int i = 1; i < n_used_; ++i) {
      lo = lo.cwiseMin(p_O_[static_cast<std::size_t>(i)]);
      hi = hi.cwiseMax(p_O_[static_cast<std::size_t>(i)]);
    }
    axis_limit_ = std::clamp((hi - lo).maxCoeff(), options_.min_axis, options_.max_axis);
    a_O = a_O.cwiseMin(axis_limit_);
  }
  a_initial_O_ = a_O;
  cover_ready_ = false;
  completed_uncovered_ = -1.0;
  if (has_viewpoint_) viewpoint_O_ = X_FO.inverse() * viewpoint_F_;

  Candidate best = RunStarts(a_O, result);
  if (!best.found) {
    result->status = Status::Error(
        StatusCode::kNotConverged,
        "fit: no start gave a finite fit within the centre limit (%d starts)", result->starts);
    return result->status;
  }
  if (options_.switching) {
    TrySwitched(&best, result);
  } else {
    CheckDiamond(&best, result);
  }
  TryHypotheses(&best, result);
  RefineOnVisible(&best, result);
  WriteResult(best, X_FO, result);
  return result->status;
}

Status SuperquadricFitter::CheckInput(const Point3f* points_F, int n, const RigidTransform& X_FO,
                                      const Plane* support_F) const {
  if (Status v = options_.Validate(); !v.ok()) return v;
  if (n < 0 || (n > 0 && points_F == nullptr))
    return Status::Error(StatusCode::kInvalidArgument, "fit: %d points at %p", n,
                         static_cast<const void*>(points_F));
  if (n > max_points_)
    return Status::Error(StatusCode::kCapacityExceeded, "fit: %d points, capacity %d", n,
                         max_points_);
  if (!X_FO.matrix().allFinite() || !IsRotation(X_FO.linear(), kRotationTolerance))
    return Status::Error(StatusCode::kInvalidArgument,
                         "fit: initial pose is not a rigid transform");
  if (support_F != nullptr && options_.support_weight > 0.0 &&
      (!support_F->n.allFinite() || !std::isfinite(support_F->d) ||
       std::abs(support_F->n.norm() - 1.0) > kUnitNormalTolerance))
    return Status::Error(StatusCode::kInvalidArgument,
                         "fit: support plane is not a unit-normal plane");
  return Status::Ok();
}

Status SuperquadricFitter::PreparePoints(const Point3f* points_F, int n, const RigidTransform& X_FO,
                                         const Plane* support_F, int visible) {
  has_support_ = support_F != nullptr && options_.support_weight > 0.0;
  if (has_support_) {
    support_n_O_ = X_FO.linear().transpose() * support_F->n;
    support_d_O_ = support_F->n.dot(X_FO.translation()) + support_F->d;
  }

  int finite = n;
  if (n > 0 && !fit_internal::AllFinite(points_F[0].data(), 3 * n)) {
    finite = 0;
    for (int i = 0; i < n; ++i) finite += IsFinite(points_F[i]) ? 1 : 0;
  }
  const int need = num_mode_parameters_ + 1;
  if (finite < need)
    return Status::Error(StatusCode::kDegenerate, "fit: %d finite points, need at least %d", finite,
                         need);

  // Deterministic, evenly strided subsample of the finite points (visible and mirrored
  // halves are both covered because the stride runs over the whole array).
  const int budget = static_cast<int>(p_O_.size());
  n_used_ = std::min(finite, budget);
  const RigidTransform X_OF = X_FO.inverse();
  n_visible_used_ = 0;
  if (finite == n) {
    // Every point finite (the usual cloud): the k-th pick is point k n / n_used_ itself,
    // without walking the whole cloud.
    for (int k = 0; k < n_used_; ++k) {
      const int i = static_cast<int>(static_cast<long>(k) * n / n_used_);
      p_O_[static_cast<std::size_t>(k)] = X_OF * points_F[i].cast<double>();
      if (i < visible) ++n_visible_used_;
    }
  } else {
    int j = 0, k = 0;
    long next = 0;
    for (int i = 0; i < n && k < n_used_; ++i) {
      if (!IsFinite(points_F[i])) continue;
      if (j == next) {
        p_O_[static_cast<std::size_t>(k)] = X_OF * points_F[i].cast<double>();
        if (i < visible) ++n_visible_used_;
        ++k;
        next = static_cast<long>(k) * finite / n_used_;
      }
      ++j;
    }
  }
  // The coarse subsample: every k-th of p_O_, so that its seen points come first too.
  n_coarse_ = options_.coarse_points > kFitParameterCount
                  ? std::min(n_used_, static_cast<int>(p_coarse_.size()))
                  : n_used_;
  n_coarse_visible_ = 0;
  if (n_coarse_ < n_used_) {
    for (int c = 0; c < n_coarse_; ++c) {
      const int i = static_cast<int>(static_cast<long>(c) * n_used_ / n_coarse_);
      p_coarse_[static_cast<std::size_t>(c)] = p_O_[static_cast<std::size_t>(i)];
      if (i < n_visible_used_) ++n_coarse_visible_;
    }
  }
  // The same points as coordinate arrays, for the cost's vector loops (TransformBlock).
  auto to_arrays = [](const std::vector<Eigen::Vector3d>& p, int count, std::vector<double>* soa) {
    const std::size_t stride = p.size();
    for (int i = 0; i < count; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      (*soa)[k] = p[k].x();
      (*soa)[stride + k] = p[k].y();
      (*soa)[2 * stride + k] = p[k].z();
    }
  };
  to_arrays(p_O_, n_used_, &soa_O_);
  if (n_coarse_ < n_used_) to_arrays(p_coarse_, n_coarse_, &soa_coarse_);
  return Status::Ok();
}

Status SuperquadricFitter::InitialAxes(Eigen::Vector3d* a_O) const {
  // Shape statistics in O: mean, covariance, extents.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int i = 0; i < n_used_; ++i) {
    const Eigen::Vector3d& p = p_O_[static_cast<std::size_t>(i)];
    mean += p;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  mean /= n_used_;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n_used_; ++i) {
    const Eigen::Vector3d d = p_O_[static_cast<std::size_t>(i)] - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= n_used_;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  const Eigen::Vector3d lambda = eig.eigenvalues().cwiseMax(0.0);  // ascending
  // Degenerate: all points at one spot (largest spread under 1 mm) or on a line (second
  // spread under 1 mm while the largest is not).
  if (!(std::sqrt(lambda(2)) >= kMinSpread))
    return Status::Error(StatusCode::kDegenerate, "fit: points span %.2g m, need >= 1 mm",
                         std::sqrt(lambda(2)));
  if (!(std::sqrt(lambda(1)) >= kMinSpread))
    return Status::Error(StatusCode::kDegenerate,
                         "fit: points are collinear (second spread %.2g m, need >= 1 mm)",
                         std::sqrt(lambda(1)));

  if (options_.init == FitInit::kCovariance) {
    // Match each eigenvector to the O axis it is closest to; sqrt(3 lambda) is the
    // semi-axis of a uniform solid or sphere surface with that variance.
    a_O->setConstant(options_.min_axis);
    bool used[3] = {false, false, false};
    for (int e = 2; e >= 0; --e) {
      int best = -1;
      for (int ax = 0; ax < 3; ++ax)
        if (!used[ax] && (best < 0 || std::abs(eig.eigenvectors()(ax, e)) >
                                          std::abs(eig.eigenvectors()(best, e))))
          best = ax;
      used[best] = true;
      (*a_O)(best) = std::sqrt(3.0 * lambda(e));
    }
  } else {
    *a_O = 0.5 * (hi - lo);
  }
  *a_O = a_O->cwiseMax(options_.min_axis).cwiseMin(options_.max_axis);
  return Status::Ok();
}

SuperquadricFitter::Problem SuperquadricFitter::CompletedCloudProblem(FitSolve solve) const {
  Problem problem;
  problem.solve = solve;
  problem.moving = mode_parameters_;
  problem.num_moving = num_mode_parameters_;
  problem.support_contact = has_support_;
  problem.points = p_O_.data();
  problem.x = soa_O_.data();
  problem.y = problem.x + p_O_.size();
  problem.z = problem.y + p_O_.size();
  problem.num_points = n_used_;
  problem.num_visible = n_visible_used_;
  return problem;
}

SuperquadricFitter::Problem SuperquadricFitter::CoarseProblem(FitSolve solve) const {
  Problem problem = CompletedCloudProblem(solve);
  if (n_coarse_ < n_used_) {
    problem.points = p_coarse_.data();
    problem.x = soa_coarse_.data();
    problem.y = problem.x + p_coarse_.size();
    problem.z = problem.y + p_coarse_.size();
    problem.num_points = n_coarse_;
    problem.num_visible = n_coarse_visible_;
  }
  return problem;
}

bool SuperquadricFitter::Sane(const State& s, double cost) const {
  return std::isfinite(cost) && s.t_OS.norm() <= centre_limit_ && s.shape.a.allFinite() &&
         s.R_OS.allFinite();
}

void SuperquadricFitter::Consider(const Problem& problem, State s, int max_iterations,
                                  Candidate* best, FitResult* result) const {
  const FitSolveSummary summary = Solve(problem, max_iterations, &s);
  result->iterations += summary.iterations;
  result->starts += 1;
  if (Sane(s, summary.final_cost) &&
      (!best->found || summary.final_cost < best->summary.final_cost)) {
    best->state = s;
    best->summary = summary;
    best->num_points = problem.num_points;
    best->found = true;
  }
}

SuperquadricFitter::Candidate SuperquadricFitter::RunStarts(const Eigen::Vector3d& a_O,
                                                            FitResult* result) const {
  const Problem problem = CompletedCloudProblem(FitSolve::kStart);
  const bool multi = options_.exponent_starts * options_.axis_permutations > 1 &&
                     options_.start_iterations < options_.max_iterations;
  const int start_iterations = multi ? options_.start_iterations : options_.max_iterations;
  auto start_state = [&](int perm, double e1, double e2) {
    State s;
    s.R_OS = Permutation(perm);
    s.t_OS.setZero();
    for (int c = 0; c < 3; ++c) s.shape.a(c) = a_O((c + perm) % 3);
    s.shape.e1 = e1;
    s.shape.e2 = e2;
    return s;
  };
  Candidate best;
  for (int perm = 0; perm < options_.axis_permutations; ++perm) {
    for (int k = 0; k < options_.exponent_starts; ++k) {
      const auto& e = FitOptions::kStartExponents[static_cast<std::size_t>(k)];
      Consider(problem, start_state(perm, e[0], e[1]), start_iterations, &best, result);
    }
  }
  // With several starts, each ran a short budget; the best one continues to convergence.
  auto continue_best = [&](Candidate* c) {
    State s = c->state;
    const FitSolveSummary more =
        Solve(problem, options_.max_iterations - options_.start_iterations, &s);
    result->iterations += more.iterations;
    if (Sane(s, more.final_cost) && more.final_cost <= c->summary.final_cost) {
      c->state = s;
      c->summary = Continued(c->summary, more);
    }
  };
  if (multi && best.found) continue_best(&best);
  return best;
}

double SuperquadricFitter::RmsRadial(const State& state, const Eigen::Vector3d* points,
                                     int num_points) const {
  // FitPointResidual's radial distance |p| (1 - F^(-e1/2)), the logarithms and powers of
  // a block of points at once (ComputeLogs).
  const Eigen::Matrix3d R_SO = state.R_OS.transpose();
  const SuperquadricShape& shape = state.shape;
  fit_internal::LogBatch batch;
  std::array<double, fit_internal::LogBatch::kSize> norm;
  double sum_sq = 0.0;
  for (int first = 0; first < num_points; first += fit_internal::LogBatch::kSize) {
    const int m = std::min(num_points - first, fit_internal::LogBatch::kSize);
    for (int b = 0; b < m; ++b) {
      const Eigen::Vector3d p_S = R_SO * (points[first + b] - state.t_OS);
      batch.x[b] = p_S.x();
      batch.y[b] = p_S.y();
      batch.z[b] = p_S.z();
      norm[static_cast<std::size_t>(b)] = p_S.norm();
    }
    fit_internal::ComputeLogs(&batch, m, shape.a.x(), shape.a.y(), shape.a.z(), 2.0 / shape.e2,
                              2.0 / shape.e1, shape.e2 / shape.e1,
                              PowerExponent(FitResidual::kRadial, shape.e1));
    for (int b = 0; b < m; ++b) {
      const double d = norm[static_cast<std::size_t>(b)] * (1.0 - batch.power[b]);
      sum_sq += d * d;
    }
  }
  return num_points > 0 ? std::sqrt(sum_sq / num_points) : 0.0;
}

void SuperquadricFitter::TrySwitched(Candidate* best, FitResult* result) const {
  const Problem problem = CompletedCloudProblem(FitSolve::kSwitched);
  const State base = best->state;
  const SuperquadricShape& b = base.shape;
  // Axes cycled with their exponents (z takes the old x, then the old y).
  for (int perm = 1; perm < FitOptions::kMaxAxisPermutations; ++perm) {
    State s = base;
    s.R_OS = base.R_OS * Permutation(perm);
    for (int c = 0; c < 3; ++c) s.shape.a(c) = b.a((c + perm) % 3);
    s.shape.e1 = b.e2;
    s.shape.e2 = b.e1;
    Consider(problem, s, options_.switch_iterations, best, result);
  }
  if (SimilarHorizontal(b)) {
    State s = base;
    TurnCrossSection(options_.min_axis, axis_limit_, &s.R_OS, &s.shape);
    Consider(problem, s, options_.switch_iterations, best, result);
  }
}

void SuperquadricFitter::CheckDiamond(Candidate* best, FitResult* result) const {
  // A square footprint fitted from a start whose yaw is off (or a round first guess) can
  // settle as a diamond: e2 near 2, 45 degrees turned, a local minimum. Its square
  // description is tried too; the lower cost stands.
  const State& fit = best->state;
  if (!options_.diamond_check || options_.mode == FitMode::kShape || !(fit.shape.e2 > kDiamondE2) ||
      !SimilarHorizontal(fit.shape) || !(std::abs(fit.R_OS(2, 2)) > kUprightCos))
    return;
  State s = fit;
  TurnCrossSection(options_.min_axis, axis_limit_, &s.R_OS, &s.shape);
  Consider(CompletedCloudProblem(FitSolve::kDiamondCheck), s, options_.switch_iterations, best,
           result);
}

Eigen::Matrix3d SuperquadricFitter::FootprintPrincipalAxes() const {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i = 0; i < n_used_; ++i) mean += p_O_[static_cast<std::size_t>(i)].head<2>();
  mean /= n_used_;
  double cxx = 0.0, cxy = 0.0, cyy = 0.0;
  for (int i = 0; i < n_used_; ++i) {
    const Eigen::Vector2d d = p_O_[static_cast<std::size_t>(i)].head<2>() - mean;
    cxx += d.x() * d.x();
    cxy += d.x() * d.y();
    cyy += d.y() * d.y();
  }
  const double yaw = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Eigen::Vector3d SuperquadricFitter::HalfExtents(const Eigen::Matrix3d& R_OS,
                                                const Eigen::Vector3d& t_OS) const {
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  for (int i = 0; i < n_used_; ++i)
    half =
        half.cwiseMax((R_OS.transpose() * (p_O_[static_cast<std::size_t>(i)] - t_OS)).cwiseAbs());
  return half.cwiseMax(options_.min_axis).cwiseMin(axis_limit_);
}

void SuperquadricFitter::TryHypotheses(Candidate* best, FitResult* result) const {
  if (!options_.orientation_hypotheses || options_.mode == FitMode::kShape) return;
  const State base = best->state;
  const double base_rms = RmsRadial(base, p_O_.data(), n_used_);
  // Explained to within hypothesis_completed_misfit (or the noise floor): no hypothesis.
  // Up to hypothesis_misfit the completed cloud is trusted and the hypotheses are fitted
  // to it; above, it is itself suspect (mirrored about a wrong centre or axis): with
  // enough seen points, the hypotheses fit those alone.
  const double mean_axis = base.shape.a.mean();
  const bool badly_explained = base_rms > options_.hypothesis_misfit * mean_axis;
  if (!badly_explained && !(base_rms > std::max(options_.hypothesis_noise_floor,
                                                options_.hypothesis_completed_misfit * mean_axis)))
    return;
  const bool on_visible =
      badly_explained && n_visible_used_ < n_used_ && n_coarse_visible_ > num_mode_parameters_ + 1;
  // The hypotheses, each from the ellipsoid with the points' half extents along its axes:
  // lying with S's z along O's x, along O's y (the starts' cyclic axis assignments), and
  // standing with S's x-y along the principal axes of the points' footprint (the
  // diagonals of a diamond, whose footprint rectangle follows an edge); the best fit's
  // cross-section turned 45 degrees about its vertical axis; on the seen points, the best
  // fit itself.
  const Eigen::Matrix3d R_OP = FootprintPrincipalAxes();
  std::array<State, 5> hypotheses;
  for (int h = 0; h < 3; ++h) {
    State& s = hypotheses[static_cast<std::size_t>(h)];
    s.R_OS = h < 2 ? Permutation(h + 1) : R_OP;
    s.t_OS = base.t_OS;
    s.shape.a = HalfExtents(s.R_OS, base.t_OS);
    s.shape.e1 = s.shape.e2 = 1.0;
  }
  hypotheses[3] = base;
  TurnCrossSection(options_.min_axis, axis_limit_, &hypotheses[3].R_OS, &hypotheses[3].shape);
  hypotheses[4] = base;
  const std::size_t count = on_visible ? 5 : 4;
  // Each on the coarse subsample; the lowest rms radial residual there is the winner.
  Problem coarse = CoarseProblem(FitSolve::kHypothesis);
  Problem fine = CompletedCloudProblem(FitSolve::kHypothesis);
  if (on_visible) {
    coarse.num_points = coarse.num_visible;
    fine.num_points = fine.num_visible;
  }
  double winner_rms = on_visible ? std::numeric_limits<double>::infinity()
                                 : RmsRadial(base, coarse.points, coarse.num_points);
  int winner = -1;
  FitSolveSummary winner_summary;
  // Every hypothesis solve (the starts and the winner's continuation) stops at this.
  const double cost_tolerance = std::max(options_.cost_tolerance, kHypothesisCostTolerance);
  for (std::size_t h = 0; h < count; ++h) {
    State& s = hypotheses[h];
    // On the seen points, a start still far above the misfit that the winner must reach to
    // continue after its first iterations is abandoned there.
    SolveControl control;
    control.cost_tolerance = cost_tolerance;
    if (on_visible) {
      control.check_iteration = kHypothesisCheckIteration;
      control.abandon_fraction = kHypothesisAbandonGateFactor * kHypothesisContinueFactor *
                                 options_.hypothesis_completed_misfit;
    }
    const FitSolveSummary summary =
        Solve(coarse, options_.hypothesis_iterations, &s, nullptr, &control);
    result->iterations += summary.iterations;
    result->starts += 1;
    if (control.abandoned || !Sane(s, summary.final_cost)) continue;
    const double rms = RmsRadial(s, coarse.points, coarse.num_points);
    if (rms < winner_rms) {
      winner_rms = rms;
      winner = static_cast<int>(h);
      winner_summary = summary;
    }
  }
  if (winner < 0) return;
  // On the seen points the winner must end explaining them to hypothesis_completed_misfit;
  // one that is still above kHypothesisContinueFactor times that on the coarse subsample
  // after its iterations does not get there (measured over bench_frames and the lying
  // family: 2 of 432 such winners stood), so it does not continue.
  if (on_visible && winner_rms > kHypothesisContinueFactor * options_.hypothesis_completed_misfit *
                                     hypotheses[static_cast<std::size_t>(winner)].shape.a.mean())
    return;
  // Free-space evidence, as for the refinement (refine_coverage): a winner whose
  // camera-facing surface the seen points leave uncovered on a share more than
  // kHypothesisCoverageMargin above the best fit's grew where the camera saw past the
  // object, and does not stand. On the seen points nothing else holds the unseen side (a
  // face is explained as well by any larger face containing it: mOSD's boxes became two to
  // three times as deep, wider than the gripper opens); on the completed cloud a lying
  // description can explain the mirrored guess a little better and still stand out of what
  // was seen. Checked on the winner that would stand and, on the seen points, already
  // before it continues there (its coarse solve had the same freedom; on the real clouds
  // most winners that fail fail there, and the continuation's work is saved). On the
  // completed cloud the coarse winner is not checked: its continuation can close the gap
  // (checking it there changed views of bench_fit's exponent range: 15 -> 14 cells).
  const bool covered_check = has_viewpoint_ && options_.refine_coverage;
  const double base_uncovered = covered_check ? UncoveredShare(base) : 0.0;
  // The refinement compares with the same share unless a winner stands (set there).
  if (covered_check) completed_uncovered_ = base_uncovered;
  if (covered_check && on_visible &&
      UncoveredShare(hypotheses[static_cast<std::size_t>(winner)]) >
          base_uncovered + kHypothesisCoverageMargin) {
    return;
  }
  // The winner continues on all the seen points, or on the whole completed cloud.
  State s = hypotheses[static_cast<std::size_t>(winner)];
  SolveControl fine_control;
  fine_control.cost_tolerance = cost_tolerance;
  const FitSolveSummary more = Solve(fine, options_.max_iterations, &s, nullptr, &fine_control);
  result->iterations += more.iterations;
  if (!Sane(s, more.final_cost)) return;
  // On the completed cloud the winner stands if it explains it better than the best fit; on
  // the seen points, if it explains them well (to hypothesis_completed_misfit: a shape that
  // no superquadric describes, such as a screwdriver, keeps the completed-cloud fit).
  const double fine_rms = RmsRadial(s, fine.points, fine.num_points);
  if (!on_visible && !(fine_rms < base_rms)) return;
  if (on_visible && !(fine_rms <= options_.hypothesis_completed_misfit * s.shape.a.mean())) return;
  // Free-space evidence, checked again on the winner that would stand.
  if (covered_check) {
    const double uncovered = UncoveredShare(s);
    if (uncovered > base_uncovered + kHypothesisCoverageMargin) return;
    completed_uncovered_ = uncovered;
  }
  best->state = s;
  best->summary = Continued(winner_summary, more);
  best->num_points = fine.num_points;
}

void SuperquadricFitter::RefineOnVisible(Candidate* best, FitResult* result) const {
  if (!options_.refine_visible || options_.mode == FitMode::kShape ||
      n_visible_used_ < num_mode_parameters_ + 1 || n_visible_used_ >= n_used_)
    return;
  Problem free = CompletedCloudProblem(FitSolve::kVisibleRefinement);
  if (options_.refine_mirrored_weight <= 0.0) {
    free.num_points = n_visible_used_;
  } else {
    free.mirrored_weight = options_.refine_mirrored_weight;
  }
  const State completed = best->state;
  // A round cross-section (upright, a1 ~ a2, e2 ~ 1: cans, cylinders, balls) is refined
  // as one: a2 = a1, e2 = 1. The front arc then fixes the centre and the radius, where a
  // free fit on the visible half can stretch an axis behind it.
  // Lying (S's z horizontal: a can on its side) the same holds about its horizontal axis.
  const SuperquadricShape& b = completed.shape;
  const bool upright = std::abs(completed.R_OS(2, 2)) > kUprightCos;
  const bool lying = std::abs(completed.R_OS(2, 2)) < kLyingCos;
  const bool round =
      options_.refine_round && (upright || lying) &&
      std::min(b.a.x(), b.a.y()) >= options_.round_axis_ratio * std::max(b.a.x(), b.a.y()) &&
      std::abs(b.e2 - 1.0) <= options_.round_max_e2_deviation;
  if (round) {
    // a2 follows a1 (Evaluate folds its column into a1's) and e2 stays 1, so those do not
    // move; upright, the yaw about S's z is not observable either (lying, the yaw about
    // the vertical turns the axis and moves).
    Problem tied = free;
    tied.solve = FitSolve::kRoundRefinement;
    tied.round_tie = true;
    tied.num_moving = 0;
    for (int k = 0; k < free.num_moving; ++k) {
      const int p = free.moving[k];
      if (p == kA2 || p == kE2 || (upright && p == kYaw)) continue;
      tied.moving[tied.num_moving++] = p;
    }
    State s = completed;
    s.shape.a.x() = s.shape.a.y() = 0.5 * (b.a.x() + b.a.y());
    s.shape.e2 = 1.0;
    if (Refine(tied, s, completed, best, result)) return;
  }
  Refine(free, completed, completed, best, result);
}

bool SuperquadricFitter::Refine(const Problem& problem, State s, const State& completed,
                                Candidate* best, FitResult* result) const {
  // The smaller horizontal extent of the completed-cloud fit: its axes projected on O's x-y.
  double min_h = std::numeric_limits<double>::infinity();
  for (int c = 0; c < 3; ++c)
    if (std::abs(completed.R_OS(2, c)) < kHorizontalCos)
      min_h = std::min(min_h, completed.shape.a(c));
  const double max_axis_change =
      problem.round_tie ? options_.round_max_axis_change : options_.refine_max_axis_change;
  auto plausible = [&](const State& r) {
    const Eigen::Vector3d shift = r.t_OS - completed.t_OS;
    const double change =
        (r.shape.a - completed.shape.a).cwiseQuotient(completed.shape.a).cwiseAbs().maxCoeff();
    return r.shape.a.allFinite() && r.R_OS.allFinite() &&
           std::hypot(shift.x(), shift.y()) <= options_.refine_max_shift * min_h &&
           change <= max_axis_change;
  };
  // In chunks, so that a fit growing behind the visible side is given up as soon as it
  // leaves the plausible region instead of after the whole budget.
  FitSolveSummary summary;
  bool ok = true;
  for (int done = 0; done < options_.refine_iterations && ok;) {
    const int chunk = std::min(kRefineChunk, options_.refine_iterations - done);
    int accepted = 0;
    const FitSolveSummary part = Solve(problem, chunk, &s, &accepted);
    summary = done == 0 ? part : Continued(summary, part);
    result->iterations += part.iterations;
    done += chunk;
    ok = std::isfinite(part.final_cost) && plausible(s);
    // Stopped before its budget (converged, or gave up at the damping limit): no more chunks.
    if (part.iterations < chunk) break;
    // Every step of the chunk was rejected (no parameter moved): the next chunk would start
    // from the same state with the same damping and reject the same steps.
    if (accepted == 0) break;
  }
  if (!ok) return false;
  if (has_viewpoint_ && options_.refine_coverage) {
    // The completed-cloud fit's share once per fit: the round and the free refinement
    // start from the same one.
    if (completed_uncovered_ < 0.0) completed_uncovered_ = UncoveredShare(completed);
    if (UncoveredShare(s) > completed_uncovered_ + options_.refine_coverage_margin) return false;
  }
  best->state = s;
  best->summary = summary;
  best->num_points = problem.num_points;
  result->refined = true;
  return true;
}

double SuperquadricFitter::UncoveredShare(const State& state) const {
  // The seen points' viewing directions, on the plane tangent to the unit sphere at their
  // mean direction, mark the cells of a grid whose cell is about a point spacing (their
  // footprint's area over their count, at least kMinCell); a surface sample is covered
  // when its direction falls in a marked cell or one next to it.
  constexpr double kMinCell = 0.002;      // rad, about a Kinect pixel at 525 px per rad
  constexpr double kAboveSupport = 0.01;  // m: lower samples the support hides or crops
  if (!cover_ready_) {
    cover_ready_ = true;
    cover_empty_ = true;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < n_visible_used_; ++i) {
      const Eigen::Vector3d d = p_O_[static_cast<std::size_t>(i)] - viewpoint_O_;
      const double len = d.norm();
      if (len > 0.0) mean += d / len;
    }
    if (!(mean.norm() > 0.0)) return 0.0;
    cover_axis_ = mean.normalized();
    cover_u_ = cover_axis_.unitOrthogonal();
    cover_w_ = cover_axis_.cross(cover_u_);
    double lo_u = std::numeric_limits<double>::infinity(), hi_u = -lo_u, lo_w = lo_u, hi_w = -lo_u;
    int n = 0;
    for (int i = 0; i < n_visible_used_; ++i) {
      Eigen::Vector2d t;
      if (!Tangent(p_O_[static_cast<std::size_t>(i)], &t)) continue;
      lo_u = std::min(lo_u, t.x());
      hi_u = std::max(hi_u, t.x());
      lo_w = std::min(lo_w, t.y());
      hi_w = std::max(hi_w, t.y());
      ++n;
    }
    if (n == 0) return 0.0;
    double cell = std::max(kMinCell, std::sqrt((hi_u - lo_u) * (hi_w - lo_w) / n));
    // A margin of two cells around the footprint; coarser cells if it would not fit.
    cell = std::max({cell, (hi_u - lo_u) / (kCoverGrid - 4), (hi_w - lo_w) / (kCoverGrid - 4)});
    cover_cell_ = cell;
    cover_origin_ = Eigen::Vector2d(lo_u - 2.0 * cell, lo_w - 2.0 * cell);
    cover_grid_.fill(0);
    for (int i = 0; i < n_visible_used_; ++i) {
      Eigen::Vector2d t;
      int cu = 0, cw = 0;
      if (!Tangent(p_O_[static_cast<std::size_t>(i)], &t) || !Cell(t, &cu, &cw)) continue;
      for (int du = -1; du <= 1; ++du)
        for (int dw = -1; dw <= 1; ++dw)
          cover_grid_[static_cast<std::size_t>((cw + dw) * kCoverGrid + cu + du)] = 1;
    }
    cover_empty_ = false;
  }
  if (cover_empty_) return 0.0;
  // Samples over the parameter grid (eta, omega), away from the poles' singular rows: the
  // surface point and normal of SurfacePoint and ParametricNormal, their powers taken once
  // per row and per column.
  constexpr int kEta = 9, kOmega = 16;
  const SuperquadricShape& sh = state.shape;
  std::array<double, kEta> ce{}, se{}, ne{}, nz{};
  for (int i = 0; i < kEta; ++i) {
    const double eta = -0.5 * kPi + kPi * (i + 0.5) / kEta;
    ce[i] = SignedPow(std::cos(eta), sh.e1);
    se[i] = SignedPow(std::sin(eta), sh.e1);
    ne[i] = SignedPow(std::cos(eta), 2.0 - sh.e1);
    nz[i] = SignedPow(std::sin(eta), 2.0 - sh.e1);
  }
  std::array<double, kOmega> co{}, so{}, nx{}, ny{};
  for (int j = 0; j < kOmega; ++j) {
    const double omega = -kPi + 2.0 * kPi * (j + 0.5) / kOmega;
    co[j] = SignedPow(std::cos(omega), sh.e2);
    so[j] = SignedPow(std::sin(omega), sh.e2);
    nx[j] = SignedPow(std::cos(omega), 2.0 - sh.e2);
    ny[j] = SignedPow(std::sin(omega), 2.0 - sh.e2);
  }
  int facing = 0, uncovered = 0;
  for (int i = 0; i < kEta; ++i) {
    for (int j = 0; j < kOmega; ++j) {
      const Eigen::Vector3d p_S(sh.a.x() * ce[i] * co[j], sh.a.y() * ce[i] * so[j],
                                sh.a.z() * se[i]);
      const Eigen::Vector3d n_S(ne[i] * nx[j] / sh.a.x(), ne[i] * ny[j] / sh.a.y(),
                                nz[i] / sh.a.z());
      const Eigen::Vector3d p = state.R_OS * p_S + state.t_OS;
      if (!((state.R_OS * n_S).dot(p - viewpoint_O_) < 0.0)) continue;  // faces away: hidden
      if (has_support_ && support_n_O_.dot(p) + support_d_O_ < kAboveSupport) continue;
      ++facing;
      Eigen::Vector2d t;
      int cu = 0, cw = 0;
      const bool covered = Tangent(p, &t) && Cell(t, &cu, &cw) &&
                           cover_grid_[static_cast<std::size_t>(cw * kCoverGrid + cu)] != 0;
      uncovered += !covered;
    }
  }
  return facing > 0 ? static_cast<double>(uncovered) / facing : 0.0;
}

bool SuperquadricFitter::Tangent(const Eigen::Vector3d& p_O, Eigen::Vector2d* t) const {
  const Eigen::Vector3d d = p_O - viewpoint_O_;
  const double along = d.dot(cover_axis_);
  if (!(along > 0.0)) return false;  // behind the camera
  *t = Eigen::Vector2d(d.dot(cover_u_), d.dot(cover_w_)) / along;
  return true;
}

bool SuperquadricFitter::Cell(const Eigen::Vector2d& t, int* cu, int* cw) const {
  const Eigen::Vector2d c = (t - cover_origin_) / cover_cell_;
  // Inside with a cell to spare on every side, so that the 3 x 3 marks stay in the grid.
  if (!(c.x() >= 1.0 && c.x() < kCoverGrid - 1 && c.y() >= 1.0 && c.y() < kCoverGrid - 1))
    return false;
  *cu = static_cast<int>(c.x());
  *cw = static_cast<int>(c.y());
  return true;
}

void SuperquadricFitter::WriteResult(const Candidate& best, const RigidTransform& X_FO,
                                     FitResult* result) const {
  result->sq.shape = best.state.shape;
  RigidTransform X_OS = RigidTransform::Identity();
  X_OS.linear() = best.state.R_OS;
  X_OS.translation() = best.state.t_OS;
  result->sq.X_FS = X_FO * X_OS;
  result->cost = best.summary.final_cost;
  // The radial distance whatever residual was minimised, so that it reads in metres.
  result->rms_residual = RmsRadial(best.state, p_O_.data(), best.num_points);
  result->points_used = best.num_points;
  result->point_evaluations = work_used_;
  result->final_solve = best.summary;
  result->status = Status::Ok();
}

SuperquadricFitter::SupportContact SuperquadricFitter::SupportContactAt(const Problem& problem,
                                                                        const State& s,
                                                                        double unit) const {
  SupportContact contact;
  const Eigen::Matrix3d R_SO = s.R_OS.transpose();
  contact.n_S = R_SO * support_n_O_;
  Eigen::Index k = 0;
  contact.n_S.cwiseAbs().maxCoeff(&k);
  contact.axis = static_cast<int>(k);
  const double gap = support_n_O_.dot(s.t_OS) + support_d_O_ - s.shape.a(k);
  contact.residual = unit * gap;
  contact.weight = options_.support_weight * problem.num_points;
  return contact;
}

bool SuperquadricFitter::EvaluateCost(const Problem& problem, double loss_scale, const State& s,
                                      NormalEquations* equations, double reject_at) const {
  equations->cost = 0.0;
  const Eigen::Matrix3d R_SO = s.R_OS.transpose();
  const double unit = MetreInResidualUnits(options_.residual, s.shape);
  const SuperquadricShape& shape = s.shape;
  const double power_exponent = PowerExponent(options_.residual, shape.e1);
  const fit_internal::ResidualForm form = FormOf(options_.residual, shape, unit);
  const bool unit_weights = options_.loss == FitLoss::kNone && problem.mirrored_weight == 1.0;
  // The points in blocks: their p_S, then the block's logarithms and powers at once
  // (ComputeLogs), then its residuals (ComputeResiduals; the near-axis points through
  // ResidualFromLogs) and their loss. The blocks stay for EvaluateJacobian.
  std::size_t block = 0;
  for (int first = 0; first < problem.num_points; first += fit_internal::LogBatch::kSize, ++block) {
    // Every term of the cost is >= 0, so a partial sum at or above reject_at already
    // decides that the whole is too (the rest of the points cannot lower it).
    if (equations->cost >= reject_at) return false;
    fit_internal::CostBlock& B = cost_blocks_[block];
    const int last = std::min(problem.num_points, first + fit_internal::LogBatch::kSize);
    work_used_ += last - first;
    int m = last - first;
    const int near_centre = fit_internal::TransformBlock(
        problem.x + first, problem.y + first, problem.z + first, m, R_SO.data(), s.t_OS.data(), &B);
    for (int b = 0; b < m; ++b) B.index[b] = first + b;
    if (near_centre > 0) {  // rare: drop the points at the centre, keeping the order
      int kept = 0;
      for (int b = 0; b < m; ++b) {
        const double qx = B.px[b], qy = B.py[b], qz = B.pz[b];
        if ((qx * qx + qy * qy) + qz * qz < kMinPointRadius * kMinPointRadius) continue;
        B.index[kept] = B.index[b];
        B.logs.x[kept] = B.px[kept] = qx;
        B.logs.y[kept] = B.py[kept] = qy;
        B.logs.z[kept] = B.pz[kept] = qz;
        ++kept;
      }
      m = kept;
    }
    B.count = m;
    fit_internal::ComputeLogs(&B.logs, m, shape.a.x(), shape.a.y(), shape.a.z(), 2.0 / shape.e2,
                              2.0 / shape.e1, shape.e2 / shape.e1, power_exponent);
    fit_internal::ComputeResiduals(&B, m, shape, form);
    for (int b = 0; b < m; ++b) {
      if (B.near_axis[b] != 0.0) {
        const PointLogs logs = LogsAt(B.logs, b);
        B.r[b] = ResidualFromLogs(options_.residual, shape, unit,
                                  Eigen::Vector3d(B.px[b], B.py[b], B.pz[b]), logs, nullptr);
      }
    }
    if (unit_weights) {  // least squares, every point weighted 1: LossOf's kNone, in order
      for (int b = 0; b < m; ++b) {
        equations->cost += 0.5 * (B.r[b] * B.r[b]);
        B.w[b] = 1.0;
      }
      continue;
    }
    for (int b = 0; b < m; ++b) {
      double c = 0.0, w = 1.0;
      LossOf(options_.loss, loss_scale, B.r[b], &c, &w);
      if (B.index[b] >= problem.num_visible && problem.mirrored_weight != 1.0) {
        c *= problem.mirrored_weight;
        w *= problem.mirrored_weight;
      }
      equations->cost += c;
      B.w[b] = w;
    }
  }
  if (problem.support_contact) {
    // Contact with the support (SupportContactAt; EvaluateJacobian has its derivatives).
    const SupportContact contact = SupportContactAt(problem, s, unit);
    const double r = contact.residual;
    equations->cost += 0.5 * contact.weight * r * r;
  }
  return std::isfinite(equations->cost);
}

bool SuperquadricFitter::EvaluateJacobian(const Problem& problem, const State& s,
                                          NormalEquations* equations) const {
  equations->JtJ.setZero();
  equations->Jtr.setZero();
  const double unit = MetreInResidualUnits(options_.residual, s.shape);
  const SuperquadricShape& shape = s.shape;
  const fit_internal::ResidualForm form = FormOf(options_.residual, shape, unit);
  FitJacobianRow j;
  const bool unit_weights = options_.loss == FitLoss::kNone && problem.mirrored_weight == 1.0;
  // Per block of the last EvaluateCost: the Jacobian rows (ComputeRows; the near-axis
  // points through ResidualFromLogs) and their sums (Accumulate).
  fit_internal::RowBatch rows;
  std::array<double, kFitParameterCount * kFitParameterCount> JtJ_rows{};
  std::size_t block = 0;
  for (int first = 0; first < problem.num_points; first += fit_internal::LogBatch::kSize, ++block) {
    const fit_internal::CostBlock& B = cost_blocks_[block];
    const int m = B.count;
    std::copy(B.px, B.px + m, rows.px);
    std::copy(B.py, B.py + m, rows.py);
    std::copy(B.pz, B.pz + m, rows.pz);
    std::copy(B.w, B.w + m, rows.w);
    fit_internal::ComputeRows(&B.logs, &rows, m, shape, form);
    for (int b = 0; b < m; ++b) {
      if (rows.near_axis[b] != 0.0) {
        const PointLogs logs = LogsAt(B.logs, b);
        rows.r[b] = ResidualFromLogs(options_.residual, shape, unit,
                                     Eigen::Vector3d(rows.px[b], rows.py[b], rows.pz[b]), logs, &j);
        for (int c = 0; c < kFitParameterCount; ++c) rows.j[c][b] = j(c);
      }
      if (problem.round_tie) {
        rows.j[kA1][b] += rows.j[kA2][b];
        rows.j[kA2][b] = 0.0;
      }
    }
    fit_internal::Accumulate(&rows, m, problem.moving.data(), problem.num_moving, unit_weights,
                             JtJ_rows.data(), equations->Jtr.data());
  }
  for (int a = 0; a < problem.num_moving; ++a) {
    for (int b = a; b < problem.num_moving; ++b) {
      const int c = problem.moving[a], d = problem.moving[b];
      equations->JtJ(c, d) = equations->JtJ(d, c) =
          JtJ_rows[static_cast<std::size_t>(c * kFitParameterCount + d)];
    }
  }
  if (problem.support_contact) {
    // The contact residual of EvaluateCost. Rotation leaves it unchanged to first order
    // for an upright superquadric, so only a_k and the translation enter its Jacobian.
    const SupportContact contact = SupportContactAt(problem, s, unit);
    const int k = contact.axis;
    const double r = contact.residual;
    const double w = contact.weight;
    j.setZero();
    if (options_.residual == FitResidual::kAuthors) {
      for (int c = 0; c < 3; ++c) j(kA1 + c) = 0.25 * r / s.shape.a(c);  // d unit / d a_c
    }
    j(kA1 + k) -= unit;
    j.segment<3>(kT) = unit * contact.n_S;
    if (problem.round_tie) FoldRound(&j);
    const FitJacobianRow wj = w * j;
    for (int c = 0; c < kFitParameterCount; ++c) equations->JtJ.col(c) += j(c) * wj;
    equations->Jtr += r * wj;
  }
  return equations->JtJ.allFinite() && equations->Jtr.allFinite();
}

FitSolveSummary SuperquadricFitter::Solve(const Problem& problem, int max_iterations, State* s,
                                          int* accepted_steps, SolveControl* control) const {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kFitParameterCount,
                            kFitParameterCount>;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kFitParameterCount, 1>;
  FitSolveSummary summary;
  summary.solve = problem.solve;
  const int P = problem.num_moving;
  // Mode b's rotation is the yaw about the support normal: about the S axis closest to O's
  // z (S's z for an upright start, x or y for one lying on its side).
  std::array<int, kFitParameterCount> moving = problem.moving;
  {
    Eigen::Index vertical = 2;
    s->R_OS.row(2).cwiseAbs().maxCoeff(&vertical);
    for (int k = 0; k < P; ++k)
      if (moving[k] == kYaw && options_.mode == FitMode::kShapeYaw)
        moving[k] = kW + static_cast<int>(vertical);
  }
  // The problem as evaluated: its normal equations over the parameters that move.
  Problem moving_problem = problem;
  moving_problem.moving = moving;
  if (problem.round_tie) {  // the tie holds from the start
    s->shape.a.y() = s->shape.a.x();
    s->shape.e2 = 1.0;
  }
  // The robust loss scale in residual units, fixed for this run so that the cost the gain
  // ratio compares is the function whose gradient built the step (the authors' residual
  // scales with the shape: its metre is (a1 a2 a3)^(1/4)).
  const double loss_scale = options_.loss_scale * MetreInResidualUnits(options_.residual, s->shape);
  NormalEquations equations[2];
  NormalEquations* current = &equations[0];  // at *s
  NormalEquations* trial = &equations[1];    // at the candidate step
  if (!EvaluateCost(moving_problem, loss_scale, *s, current) ||
      !EvaluateJacobian(moving_problem, *s, current)) {
    summary.termination = FitTermination::kEvaluationFailed;
    summary.initial_cost = summary.final_cost = std::numeric_limits<double>::infinity();
    return summary;
  }
  summary.initial_cost = current->cost;
  summary.termination = FitTermination::kMaxIterations;
  Mat JtJ(P, P);
  Vec Jtr(P), delta(P), x(P);
  Mat A(P, P);
  Eigen::LDLT<Mat> ldlt(P);
  std::array<int, kFitParameterCount> free{};  // indices into moving of the unheld parameters
  // Nielsen's damping: a rejected step multiplies lambda by nu, which doubles each time.
  const double cost_tolerance =
      control != nullptr ? control->cost_tolerance : options_.cost_tolerance;
  double lambda = options_.initial_damping;
  double nu = kDampingGrowth;
  auto reject = [&] {
    lambda *= nu;
    nu *= 2.0;
  };
  int it = 0;
  while (it < max_iterations && work_used_ < options_.work_budget) {
    if (control != nullptr && it == control->check_iteration && it > 0) {
      const double rms = RmsRadial(*s, problem.points, problem.num_points);
      if (rms > control->abandon_fraction * s->shape.a.mean()) {
        control->abandoned = true;
        break;
      }
    }
    ++it;
    for (int r = 0; r < P; ++r) {
      Jtr(r) = current->Jtr(moving[r]);
      for (int c = 0; c < P; ++c) JtJ(r, c) = current->JtJ(moving[r], moving[c]);
    }
    // The bounds' active set: a parameter at its bound whose descent direction (-J^T r)
    // points out of the box is held there for this step, and the step is solved for the
    // others. Projecting a step computed as if it could move would leave the others'
    // share of it wrong for the clamped one (steps rejected, the damping growing: a crawl
    // along the bound).
    int num_free = 0;
    for (int k = 0; k < P; ++k) {
      const int p = moving[k];
      const double value = p < kE1 ? s->shape.a(p) : p == kE1 ? s->shape.e1 : s->shape.e2;
      const double lo = p < kE1 ? options_.min_axis : kMinExponent;
      const double hi = p < kE1 ? axis_limit_ : kMaxExponent;
      const bool held = options_.hold_at_bounds && p <= kE2 &&
                        ((value <= lo && Jtr(k) > 0.0) || (value >= hi && Jtr(k) < 0.0));
      if (!held) free[num_free++] = k;
    }
    double gradient = 0.0;  // the largest entry of the projected gradient
    for (int f = 0; f < num_free; ++f) gradient = std::max(gradient, std::abs(Jtr(free[f])));
    if (gradient <= options_.gradient_tolerance) {
      summary.termination = FitTermination::kGradientTooSmall;
      break;
    }
    // Marquardt's scaling by diag(J^T J), floored so that a parameter the points do not
    // see (a flat direction) is still damped.
    const double diag_max = JtJ.diagonal().maxCoeff();
    const double floor = kRelativeDampingFloor * diag_max + kAbsoluteDampingFloor;
    bool solved = false;
    if (num_free == P) {
      A = JtJ;
      for (int k = 0; k < P; ++k) A(k, k) += lambda * std::max(JtJ(k, k), floor);
      ldlt.compute(A);
      delta = ldlt.solve(-Jtr);
      solved = ldlt.info() == Eigen::Success;
    } else {
      Mat A_free(num_free, num_free);
      Vec g_free(num_free);
      for (int f = 0; f < num_free; ++f) {
        g_free(f) = Jtr(free[f]);
        for (int h = 0; h < num_free; ++h) A_free(f, h) = JtJ(free[f], free[h]);
        A_free(f, f) += lambda * std::max(JtJ(free[f], free[f]), floor);
      }
      Eigen::LDLT<Mat> ldlt_free(A_free);
      const Vec step_free = ldlt_free.solve(-g_free);
      delta.setZero();
      for (int f = 0; f < num_free; ++f) delta(free[f]) = step_free(f);
      solved = ldlt_free.info() == Eigen::Success;
    }
    if (!solved || !delta.allFinite()) {
      reject();
      continue;
    }
    // The candidate, projected onto the bounds; the pose step stays on the manifold.
    State c = *s;
    Eigen::Vector3d dt = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero();
    for (int k = 0; k < P; ++k) {
      const int p = moving[k];
      if (p < kE1) {
        c.shape.a(p) = std::clamp(s->shape.a(p) + delta(k), options_.min_axis, axis_limit_);
        delta(k) = c.shape.a(p) - s->shape.a(p);
      } else if (p == kE1) {
        c.shape.e1 = std::clamp(s->shape.e1 + delta(k), kMinExponent, kMaxExponent);
        delta(k) = c.shape.e1 - s->shape.e1;
      } else if (p == kE2) {
        c.shape.e2 = std::clamp(s->shape.e2 + delta(k), kMinExponent, kMaxExponent);
        delta(k) = c.shape.e2 - s->shape.e2;
      } else if (p < kW) {
        dt(p - kT) = delta(k);
      } else {
        w(p - kW) = delta(k);
      }
    }
    if (problem.round_tie) c.shape.a(kA2) = c.shape.a(kA1);
    c.t_OS = s->t_OS + s->R_OS * dt;
    c.R_OS = s->R_OS * RotationFromVector(w);

    for (int k = 0; k < P; ++k) {
      const int p = moving[k];
      x(k) = p < kE1 ? s->shape.a(p) : (p == kE1 ? s->shape.e1 : (p == kE2 ? s->shape.e2 : 0.0));
    }
    const double x_norm = x.norm() + s->t_OS.norm();
    if (delta.norm() <= options_.step_tolerance * (x_norm + options_.step_tolerance)) {
      summary.termination = FitTermination::kStepTooSmall;
      break;
    }

    const double predicted = -(Jtr.dot(delta) + 0.5 * delta.dot(JtJ * delta));
    // The Jacobian only for a step that is taken (a rejected step needs only its cost).
    // A trial whose cost reaches the current one is rejected whatever the rest of its
    // points add: its evaluation stops there (the same decision, less work).
    const bool finite = EvaluateCost(moving_problem, loss_scale, c, trial, current->cost);
    const double actual = current->cost - trial->cost;
    if (finite && predicted > 0.0 && actual > 0.0 && EvaluateJacobian(moving_problem, c, trial)) {
      const double rho = actual / predicted;
      const double old_cost = current->cost;
      *s = c;
      std::swap(current, trial);
      if (accepted_steps != nullptr) ++*accepted_steps;
      const double t = 2.0 * rho - 1.0;
      lambda *= std::max(kMinDampingFactor, 1.0 - t * t * t);
      nu = kDampingGrowth;
      if (actual <= cost_tolerance * old_cost) {
        summary.termination = FitTermination::kCostChangeTooSmall;
        break;
      }
    } else {
      reject();
      if (lambda > kMaxDamping) {
        summary.termination = FitTermination::kDampingTooLarge;
        break;
      }
    }
  }
  // Re-orthonormalise: many small rotation steps accumulate rounding.
  const Eigen::Quaterniond q(s->R_OS);
  s->R_OS = q.normalized().toRotationMatrix();
  summary.final_cost = current->cost;
  summary.iterations = it;
  return summary;
}

}  // namespace sqgrasp
