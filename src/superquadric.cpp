// Superellipsoid model functions (see superquadric.hpp for the equations).
#include "sqgrasp/superquadric.hpp"

#include <algorithm>
#include <cmath>

namespace sqgrasp {
namespace {

double Beta(double x, double y) { return std::exp(std::lgamma(x) + std::lgamma(y) - std::lgamma(x + y)); }

double Sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

}  // namespace

double SignedPow(double v, double e) {
  if (v == 0.0) return 0.0;
  return Sign(v) * std::pow(std::abs(v), e);
}

double InsideOutside(const SuperquadricShape& s, const Eigen::Vector3d& p) {
  const double X = std::pow(std::abs(p.x()) / s.a.x(), 2.0 / s.e2);
  const double Y = std::pow(std::abs(p.y()) / s.a.y(), 2.0 / s.e2);
  const double Z = std::pow(std::abs(p.z()) / s.a.z(), 2.0 / s.e1);
  return std::pow(X + Y, s.e2 / s.e1) + Z;
}

Eigen::Vector3d InsideOutsideGradient(const SuperquadricShape& s, const Eigen::Vector3d& p) {
  const double ux = std::abs(p.x()) / s.a.x();
  const double uy = std::abs(p.y()) / s.a.y();
  const double uz = std::abs(p.z()) / s.a.z();
  const double S = std::pow(ux, 2.0 / s.e2) + std::pow(uy, 2.0 / s.e2);
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  if (S > 0.0) {
    // dF/dx = (2/e1) S^(e2/e1 - 1) (|x|/a1)^(2/e2 - 1) sign(x) / a1; the exponent
    // 2/e2 - 1 > 0 for e2 < 2, so the factor vanishes (not blows up) at x = 0.
    const double outer = (2.0 / s.e1) * std::pow(S, s.e2 / s.e1 - 1.0);
    g.x() = outer * std::pow(ux, 2.0 / s.e2 - 1.0) * Sign(p.x()) / s.a.x();
    g.y() = outer * std::pow(uy, 2.0 / s.e2 - 1.0) * Sign(p.y()) / s.a.y();
  }
  g.z() = (2.0 / s.e1) * std::pow(uz, 2.0 / s.e1 - 1.0) * Sign(p.z()) / s.a.z();
  return g;
}

Eigen::Vector3d SurfaceNormal(const SuperquadricShape& s, const Eigen::Vector3d& p) {
  const Eigen::Vector3d g = InsideOutsideGradient(s, p);
  const double n = g.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return Eigen::Vector3d::UnitZ();
  return g / n;
}

Eigen::Vector3d SurfacePoint(const SuperquadricShape& s, double eta, double omega) {
  const double ce = SignedPow(std::cos(eta), s.e1);
  return {s.a.x() * ce * SignedPow(std::cos(omega), s.e2),
          s.a.y() * ce * SignedPow(std::sin(omega), s.e2), s.a.z() * SignedPow(std::sin(eta), s.e1)};
}

Eigen::Vector3d ParametricNormal(const SuperquadricShape& s, double eta, double omega) {
  const double ce = SignedPow(std::cos(eta), 2.0 - s.e1);
  Eigen::Vector3d n(ce * SignedPow(std::cos(omega), 2.0 - s.e2) / s.a.x(),
                    ce * SignedPow(std::sin(omega), 2.0 - s.e2) / s.a.y(),
                    SignedPow(std::sin(eta), 2.0 - s.e1) / s.a.z());
  const double len = n.norm();
  return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitZ();
}

double RadialDistance(const SuperquadricShape& s, const Eigen::Vector3d& p) {
  const double r = p.norm();
  if (r < 1e-12) return s.a.minCoeff();
  const double F = InsideOutside(s, p);
  return r * std::abs(1.0 - std::pow(F, -s.e1 / 2.0));
}

double Volume(const SuperquadricShape& s) {
  return 2.0 * s.a.x() * s.a.y() * s.a.z() * s.e1 * s.e2 * Beta(s.e1 / 2.0 + 1.0, s.e1) *
         Beta(s.e2 / 2.0, s.e2 / 2.0);
}

}  // namespace sqgrasp
