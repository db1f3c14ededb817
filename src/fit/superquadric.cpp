// Superellipsoid model functions (see superquadric.hpp for the equations).
#include "sqgrasp/fit/superquadric.hpp"

#include <algorithm>
#include <cmath>

namespace sqgrasp {
namespace {

double Beta(double x, double y) {
  return std::exp(std::lgamma(x) + std::lgamma(y) - std::lgamma(x + y));
}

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
          s.a.y() * ce * SignedPow(std::sin(omega), s.e2),
          s.a.z() * SignedPow(std::sin(eta), s.e1)};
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

namespace {

// Steps t upwards from 0 to pi/4 on the quarter curve (a cos^e t, b sin^e t).
void StepQuarter(double a, double b, double e, double arc, std::vector<double>* out) {
  constexpr double kThreshold = 1e-2;  // below it the closed form near t = 0 is used
  constexpr int kMaxSteps = 4096;
  double t = 0.0;
  out->push_back(t);
  for (int k = 0; k < kMaxSteps; ++k) {
    double dt = 0.0;
    if (t < kThreshold) {
      dt = std::abs(std::pow(arc / b + std::pow(t, e), 1.0 / e) - t);
    } else {
      const double c = std::cos(t), s = std::sin(t);
      const double den = a * a * std::pow(c, 2.0 * e) * s * s * s * s +
                         b * b * std::pow(s, 2.0 * e) * c * c * c * c;
      dt = arc / e * std::sqrt(c * c * s * s / den);
    }
    if (!(dt > 0.0) || !std::isfinite(dt)) dt = 1e-6;
    // The first-order step can jump a sharp corner (small e) or crawl; correct it against
    // the true chord, within a bounded number of doublings and halvings.
    auto chord = [&](double u) {
      return std::hypot(a * (SignedPow(std::cos(u), e) - SignedPow(std::cos(t), e)),
                        b * (SignedPow(std::sin(u), e) - SignedPow(std::sin(t), e)));
    };
    for (int g = 0; g < 20 && chord(t + dt) < 0.6 * arc && t + dt < kPi / 4.0; ++g) dt *= 2.0;
    for (int g = 0; g < 40 && chord(t + dt) > 1.4 * arc; ++g) dt *= 0.5;
    t += std::max(dt, 1e-9);
    if (t >= kPi / 4.0) break;
    out->push_back(t);
  }
}

}  // namespace

std::vector<double> SuperellipseAngles(double a, double b, double e, double arc) {
  std::vector<double> low, high;
  if (!(a > 0.0) || !(b > 0.0) || !(e > 0.0) || !(arc > 0.0)) return {0.0, kPi / 2.0};
  StepQuarter(a, b, e, arc, &low);
  StepQuarter(b, a, e, arc, &high);  // phi = pi/2 - t, from the other end
  std::vector<double> t = low;
  for (auto it = high.rbegin(); it != high.rend(); ++it) {
    const double v = kPi / 2.0 - *it;
    if (v > t.back() + 1e-12) t.push_back(v);
  }
  t.back() = kPi / 2.0;  // exactly, so that the ends of the quarters meet
  // Where the two runs meet near pi/4 the gap can be up to two steps: bisect any chord
  // still longer than 1.4 arc.
  auto point = [&](double u) {
    return Eigen::Vector2d(a * SignedPow(std::cos(u), e), b * SignedPow(std::sin(u), e));
  };
  std::vector<double> out{t.front()};
  auto bisect = [&](auto&& self, double lo, double hi, int depth) -> void {
    if (depth < 48 && (point(hi) - point(lo)).norm() > 1.4 * arc) {
      const double mid = 0.5 * (lo + hi);
      self(self, lo, mid, depth + 1);
      self(self, mid, hi, depth + 1);
      return;
    }
    out.push_back(hi);
  };
  for (std::size_t i = 1; i < t.size(); ++i) bisect(bisect, t[i - 1], t[i], 0);
  return out;
}

namespace {

// Full-turn angles [0, 2 pi) from quarter angles q[0] = 0 .. q[m] = pi/2, without repeats.
std::vector<double> FullTurn(const std::vector<double>& q) {
  const std::size_t m = q.size() - 1;
  std::vector<double> w;
  w.reserve(4 * m);
  for (std::size_t i = 0; i < m; ++i) w.push_back(q[i]);
  for (std::size_t i = m; i >= 1; --i) w.push_back(kPi - q[i]);
  for (std::size_t i = 0; i < m; ++i) w.push_back(kPi + q[i]);
  for (std::size_t i = m; i >= 1; --i) w.push_back(2.0 * kPi - q[i]);
  return w;
}

// Eta from -pi/2 to pi/2 from quarter angles q[0] = 0 .. q[m] = pi/2.
std::vector<double> HalfTurn(const std::vector<double>& q) {
  std::vector<double> eta;
  for (std::size_t i = q.size() - 1; i >= 1; --i) eta.push_back(-q[i]);
  for (double v : q) eta.push_back(v);
  return eta;
}

}  // namespace

std::vector<Eigen::Vector3d> SampleSurface(const SuperquadricShape& s, double spacing) {
  std::vector<Eigen::Vector3d> points;
  if (!(spacing > 0.0)) return points;
  const double ring_scale = std::max(s.a.x(), s.a.y());
  const std::vector<double> eta = HalfTurn(SuperellipseAngles(ring_scale, s.a.z(), s.e1, spacing));
  for (double h : eta) {
    const double c = SignedPow(std::cos(h), s.e1);
    const double z = s.a.z() * SignedPow(std::sin(h), s.e1);
    if (c * ring_scale < 0.5 * spacing) {
      points.emplace_back(0.0, 0.0, z);
      continue;
    }
    for (double w : FullTurn(SuperellipseAngles(c * s.a.x(), c * s.a.y(), s.e2, spacing))) {
      points.emplace_back(c * s.a.x() * SignedPow(std::cos(w), s.e2),
                          c * s.a.y() * SignedPow(std::sin(w), s.e2), z);
    }
  }
  return points;
}

SurfaceMesh MeshSurface(const SuperquadricShape& s, double spacing) {
  SurfaceMesh mesh;
  if (!(spacing > 0.0)) return mesh;
  const std::vector<double> eta =
      HalfTurn(SuperellipseAngles(std::max(s.a.x(), s.a.y()), s.a.z(), s.e1, spacing));
  const std::vector<double> omega = FullTurn(SuperellipseAngles(s.a.x(), s.a.y(), s.e2, spacing));
  const int rings = static_cast<int>(eta.size()) - 2;  // without the poles
  const int cols = static_cast<int>(omega.size());
  if (rings < 1 || cols < 3) return mesh;
  mesh.vertices.push_back(SurfacePoint(s, -kPi / 2.0, 0.0));  // bottom pole: index 0
  for (int i = 1; i <= rings; ++i)
    for (double w : omega)
      mesh.vertices.push_back(SurfacePoint(s, eta[static_cast<std::size_t>(i)], w));
  mesh.vertices.push_back(SurfacePoint(s, kPi / 2.0, 0.0));  // top pole
  const int top = static_cast<int>(mesh.vertices.size()) - 1;
  auto at = [&](int ring, int col) { return 1 + ring * cols + (col % cols); };
  // Outward normal = dr/domega x dr/deta, so (omega+, then eta+) is counter-clockwise.
  for (int j = 0; j < cols; ++j) mesh.triangles.push_back({0, at(0, j + 1), at(0, j)});
  for (int i = 0; i + 1 < rings; ++i) {
    for (int j = 0; j < cols; ++j) {
      mesh.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      mesh.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  }
  for (int j = 0; j < cols; ++j)
    mesh.triangles.push_back({at(rings - 1, j), at(rings - 1, j + 1), top});
  return mesh;
}

double MeanRadialErrorRatio(const Superquadric& truth, const Superquadric& fitted, double spacing) {
  const std::vector<Eigen::Vector3d> samples = SampleSurface(truth.shape, spacing);
  if (samples.empty()) return 0.0;
  const RigidTransform X_fit_truth = fitted.X_FS.inverse() * truth.X_FS;
  double sum = 0.0;
  for (const Eigen::Vector3d& q : samples) {
    const Eigen::Vector3d p = X_fit_truth * q;
    const double r = p.norm();
    sum += r > 1e-12 ? RadialDistance(fitted.shape, p) / r : 1.0;
  }
  return sum / static_cast<double>(samples.size());
}

}  // namespace sqgrasp
