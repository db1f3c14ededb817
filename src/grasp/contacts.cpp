// Table I contacts, the curvature k(eta) and the antipodal search (see contacts.hpp).
#include "sqgrasp/grasp/contacts.hpp"

#include <algorithm>
#include <cmath>

namespace sqgrasp {
namespace {

constexpr double kHalfPi = kPi / 2.0;

// The superellipse's signed normal-line distance from the centre, scaled by 1/|p|: the
// sine of the angle between the normal and the radial line (sign tells the side).
double NormalOffset(double A, double B, double e, double t) {
  const double c = std::cos(t), s = std::sin(t);
  const double u = A * std::pow(c, e), v = B * std::pow(s, e);
  const double nu = std::pow(c, 2.0 - e) / A, nv = std::pow(s, 2.0 - e) / B;
  const double pn = std::hypot(u, v) * std::hypot(nu, nv);
  return pn > 0.0 ? (u * nv - v * nu) / pn : 0.0;
}

// The point of the plane's cross-section in direction (cos w, sin w), exactly on the
// surface: the radial intersection, r = ((|cos w|/A)^(2/e) + (|sin w|/B)^(2/e))^(-e/2).
Eigen::Vector2d RadialPoint(double A, double B, double e, double w) {
  const double c = std::cos(w), s = std::sin(w);
  const double f = std::pow(std::abs(c) / A, 2.0 / e) + std::pow(std::abs(s) / B, 2.0 / e);
  const double r = std::pow(f, -e / 2.0);
  return {r * c, r * s};
}

// Outward normal of the section at a curve point (gradient of the implicit form).
Eigen::Vector2d SectionNormal(double A, double B, double e, const Eigen::Vector2d& q) {
  const double p = 2.0 / e;
  const Eigen::Vector2d n(SignedPow(q.x() / A, p - 1.0) / A, SignedPow(q.y() / B, p - 1.0) / B);
  const double len = n.norm();
  return len > 0.0 ? Eigen::Vector2d(n / len) : Eigen::Vector2d(q.normalized());
}

ContactPair MakePair(const GraspPlane& g, const Eigen::Vector2d& q, ContactRule rule,
                     double patch_half_width) {
  ContactPair pair;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  p[g.i] = q.x();
  p[g.j] = q.y();
  // Contact 0 on the negative side of the closing line, so closing = p1 - p0 = 2 p.
  pair.p_S[0] = -p;
  pair.p_S[1] = p;
  pair.closing_S = p.normalized();
  const double t = SuperellipseParameter(g.A, g.B, g.e, std::abs(q.x()), std::abs(q.y()));
  pair.curvature = SuperellipseCurvature(g.A, g.B, g.e, t);
  pair.patch_curvature = PatchCurvature(g.A, g.B, g.e, q.x(), q.y(), patch_half_width);
  pair.rule = rule;
  return pair;
}

}  // namespace

const char* ToString(ContactRule rule) {
  switch (rule) {
    case ContactRule::kShorterAxis:
      return "shorter_axis";
    case ContactRule::kEitherAxis:
      return "either_axis";
    case ContactRule::kCircle:
      return "circle";
    case ContactRule::kDiagonal:
      return "diagonal";
    case ContactRule::kAntipodal:
      return "antipodal";
    case ContactRule::kLongerAxis:
      return "longer_axis";
  }
  return "unknown";
}

double SuperellipseCurvature(double A, double B, double e, double t) {
  t = std::clamp(t, 1e-6, kHalfPi - 1e-6);
  const double c = std::cos(t), s = std::sin(t);
  // The paper's k(eta) with (a1, a3) = (A, B), written with logs of c and s to stay finite
  // where c^(e-4) and s^(e-4) alone would overflow.
  const double lc = std::log(c), ls = std::log(s);
  const double num = std::abs(e - 2.0) * A * B * std::exp((e - 4.0) * (lc + ls));
  const double inner =
      A * A * std::exp((2.0 * e - 4.0) * lc) + B * B * std::exp((2.0 * e - 4.0) * ls);
  const double k = num / (e * std::pow(inner, 1.5));
  return std::isfinite(k) ? k : 1e12;
}

double PatchCurvature(double A, double B, double e, double u, double v, double delta) {
  const Eigen::Vector2d p(u, v);
  const Eigen::Vector2d n = SectionNormal(A, B, e, p);
  const Eigen::Vector2d tangent(-n.y(), n.x());
  Eigen::Vector2d ends[2];
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2d q = p + (k == 0 ? -delta : delta) * tangent;
    ends[k] = RadialPoint(A, B, e, std::atan2(q.y(), q.x()));
  }
  const Eigen::Vector2d n0 = SectionNormal(A, B, e, ends[0]), n1 = SectionNormal(A, B, e, ends[1]);
  const double arc = (ends[1] - p).norm() + (p - ends[0]).norm();
  const double turn = std::atan2(std::abs(n0.x() * n1.y() - n0.y() * n1.x()), n0.dot(n1));
  return arc > 0.0 ? turn / arc : 0.0;
}

double SuperellipseParameter(double A, double B, double e, double u, double v) {
  const double c = std::pow(std::clamp(std::abs(u) / A, 0.0, 1.0), 1.0 / e);
  const double s = std::pow(std::clamp(std::abs(v) / B, 0.0, 1.0), 1.0 / e);
  return std::atan2(s, c);
}

GraspPlane PlaneNormalTo(const SuperquadricShape& s, int approach_axis) {
  GraspPlane g;
  switch (approach_axis) {
    case 0:
      g.i = 1, g.j = 2, g.e = s.e1;
      break;  // y-z plane: vertical profile, e1
    case 1:
      g.i = 0, g.j = 2, g.e = s.e1;
      break;  // x-z plane: e1
    default:
      g.i = 0, g.j = 1, g.e = s.e2;
      break;  // x-y plane: horizontal section, e2
  }
  g.A = s.a[g.i];
  g.B = s.a[g.j];
  return g;
}

bool AntipodalParameter(double A, double B, double e, double* t_out, int grid) {
  if (!(e > 1.0) || grid < 2) return false;
  // Brackets include points next to the axis ends: for e just above 1 the pair sits at
  // tan t = (A/B)^(1/(e-1)), arbitrarily close to an axis.
  constexpr double kEnd = 1e-9;
  auto sample = [&](int k) {
    if (k == 0) return kEnd;
    if (k == grid + 1) return kHalfPi - kEnd;
    return (k - 0.5) * kHalfPi / grid;
  };
  double t0 = sample(0), g0 = NormalOffset(A, B, e, t0);
  for (int k = 1; k <= grid + 1; ++k) {
    const double t1 = sample(k), g1 = NormalOffset(A, B, e, t1);
    if (g0 != 0.0 && g1 != 0.0 && (g0 > 0.0) != (g1 > 0.0)) {
      double lo = t0, hi = t1, glo = g0;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi), gm = NormalOffset(A, B, e, mid);
        if ((gm > 0.0) == (glo > 0.0)) {
          lo = mid, glo = gm;
        } else {
          hi = mid;
        }
      }
      *t_out = 0.5 * (lo + hi);
      return true;
    }
    t0 = t1, g0 = g1;
  }
  return false;
}

int PlaneContacts(const SuperquadricShape& s, int approach_axis, const ContactOptions& options,
                  ContactPair* out, int capacity) {
  const GraspPlane g = PlaneNormalTo(s, approach_axis);
  int n = 0;
  auto push = [&](const Eigen::Vector2d& q, ContactRule rule) {
    if (n < capacity) out[n++] = MakePair(g, q, rule, options.patch_half_width);
  };
  const bool equal = std::abs(g.A - g.B) <= options.axis_equal_tolerance * std::max(g.A, g.B);
  const bool e_is_one = std::abs(g.e - 1.0) <= options.exponent_tolerance;
  // Axis ends (A, 0) and (0, B) satisfy the surface equation for every exponent, so the
  // axis rows of Table I are used as printed.
  const Eigen::Vector2d on_i(g.A, 0.0), on_j(0.0, g.B);
  const Eigen::Vector2d& shorter = g.A <= g.B ? on_i : on_j;
  const Eigen::Vector2d& longer = g.A <= g.B ? on_j : on_i;

  if (e_is_one && equal) {
    // Table I, e = 1, a1 = a2: (a1 cos w, a1 sin w) for all w. That point is on the surface
    // only for e exactly 1 and a1 = a2; within the tolerances the radial intersection in
    // direction w is used instead, which is on the surface for any e and axes.
    for (double w = 0.0; w < kPi - 1e-9; w += options.circle_step_rad) {
      push(RadialPoint(g.A, g.B, g.e, w), ContactRule::kCircle);
    }
    return n;
  }
  if (g.e < 1.0 || e_is_one) {
    if (equal) {
      push(on_i, ContactRule::kEitherAxis);
      push(on_j, ContactRule::kEitherAxis);
      return n;
    }
    push(shorter, ContactRule::kShorterAxis);
    if (options.longer_axis) push(longer, ContactRule::kLongerAxis);
    return n;
  }
  // e > 1: the flattest part of the section is away from the axes (where it has a vertex).
  if (equal) {
    // Table I prints (a1/sqrt2, a1/sqrt2, 0), which has F = 2^(1 - 1/e) != 1: it is on the
    // surface only for e = 1. The 45 degree point of the surface is a1 2^(-e/2) on each
    // axis (F = (2 (2^(-e/2))^(2/e)) = 1), and with unequal-but-within-tolerance axes the
    // radial intersection at 45 degrees generalises it.
    push(RadialPoint(g.A, g.B, g.e, 0.25 * kPi), ContactRule::kDiagonal);
    push(RadialPoint(g.A, g.B, g.e, -0.25 * kPi), ContactRule::kDiagonal);
    return n;
  }
  double t = 0.0;
  if (AntipodalParameter(g.A, g.B, g.e, &t)) {
    // r(t) = (A C^e, B S^e) is on the surface by construction; its mirror image in the
    // u axis is the second, symmetric solution the paper mentions.
    const double u = g.A * std::pow(std::cos(t), g.e), v = g.B * std::pow(std::sin(t), g.e);
    push({u, v}, ContactRule::kAntipodal);
    push({u, -v}, ContactRule::kAntipodal);
  }
  // The axis ends are antipodal too, at higher curvature ("a cusp for extreme cases").
  push(shorter, ContactRule::kShorterAxis);
  if (options.longer_axis) push(longer, ContactRule::kLongerAxis);
  return n;
}

double SupportDistance(const SuperquadricShape& s, const Eigen::Vector3d& u) {
  const double q1 = 2.0 / (2.0 - s.e1), q2 = 2.0 / (2.0 - s.e2);
  const double xy =
      std::pow(std::abs(s.a.x() * u.x()), q2) + std::pow(std::abs(s.a.y() * u.y()), q2);
  const double total = std::pow(xy, q1 / q2) + std::pow(std::abs(s.a.z() * u.z()), q1);
  return std::pow(total, 1.0 / q1);
}

bool LineExit(const SuperquadricShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
              Eigen::Vector3d* exit_S) {
  if (o.squaredNorm() == 0.0) {
    // Through the centre F is homogeneous, F(l d) = l^(2/e1) F(d): the exit is exact.
    const double F = InsideOutside(s, d);
    if (!(F > 0.0)) return false;
    *exit_S = d * std::pow(F, -s.e1 / 2.0);
    return true;
  }
  // The gauge G = F^(e1/2) is convex and 1-homogeneous, so along the line G - 1 is convex
  // with one root after the inside start: regula falsi with the Illinois modification
  // brackets it and converges superlinearly (bisection would need ~30 steps).
  auto g = [&](double l) { return std::pow(InsideOutside(s, o + l * d), s.e1 / 2.0) - 1.0; };
  double lo = 0.0, hi = o.norm() + s.a.norm() * 1.01;
  double glo = g(lo), ghi = g(hi);
  if (!(glo < 0.0) || !(ghi > 0.0)) return false;
  int side = 0;
  for (int it = 0; it < 40 && hi - lo > 1e-8; ++it) {
    const double x = (lo * ghi - hi * glo) / (ghi - glo);
    const double gx = g(x);
    if (gx > 0.0) {
      hi = x, ghi = gx;
      if (side == -1) glo *= 0.5;
      side = -1;
    } else {
      lo = x, glo = gx;
      if (side == 1) ghi *= 0.5;
      side = 1;
    }
    if (std::abs(gx) < 1e-10) break;
  }
  *exit_S = o + (glo > -ghi ? lo : hi) * d;
  return true;
}

}  // namespace sqgrasp
