// The superquadric fitter of the paper's section "Superquadric fitting": a Levenberg-
// Marquardt written here (after Ceres' tiny_solver) that fits a superellipsoid to one
// completed (visible + mirrored) object cloud, without touching the heap while it runs.
//
// Residual (reference.md section 1), selectable: the radial Euclidean distance of each
// point to the surface along the ray from the centre, r = |p| (1 - F(p)^(-e1/2)) (Jaklic et
// al. 2000, metres); the classic sqrt(a1 a2 a3) (F^e1 - 1) (Solina & Bajcsy); and the
// authors' released variant |p| (F^(e1/2) - 1) (a1 a2 a3)^(1/4), the default. The authors'
// form is not in metres, so the robust loss scale and the support contact, given in
// metres, are converted to its units. Whatever the fit's residual, FitResult::rms_residual
// is the radial distance in metres.
//
// Parameters: the shape (a1, a2, a3, e1, e2) and, by mode, the pose X_OS of the
// superquadric frame S in the initial object frame O (O from the pose stage: z = up).
// Pose steps are taken on the manifold: the translation step is in S, the rotation step
// is a rotation vector about S's axes, applied as X_OS <- X_OS * (Exp(w), dt) and re-
// anchored after every accepted step. Mode kShapeYaw rotates about S's z only, which stays
// O's z (the support normal). Bounds: a_i in [min_axis, max_axis], e1, e2 in [0.1, 1.9], by
// projecting every step onto the box (the gain ratio uses the projected step); with
// FitOptions::hold_at_bounds, a parameter at its bound whose descent direction points out
// of the box is first held for the step (the active set; the step is solved for the others).
//
// One Fit() runs, in order: the starts (the best continues to max_iterations), then either
// the switched candidates or the diamond check, then the orientation hypotheses (when the
// fit explains its cloud poorly), then the visible refinement; each is described at its
// option in FitOptions. With a support plane, a contact residual ties the
// superquadric's lowest point to it.
//
// Memory: everything is sized in the constructor from (options, max_points). Fit() copies
// a deterministic, evenly strided subsample of at most `point_budget` points into that
// storage and accumulates J^T J (11x11) and J^T r (11) point by point: no N-row Jacobian.
// A trial step's cost is evaluated first, its logarithms kept, and given up at the first
// block whose partial sum reaches the current cost; the Jacobian is computed from them
// only when the step is taken.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/fit/superquadric.hpp"

namespace sqgrasp {

enum class FitMode {
  kShape = 5,     // (a) the paper's: a1..a3, e1, e2; pose fixed by the pose stage
  kShapeYaw = 9,  // (b) + position (3) + yaw about the up axis
  kFull = 11,     // (c) + roll and pitch: objects that do not stand upright
};

enum class FitResidual {
  kRadial,   // |p| (1 - F^(-e1/2)): radial Euclidean distance, metres
  kSolina,   // sqrt(a1 a2 a3) (F^e1 - 1)
  kAuthors,  // |p| (F^(e1/2) - 1) (a1 a2 a3)^(1/4): the authors' released code (default)
};

enum class FitLoss {
  kNone,    // least squares
  kHuber,   // quadratic below loss_scale, linear above
  kCauchy,  // (s^2/2) log(1 + (r/s)^2)
};

enum class FitInit {
  kExtents,     // a_i = half the extent of the cloud along each axis of O
  kCovariance,  // the paper's: a_i = sqrt(3 lambda_i), covariance eigenvalues matched to O's axes
};

// Names as written in the configuration and the JSON output ("shape_yaw", "radial", ...).
// Inline, so that the configuration reader needs no link to the fitter.
inline const char* ToString(FitMode mode) {
  switch (mode) {
    case FitMode::kShape:
      return "shape";
    case FitMode::kShapeYaw:
      return "shape_yaw";
    case FitMode::kFull:
      return "full";
  }
  return "?";
}

inline const char* ToString(FitResidual residual) {
  switch (residual) {
    case FitResidual::kRadial:
      return "radial";
    case FitResidual::kSolina:
      return "solina";
    case FitResidual::kAuthors:
      return "authors";
  }
  return "?";
}

inline const char* ToString(FitLoss loss) {
  switch (loss) {
    case FitLoss::kNone:
      return "none";
    case FitLoss::kHuber:
      return "huber";
    case FitLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}

inline const char* ToString(FitInit init) {
  switch (init) {
    case FitInit::kExtents:
      return "extents";
    case FitInit::kCovariance:
      return "covariance";
  }
  return "?";
}

struct FitOptions {
  FitMode mode{FitMode::kShapeYaw};
  FitResidual residual{FitResidual::kAuthors};
  FitLoss loss{FitLoss::kNone};
  // Where the robust loss turns: metres of radial distance for kRadial and kAuthors (whose
  // residual is about (a1 a2 a3)^(1/4) times it), Solina's own units for kSolina.
  double loss_scale{0.004};
  FitInit init{FitInit::kExtents};

  int point_budget{400};  // points used per fit, after mirroring (evenly strided subsample)
  // The orientation hypotheses (below) are screened on an evenly strided subsample of
  // this many of the budget's points (its seen ones first, as in the budget); the winner
  // continues on the whole budget. 0, or a value >= point_budget: on the whole budget.
  int coarse_points{100};
  int max_iterations{40};  // per start
  // Starts: every (e1, e2) pair of the list below times the first `axis_permutations`
  // cyclic axis assignments (1: S = O; 2: + S's z along O's x; 3: + along O's y).
  int exponent_starts{1};    // how many pairs of kStartExponents to use, 1..kMaxExponentStarts
  int axis_permutations{1};  // 1..kMaxAxisPermutations
  // With more than one start, each runs this many iterations and only the lowest-cost one
  // continues up to max_iterations (>= max_iterations: every start runs to the end).
  int start_iterations{8};
  // EMS-style switching (Liu et al. 2022): from the best fit, also try the equivalent
  // candidates (axes cycled with their exponents; for two similar axes a 45 degree turn
  // with e2 -> 2 - e2) and keep the lowest cost.
  bool switching{false};
  int switch_iterations{15};  // iteration cap of each switched candidate
  // Without switching, in modes b and c: an upright fit whose horizontal cross-section
  // came out diamond-like (e2 > 1.3, similar horizontal axes) is also tried as the
  // equivalent square turned 45 degrees (e2 -> 2 - e2) for switch_iterations; the lower
  // cost stands. A die from a round first guess otherwise often settles as the diamond,
  // a local minimum.
  bool diamond_check{true};
  // Orientation hypotheses (modes b and c): when the best fit explains the completed cloud
  // poorly (rms radial residual above hypothesis_completed_misfit times its mean semi-axis
  // and above hypothesis_noise_floor, metres: a residual at the sensor's noise at working
  // range says nothing about the model), the other descriptions a resting object can have
  // are tried: lying on its side (S's z along O's x, along O's y), standing with its axes
  // along the footprint's principal axes, the best fit's cross-section turned 45 degrees
  // about the vertical (e2 -> 2 - e2, a local minimum of pinched shapes). Each runs
  // hypothesis_iterations on the coarse subsample; the lowest rms radial residual there
  // continues on the whole budget. Up to hypothesis_misfit the completed cloud is trusted:
  // the hypotheses are fitted to it and the winner stands only if it explains it better than
  // the best fit. Above, the cloud is explained badly and is itself suspect (mirrored about
  // a wrong centre or axis), so when enough points were seen (`visible` given to Fit()) the
  // hypotheses and the best fit itself are fitted to the seen points alone, and the winner
  // stands only if it explains them well (rms radial residual there <=
  // hypothesis_completed_misfit times its mean semi-axis): a shape that no superquadric
  // describes (a screwdriver) keeps the completed-cloud fit.
  // For objects that rest lying on their side or turned in their footprint, where the
  // upright start settles in a wrong orientation (issue 17). Kept cheap (issue 15): the
  // coarse solves and the winner's continuation stop at a relative cost decrease of 1e-3,
  // and on the seen points a hypothesis still explaining them worse than three times the
  // winner's gate after its second iteration is abandoned there (SolveControl in
  // fitter.cpp). With the camera given (SuperquadricFitter::SetViewpoint) and
  // refine_coverage on, a winner whose camera-facing surface the seen points leave
  // uncovered on a share 0.05 above the best fit's does not stand: it grew where the camera
  // saw past the object (without that check the real mOSD boxes, seen on their front and
  // top, were made two to three times as deep, and 3 of 23 frames lost every grasp; README
  // "The hypotheses on by default, with free-space evidence (f-hyp2)").
  bool orientation_hypotheses{true};
  double hypothesis_misfit{0.12};
  double hypothesis_completed_misfit{0.06};
  double hypothesis_noise_floor{0.003};
  int hypothesis_iterations{15};

  // The work of one Fit(), whatever the settings above (starts, switching, hypotheses,
  // refinement): once its solves have evaluated this many point residuals in all (a cost
  // over n points counts n), every solve stops at its next iteration (termination
  // kMaxIterations), and each solve still to come runs only its first evaluation. So a
  // fit's work is at most work_budget + (its solves, fewer than 30) x point_budget point
  // evaluations, and a frame's at most capacities.max_objects times that. The default is
  // above the most the default settings can use (about 62,000: the start, the diamond
  // check, the hypotheses, both refinements, each to its iteration cap), and above what
  // bench_fit's ablations (12 starts, switching) need.
  long work_budget{100000};
  // The bounds' active set: a parameter at its bound whose descent direction points out of
  // the box is held there for the step, and the step is solved for the others (instead of
  // a step computed as if it could move, then projected: its share of the step is wrong
  // for the others, the gain ratio rejects it, the damping grows, and the solve crawls
  // along the bound). Fewer iterations for boxes and cylinders (exponents at 0.1) and
  // Table II's figures the same or better, but off by default: bench_grasp's clutter lost
  // 4 of 200 scenes with it (README, "The fourth round").
  bool hold_at_bounds{false};

  double step_tolerance{1e-5};       // stop when |dx| <= tol (|x| + tol)
  double cost_tolerance{1e-5};       // stop when the relative cost decrease is below this
  double gradient_tolerance{1e-12};  // stop when max |J^T r| over the moving parameters <= this
  double initial_damping{1e-3};      // lambda, relative to diag(J^T J), at the start of a solve

  double min_axis{0.002};  // metres
  double max_axis{2.0};    // metres; a fit's semi-axes are also at most the points' largest extent
  // A fit whose pose moved the centre by more than this times the largest initial axis
  // is treated as a run-away start and scored as failed.
  double max_centre_shift{1.0};
  // With a support plane given to Fit(), objects rest on it: one extra residual, the
  // distance from the superquadric's lowest point to the plane, weighted as this many
  // times the point count (0 = off). It fixes the height that mirroring alone leaves to
  // the noisiest point (the highest).
  double support_weight{1.0};
  // Visible refinement (modes b and c, when Fit() is told how many points were seen):
  // mirroring about a biased centre puts the hidden half in the wrong place, and a fit on
  // the completed cloud keeps that centre (the cloud is symmetric about it). So the best
  // fit is refined on the visible points alone, and kept only if it stays plausible:
  // horizontal centre shift <= refine_max_shift * its smaller horizontal axis, and every
  // axis within refine_max_axis_change (relative) of the completed-cloud fit. A fit that
  // grows behind the visible surface (a known failure of partial-view fitting) fails that
  // test and the completed-cloud fit stands.
  bool refine_visible{true};
  double refine_max_shift{2.0};
  double refine_max_axis_change{1.0};
  int refine_iterations{15};
  // Free-space evidence (needs SuperquadricFitter::SetViewpoint): the part of a fit's
  // surface that faces the camera above the support, seen from the camera, should be
  // covered by the seen points, since the camera would have measured it. A refinement whose
  // camera-facing surface is uncovered (no seen point within a few point spacings of its
  // viewing direction) on a share more than refine_coverage_margin above the
  // completed-cloud fit's is not kept: it grew where the camera saw past the object. The
  // same evidence holds the orientation hypotheses' winner (margin 0.05 over the best fit's
  // share, fitter.cpp kHypothesisCoverageMargin).
  bool refine_coverage{true};
  double refine_coverage_margin{0.1};
  // Weight of the mirrored points during the refinement (0 = the visible points alone): a
  // little of the completed cloud holds the fit back from growing behind the visible side.
  double refine_mirrored_weight{0.0};
  // A completed-cloud fit with a round cross-section (upright, smaller horizontal axis >=
  // round_axis_ratio x the larger, |e2 - 1| <= round_max_e2_deviation: cans, cylinders,
  // balls) is refined with that cross-section kept round (a2 = a1, e2 = 1, no yaw), and
  // freely only if that fails the plausibility test. The seen front arc then fixes the
  // centre and the radius, where a free fit on a half-seen cylinder can stretch one axis
  // behind it (and then fail the plausibility test, leaving the pose stage's centre). It
  // cannot stretch one axis alone, so its axis-change limit is round_max_axis_change.
  bool refine_round{true};
  double round_axis_ratio{0.85};
  double round_max_e2_deviation{0.2};
  double round_max_axis_change{0.5};

  static constexpr int kMaxExponentStarts = 4;
  static constexpr int kMaxAxisPermutations = 3;  // the cyclic assignments of three axes
  // (e1, e2) of the starts, in order: ellipsoid, box, cylinder, box-like cylinder ends.
  static constexpr std::array<std::array<double, 2>, kMaxExponentStarts> kStartExponents{
      {{1.0, 1.0}, {0.3, 0.3}, {0.3, 1.0}, {1.0, 0.3}}};

  // Empty when valid, else the reason.
  Status Validate() const;
};

// Why one Levenberg-Marquardt solve stopped.
enum class FitTermination {
  kNone,                // no solve produced the result (FitResult::status says why)
  kGradientTooSmall,    // converged: max |J^T r| <= gradient_tolerance
  kStepTooSmall,        // converged: |dx| <= step_tolerance (|x| + step_tolerance)
  kCostChangeTooSmall,  // converged: an accepted step lowered the cost by a fraction
                        // <= cost_tolerance
  kDampingTooLarge,     // gave up: steps were rejected until the damping passed its limit
                        // (1e16 x diag(J^T J)): no step lowers the cost
  kMaxIterations,       // the solve's iteration budget ran out
  kEvaluationFailed,    // the cost at the solve's first state was not finite
};

// Which solve of a Fit() produced the reported superquadric (FitOptions describes each).
enum class FitSolve {
  kNone,               // no fit
  kStart,              // a start (with its continuation when several starts ran)
  kSwitched,           // a switched candidate (FitOptions::switching)
  kDiamondCheck,       // the square tried for a diamond-like fit (FitOptions::diamond_check)
  kHypothesis,         // an orientation hypothesis (FitOptions::orientation_hypotheses)
  kRoundRefinement,    // the visible refinement with the cross-section kept round
  kVisibleRefinement,  // the free visible refinement
};

inline const char* ToString(FitTermination termination) {
  switch (termination) {
    case FitTermination::kNone:
      return "none";
    case FitTermination::kGradientTooSmall:
      return "gradient_too_small";
    case FitTermination::kStepTooSmall:
      return "step_too_small";
    case FitTermination::kCostChangeTooSmall:
      return "cost_change_too_small";
    case FitTermination::kDampingTooLarge:
      return "damping_too_large";
    case FitTermination::kMaxIterations:
      return "max_iterations";
    case FitTermination::kEvaluationFailed:
      return "evaluation_failed";
  }
  return "?";
}

inline const char* ToString(FitSolve solve) {
  switch (solve) {
    case FitSolve::kNone:
      return "none";
    case FitSolve::kStart:
      return "start";
    case FitSolve::kSwitched:
      return "switched";
    case FitSolve::kDiamondCheck:
      return "diamond_check";
    case FitSolve::kHypothesis:
      return "hypothesis";
    case FitSolve::kRoundRefinement:
      return "round_refinement";
    case FitSolve::kVisibleRefinement:
      return "visible_refinement";
  }
  return "?";
}

// True for the three reasons that mean the solve converged.
inline bool Converged(FitTermination termination) {
  return termination == FitTermination::kGradientTooSmall ||
         termination == FitTermination::kStepTooSmall ||
         termination == FitTermination::kCostChangeTooSmall;
}

// One solve, in the manner of Ceres' TinySolver::Summary. Costs are 0.5 sum rho(r_i) over
// the points that solve used (plus the support contact), in residual units squared. A
// solve that Fit() runs in parts (a start and its continuation, the refinement's chunks)
// is summarised as one: the first part's initial cost, the last part's final cost and
// termination, the iterations of all parts.
struct FitSolveSummary {
  FitSolve solve{FitSolve::kNone};
  FitTermination termination{FitTermination::kNone};
  double initial_cost{0.0};
  double final_cost{0.0};  // FitResult::cost when this is the result's solve
  int iterations{0};
};

struct FitResult {
  Superquadric sq;   // in the frame of the input points: p_F = sq.X_FS * p_S
  double cost{0.0};  // 0.5 sum rho(r_i) over the points used, at the reported fit
  // sqrt(mean d_i^2) over the points used, d_i the radial distance of point i to the
  // surface (metres, whatever FitOptions::residual the fit minimised).
  double rms_residual{0.0};
  int iterations{0};    // LM iterations over all solves
  int starts{0};        // starts (and switched or diamond-check candidates) run
  bool refined{false};  // the visible refinement was run and kept
  int points_used{0};
  long point_evaluations{0};  // point residuals evaluated by all solves (FitOptions::work_budget)
  // The solve that produced `sq` (kNone in every field when `status` is not OK).
  FitSolveSummary final_solve;
  Status status;  // OK, or why no fit was produced
};

// The parameters, in the order of a Jacobian row: a1, a2, a3, e1, e2, translation step in
// S (3), rotation step about S's axes (3).
inline constexpr int kFitParameterCount = 11;
inline constexpr int kFitShapeParameterCount = 5;

// Internal: the residual of one point and its derivatives with respect to all 11
// parameters at p_S (the point in the superquadric's frame). Exposed for the Jacobian test.
using FitJacobianRow = Eigen::Matrix<double, kFitParameterCount, 1>;
double FitPointResidual(FitResidual kind, const SuperquadricShape& shape,
                        const Eigen::Vector3d& p_S, FitJacobianRow* jacobian);

// Internal: the fitter's per-point work in blocks, structure-of-arrays (fitter.cpp).
namespace fit_internal {

// The logarithms and powers of the inside-outside function of a block of points.
struct LogBatch {
  static constexpr int kSize = 64;
  alignas(32) double x[kSize], y[kSize], z[kSize];  // |p_S| components in, then lx, ly, lz
  alignas(32) double X[kSize], Y[kSize], Z[kSize], lS[kSize], W[kSize], lF[kSize], power[kSize];
};

// One block of a cost evaluation, kept so that the Jacobian at the same state can follow
// without computing the logarithms again: the points in S, their logarithms, residuals and
// loss weights, and which point of the problem each is.
struct CostBlock {
  static constexpr int kSize = LogBatch::kSize;
  LogBatch logs;
  alignas(32) double px[kSize], py[kSize], pz[kSize];
  alignas(32) double r[kSize], w[kSize], near_axis[kSize];
  int index[kSize];
  int count{0};
};

}  // namespace fit_internal

class SuperquadricFitter {
 public:
  // Sizes all storage for clouds of at most `max_points` points (after mirroring).
  SuperquadricFitter(const FitOptions& options, int max_points);

  // Fits the points p_F (n of them, NaN points are skipped). X_FO_initial is the object's
  // pose from the pose stage (z = up): the fit starts with S = O. `support_F`, when given,
  // is the plane the object stands on (n.p + d = 0, n = up, in F). The result's
  // superquadric is in frame F. Never allocates; never leaves a NaN in `result`.
  // `visible`, when >= 0, says that points_F[0, visible) were seen and the rest were made
  // by mirroring (the ObjectCloud layout); it enables the visible refinement.
  Status Fit(const Point3f* points_F, int n, const RigidTransform& X_FO_initial, FitResult* result,
             const Plane* support_F = nullptr, int visible = -1);

  // Where the camera was, in the points' frame F of Fit() (the origin for points in the
  // camera frame); kept for every later Fit(). Enables FitOptions::refine_coverage.
  void SetViewpoint(const Eigen::Vector3d& viewpoint_F) {
    viewpoint_F_ = viewpoint_F;
    has_viewpoint_ = viewpoint_F.allFinite();
  }

  const FitOptions& options() const { return options_; }
  int max_points() const { return max_points_; }

 private:
  // A point of the search: the shape and the pose X_OS.
  struct State {
    SuperquadricShape shape;
    Eigen::Matrix3d R_OS{Eigen::Matrix3d::Identity()};
    Eigen::Vector3d t_OS{Eigen::Vector3d::Zero()};
  };
  // The Gauss-Newton normal equations at a state: J^T W J, J^T W r over all 11 parameters
  // and the cost, W the robust loss's weights.
  struct NormalEquations {
    Eigen::Matrix<double, kFitParameterCount, kFitParameterCount> JtJ;
    FitJacobianRow Jtr;
    double cost{0.0};
  };
  // What one solve fits, beyond the options' residual and loss (the same for every solve):
  // the parameters that move and the residuals that enter the cost.
  struct Problem {
    FitSolve solve{FitSolve::kNone};  // the role of this solve in Fit(), for its summary
    std::array<int, kFitParameterCount> moving{};  // parameter indices the steps change
    int num_moving{0};
    // a2 tied to a1 (a2's Jacobian column folded into a1's), e2 = 1, no yaw: a round
    // cross-section. The tie is imposed on the state when the solve begins.
    bool round_tie{false};
    bool support_contact{false};  // the contact residual with support_n_O_, support_d_O_
    // points[0, num_points) enter the cost (p_O_ or the coarse subsample p_coarse_).
    const Eigen::Vector3d* points{nullptr};
    const double *x{nullptr}, *y{nullptr}, *z{nullptr};  // the same points' coordinates
    int num_points{0};
    int num_visible{0};           // points[0, num_visible) were seen, the rest mirrored
    double mirrored_weight{1.0};  // weight of the mirrored points' residuals
  };
  // The best state found so far and the solve that found it.
  struct Candidate {
    State state;
    FitSolveSummary summary;
    int num_points{0};  // the points its cost is over
    bool found{false};
  };

  // The phases of Fit(), in order. CheckInput: the options, the pose and the support
  // plane are valid and the points fit the storage. PreparePoints: the support plane in O
  // and the subsample of the finite points in O (p_O_, n_used_, n_visible_used_).
  // InitialAxes: the starts' semi-axes in O, or why the points are degenerate. RunStarts:
  // the best of the starts. TrySwitched or CheckDiamond: a better equivalent of it, if one
  // is found. RefineOnVisible: the refinement on the visible points, when it is plausible.
  // WriteResult: the best fit in frame F, its rms radial residual and its summary.
  Status CheckInput(const Point3f* points_F, int n, const RigidTransform& X_FO,
                    const Plane* support_F) const;
  Status PreparePoints(const Point3f* points_F, int n, const RigidTransform& X_FO,
                       const Plane* support_F, int visible);
  Status InitialAxes(Eigen::Vector3d* a_O) const;
  Candidate RunStarts(const Eigen::Vector3d& a_O, FitResult* result) const;
  void TrySwitched(Candidate* best, FitResult* result) const;
  void CheckDiamond(Candidate* best, FitResult* result) const;
  void TryHypotheses(Candidate* best, FitResult* result) const;
  // The principal axes of the points' horizontal spread (O's x-y): a rotation about O's z.
  Eigen::Matrix3d FootprintPrincipalAxes() const;
  // The largest |coordinate| of the points along each axis of the frame (R_OS, t_OS),
  // within the semi-axis bounds.
  Eigen::Vector3d HalfExtents(const Eigen::Matrix3d& R_OS, const Eigen::Vector3d& t_OS) const;
  void RefineOnVisible(Candidate* best, FitResult* result) const;
  // The share of `state`'s camera-facing surface above the support that no seen point
  // covers as the camera sees it (refine_coverage); 0 when nothing faces the camera.
  double UncoveredShare(const State& state) const;
  // A point's viewing direction on the coverage grid's tangent plane (false behind the
  // camera), and its cell (false outside the grid but for a one-cell border).
  bool Tangent(const Eigen::Vector3d& p_O, Eigen::Vector2d* t) const;
  bool Cell(const Eigen::Vector2d& t, int* cu, int* cw) const;
  void WriteResult(const Candidate& best, const RigidTransform& X_FO, FitResult* result) const;
  // sqrt(mean d_i^2) over points[0, num_points), d_i the radial distance to `state`'s surface.
  double RmsRadial(const State& state, const Eigen::Vector3d* points, int num_points) const;

  // The problem of the completed cloud: the mode's parameters, every point, the support.
  Problem CompletedCloudProblem(FitSolve solve) const;
  // The same on the coarse subsample (the whole budget when there is none).
  Problem CoarseProblem(FitSolve solve) const;
  // A state a solve may end with: finite, and its centre within centre_limit_ of O's.
  bool Sane(const State& s, double cost) const;
  // Solves `problem` from `s` and keeps the result in `best` when it is sane and cheaper.
  // Counts the iterations and the start in `result`.
  void Consider(const Problem& problem, State s, int max_iterations, Candidate* best,
                FitResult* result) const;
  // Refines `s` on `problem` in chunks, given up as soon as it leaves the plausible region
  // around the completed-cloud fit `completed`; true (and `best` replaced, result->refined
  // set) when it stays plausible to the end.
  bool Refine(const Problem& problem, State s, const State& completed, Candidate* best,
              FitResult* result) const;

  // The support-contact residual of `problem` at `s`: the vertical S axis (the one closest
  // to the plane normal) reaches a_axis below the centre; its residual is that lowest
  // point's signed distance to the plane (metres, positive above it) times `unit`, so
  // that support_weight means the same for the radial and the authors' residual
  // (Solina's has no fixed scale to metres; there it is in metres).
  struct SupportContact {
    Eigen::Vector3d n_S{Eigen::Vector3d::UnitZ()};  // the plane normal in S
    int axis{2};                                    // the vertical S axis
    double residual{0.0};                           // residual units
    double weight{0.0};                             // support_weight x the problem's points
  };
  SupportContact SupportContactAt(const Problem& problem, const State& s, double unit) const;

  // Cost of `problem` at `s` (equations->cost), the robust loss turning at `loss_scale`
  // residual units; keeps the blocks (cost_blocks_) for EvaluateJacobian. False if not
  // finite, or as soon as the sum of the blocks so far reaches `reject_at` (then the cost
  // is partial: a trial step that cannot lower the cost is not evaluated to the end).
  bool EvaluateCost(const Problem& problem, double loss_scale, const State& s,
                    NormalEquations* equations,
                    double reject_at = std::numeric_limits<double>::infinity()) const;
  // The normal equations at the state of the last EvaluateCost (the same problem and `s`):
  // their entries of the problem's moving parameters, the others unspecified. False if not
  // finite.
  bool EvaluateJacobian(const Problem& problem, const State& s, NormalEquations* equations) const;
  // What a solve may do beyond the options (the orientation hypotheses' solves): its own
  // relative cost tolerance, and a checkpoint: after `check_iteration` iterations the solve
  // is abandoned (`abandoned` set) when its rms radial residual over the problem's points
  // exceeds `abandon_fraction` times the state's mean semi-axis.
  struct SolveControl {
    double cost_tolerance{0.0};
    int check_iteration{0};  // 0: no checkpoint
    double abandon_fraction{std::numeric_limits<double>::infinity()};
    bool abandoned{false};
  };
  // Runs LM on `problem` from `s` (in place) for at most `max_iterations`; counts the
  // steps it took (accepted) in `accepted_steps` when given; `control` (when given)
  // replaces the options' cost tolerance and may abandon the solve at its checkpoint.
  FitSolveSummary Solve(const Problem& problem, int max_iterations, State* s,
                        int* accepted_steps = nullptr, SolveControl* control = nullptr) const;

  FitOptions options_;
  int max_points_{0};
  std::array<int, kFitParameterCount> mode_parameters_{};  // the parameters the mode estimates
  int num_mode_parameters_{0};
  std::vector<Eigen::Vector3d> p_O_;  // the subsample in O, capacity point_budget
  // p_O_'s and p_coarse_'s coordinates as arrays: all x, then all y, then all z (each
  // of the capacity's length), for the cost's vector loops.
  std::vector<double> soa_O_, soa_coarse_;
  // The last cost evaluation's blocks (EvaluateCost, read by EvaluateJacobian): scratch,
  // sized for point_budget points.
  mutable std::vector<fit_internal::CostBlock> cost_blocks_;
  int n_used_{0};
  // Every k-th of p_O_ (capacity coarse_points), its first n_coarse_visible_ seen.
  std::vector<Eigen::Vector3d> p_coarse_;
  int n_coarse_{0};
  int n_coarse_visible_{0};
  int n_visible_used_{0};  // the first n_visible_used_ of p_O_ were seen (not mirrored)
  double centre_limit_{0.0};
  Eigen::Vector3d a_initial_O_{Eigen::Vector3d::Zero()};  // the starts' semi-axes in O
  // This fit's largest semi-axis: max_axis, or the points' largest extent in O if smaller.
  double axis_limit_{2.0};
  bool has_support_{false};
  Eigen::Vector3d support_n_O_{Eigen::Vector3d::UnitZ()};  // the support plane in O
  double support_d_O_{0.0};
  // Point residuals evaluated by this Fit() so far (against options_.work_budget).
  mutable long work_used_{0};
  // The camera (SetViewpoint) in F and, during a Fit(), in O; the coverage grid of the seen
  // points' viewing directions (UncoveredShare), built on its first call in a fit.
  static constexpr int kCoverGrid = 64;
  Eigen::Vector3d viewpoint_F_{Eigen::Vector3d::Zero()};
  bool has_viewpoint_{false};
  Eigen::Vector3d viewpoint_O_{Eigen::Vector3d::Zero()};
  mutable bool cover_ready_{false}, cover_empty_{true};
  mutable double completed_uncovered_{-1.0};
  mutable Eigen::Vector3d cover_axis_{Eigen::Vector3d::UnitZ()}, cover_u_{Eigen::Vector3d::UnitX()},
      cover_w_{Eigen::Vector3d::UnitY()};
  mutable Eigen::Vector2d cover_origin_{Eigen::Vector2d::Zero()};
  mutable double cover_cell_{1.0};
  mutable std::array<std::uint8_t, kCoverGrid * kCoverGrid> cover_grid_{};
};

}  // namespace sqgrasp
