// 2-D geometry: hull, column extremes, rotating calipers, circle fit, point in polygon.
#include "sqgrasp/core/geometry2d.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace sqgrasp {
namespace {

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

}  // namespace

int ConvexHull2d(Eigen::Vector2d* points, int n, Eigen::Vector2d* hull) {
  std::sort(points, points + n, [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  n = static_cast<int>(std::unique(points, points + n) - points);
  if (n < 3) {
    for (int i = 0; i < n; ++i) hull[i] = points[i];
    return n;
  }
  int k = 0;
  for (int i = 0; i < n; ++i) {  // lower hull
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  for (int i = n - 2, lower = k + 1; i >= 0; --i) {  // upper hull
    while (k >= lower && Cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  return k - 1;  // the last point repeats the first
}

int ColumnExtremes2d(const Eigen::Vector2d* in, int n, int bins, Eigen::Vector2d* out) {
  if (n <= 0) return 0;
  double u_min = in[0].x();
  double u_max = in[0].x();
  int i_min = 0;
  int i_max = 0;
  for (int i = 1; i < n; ++i) {
    if (in[i].x() < u_min) {
      u_min = in[i].x();
      i_min = i;
    }
    if (in[i].x() > u_max) {
      u_max = in[i].x();
      i_max = i;
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int b = 0; b < 2 * bins; ++b) out[b] = Eigen::Vector2d(nan, nan);
  const double scale = u_max > u_min ? bins / (u_max - u_min) : 0.0;
  for (int i = 0; i < n; ++i) {
    const int b = std::min(bins - 1, static_cast<int>((in[i].x() - u_min) * scale));
    Eigen::Vector2d& lo = out[2 * b];
    Eigen::Vector2d& hi = out[2 * b + 1];
    // NaN compares false, so the first point of a bin always enters.
    if (!(in[i].y() >= lo.y())) lo = in[i];
    if (!(in[i].y() <= hi.y())) hi = in[i];
  }
  int count = 0;
  for (int b = 0; b < 2 * bins; ++b) {
    if (!std::isnan(out[b].x())) out[count++] = out[b];
  }
  out[count++] = in[i_min];
  out[count++] = in[i_max];
  return count;
}

Rectangle2d MinAreaRectangle(const Eigen::Vector2d* p, int h) {
  Rectangle2d best;
  if (h <= 0) return best;
  if (h == 1) {
    best.centre = p[0];
    return best;
  }
  if (h == 2) {
    const Eigen::Vector2d d = p[1] - p[0];
    best.centre = 0.5 * (p[0] + p[1]);
    best.length = d.norm();
    if (best.length > 0.0) best.axis = d / best.length;
    return best;
  }
  double best_area = std::numeric_limits<double>::infinity();
  int j = 0;  // farthest along the edge direction
  int k = 0;  // farthest against it
  int m = 0;  // farthest from the edge (inward normal)
  constexpr double kEps = 1e-15;
  for (int i = 0; i < h; ++i) {
    const Eigen::Vector2d a = p[i];
    Eigen::Vector2d e = p[(i + 1) % h] - a;
    const double len = e.norm();
    if (len <= 0.0) continue;
    e /= len;
    const Eigen::Vector2d nrm(-e.y(), e.x());  // inward for a counter-clockwise polygon
    if (i == 0) {
      for (int q = 1; q < h; ++q) {
        if ((p[q] - a).dot(e) > (p[j] - a).dot(e)) j = q;
        if ((p[q] - a).dot(e) < (p[k] - a).dot(e)) k = q;
        if ((p[q] - a).dot(nrm) > (p[m] - a).dot(nrm)) m = q;
      }
    } else {
      // Each caliper only ever moves forward as the edge direction turns, so the whole
      // sweep is O(h). The step count bound guards against rounding on near-flat hulls.
      for (int s = 0; s < h && (p[(j + 1) % h] - p[j]).dot(e) > kEps; ++s) j = (j + 1) % h;
      for (int s = 0; s < h && (p[(k + 1) % h] - p[k]).dot(e) < -kEps; ++s) k = (k + 1) % h;
      for (int s = 0; s < h && (p[(m + 1) % h] - p[m]).dot(nrm) > kEps; ++s) m = (m + 1) % h;
    }
    const double e_max = (p[j] - a).dot(e);
    const double e_min = (p[k] - a).dot(e);
    const double n_max = (p[m] - a).dot(nrm);
    const double along = e_max - e_min;
    const double area = along * n_max;
    if (area < best_area * (1.0 - 1e-12)) {
      best_area = area;
      best.centre = a + e * (0.5 * (e_max + e_min)) + nrm * (0.5 * n_max);
      if (along >= n_max) {
        best.axis = e;
        best.length = along;
        best.width = n_max;
      } else {
        best.axis = nrm;
        best.length = n_max;
        best.width = along;
      }
    }
  }
  return best;
}

Circle2d FitCircle(const Eigen::Vector2d* p, int h) {
  Circle2d c;
  if (h < 3) return c;
  // Centred coordinates keep the normal equations well conditioned at any plane offset.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i = 0; i < h; ++i) mean += p[i];
  mean /= h;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (int i = 0; i < h; ++i) scatter += (p[i] - mean) * (p[i] - mean).transpose();
  // Collinear (or nearly) vertices: no circle; a huge one would fit them.
  if (!(scatter.determinant() > 1e-6 * scatter.trace() * scatter.trace())) return c;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int i = 0; i < h; ++i) {
    const Eigen::Vector2d u = p[i] - mean;
    const Eigen::Vector3d row(u.x(), u.y(), 1.0);
    A += row * row.transpose();
    b -= row * u.squaredNorm();
  }
  // Kasa: x^2 + y^2 + D x + E y + F = 0 in the least-squares sense.
  const Eigen::Vector3d def = A.ldlt().solve(b);
  Eigen::Vector2d centre(-0.5 * def.x(), -0.5 * def.y());
  const double r2 = centre.squaredNorm() - def.z();
  if (!def.allFinite() || !(r2 > 0.0)) return c;
  double radius = std::sqrt(r2);
  // Gauss-Newton on the geometric distance |u - c| - r, over the vertices near the first
  // fit (Kasa under-weights short arcs and lets a stray vertex pull the centre).
  const double gate = 2.5 * kCircleTolerance;
  for (int iter = 0; iter < 5; ++iter) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    int used = 0;
    for (int i = 0; i < h; ++i) {
      const Eigen::Vector2d u = p[i] - mean - centre;
      const double dist = u.norm();
      const double res = dist - radius;
      if (dist <= 0.0 || std::abs(res) > gate * radius) continue;
      const Eigen::Vector3d J(-u.x() / dist, -u.y() / dist, -1.0);
      JtJ += J * J.transpose();
      Jtr += J * res;
      ++used;
    }
    if (used < 3) break;
    const Eigen::Vector3d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) break;
    centre += step.head<2>();
    radius += step.z();
    if (step.norm() < 1e-9 * radius) break;
  }
  if (!(radius > 0.0) || !centre.allFinite()) return c;
  c.centre = centre + mean;
  c.radius = radius;
  const double tol = kCircleTolerance * radius;
  double perimeter = 0.0;
  double longest = 0.0;
  double on_length = 0.0;
  for (int i = 0; i < h; ++i) {
    const Eigen::Vector2d a = p[i] - c.centre;
    const Eigen::Vector2d e = p[(i + 1) % h] - c.centre;
    const Eigen::Vector2d m = 0.5 * (a + e);
    const double len = (e - a).norm();
    perimeter += len;
    longest = std::max(longest, len);
    if (std::abs(a.norm() - radius) > tol || std::abs(e.norm() - radius) > tol ||
        std::abs(m.norm() - radius) > tol) {
      continue;  // off the circle, or a chord (the unseen back of a round footprint)
    }
    on_length += len;
    c.arc += std::abs(std::atan2(a.x() * e.y() - a.y() * e.x(), a.dot(e)));
  }
  c.on_fraction = perimeter > longest ? on_length / (perimeter - longest) : 0.0;
  return c;
}

bool InsideConvexPolygon(const Eigen::Vector2d* hull, int h, const Eigen::Vector2d& q,
                         double margin) {
  if (h < 3) return false;
  for (int e = 0; e < h; ++e) {
    const Eigen::Vector2d& a = hull[e];
    const Eigen::Vector2d ab = hull[(e + 1) % h] - a;
    // Signed distance to the edge's line, positive inside (counter-clockwise hull).
    if ((ab.x() * (q.y() - a.y()) - ab.y() * (q.x() - a.x())) / ab.norm() < -margin) return false;
  }
  return true;
}

}  // namespace sqgrasp
