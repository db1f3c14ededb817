// The Levenberg-Marquardt superquadric fitter (see fit.hpp for the model and choices).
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

// Parameter indices.
constexpr int kA1 = 0, kE1 = 3, kE2 = 4, kT = 5, kW = 8;

// A cross-section with e2 above this is diamond-like (see FitOptions::diamond_check).
constexpr double kDiamondE2 = 1.3;
// Horizontal axes within this ratio describe the same cross-section turned 45 degrees
// (switching and the diamond check).
constexpr double kSimilarAxes = 0.7;

double ClampedExp(double v) { return std::exp(std::min(v, kMaxExp)); }

Eigen::Matrix3d RotationFromVector(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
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
  (*j)(kA1) += (*j)(kA1 + 1);
  (*j)(kA1 + 1) = 0.0;
}

}  // namespace

Status FitOptions::Validate() const {
  if (point_budget < 11)
    return Status::Error(StatusCode::kInvalidArgument, "fit.point_budget %d < 11", point_budget);
  if (max_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.max_iterations must be >= 1");
  if (exponent_starts < 1 || exponent_starts > kMaxExponentStarts)
    return Status::Error(StatusCode::kInvalidArgument, "fit.exponent_starts must be 1..%d",
                         kMaxExponentStarts);
  if (axis_permutations < 1 || axis_permutations > 3)
    return Status::Error(StatusCode::kInvalidArgument, "fit.axis_permutations must be 1..3");
  if (refine_iterations < 1)
    return Status::Error(StatusCode::kInvalidArgument, "fit.refine_iterations must be >= 1");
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
  if (!(loss_scale > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.loss_scale must be > 0");
  if (!(min_axis > 0.0) || !(max_axis > min_axis))
    return Status::Error(StatusCode::kInvalidArgument, "fit: need 0 < min_axis < max_axis");
  if (!(step_tolerance >= 0.0) || !(cost_tolerance >= 0.0) || !(gradient_tolerance >= 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit: tolerances must be >= 0");
  if (!(initial_damping > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.initial_damping must be > 0");
  if (!(max_centre_shift > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "fit.max_centre_shift must be > 0");
  return Status::Ok();
}

double FitPointResidual(FitResidual kind, const SuperquadricShape& s, const Eigen::Vector3d& p,
                        FitJacobianRow* J) {
  const double a1 = s.a.x(), a2 = s.a.y(), a3 = s.a.z(), e1 = s.e1, e2 = s.e2;
  const double p2 = 2.0 / e2, q2 = 2.0 / e1, r21 = e2 / e1;
  const double lx = std::log(std::max(std::abs(p.x()) / a1, kTiny));
  const double ly = std::log(std::max(std::abs(p.y()) / a2, kTiny));
  const double lz = std::log(std::max(std::abs(p.z()) / a3, kTiny));
  const double X = std::exp(p2 * lx), Y = std::exp(p2 * ly), Z = std::exp(q2 * lz);
  const double S = X + Y;
  const double lS = std::log(std::max(S, kTiny));
  const double W = std::exp(r21 * lS);
  const double F = W + Z;
  const double lF = std::log(std::max(F, kTiny));
  const double Fs = std::max(F, kTiny), Ss = std::max(S, kTiny);
  const double wF = W / Fs, zF = Z / Fs, xS = X / Ss, yS = Y / Ss;
  const double rn = p.norm();

  // h(|p|, ln F, e1, a): cF = dh/d(ln F); explicit partials in e1, a_i and along p.
  double h = 0.0, cF = 0.0, he1 = 0.0, ha = 0.0, hp = 0.0;  // ha: dh/da_i = ha / a_i
  switch (kind) {
    case FitResidual::kRadial: {
      const double G = ClampedExp(-0.5 * e1 * lF);  // 1 / t, t = radial scale of p
      h = rn * (1.0 - G);
      cF = 0.5 * e1 * rn * G;
      he1 = 0.5 * lF * rn * G;
      hp = 1.0 - G;  // times p / |p|
      break;
    }
    case FitResidual::kSolina: {
      const double V = std::sqrt(a1 * a2 * a3);
      const double T2 = ClampedExp(e1 * lF);
      h = V * (T2 - 1.0);
      cF = V * e1 * T2;
      he1 = V * T2 * lF;
      ha = 0.5 * h;
      break;
    }
    case FitResidual::kAuthors: {
      const double K = MetreInResidualUnits(FitResidual::kAuthors, s);
      const double t = ClampedExp(0.5 * e1 * lF);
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
  // Away from the axes (u >= 1e-6) the plain ratios are safe and save an exp each.
  auto axis_term = [&](double l, double coord, double a, double ratio) {
    if (coord == 0.0) return 0.0;
    const double u = std::abs(coord) / a;
    const double mag = u >= 1e-6 ? q2 * wF * ratio / std::abs(coord)
                                 : q2 / a * ClampedExp(lWF + (p2 - 1.0) * l - lS);
    return coord > 0.0 ? mag : -mag;
  };
  Eigen::Vector3d grad_lnF(axis_term(lx, p.x(), a1, xS), axis_term(ly, p.y(), a2, yS), 0.0);
  if (p.z() != 0.0) {
    const double u = std::abs(p.z()) / a3;
    const double mag = u >= 1e-6 ? q2 * zF / std::abs(p.z())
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

SuperquadricFitter::SuperquadricFitter(const FitOptions& options, int max_points)
    : options_(options), max_points_(std::max(max_points, 0)) {
  const int n = std::max(1, std::min(options_.point_budget, std::max(max_points_, 1)));
  p_O_.resize(static_cast<std::size_t>(n));
  // Active parameters by mode.
  for (int k = 0; k < 5; ++k) active_[num_active_++] = k;
  if (options_.mode == FitMode::kShapeYaw) {
    for (int k = kT; k < kT + 3; ++k) active_[num_active_++] = k;
    active_[num_active_++] = kW + 2;
  } else if (options_.mode == FitMode::kFull) {
    for (int k = kT; k < kT + 6; ++k) active_[num_active_++] = k;
  }
}

bool SuperquadricFitter::Evaluate(const State& s, Normal* out, bool with_jacobian) const {
  out->cost = 0.0;
  if (with_jacobian) {
    out->H.setZero();
    out->g.setZero();
  }
  const Eigen::Matrix3d R_SO = s.R_OS.transpose();
  const double unit = MetreInResidualUnits(options_.residual, s.shape);
  FitJacobianRow j;
  for (int i = 0; i < n_eval_; ++i) {
    const Eigen::Vector3d p_S = R_SO * (p_O_[static_cast<std::size_t>(i)] - s.t_OS);
    if (p_S.squaredNorm() < kMinPointRadius * kMinPointRadius) continue;
    const double r =
        FitPointResidual(options_.residual, s.shape, p_S, with_jacobian ? &j : nullptr);
    double c = 0.0, w = 1.0;
    LossOf(options_.loss, loss_scale_, r, &c, &w);
    if (round_ && with_jacobian) FoldRound(&j);
    if (i >= n_visible_used_ && mirrored_weight_ != 1.0) {
      c *= mirrored_weight_;
      w *= mirrored_weight_;
    }
    out->cost += c;
    if (with_jacobian) {
      out->H.selfadjointView<Eigen::Lower>().rankUpdate(j, w);
      out->g.noalias() += (w * r) * j;
    }
  }
  if (has_support_) {
    // Contact with the support: the vertical S axis k (the one closest to the plane
    // normal) reaches a_k below the centre. Rotation leaves it unchanged to first order
    // for an upright superquadric, so only a_k and the translation enter its Jacobian.
    const Eigen::Vector3d n_S = R_SO * support_n_O_;
    Eigen::Index k = 0;
    n_S.cwiseAbs().maxCoeff(&k);
    // In metres, times `unit` so that its weight means the same for the radial and the
    // authors' residual (Solina's has no fixed scale to metres; there it is in metres).
    const double gap = support_n_O_.dot(s.t_OS) + support_d_O_ - s.shape.a(k);
    const double r = unit * gap;
    const double w = options_.support_weight * n_eval_;
    out->cost += 0.5 * w * r * r;
    if (with_jacobian) {
      j.setZero();
      if (options_.residual == FitResidual::kAuthors) {
        for (int c = 0; c < 3; ++c) j(kA1 + c) = 0.25 * r / s.shape.a(c);  // d unit / d a_c
      }
      j(kA1 + k) -= unit;
      j.segment<3>(kT) = unit * n_S;
      if (round_) FoldRound(&j);
      out->H.selfadjointView<Eigen::Lower>().rankUpdate(j, w);
      out->g.noalias() += (w * r) * j;
    }
  }
  if (with_jacobian) out->H.triangularView<Eigen::StrictlyUpper>() = out->H.transpose();
  if (!std::isfinite(out->cost)) return false;
  if (with_jacobian && (!out->H.allFinite() || !out->g.allFinite())) return false;
  return true;
}

int SuperquadricFitter::Solve(State* s, int max_iterations, Normal* N) {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 11, 11>;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 11, 1>;
  // A round cross-section (round_): a2 follows a1 (Evaluate folds its column into a1's),
  // e2 stays 1 and the yaw about S's z is not observable, so those three are not estimated.
  int active[11]{};
  int P = 0;
  for (int k = 0; k < num_active_; ++k) {
    const int p = active_[k];
    if (round_ && (p == kA1 + 1 || p == kE2 || p == kW + 2)) continue;
    active[P++] = p;
  }
  if (round_) {  // the tie holds from the start
    s->shape.a.y() = s->shape.a.x();
    s->shape.e2 = 1.0;
  }
  // The robust loss scale in residual units, fixed for this run so that the cost the gain
  // ratio compares is the function whose gradient built the step (the authors' residual
  // scales with the shape: its metre is (a1 a2 a3)^(1/4)).
  loss_scale_ = options_.loss_scale * MetreInResidualUnits(options_.residual, s->shape);
  if (!Evaluate(*s, N, true)) {
    N->cost = std::numeric_limits<double>::infinity();
    return 0;
  }
  Mat H(P, P);
  Vec g(P), delta(P), x(P);
  Mat A(P, P);
  Eigen::LDLT<Mat> ldlt(P);
  Normal Nc;
  double lambda = options_.initial_damping;
  double nu = 2.0;
  int it = 0;
  while (it < max_iterations) {
    ++it;
    for (int r = 0; r < P; ++r) {
      g(r) = N->g(active[r]);
      for (int c = 0; c < P; ++c) H(r, c) = N->H(active[r], active[c]);
    }
    if (g.lpNorm<Eigen::Infinity>() <= options_.gradient_tolerance) break;
    // Marquardt's scaling by diag(J^T J), floored so that a parameter the points do not
    // see (a flat direction) is still damped.
    const double diag_max = H.diagonal().maxCoeff();
    A = H;
    for (int k = 0; k < P; ++k) A(k, k) += lambda * std::max(H(k, k), 1e-9 * diag_max + 1e-30);
    ldlt.compute(A);
    delta = ldlt.solve(-g);
    if (ldlt.info() != Eigen::Success || !delta.allFinite()) {
      lambda *= nu;
      nu *= 2.0;
      continue;
    }
    // The candidate, projected onto the bounds; the pose step stays on the manifold.
    State c = *s;
    Eigen::Vector3d dt = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero();
    for (int k = 0; k < P; ++k) {
      const int p = active[k];
      if (p < 3) {
        c.shape.a(p) = std::clamp(s->shape.a(p) + delta(k), options_.min_axis, options_.max_axis);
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
    if (round_) c.shape.a(1) = c.shape.a(0);
    c.t_OS = s->t_OS + s->R_OS * dt;
    c.R_OS = s->R_OS * RotationFromVector(w);

    for (int k = 0; k < P; ++k) {
      const int p = active[k];
      x(k) = p < 3 ? s->shape.a(p) : (p == kE1 ? s->shape.e1 : (p == kE2 ? s->shape.e2 : 0.0));
    }
    const double x_norm = x.norm() + s->t_OS.norm();
    if (delta.norm() <= options_.step_tolerance * (x_norm + options_.step_tolerance)) break;

    const double predicted = -(g.dot(delta) + 0.5 * delta.dot(H * delta));
    const bool finite = Evaluate(c, &Nc, true);
    const double actual = N->cost - Nc.cost;
    if (finite && predicted > 0.0 && actual > 0.0) {
      const double rho = actual / predicted;
      const double old_cost = N->cost;
      *s = c;
      *N = Nc;
      const double t = 2.0 * rho - 1.0;
      lambda *= std::max(1.0 / 3.0, 1.0 - t * t * t);
      nu = 2.0;
      if (actual <= options_.cost_tolerance * old_cost) break;
    } else {
      lambda *= nu;
      nu *= 2.0;
      if (lambda > 1e16) break;  // no descent left at any damping
    }
  }
  // Re-orthonormalise: many small rotation steps accumulate rounding.
  const Eigen::Quaterniond q(s->R_OS);
  s->R_OS = q.normalized().toRotationMatrix();
  return it;
}

Status SuperquadricFitter::Fit(const Point3f* points_F, int n, const RigidTransform& X_FO,
                               FitResult* result, const Plane* support_F, int visible) {
  if (result == nullptr) return Status::Error(StatusCode::kInvalidArgument, "fit: result is null");
  *result = FitResult{};
  auto fail = [&](Status st) {
    result->status = st;
    return st;
  };
  if (Status v = options_.Validate(); !v.ok()) return fail(v);
  if (n < 0 || (n > 0 && points_F == nullptr))
    return fail(Status::Error(StatusCode::kInvalidArgument, "fit: %d points at %p", n,
                              static_cast<const void*>(points_F)));
  if (n > max_points_)
    return fail(Status::Error(StatusCode::kCapacityExceeded, "fit: %d points, capacity %d", n,
                              max_points_));
  if (!X_FO.matrix().allFinite() || !IsRotation(X_FO.linear(), 1e-4))
    return fail(
        Status::Error(StatusCode::kInvalidArgument, "fit: initial pose is not a rigid transform"));

  has_support_ = false;
  if (support_F != nullptr && options_.support_weight > 0.0) {
    if (!support_F->n.allFinite() || !std::isfinite(support_F->d) ||
        std::abs(support_F->n.norm() - 1.0) > 1e-3)
      return fail(Status::Error(StatusCode::kInvalidArgument,
                                "fit: support plane is not a unit-normal plane"));
    has_support_ = true;
    support_n_O_ = X_FO.linear().transpose() * support_F->n;
    support_d_O_ = support_F->n.dot(X_FO.translation()) + support_F->d;
  }

  int finite = 0;
  for (int i = 0; i < n; ++i) finite += IsFinite(points_F[i]) ? 1 : 0;
  const int need = num_active_ + 1;
  if (finite < need)
    return fail(Status::Error(StatusCode::kDegenerate, "fit: %d finite points, need at least %d",
                              finite, need));

  // Deterministic, evenly strided subsample of the finite points (visible and mirrored
  // halves are both covered because the stride runs over the whole array).
  const int budget = static_cast<int>(p_O_.size());
  n_used_ = std::min(finite, budget);
  const RigidTransform X_OF = X_FO.inverse();
  n_visible_used_ = 0;
  {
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

  n_eval_ = n_used_;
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
  if (!(std::sqrt(lambda(2)) >= 1e-3))
    return fail(Status::Error(StatusCode::kDegenerate, "fit: points span %.2g m, need >= 1 mm",
                              std::sqrt(lambda(2))));
  if (!(std::sqrt(lambda(1)) >= 1e-3))
    return fail(Status::Error(StatusCode::kDegenerate,
                              "fit: points are collinear (second spread %.2g m, need >= 1 mm)",
                              std::sqrt(lambda(1))));

  Eigen::Vector3d a_O;
  if (options_.init == FitInit::kCovariance) {
    // Match each eigenvector to the O axis it is closest to; sqrt(3 lambda) is the
    // semi-axis of a uniform solid or sphere surface with that variance.
    a_O.setConstant(options_.min_axis);
    bool used[3] = {false, false, false};
    for (int e = 2; e >= 0; --e) {
      int best = -1;
      for (int ax = 0; ax < 3; ++ax)
        if (!used[ax] && (best < 0 || std::abs(eig.eigenvectors()(ax, e)) >
                                          std::abs(eig.eigenvectors()(best, e))))
          best = ax;
      used[best] = true;
      a_O(best) = std::sqrt(3.0 * lambda(e));
    }
  } else {
    a_O = 0.5 * (hi - lo);
  }
  a_O = a_O.cwiseMax(options_.min_axis).cwiseMin(options_.max_axis);
  centre_limit_ = options_.max_centre_shift * a_O.maxCoeff();

  State best;
  Normal best_eval, eval;
  double best_cost = std::numeric_limits<double>::infinity();
  auto consider = [&](State& s, int iterations) {
    const int used = Solve(&s, iterations, &eval);
    result->iterations += used;
    result->starts += 1;
    const bool sane = std::isfinite(eval.cost) && s.t_OS.norm() <= centre_limit_ &&
                      s.shape.a.allFinite() && s.R_OS.allFinite();
    if (sane && eval.cost < best_cost) {
      best_cost = eval.cost;
      best = s;
      best_eval = eval;
    }
  };

  const bool multi = options_.exponent_starts * options_.axis_permutations > 1 &&
                     options_.start_iterations < options_.max_iterations;
  const int start_iterations = options_.start_iterations;
  for (int perm = 0; perm < options_.axis_permutations; ++perm) {
    const Eigen::Matrix3d R = Permutation(perm);
    for (int k = 0; k < options_.exponent_starts; ++k) {
      State s;
      s.R_OS = R;
      s.t_OS.setZero();
      for (int c = 0; c < 3; ++c) s.shape.a(c) = a_O((c + perm) % 3);
      s.shape.e1 = FitOptions::kStartExponents[static_cast<std::size_t>(k)][0];
      s.shape.e2 = FitOptions::kStartExponents[static_cast<std::size_t>(k)][1];
      consider(s, multi ? start_iterations : options_.max_iterations);
    }
  }
  // With several starts, each ran a short budget; the best one continues to convergence.
  if (multi && std::isfinite(best_cost)) {
    State s = best;
    const int used = Solve(&s, options_.max_iterations - start_iterations, &eval);
    result->iterations += used;
    if (std::isfinite(eval.cost) && s.t_OS.norm() <= centre_limit_ && s.shape.a.allFinite() &&
        s.R_OS.allFinite() && eval.cost <= best_cost) {
      best_cost = eval.cost;
      best = s;
      best_eval = eval;
    }
  }

  // Two similar horizontal axes: the same cross-section 45 degrees turned, e2 -> 2 - e2,
  // axes scaled by 2^((1 - e2)/2) (square of half side a = diamond of half diagonal a sqrt 2).
  auto turned = [&](const State& base) {
    const SuperquadricShape& b = base.shape;
    State s = base;
    s.R_OS = base.R_OS * Eigen::AngleAxisd(M_PI / 4.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const double scale = std::pow(2.0, 0.5 * (1.0 - b.e2)) * 0.5 * (b.a.x() + b.a.y());
    s.shape.a.x() = s.shape.a.y() = std::clamp(scale, options_.min_axis, options_.max_axis);
    s.shape.e2 = std::clamp(2.0 - b.e2, kMinExponent, kMaxExponent);
    return s;
  };
  auto similar_horizontal = [](const SuperquadricShape& b) {
    return std::min(b.a.x(), b.a.y()) > kSimilarAxes * std::max(b.a.x(), b.a.y());
  };

  if (options_.switching && std::isfinite(best_cost)) {
    const State base = best;
    const SuperquadricShape& b = base.shape;
    // Axes cycled with their exponents (z takes the old x, then the old y).
    for (int perm = 1; perm <= 2; ++perm) {
      State s = base;
      s.R_OS = base.R_OS * Permutation(perm);
      for (int c = 0; c < 3; ++c) s.shape.a(c) = b.a((c + perm) % 3);
      s.shape.e1 = b.e2;
      s.shape.e2 = b.e1;
      consider(s, options_.switch_iterations);
    }
    if (similar_horizontal(b)) {
      State s = turned(base);
      consider(s, options_.switch_iterations);
    }
  } else if (options_.diamond_check && options_.mode != FitMode::kShape &&
             std::isfinite(best_cost) && best.shape.e2 > kDiamondE2 &&
             similar_horizontal(best.shape) && std::abs(best.R_OS(2, 2)) > 0.9) {
    // A square footprint fitted from a start whose yaw is off (or a round first guess) can
    // settle as a diamond: e2 near 2, 45 degrees turned, a local minimum. Its square
    // description is tried too; the lower cost stands.
    State s = turned(best);
    consider(s, options_.switch_iterations);
  }

  if (options_.refine_visible && options_.mode != FitMode::kShape && std::isfinite(best_cost) &&
      n_visible_used_ >= need && n_visible_used_ < n_used_) {
    Normal refined;
    const bool visible_only = options_.refine_mirrored_weight <= 0.0;
    n_eval_ = visible_only ? n_visible_used_ : n_used_;
    mirrored_weight_ = visible_only ? 1.0 : options_.refine_mirrored_weight;
    // The smaller horizontal extent of the completed-cloud fit: its axes projected on O's x-y.
    double min_h = std::numeric_limits<double>::infinity();
    for (int c = 0; c < 3; ++c)
      if (std::abs(best.R_OS(2, c)) < 0.7) min_h = std::min(min_h, best.shape.a(c));
    auto plausible = [&](const State& r) {
      const Eigen::Vector3d shift = r.t_OS - best.t_OS;
      const double change =
          (r.shape.a - best.shape.a).cwiseQuotient(best.shape.a).cwiseAbs().maxCoeff();
      return r.shape.a.allFinite() && r.R_OS.allFinite() &&
             std::hypot(shift.x(), shift.y()) <= options_.refine_max_shift * min_h &&
             change <= (round_ ? options_.round_max_axis_change : options_.refine_max_axis_change);
    };
    // In chunks of 5 iterations, so that a fit growing behind the visible side is given up
    // as soon as it leaves the plausible region instead of after the whole budget.
    auto refine = [&](State s) {
      bool ok = true;
      for (int done = 0; done < options_.refine_iterations && ok;) {
        const int chunk = std::min(5, options_.refine_iterations - done);
        const int used = Solve(&s, chunk, &refined);
        result->iterations += used;
        done += chunk;
        ok = std::isfinite(refined.cost) && plausible(s);
        if (used < chunk) break;  // converged
      }
      if (ok) {
        best = s;
        best_eval = refined;
        result->refined = true;
      }
      return ok;
    };
    // A round cross-section (upright, a1 ~ a2, e2 ~ 1: cans, cylinders, balls) is refined
    // as one: a2 = a1, e2 = 1. The front arc then fixes the centre and the radius, where a
    // free fit on the visible half can stretch an axis behind it.
    const SuperquadricShape& b = best.shape;
    const bool round =
        options_.refine_round && std::abs(best.R_OS(2, 2)) > 0.9 &&
        std::min(b.a.x(), b.a.y()) >= options_.round_axis_ratio * std::max(b.a.x(), b.a.y()) &&
        std::abs(b.e2 - 1.0) <= options_.round_max_e2_deviation;
    bool done = false;
    if (round) {
      State s = best;
      s.shape.a.x() = s.shape.a.y() = 0.5 * (b.a.x() + b.a.y());
      s.shape.e2 = 1.0;
      round_ = true;
      done = refine(s);
      round_ = false;
    }
    if (!done) refine(best);
    n_eval_ = n_used_;
    mirrored_weight_ = 1.0;
    if (result->refined && visible_only)
      n_used_ = n_visible_used_;  // the residual reported is over this fit's points
  }

  if (!std::isfinite(best_cost))
    return fail(Status::Error(StatusCode::kNotConverged,
                              "fit: no start gave a finite fit within the centre limit (%d starts)",
                              result->starts));

  result->sq.shape = best.shape;
  RigidTransform X_OS = RigidTransform::Identity();
  X_OS.linear() = best.R_OS;
  X_OS.translation() = best.t_OS;
  result->sq.X_FS = X_FO * X_OS;
  result->cost = best_eval.cost;
  // The radial distance whatever residual was minimised, so that it reads in metres.
  {
    const Eigen::Matrix3d R_SO = best.R_OS.transpose();
    double sum_sq = 0.0;
    for (int i = 0; i < n_used_; ++i) {
      const Eigen::Vector3d p_S = R_SO * (p_O_[static_cast<std::size_t>(i)] - best.t_OS);
      const double d = FitPointResidual(FitResidual::kRadial, best.shape, p_S, nullptr);
      sum_sq += d * d;
    }
    result->rms_residual = std::sqrt(sum_sq / n_used_);
  }
  result->points_used = n_used_;
  result->status = Status::Ok();
  return Status::Ok();
}

}  // namespace sqgrasp
