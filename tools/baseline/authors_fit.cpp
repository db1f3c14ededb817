#include "authors_fit.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

namespace sqgrasp::baseline {
namespace {

constexpr int kUnknowns = 11;

double Clamp(double e) { return std::clamp(e, 0.1, 1.9); }
// Semi-axes clamped as the exponents are (sqgrasp's own bounds, FitOptions min_axis and
// max_axis): without it the volume factor lets an axis shrink to zero, where every residual
// vanishes.
double ClampAxis(double a) { return std::clamp(std::abs(a), 0.002, 2.0); }

// The inside-outside function F with the authors' clamping.
double InsideOutside(const Eigen::Vector3d& q, double a, double b, double c, double e1, double e2) {
  e1 = Clamp(e1);
  e2 = Clamp(e2);
  a = ClampAxis(a);
  b = ClampAxis(b);
  c = ClampAxis(c);
  const double t1 = std::pow(std::abs(q.x() / a), 2.0 / e2);
  const double t2 = std::pow(std::abs(q.y() / b), 2.0 / e2);
  const double t3 = std::pow(std::abs(q.z() / c), 2.0 / e1);
  return std::pow(std::abs(t1 + t2), e2 / e1) + t3;
}

// The authors' create_transformation_matrix: Rz(az) Ry(ay) Rx(ax) * Translation(t).
Eigen::Isometry3d LmTransform(const Eigen::VectorXd& x) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(x[10], Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(x[9], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(x[8], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = t.linear() * Eigen::Vector3d(x[5], x[6], x[7]);
  return t;
}

// The residual vector of the authors' OptimizationFunctor, one value per point.
struct Functor {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;

  const std::vector<Eigen::Vector3d>* points{nullptr};  // pre-aligned
  int* evaluations{nullptr};

  int inputs() const { return kUnknowns; }
  int values() const { return static_cast<int>(points->size()); }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& f) const {
    ++*evaluations;
    const Eigen::Isometry3d t = LmTransform(x);
    const double scale = std::pow(ClampAxis(x[0]) * ClampAxis(x[1]) * ClampAxis(x[2]), 0.25);
    for (int i = 0; i < values(); ++i) {
      const Eigen::Vector3d q = t * (*points)[i];
      const double F = InsideOutside(q, x[0], x[1], x[2], x[3], x[4]);
      f[i] = q.norm() * (std::pow(F, Clamp(x[3]) / 2.0) - 1.0) * scale;
    }
    return 0;
  }
};

}  // namespace

AuthorsFit FitAuthorsLm(const std::vector<Point3f>& points) {
  AuthorsFit best;
  const int n = static_cast<int>(points.size());
  if (n < kUnknowns) return best;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Point3f& p : points) centroid += p.cast<double>();
  centroid /= n;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // pcl::computeCovarianceMatrix: a sum
  for (const Point3f& p : points) {
    const Eigen::Vector3d d = p.cast<double>() - centroid;
    covariance += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance);  // ascending, as eigen33
  std::vector<Eigen::Vector3d> aligned(n);
  double best_mse = HUGE_VAL;
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Matrix3d vectors = eig.eigenvectors();
    Eigen::Vector3d values = eig.eigenvalues();
    vectors.col(0).swap(vectors.col(axis));
    std::swap(values[0], values[axis]);
    // Pre-alignment X_AF: p_A = V^T (p_F - centroid).
    Eigen::Isometry3d X_AF = Eigen::Isometry3d::Identity();
    X_AF.linear() = vectors.transpose();
    X_AF.translation() = -(vectors.transpose() * centroid);
    for (int i = 0; i < n; ++i) aligned[i] = X_AF * points[i].cast<double>();

    Eigen::VectorXd x(kUnknowns);
    for (int k = 0; k < 3; ++k) x[k] = 3.0 * std::sqrt(std::max(values[k], 0.0) / n);
    x[3] = x[4] = 1.0;
    for (int k = 5; k < kUnknowns; ++k) x[k] = 0.0;

    Functor functor;
    functor.points = &aligned;
    functor.evaluations = &best.evaluations;
    Eigen::NumericalDiff<Functor> numeric(functor);
    Eigen::LevenbergMarquardt<Eigen::NumericalDiff<Functor>, double> lm(numeric);
    lm.minimize(x);

    // p_S = LmTransform(x) * p_A, so X_FS = (LmTransform(x) X_AF)^-1.
    Superquadric sq;
    sq.shape.a = {ClampAxis(x[0]), ClampAxis(x[1]), ClampAxis(x[2])};
    sq.shape.e1 = Clamp(x[3]);
    sq.shape.e2 = Clamp(x[4]);
    const Eigen::Isometry3d X_SF = LmTransform(x) * X_AF;
    sq.X_FS = X_SF.inverse();
    // The authors' sq_error and the radial rms, at the clamped parameters.
    const double scale = std::pow(sq.shape.a.prod(), 0.25);
    double sum = 0.0, sum_radial = 0.0;
    for (const Point3f& p : points) {
      const Eigen::Vector3d q = X_SF * p.cast<double>();
      const double F = InsideOutside(q, sq.shape.a.x(), sq.shape.a.y(), sq.shape.a.z(), sq.shape.e1,
                                     sq.shape.e2);
      const double r = q.norm() * (std::pow(F, sq.shape.e1 / 2.0) - 1.0) * scale;
      const double radial = q.norm() * (1.0 - std::pow(F, -sq.shape.e1 / 2.0));
      sum += r * r;
      sum_radial += radial * radial;
    }
    const double mse = sum / n;
    if (std::isfinite(mse) && sq.X_FS.matrix().allFinite() && sq.shape.a.minCoeff() > 0.0 &&
        mse < best_mse) {
      best_mse = mse;
      best.ok = true;
      best.sq = sq;
      best.mse = mse;
      best.rms_m = std::sqrt(sum_radial / n);
    }
  }
  return best;
}

}  // namespace sqgrasp::baseline
