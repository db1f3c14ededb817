// The superquadric fitter of the paper's section "Superquadric fitting": a Levenberg-
// Marquardt written here (after Ceres' tiny_solver) that fits a superellipsoid to one
// completed (visible + mirrored) object cloud, without touching the heap while it runs.
//
// Residual (reference.md section 1), selectable: the radial Euclidean distance of each
// point to the surface along the ray from the centre, r = |p| (1 - F(p)^(-e1/2)) (Jaklic et
// al. 2000, metres); the classic sqrt(a1 a2 a3) (F^e1 - 1) (Solina & Bajcsy); and the
// authors' released variant |p| (F^(e1/2) - 1) (a1 a2 a3)^(1/4), the default. Measured
// (README, issue 5): the authors' form fits the Table II kinds closer (mean at 0.9 m 0.93
// against 1.52 %, worst view 4.4 against 11.7 %): its volume factor leans towards the
// smaller of two near-equal fits, against the points that the sensor's depth-edge effects
// (rays jittered across the silhouette) put outside the true surface, which the radial
// form follows; grasping in clutter is the same within one scene of 200 (bench_grasp).
// Its units are not metres, so the robust loss scale and the support contact are
// converted (MetreInResidualUnits in fit.cpp).
// Whatever the fit's residual, FitResult::rms_residual is the radial distance in metres.
//
// Parameters: the shape (a1, a2, a3, e1, e2) and, by mode, the pose X_OS of the
// superquadric frame S in the initial object frame O (O from the pose stage: z = up).
// Pose steps are taken on the manifold: the translation step is in S, the rotation step
// is a rotation vector about S's axes, applied as X_OS <- X_OS * (Exp(w), dt) and re-
// anchored after every accepted step. Mode kShapeYaw rotates about S's z only, which stays
// O's z (the support normal). Bounds: a_i in [min_axis, max_axis], e1, e2 in [0.1, 1.9], by
// projecting every step onto the box (the gain ratio uses the projected step).
//
// What the benchmark (tools/bench_fit) showed to matter more than the solver: a contact
// residual with the support plane (objects rest on it, so the height is not left to the
// noisiest point); a refinement on the visible points alone that corrects the centre
// which mirroring took from the pose stage, kept only when it stays plausible, and run
// with the cross-section kept round for round objects (a free one stretches a half-seen
// cylinder behind it); and a check that a square cross-section did not settle as the
// equivalent 45-degree diamond.
//
// Memory: everything is sized in the constructor from (options, max_points). Fit() copies
// a deterministic, evenly strided subsample of at most `point_budget` points into that
// storage and accumulates J^T J (11x11) and J^T r (11) point by point: no N-row Jacobian.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/base/status.hpp"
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

  int point_budget{400};   // points used per fit, after mirroring (evenly strided subsample)
  int max_iterations{40};  // per start
  // Starts: every (e1, e2) pair of the list below times the first `axis_permutations`
  // cyclic axis assignments (1: S = O; 2: + S's z along O's x; 3: + along O's y).
  int exponent_starts{1};  // how many pairs of kStartExponents to use, 1..kMaxExponentStarts
  int axis_permutations{1};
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

  double step_tolerance{1e-5};  // stop when |dx| <= tol (|x| + tol)
  double cost_tolerance{1e-5};  // stop when the relative cost decrease is below this
  double gradient_tolerance{1e-12};
  double initial_damping{1e-3};  // lambda, relative to diag(J^T J)

  double min_axis{0.002};  // metres
  double max_axis{2.0};    // metres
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
  double refine_max_shift{0.35};
  double refine_max_axis_change{0.2};
  int refine_iterations{15};
  // Weight of the mirrored points during the refinement (0 = the visible points alone): a
  // little of the completed cloud holds the fit back from growing behind the visible side.
  double refine_mirrored_weight{0.0};
  // A completed-cloud fit with a round cross-section (upright, smaller horizontal axis >=
  // round_axis_ratio x the larger, |e2 - 1| <= round_max_e2_deviation: cans, cylinders,
  // balls) is refined with that cross-section kept round (a2 = a1, e2 = 1, no yaw), and
  // freely only if that fails the plausibility test. The seen front arc then fixes the
  // centre and the radius, where a free fit on a half-seen cylinder stretches one axis
  // behind it (measured: rejected in most views, leaving the pose stage's centre). It
  // cannot stretch one axis alone, so its axis-change limit is round_max_axis_change.
  bool refine_round{true};
  double round_axis_ratio{0.85};
  double round_max_e2_deviation{0.2};
  double round_max_axis_change{0.5};

  static constexpr int kMaxExponentStarts = 4;
  // (e1, e2) of the starts, in order: ellipsoid, box, cylinder, box-like cylinder ends.
  static constexpr std::array<std::array<double, 2>, kMaxExponentStarts> kStartExponents{
      {{1.0, 1.0}, {0.3, 0.3}, {0.3, 1.0}, {1.0, 0.3}}};

  // Empty when valid, else the reason.
  Status Validate() const;
};

struct FitResult {
  Superquadric sq;   // in the frame of the input points: p_F = sq.X_FS * p_S
  double cost{0.0};  // 0.5 sum rho(r_i) over the points used, at the best start
  // sqrt(mean d_i^2) over the points used, d_i the radial distance of point i to the
  // surface (metres, whatever FitOptions::residual the fit minimised).
  double rms_residual{0.0};
  int iterations{0};    // LM iterations over all starts
  int starts{0};        // starts (and switched candidates) run
  bool refined{false};  // the visible refinement was run and kept
  int points_used{0};
  Status status;  // OK, or why no fit was produced
};

// Internal: the residual of one point and its derivatives with respect to all 11
// parameters (a1, a2, a3, e1, e2, translation step in S (3), rotation step about S (3)),
// at p_S (the point in the superquadric's frame). Exposed for the Jacobian test.
using FitJacobianRow = Eigen::Matrix<double, 11, 1>;
double FitPointResidual(FitResidual kind, const SuperquadricShape& shape,
                        const Eigen::Vector3d& p_S, FitJacobianRow* jacobian);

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

  const FitOptions& options() const { return options_; }
  int max_points() const { return max_points_; }

 private:
  struct State {
    SuperquadricShape shape;
    Eigen::Matrix3d R_OS{Eigen::Matrix3d::Identity()};
    Eigen::Vector3d t_OS{Eigen::Vector3d::Zero()};
  };
  struct Normal {
    Eigen::Matrix<double, 11, 11> H;
    FitJacobianRow g;
    double cost{0.0};
  };

  // Cost (and normal equations when `normal` wants them) at `s`. False if non-finite.
  bool Evaluate(const State& s, Normal* normal, bool with_jacobian) const;
  // Runs LM from `s` (in place) for at most `max_iterations`; returns iterations used.
  int Solve(State* s, int max_iterations, Normal* final_eval);

  FitOptions options_;
  int max_points_{0};
  int active_[11]{};  // indices of the parameters the mode estimates
  int num_active_{0};
  std::vector<Eigen::Vector3d> p_O_;  // the subsample in O, capacity point_budget
  int n_used_{0};
  int n_visible_used_{0};        // the first n_visible_used_ of p_O_ were seen (not mirrored)
  int n_eval_{0};                // points Evaluate() looks at: n_used_, or the visible ones
  double mirrored_weight_{1.0};  // weight of p_O_[n_visible_used_, n_used_) in Evaluate()
  double centre_limit_{0.0};
  bool has_support_{false};
  bool round_{false};       // Solve/Evaluate: a2 tied to a1, e2 and yaw fixed (a round refinement)
  double loss_scale_{0.0};  // Evaluate's robust loss scale, set by Solve
  Eigen::Vector3d support_n_O_{Eigen::Vector3d::UnitZ()};  // the support plane in O
  double support_d_O_{0.0};
};

}  // namespace sqgrasp
