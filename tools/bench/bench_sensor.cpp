// bench_sensor: what the depth sensor does, measured the same way on the real clouds of
// ../shared/data (the milk and mug scenes, every mOSD scene) and on synthetic frames that
// SceneRenderer renders from the same camera pose with the same intrinsics, so that the
// synthetic Kinect can be checked against the real one.
//
// Per real cloud: the intrinsics are fitted to its points (u = fx x/z + cx, v = fy y/z + cy,
// least squares), the support plane comes from the Pipeline's plane stage (default options,
// no extrinsics), and the camera pose is taken from that plane (height d above it, tilt from
// n; the table's top in the synthetic scene is that plane, five household objects - boxes,
// cylinders, mugs, as in mOSD - stand in a 0.4 x 0.3 m area where the optical axis meets it).
// The synthetic frame goes through the same plane stage and the same statistics:
//  - plane residual: robust spread (1.4826 x median absolute deviation about the bin's
//    median) of the signed distances of the plane's points (within kPlaneBand) per depth bin;
//  - quantisation: per depth bin, the median gap between consecutive distinct depth values
//    of all points, divided by z^2 (a Kinect's disparity step is about 2.85e-3 to 3.07e-3 z^2);
//  - depth steps along image rows: a step is a run of pixels where the medians of the valid
//    depths in the kWindow pixels left and right differ by more than kStepMin (and 8 noise
//    sigmas); around it, pixels are foreground (within a quarter of the step's height of the
//    near side), background (within a quarter of the far side), between (flying pixels) or
//    NaN. Transition width = pixels between the last foreground and the first background
//    pixel; NaN share within kNearPx pixels of that transition; flying share = between
//    pixels / valid pixels of the window; the NaN run on each side (projector shadow: the
//    background side of a foreground to the right or to the left);
//  - missing depth against incidence: the NaN share near steps per incidence angle of the
//    foreground surface at the step (its normal from the valid pixels 1-4 px inside), and the
//    NaN share of the 8 neighbours of every valid pixel per incidence angle of its local
//    normal (away from steps).
// The mug scene is a stereo camera, not a Kinect: it is printed but left out of the
// aggregate. Not a test: run it by hand.
//
//   build/tools/bench_sensor [--seed S] [DATA_DIR]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "sqgrasp/capture/kinect_depth.hpp"
#include "sqgrasp/io/format_error.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {
namespace {

using bench::Median;

constexpr double kPlaneBand = 0.025;  // m either side of the plane
constexpr int kWindow = 5;            // plateau half-window, px
constexpr double kStepMin = 0.03;     // m
constexpr int kNearPx = 3;
constexpr double kDegPerRad = 57.29577951308232;

constexpr std::array<double, 7> kDepthEdges = {0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0};
constexpr int kDepthBins = static_cast<int>(kDepthEdges.size()) - 1;
constexpr std::array<double, 7> kAngleEdges = {0, 45, 60, 70, 75, 80, 90};
constexpr int kAngleBins = static_cast<int>(kAngleEdges.size()) - 1;
// Step heights for the flying-pixel share: on a small step, a curved or sloped foreground
// surface (a cylinder near its silhouette) already lies a quarter of the step behind its
// near side, so the share there measures the scene's shapes as much as the sensor.
constexpr std::array<double, 4> kHeightEdges = {0.03, 0.06, 0.15, 10.0};
constexpr int kHeightBins = static_cast<int>(kHeightEdges.size()) - 1;

template <std::size_t N>
int Bin(const std::array<double, N>& edges, double x) {
  for (std::size_t i = 0; i + 1 < N; ++i) {
    if (x >= edges[i] && x < edges[i + 1]) return static_cast<int>(i);
  }
  return -1;
}

// Everything measured on a set of frames (one cloud, or pooled).
struct Stats {
  std::array<std::vector<double>, kDepthBins> residual;  // centred per cloud and bin
  // A pixel's residual minus the mean of the residuals 3 px up, down, left and right.
  std::array<std::vector<double>, kDepthBins> local;
  std::array<std::vector<double>, kDepthBins> step_coeff;
  int steps{0};
  std::vector<double> width_px;
  double near_nan{0}, near_total{0};
  double flying{0}, window_valid{0};
  std::array<double, kHeightBins> flying_by_height{}, valid_by_height{};
  std::vector<double> shadow_fore_right, shadow_fore_left;  // NaN px on the background side
  std::array<double, kAngleBins> step_nan{}, step_total{};
  std::array<double, kAngleBins> pix_nan{}, pix_total{};

  void Add(const Stats& o) {
    for (int b = 0; b < kDepthBins; ++b) {
      residual[b].insert(residual[b].end(), o.residual[b].begin(), o.residual[b].end());
      local[b].insert(local[b].end(), o.local[b].begin(), o.local[b].end());
      step_coeff[b].insert(step_coeff[b].end(), o.step_coeff[b].begin(), o.step_coeff[b].end());
    }
    steps += o.steps;
    width_px.insert(width_px.end(), o.width_px.begin(), o.width_px.end());
    near_nan += o.near_nan;
    near_total += o.near_total;
    flying += o.flying;
    window_valid += o.window_valid;
    for (int h = 0; h < kHeightBins; ++h) {
      flying_by_height[h] += o.flying_by_height[h];
      valid_by_height[h] += o.valid_by_height[h];
    }
    shadow_fore_right.insert(shadow_fore_right.end(), o.shadow_fore_right.begin(),
                             o.shadow_fore_right.end());
    shadow_fore_left.insert(shadow_fore_left.end(), o.shadow_fore_left.begin(),
                            o.shadow_fore_left.end());
    for (int a = 0; a < kAngleBins; ++a) {
      step_nan[a] += o.step_nan[a];
      step_total[a] += o.step_total[a];
      pix_nan[a] += o.pix_nan[a];
      pix_total[a] += o.pix_total[a];
    }
  }
};

double RobustSigma(std::vector<double> v) {
  if (v.size() < 20) return std::nan("");
  const double m = Median(v);
  for (double& x : v) x = std::abs(x - m);
  return 1.4826 * Median(v);
}

double Mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double Share(const std::vector<double>& v, double lo) {
  if (v.empty()) return std::nan("");
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double x) { return x >= lo; })) /
         static_cast<double>(v.size());
}

// Least-squares u = fx x/z + cx and v = fy y/z + cy over the finite points.
bool FitIntrinsics(const OrganizedCloud& cloud, Intrinsics* in) {
  double sxx[2] = {0, 0}, sx[2] = {0, 0}, sxy[2] = {0, 0}, sy[2] = {0, 0};
  double n = 0;
  for (int v = 0; v < cloud.height(); ++v) {
    for (int u = 0; u < cloud.width(); ++u) {
      const Point3f& p = cloud.at(u, v);
      if (!std::isfinite(p.z()) || p.z() <= 0) continue;
      const double a[2] = {p.x() / p.z(), p.y() / p.z()};
      const double b[2] = {static_cast<double>(u), static_cast<double>(v)};
      for (int k = 0; k < 2; ++k) {
        sxx[k] += a[k] * a[k];
        sx[k] += a[k];
        sxy[k] += a[k] * b[k];
        sy[k] += b[k];
      }
      n += 1;
    }
  }
  if (n < 100) return false;
  double f[2], c[2];
  for (int k = 0; k < 2; ++k) {
    const double det = n * sxx[k] - sx[k] * sx[k];
    if (std::abs(det) < 1e-12) return false;
    f[k] = (n * sxy[k] - sx[k] * sy[k]) / det;
    c[k] = (sy[k] - f[k] * sx[k]) / n;
  }
  in->fx = f[0];
  in->fy = f[1];
  in->cx = c[0];
  in->cy = c[1];
  in->width = cloud.width();
  in->height = cloud.height();
  return true;
}

double Depth(const OrganizedCloud& c, int u, int v) {
  if (u < 0 || v < 0 || u >= c.width() || v >= c.height()) return std::nan("");
  const float z = c.at(u, v).z();
  return std::isfinite(z) ? z : std::nan("");
}

// Incidence angle (deg) of the surface at (u, v) from the points du px either side along
// the row and dv along the column; NaN when one is missing.
double Incidence(const OrganizedCloud& c, int u0, int u1, int v, int dv) {
  auto at = [&](int u, int vv) -> const Point3f* {
    if (u < 0 || vv < 0 || u >= c.width() || vv >= c.height()) return nullptr;
    const Point3f& p = c.at(u, vv);
    return std::isfinite(p.z()) ? &p : nullptr;
  };
  const int um = (u0 + u1) / 2;
  const Point3f *a = at(u0, v), *b = at(u1, v), *up = at(um, v - dv), *dn = at(um, v + dv),
                *m = at(um, v);
  if (!a || !b || !up || !dn || !m) return std::nan("");
  const Eigen::Vector3d h = (*b - *a).cast<double>(), w = (*dn - *up).cast<double>();
  const Eigen::Vector3d n = h.cross(w);
  const Eigen::Vector3d ray = m->cast<double>();
  if (n.norm() < 1e-12) return std::nan("");
  return std::acos(std::min(1.0, std::abs(n.dot(ray)) / (n.norm() * ray.norm()))) * kDegPerRad;
}

Stats Measure(const OrganizedCloud& cloud, const Plane& plane) {
  Stats s;
  const int W = cloud.width(), H = cloud.height();
  // Plane residuals per depth bin, centred on each bin's median.
  std::array<std::vector<double>, kDepthBins> res;
  std::array<std::vector<float>, kDepthBins> depths;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const Point3f& p = cloud.at(u, v);
      if (!std::isfinite(p.z())) continue;
      const int b = Bin(kDepthEdges, p.z());
      if (b < 0) continue;
      depths[b].push_back(p.z());
      const double r = plane.SignedDistance(p.cast<double>());
      if (std::abs(r) <= kPlaneBand) res[b].push_back(r);
    }
  }
  auto inlier = [&](int u, int v, double* r) {
    if (u < 0 || v < 0 || u >= W || v >= H) return false;
    const Point3f& p = cloud.at(u, v);
    if (!std::isfinite(p.z())) return false;
    *r = plane.SignedDistance(p.cast<double>());
    return std::abs(*r) <= kPlaneBand;
  };
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      double r0, r1, r2, r3, r4;
      if (!inlier(u, v, &r0) || !inlier(u - 3, v, &r1) || !inlier(u + 3, v, &r2) ||
          !inlier(u, v - 3, &r3) || !inlier(u, v + 3, &r4))
        continue;
      const int b = Bin(kDepthEdges, cloud.at(u, v).z());
      // White noise of sigma s gives a spread of s sqrt(1 + 1/4): scaled back to s.
      if (b >= 0) s.local[b].push_back((r0 - 0.25 * (r1 + r2 + r3 + r4)) / std::sqrt(1.25));
    }
  }
  for (int b = 0; b < kDepthBins; ++b) {
    if (res[b].size() >= 200) {
      const double m = Median(res[b]);
      for (double r : res[b]) s.residual[b].push_back(r - m);
    }
    std::vector<float>& d = depths[b];
    std::sort(d.begin(), d.end());
    d.erase(std::unique(d.begin(), d.end()), d.end());
    for (std::size_t i = 1; i < d.size(); ++i) {
      const double z = 0.5 * (d[i] + d[i - 1]);
      s.step_coeff[b].push_back((d[i] - d[i - 1]) / (z * z));
    }
  }

  // Depth steps along rows.
  std::vector<char> near_step(static_cast<std::size_t>(W) * H, 0);
  std::vector<double> row(W), left, right;
  std::vector<double> med_l(W), med_r(W);
  std::vector<char> mark(W);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) row[u] = Depth(cloud, u, v);
    for (int u = 0; u < W; ++u) {
      mark[u] = 0;
      if (u < kWindow || u >= W - kWindow) continue;
      left.clear();
      right.clear();
      for (int k = 1; k <= kWindow; ++k) {
        if (std::isfinite(row[u - k])) left.push_back(row[u - k]);
        if (std::isfinite(row[u + k])) right.push_back(row[u + k]);
      }
      if (left.size() < 3 || right.size() < 3) continue;
      med_l[u] = Median(left);
      med_r[u] = Median(right);
      const double zf = std::min(med_l[u], med_r[u]);
      const double delta = std::abs(med_l[u] - med_r[u]);
      mark[u] = delta > std::max(kStepMin, 8.0 * kinect::kDepthSigmaCoefficient * zf * zf);
    }
    for (int u = 0; u < W;) {
      if (!mark[u]) {
        ++u;
        continue;
      }
      int e = u;
      while (e + 1 < W && mark[e + 1]) ++e;
      const int c = (u + e) / 2;
      const double zf = std::min(med_l[c], med_r[c]), zb = std::max(med_l[c], med_r[c]);
      const double delta = zb - zf, tol = 0.25 * delta;
      const bool fore_left = med_l[c] < med_r[c];
      const int lo = std::max(0, u - kWindow), hi = std::min(W - 1, e + kWindow);
      // Last foreground pixel a and first background pixel b past it, walking from the
      // foreground side.
      int a = -1, b = -1;
      const int step = fore_left ? 1 : -1;
      const int from = fore_left ? lo : hi, to = fore_left ? hi : lo;
      for (int x = from; x != to + step; x += step) {
        if (std::isfinite(row[x]) && std::abs(row[x] - zf) <= tol) a = x;
      }
      if (a >= 0) {
        for (int x = a + step; x != to + step; x += step) {
          if (std::isfinite(row[x]) && std::abs(row[x] - zb) <= tol) {
            b = x;
            break;
          }
        }
      }
      u = e + 1;
      if (a < 0 || b < 0) continue;
      ++s.steps;
      const int t0 = std::min(a, b), t1 = std::max(a, b);
      s.width_px.push_back(t1 - t0 - 1);
      int nan_between = 0;
      for (int x = t0 + 1; x < t1; ++x) nan_between += !std::isfinite(row[x]);
      (fore_left ? s.shadow_fore_left : s.shadow_fore_right).push_back(nan_between);
      int near_nan = 0, near_total = 0;
      for (int x = std::max(0, t0 - kNearPx); x <= std::min(W - 1, t1 + kNearPx); ++x) {
        near_nan += !std::isfinite(row[x]);
        ++near_total;
        near_step[static_cast<std::size_t>(v) * W + x] = 1;
      }
      s.near_nan += near_nan;
      s.near_total += near_total;
      const int hb = Bin(kHeightEdges, delta);
      for (int x = lo; x <= hi; ++x) {
        if (!std::isfinite(row[x])) continue;
        const bool between = row[x] > zf + tol && row[x] < zb - tol;
        s.window_valid += 1;
        s.flying += between;
        if (hb >= 0) {
          s.valid_by_height[hb] += 1;
          s.flying_by_height[hb] += between;
        }
      }
      // Incidence of the foreground surface 1-4 px inside its edge.
      const double ang = Incidence(cloud, a - 4 * step, a, v, 2);
      const int ab = std::isfinite(ang) ? Bin(kAngleEdges, ang) : -1;
      if (ab >= 0) {
        s.step_nan[ab] += near_nan;
        s.step_total[ab] += near_total;
      }
    }
  }
  // Missing neighbours of every valid pixel against its incidence, away from steps.
  for (int v = 3; v < H - 3; ++v) {
    for (int u = 3; u < W - 3; ++u) {
      if (!std::isfinite(Depth(cloud, u, v)) || near_step[static_cast<std::size_t>(v) * W + u])
        continue;
      const double ang = Incidence(cloud, u - 2, u + 2, v, 2);
      const int ab = std::isfinite(ang) ? Bin(kAngleEdges, ang) : -1;
      if (ab < 0) continue;
      int nan = 0;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du)
          nan += (du || dv) && !std::isfinite(Depth(cloud, u + du, v + dv));
      }
      s.pix_nan[ab] += nan;
      s.pix_total[ab] += 8;
    }
  }
  return s;
}

// Camera X_WC that sees the world plane z = table.height as `plane` (camera frame), image
// x kept horizontal, the table's top centre where the optical axis meets the plane.
bool PoseFromPlane(const Plane& plane, const Table& table, RigidTransform* X_WC) {
  const Eigen::Vector3d z_W = plane.n.normalized();
  Eigen::Vector3d x_W = Eigen::Vector3d::UnitX() - z_W.x() * z_W;
  if (x_W.norm() < 1e-6 || plane.n.z() > -1e-3) return false;
  x_W.normalize();
  const Eigen::Vector3d y_W = z_W.cross(x_W);
  Eigen::Matrix3d R_CW;  // rows: world axes in camera coordinates
  R_CW.row(0) = x_W;
  R_CW.row(1) = y_W;
  R_CW.row(2) = z_W;
  const Eigen::Matrix3d R_WC = R_CW;
  const double s = -plane.d / plane.n.z();  // optical axis meets the plane at (0, 0, s)
  X_WC->linear() = R_WC;
  X_WC->translation() = table.TopCenter() - R_WC * Eigen::Vector3d(0, 0, s);
  return true;
}

void PrintRow(const char* name, double real, double synth, const char* unit) {
  std::printf("  %-44s %10.4g %10.4g  %s\n", name, real, synth, unit);
}

void PrintComparison(const Stats& r, const Stats& y) {
  std::printf("\n%-46s %10s %10s\n", "statistic (Kinect clouds pooled)", "real", "synthetic");
  std::printf(" plane residual sigma (mm) per depth bin [points real / synthetic]\n");
  for (int b = 0; b < kDepthBins; ++b) {
    char name[64];
    std::snprintf(name, sizeof name, "%.2f-%.2f m [%zu / %zu]", kDepthEdges[b], kDepthEdges[b + 1],
                  r.residual[b].size(), y.residual[b].size());
    PrintRow(name, 1e3 * RobustSigma(r.residual[b]), 1e3 * RobustSigma(y.residual[b]), "mm");
  }
  std::printf(" local plane residual sigma (mm): against the mean of the residuals 3 px away\n");
  for (int b = 0; b < kDepthBins; ++b) {
    char name[64];
    std::snprintf(name, sizeof name, "%.2f-%.2f m", kDepthEdges[b], kDepthEdges[b + 1]);
    PrintRow(name, 1e3 * RobustSigma(r.local[b]), 1e3 * RobustSigma(y.local[b]), "mm");
  }
  std::printf(" same as sigma / z^2 (1/m), z the bin's middle\n");
  for (int b = 0; b < kDepthBins; ++b) {
    const double z = 0.5 * (kDepthEdges[b] + kDepthEdges[b + 1]);
    char name[64];
    std::snprintf(name, sizeof name, "%.2f-%.2f m", kDepthEdges[b], kDepthEdges[b + 1]);
    PrintRow(name, RobustSigma(r.residual[b]) / (z * z), RobustSigma(y.residual[b]) / (z * z),
             "1/m");
  }
  std::printf(" quantisation: median gap of distinct depths / z^2 per depth bin (1/m)\n");
  for (int b = 0; b < kDepthBins; ++b) {
    char name[64];
    std::snprintf(name, sizeof name, "%.2f-%.2f m [gaps %zu / %zu]", kDepthEdges[b],
                  kDepthEdges[b + 1], r.step_coeff[b].size(), y.step_coeff[b].size());
    PrintRow(name, Median(r.step_coeff[b]), Median(y.step_coeff[b]), "1/m");
  }
  std::printf(" depth steps along rows\n");
  PrintRow("steps found", r.steps, y.steps, "");
  PrintRow("transition width, mean", Mean(r.width_px), Mean(y.width_px), "px");
  PrintRow("transition width, median", Median(r.width_px), Median(y.width_px), "px");
  PrintRow("steps with width >= 1 px", Share(r.width_px, 1), Share(y.width_px, 1), "share");
  PrintRow("steps with width >= 3 px", Share(r.width_px, 3), Share(y.width_px, 3), "share");
  PrintRow("NaN within 3 px of the transition", r.near_nan / r.near_total,
           y.near_nan / y.near_total, "share");
  PrintRow("flying (between the sides) / valid", r.flying / r.window_valid,
           y.flying / y.window_valid, "share");
  for (int h = 0; h < kHeightBins; ++h) {
    char name[64];
    std::snprintf(name, sizeof name, "  steps of %.0f-%.0f cm [valid px %.0f / %.0f]",
                  100 * kHeightEdges[h], h + 1 < kHeightBins ? 100 * kHeightEdges[h + 1] : 999.0,
                  r.valid_by_height[h], y.valid_by_height[h]);
    PrintRow(name, r.flying_by_height[h] / r.valid_by_height[h],
             y.flying_by_height[h] / y.valid_by_height[h], "share");
  }
  PrintRow("NaN px in transition, fore on the right", Mean(r.shadow_fore_right),
           Mean(y.shadow_fore_right), "px");
  PrintRow("NaN px in transition, fore on the left", Mean(r.shadow_fore_left),
           Mean(y.shadow_fore_left), "px");
  std::printf(" NaN within 3 px of a step, by incidence of its foreground (deg) [steps]\n");
  for (int a = 0; a < kAngleBins; ++a) {
    char name[64];
    std::snprintf(name, sizeof name, "%2.0f-%2.0f deg [%.0f / %.0f]", kAngleEdges[a],
                  kAngleEdges[a + 1], r.step_total[a] / 7, y.step_total[a] / 7);
    PrintRow(name, r.step_nan[a] / r.step_total[a], y.step_nan[a] / y.step_total[a], "share");
  }
  std::printf(" NaN among the 8 neighbours of a valid pixel (away from steps), by incidence\n");
  for (int a = 0; a < kAngleBins; ++a) {
    char name[64];
    std::snprintf(name, sizeof name, "%2.0f-%2.0f deg [%.0f / %.0f px]", kAngleEdges[a],
                  kAngleEdges[a + 1], r.pix_total[a] / 8, y.pix_total[a] / 8);
    PrintRow(name, r.pix_nan[a] / r.pix_total[a], y.pix_nan[a] / y.pix_total[a], "share");
  }
}

int Usage() {
  std::fprintf(stderr,
               "usage: bench_sensor [--seed S] [--sensor KEY VALUE]... [DATA_DIR]\n"
               "  KEY: sigma_coefficient corr_floor corr_coefficient corr_cell lateral_px "
               "grazing_start grazing_full\n"
               "       projector_baseline occlusion_baseline (0 = off)\n");
  return 2;
}

int Run(int argc, char** argv) {
  std::string dir = SQGRASP_DATA_DIR;
  long seed = 1;
  SensorOptions sensor;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc) {
      seed = bench::ParseWhole(argv[++i], 0);
      if (seed < 0) return Usage();
    } else if (std::strcmp(argv[i], "--sensor") == 0 && i + 2 < argc) {
      const std::string key = argv[i + 1];
      char* end = nullptr;
      const double value = std::strtod(argv[i + 2], &end);
      if (end == argv[i + 2] || *end != '\0') return Usage();
      i += 2;
      if (key == "sigma_coefficient") {
        sensor.depth_sigma_coefficient = value;
      } else if (key == "corr_floor") {
        sensor.correlated_sigma_floor = value;
      } else if (key == "corr_coefficient") {
        sensor.correlated_sigma_coefficient = value;
      } else if (key == "corr_cell") {
        sensor.correlated_cell_px = value;
      } else if (key == "lateral_px") {
        sensor.lateral_sigma_px = value;
      } else if (key == "grazing_start") {
        sensor.grazing_start_deg = value;
      } else if (key == "grazing_full") {
        sensor.grazing_full_deg = value;
      } else if (key == "projector_baseline") {
        sensor.projector_baseline = value;
        sensor.projector_shadow = value != 0.0;
      } else if (key == "occlusion_baseline") {
        sensor.occlusion_baseline = value;
        sensor.camera_occlusion = value != 0.0;
      } else {
        return Usage();
      }
    } else if (argv[i][0] == '-') {
      return Usage();
    } else {
      dir = argv[i];
    }
  }
  int mosd_count = 0;
  const std::vector<std::string> files = bench::SharedRealClouds(dir, &mosd_count);
  if (mosd_count == 0) {
    std::fprintf(stderr, "bench_sensor: %s/mosd: no .pcd files\n", dir.c_str());
    return 2;
  }

  Pipeline pipeline{PipelineOptions{}};
  FrameResult result = pipeline.MakeResult();
  SceneRenderer renderer(16);
  if (Status st = sensor.Validate(); !st.ok()) {
    std::fprintf(stderr, "bench_sensor: %s\n", st.reason());
    return 2;
  }
  SceneOptions scene_options;
  scene_options.objects = 5;
  scene_options.kinds =
      KindBit(ObjectKind::kBox) | KindBit(ObjectKind::kCylinder) | KindBit(ObjectKind::kMug);
  scene_options.table.length = 1.6;
  scene_options.table.width = 1.2;

  std::printf("bench_sensor: real clouds against SceneRenderer at the same pose (seed %ld)\n",
              seed);
  std::printf(
      "sensor: sigma %.4g z^2, correlated %s %.4g m + %.4g z^2 over %.0f px, lateral %.2f px, "
      "grazing %.0f-%.0f deg, "
      "projector %s %.3f m, occlusion %s %.3f m\n",
      sensor.depth_sigma_coefficient, sensor.correlated_noise ? "on" : "off",
      sensor.correlated_sigma_floor, sensor.correlated_sigma_coefficient, sensor.correlated_cell_px,
      sensor.lateral_sigma_px, sensor.grazing_start_deg, sensor.grazing_full_deg,
      sensor.projector_shadow ? "on" : "off", sensor.projector_baseline,
      sensor.camera_occlusion ? "on" : "off", sensor.occlusion_baseline);
  std::printf("%-36s %7s %7s %6s %6s %6s %6s | %7s %7s %6s %6s\n", "cloud", "fx", "cx", "h m",
              "tilt", "steps", "width", "sig1m", "flying", "sStep", "sFly");
  Stats real_all, synth_all;
  int index = 0;
  for (const std::string& path : files) {
    ++index;
    io::PcdData pcd;
    try {
      pcd = io::ReadPcdFile(path);
    } catch (const io::FormatError& e) {
      std::fprintf(stderr, "bench_sensor: %s\n", e.what());
      return 2;
    }
    const std::string name = std::filesystem::path(path).filename().string();
    Intrinsics in;
    if (!FitIntrinsics(pcd.cloud, &in)) {
      std::fprintf(stderr, "bench_sensor: %s: too few points for the intrinsics\n", path.c_str());
      return 2;
    }
    pipeline.ProcessFrame(pcd.cloud, &result).IgnoreError();
    if (!result.plane.found) {
      std::printf("%-36s no plane\n", name.c_str());
      continue;
    }
    const Plane plane = result.plane.plane;
    const Stats real = Measure(pcd.cloud, plane);

    Scene scene;
    if (!PlaceObjects(scene_options, static_cast<std::uint64_t>(seed) * 1000 + index, &scene)
             .ok() ||
        !PoseFromPlane(plane, scene.table, &scene.X_WC)) {
      std::printf("%-36s no synthetic scene\n", name.c_str());
      continue;
    }
    scene.intrinsics = in;
    SensorFrame frame(in, 16);
    if (Status st =
            renderer.Render(scene, sensor, static_cast<std::uint64_t>(seed) + index, &frame);
        !st.ok()) {
      std::fprintf(stderr, "bench_sensor: %s\n", st.reason());
      return 1;
    }
    pipeline.ProcessFrame(frame.cloud, &result).IgnoreError();
    const Plane synth_plane = result.plane.found ? result.plane.plane : scene.TablePlaneInCamera();
    const Stats synth = Measure(frame.cloud, synth_plane);

    const double tilt = std::acos(std::min(1.0, std::abs(plane.n.z()))) * kDegPerRad;
    auto sig1 = [](const Stats& s) { return 1e3 * RobustSigma(s.residual[1]); };
    std::printf("%-36s %7.1f %7.1f %6.3f %6.1f %6d %6.2f | %7.2f %7.4f %6d %6.4f  (synth %6.2f)\n",
                name.c_str(), in.fx, in.cx, plane.d, tilt, real.steps, Mean(real.width_px),
                sig1(real), real.flying / real.window_valid, synth.steps,
                synth.flying / synth.window_valid, Mean(synth.width_px));
    if (name.find("stereo") != std::string::npos) continue;  // not a Kinect
    real_all.Add(real);
    synth_all.Add(synth);
  }
  std::printf(
      "(h: camera height above the plane; tilt: angle between the optical axis' "
      "normal and the plane normal; sig1m: plane sigma 0.75-1.0 m, mm)\n");
  PrintComparison(real_all, synth_all);
  return 0;
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) { return sqgrasp::Run(argc, argv); }
