// The frame overlay (see draw/overlay.hpp).
#include "sqgrasp/draw/overlay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

namespace sqgrasp::draw {
namespace {

constexpr float kFar = std::numeric_limits<float>::infinity();
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kDark{20, 20, 20};

Rgb Lighter(Rgb c) {
  return {static_cast<std::uint8_t>((c.r + 255) / 2), static_cast<std::uint8_t>((c.g + 255) / 2),
          static_cast<std::uint8_t>((c.b + 255) / 2)};
}

// Least squares of y = slope x + offset from running sums.
struct LineFit {
  double n{0}, sx{0}, sxx{0}, sy{0}, sxy{0};
  void Add(double x, double y) {
    n += 1;
    sx += x;
    sxx += x * x;
    sy += y;
    sxy += x * y;
  }
  double Spread() const { return n * sxx - sx * sx; }
  double Slope() const { return (n * sxy - sx * sy) / Spread(); }
  double Offset() const { return (sy - Slope() * sx) / n; }
};

// "text" cut to at most `max_chars` characters into out (ending in ".." when cut).
void Truncate(const char* text, int max_chars, char* out, int capacity) {
  const int limit = std::clamp(max_chars, 3, capacity - 1);
  int n = 0;
  while (text[n] != '\0' && n < limit) {
    out[n] = text[n];
    ++n;
  }
  if (text[n] != '\0') {
    out[n - 2] = '.';
    out[n - 1] = '.';
  }
  out[n] = '\0';
}

// Why object o has no grasp, in its first failing stage.
const char* NoGraspReason(const DetectedObject& o) {
  if (!o.status.ok() && o.status.code() != StatusCode::kCapacityExceeded) return o.status.reason();
  if (!o.fit.status.ok()) return o.fit.status.reason();
  return o.grasps.status.reason();
}

}  // namespace

Rgb ObjectColor(int k) {
  static constexpr Rgb kColors[] = {{230, 159, 0}, {86, 180, 233}, {0, 158, 115},  {240, 228, 66},
                                    {0, 114, 178}, {213, 94, 0},   {204, 121, 167}};
  constexpr int n = static_cast<int>(sizeof(kColors) / sizeof(kColors[0]));
  return kColors[((k % n) + n) % n];
}

Status RecoverIntrinsics(const OrganizedCloud& cloud, Intrinsics* out) {
  if (!cloud.organized()) {
    return Status::Error(StatusCode::kDegenerate,
                         "no intrinsics: the cloud is not organized (%dx%d points)", cloud.width(),
                         cloud.height());
  }
  LineFit fu;
  LineFit fv;
  for (int v = 0; v < cloud.height(); ++v) {
    for (int u = 0; u < cloud.width(); ++u) {
      const Point3f& p = cloud.at(u, v);
      if (!IsFinite(p) || !(p.z() > 0.0f)) continue;
      fu.Add(static_cast<double>(p.x()) / p.z(), u);
      fv.Add(static_cast<double>(p.y()) / p.z(), v);
    }
  }
  if (fu.n < 100 || !(fu.Spread() > 1e-9 * fu.n * fu.n) || !(fv.Spread() > 1e-9 * fv.n * fv.n)) {
    return Status::Error(StatusCode::kDegenerate,
                         "no intrinsics: %.0f finite points do not span a camera image", fu.n);
  }
  Intrinsics k;
  k.fx = fu.Slope();
  k.cx = fu.Offset();
  k.fy = fv.Slope();
  k.cy = fv.Offset();
  k.width = cloud.width();
  k.height = cloud.height();
  double sum_sq = 0.0;
  for (int v = 0; v < cloud.height(); ++v) {
    for (int u = 0; u < cloud.width(); ++u) {
      const Point3f& p = cloud.at(u, v);
      if (!IsFinite(p) || !(p.z() > 0.0f)) continue;
      const Eigen::Vector2d uv = k.Project(p.cast<double>());
      sum_sq += (uv - Eigen::Vector2d(u, v)).squaredNorm();
    }
  }
  const double rms = std::sqrt(sum_sq / fu.n);
  if (!(rms <= 0.5) || !(k.fx > 0.0) || !(k.fy > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "no intrinsics: the points are not a pinhole image of their grid "
                         "(fx %.1f, fy %.1f, reprojection rms %.2f px, need <= 0.5)",
                         k.fx, k.fy, rms);
  }
  *out = k;
  return Status::Ok();
}

OverlayRenderer::OverlayRenderer(const Capacities& capacities, const GripperOptions& gripper)
    : gripper_(gripper),
      image_(capacities.frame_width, capacities.frame_height),
      depth_(static_cast<std::size_t>(capacities.frame_width) * capacities.frame_height, kFar),
      mask_(depth_.size(), 0),
      ring_(2 * static_cast<std::size_t>(OverlayOptions{}.outline_segments) + 2) {}

void OverlayRenderer::DrawBackground(const OrganizedCloud& cloud) {
  const int w = cloud.width();
  const int h = cloud.height();
  if (cloud.has_rgb()) {
    // Colour, darkened where there is no depth reading.
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i = cloud.Index(u, v);
        image_.at(u, v) = cloud.rgb(i);
        if (!IsFinite(cloud[i])) Blend(&image_, u, v, {}, 0.7);
      }
    }
    return;
  }
  // Shaded depth: nearer brighter, lit from the camera; no reading black.
  float z_lo = kFar;
  float z_hi = -kFar;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!IsFinite(cloud[i])) continue;
    z_lo = std::min(z_lo, cloud[i].z());
    z_hi = std::max(z_hi, cloud[i].z());
  }
  const double range = std::max(1e-3, static_cast<double>(z_hi) - z_lo);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Point3f& p = cloud.at(u, v);
      if (!IsFinite(p)) {
        image_.at(u, v) = {};
        continue;
      }
      double shade = 0.8;
      if (u + 1 < w && v + 1 < h && IsFinite(cloud.at(u + 1, v)) && IsFinite(cloud.at(u, v + 1))) {
        const Eigen::Vector3d du = (cloud.at(u + 1, v) - p).cast<double>();
        const Eigen::Vector3d dv = (cloud.at(u, v + 1) - p).cast<double>();
        const Eigen::Vector3d n = du.cross(dv);
        const double norm = n.norm() * p.cast<double>().norm();
        if (norm > 0.0) shade = 0.35 + 0.65 * std::abs(n.dot(p.cast<double>())) / norm;
      }
      const double grey = (235.0 - 150.0 * (p.z() - z_lo) / range) * shade;
      const auto g = static_cast<std::uint8_t>(std::clamp(std::lround(grey), 0L, 255L));
      image_.at(u, v) = {g, g, g};
    }
  }
}

void OverlayRenderer::DrawOutline(const OrganizedCloud& cloud, const Superquadric& sq_C, Rgb color,
                                  const OverlayOptions& options) {
  const int w = image_.width();
  const int h = image_.height();
  const int rings = std::max(options.outline_rings, 4);
  const int segments =
      std::clamp(options.outline_segments, 8, static_cast<int>(ring_.size() / 2) - 1);
  int u0 = w;
  int v0 = h;
  int u1 = -1;
  int v1 = -1;
  Eigen::Vector3d* previous = ring_.data();
  Eigen::Vector3d* current = ring_.data() + segments + 1;
  auto fill_ring = [&](Eigen::Vector3d* ring, int i) {
    const double eta = -kPi / 2.0 + kPi * i / rings;
    for (int j = 0; j <= segments; ++j) {
      const double omega = -kPi + 2.0 * kPi * j / segments;
      ring[j] = sq_C.X_FS * SurfacePoint(sq_C.shape, eta, omega);
    }
  };
  fill_ring(previous, 0);
  for (int i = 1; i <= rings; ++i) {
    fill_ring(current, i);
    for (int j = 0; j < segments; ++j) {
      const Eigen::Vector3d* corners[4] = {&previous[j], &previous[j + 1], &current[j + 1],
                                           &current[j]};
      Eigen::Vector2d uv[4];
      float z = kFar;
      bool visible = true;
      for (int c = 0; c < 4 && visible; ++c) {
        visible = Project(intrinsics_, *corners[c], &uv[c]);
        z = std::min(z, static_cast<float>(corners[c]->z()));
      }
      if (!visible) continue;
      ScanPolygon(uv, 4, w, h, [&](int u, int v) {
        const std::size_t at = static_cast<std::size_t>(v) * w + u;
        mask_[at] = 1;
        depth_[at] = std::min(depth_[at], z);
        u0 = std::min(u0, u);
        v0 = std::min(v0, v);
        u1 = std::max(u1, u);
        v1 = std::max(v1, v);
      });
    }
    std::swap(previous, current);
  }
  if (u1 < 0) return;
  auto covered = [&](int u, int v) {
    return u >= 0 && v >= 0 && u < w && v < h && mask_[static_cast<std::size_t>(v) * w + u] != 0;
  };
  const Rgb hidden_color = Lighter(color);
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      if (!covered(u, v)) continue;
      const bool edge =
          !covered(u - 1, v) || !covered(u + 1, v) || !covered(u, v - 1) || !covered(u, v + 1);
      if (!edge) continue;
      const float z = depth_[static_cast<std::size_t>(v) * w + u];
      const Point3f& p = cloud.at(u, v);
      const bool hidden = IsFinite(p) && p.z() < z - options.hidden_margin;
      if (hidden) {
        if (((u + v) / 4) % 2 == 0) Blend(&image_, u, v, hidden_color);
        continue;
      }
      Blend(&image_, u, v, color);
      // Thicken outwards.
      if (!covered(u - 1, v)) Blend(&image_, u - 1, v, color);
      if (!covered(u + 1, v)) Blend(&image_, u + 1, v, color);
      if (!covered(u, v - 1)) Blend(&image_, u, v - 1, color);
      if (!covered(u, v + 1)) Blend(&image_, u, v + 1, color);
    }
  }
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const std::size_t at = static_cast<std::size_t>(v) * w + u;
      mask_[at] = 0;
      depth_[at] = kFar;
    }
  }
}

void OverlayRenderer::DrawGripper(const Grasp& g_F, Rgb color, int thickness, double opacity,
                                  bool arrow) {
  const RigidTransform X_FG = GraspFrame(g_F.position_F, g_F.approach_F, g_F.closing_F);
  OrientedBox boxes[kGripperPartCount];
  GripperBoxes(gripper_, X_FG, g_F.opening, g_F.tip_offset, 0.0, boxes);
  const Stroke stroke{color, thickness, 0, 0, opacity};
  for (const OrientedBox& box : boxes) {
    Eigen::Vector2d uv[8];
    bool ok[8];
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
      const Eigen::Vector3d corner_F = box.center + box.R * s.cwiseProduct(box.half);
      ok[c] = Project(intrinsics_, X_CF_ * corner_F, &uv[c]);
    }
    // The 12 edges: corners differing in one bit.
    for (int c = 0; c < 8; ++c) {
      for (int bit = 1; bit < 8; bit <<= 1) {
        const int d = c | bit;
        if (d == c || !ok[c] || !ok[d]) continue;
        DrawLine(&image_, uv[c], uv[d], stroke);
      }
    }
  }
  Eigen::Vector2d tcp;
  if (!Project(intrinsics_, X_CF_ * g_F.position_F, &tcp)) return;
  DrawCircle(&image_, tcp, 3.0 + thickness, stroke);
  Eigen::Vector2d from;
  if (!arrow || !Project(intrinsics_, X_CF_ * g_F.pregrasp_F, &from)) return;
  DrawLine(&image_, from, tcp, stroke);
  const Eigen::Vector2d d = tcp - from;
  if (d.norm() < 1.0) return;
  const Eigen::Vector2d back = -d.normalized() * 9.0;
  const Eigen::Vector2d side(-back.y() * 0.5, back.x() * 0.5);
  DrawLine(&image_, tcp, tcp + back + side, stroke);
  DrawLine(&image_, tcp, tcp + back - side, stroke);
}

Status OverlayRenderer::Render(const OrganizedCloud& cloud, const FrameResult& frame,
                               const Intrinsics& intrinsics, const OverlayOptions& options,
                               const RejectedGrasp* rejected, int rejected_count) {
  if (!cloud.organized()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "picture: the cloud is not organized (%dx%d points), it has no image",
                         cloud.width(), cloud.height());
  }
  if (!image_.Reset(cloud.width(), cloud.height())) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "picture: %dx%d exceeds the capacities' frame size", cloud.width(),
                         cloud.height());
  }
  intrinsics_ = intrinsics;
  X_CF_ = frame.X_FC.inverse();
  DrawBackground(cloud);
  const int w = cloud.width();
  const int h = cloud.height();
  if (options.background_levels >= 2 && options.background_levels < 256) {
    const int steps = options.background_levels - 1;
    auto level = [steps](std::uint8_t c) {
      return static_cast<std::uint8_t>((c * steps + 127) / 255 * 255 / steps);
    };
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        Rgb& p = image_.at(u, v);
        p = {level(p.r), level(p.g), level(p.b)};
      }
    }
  }

  if (frame.plane.found) {
    const Plane& plane = frame.plane.plane;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (!IsFinite(cloud[i])) continue;
      if (std::abs(plane.SignedDistance(cloud[i].cast<double>())) > options.plane_band) continue;
      Blend(&image_, static_cast<int>(i % w), static_cast<int>(i / w), kPlaneTint, 0.35);
    }
  }
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    for (int i = 0; i < o.pixel_count; ++i) {
      const int p = o.pixels[i];
      Blend(&image_, p % w, p / w, ObjectColor(k), 0.45);
    }
  }
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    if (o.fit.status.ok()) DrawOutline(cloud, o.fit.sq, ObjectColor(k), options);
  }
  if (options.rejected && rejected != nullptr) {
    // Each rejected candidate: its approach as a 4 cm line ending at the object's centre and,
    // when it got as far as its contacts (the reasons after kContactNormal in the planner's
    // order), the closing line between them.
    const Stroke red{kRejectedColor, 1, 0, 0, 0.7};
    for (int i = 0; i < rejected_count; ++i) {
      const RejectedGrasp& r = rejected[i];
      if (r.object < 0 || r.object >= frame.object_count) continue;
      const Grasp& g = r.candidate.grasp;
      const Eigen::Vector3d centre_F = frame.objects[r.object].sq_F.X_FS.translation();
      Eigen::Vector2d a;
      Eigen::Vector2d b;
      if (Project(intrinsics_, X_CF_ * (centre_F - 0.04 * g.approach_F), &a) &&
          Project(intrinsics_, X_CF_ * centre_F, &b)) {
        DrawLine(&image_, a, b, red);
      }
      const bool has_contacts = r.candidate.rejection.has_value() &&
                                *r.candidate.rejection >= RejectReason::kContactNormal &&
                                *r.candidate.rejection != RejectReason::kCapacity;
      if (has_contacts && Project(intrinsics_, X_CF_ * g.contacts_F[0], &a) &&
          Project(intrinsics_, X_CF_ * g.contacts_F[1], &b)) {
        DrawLine(&image_, a, b, red);
      }
    }
  }
  for (int k = 0; k < frame.object_count; ++k) {
    const GraspSet& set = frame.objects[k].grasps;
    int drawn = 0;
    for (int i = 0; i < set.count && drawn < options.max_accepted_drawn; ++i) {
      if (k == frame.best_object && i == frame.best_grasp) continue;
      DrawGripper(set.grasps[i], kGraspColor, 1, 0.5, false);
      ++drawn;
    }
  }
  if (frame.best_object >= 0 && frame.best_grasp >= 0) {
    DrawGripper(frame.objects[frame.best_object].grasps.grasps[frame.best_grasp], kBestGraspColor,
                2, 1.0, true);
  }

  // Labels: the id at the top-left of each object, the reason under one without a grasp.
  char text[256];
  char cut[256];
  for (int k = 0; k < frame.object_count; ++k) {
    const DetectedObject& o = frame.objects[k];
    int lu = 0;
    int lv = 0;
    int bottom = 0;
    if (o.has_bbox) {
      lu = o.bbox_px[0];
      lv = o.bbox_px[1] - kGlyphHeight - 3;
      bottom = o.bbox_px[3] + 4;
    } else if (o.pixel_count > 0) {
      lu = o.pixels[0] % w;
      lv = o.pixels[0] / w;
      bottom = lv + kGlyphHeight + 4;
    }
    lu = std::clamp(lu, 2, std::max(2, w - 40));
    lv = std::clamp(lv, kGlyphHeight + 6, std::max(2, h - kGlyphHeight - 2));
    std::snprintf(text, sizeof(text), "#%d", o.id);
    DrawLabel(&image_, lu, lv, text, ObjectColor(k), kDark);
    if (o.grasps.count == 0) {
      std::snprintf(text, sizeof(text), "no grasp: %s", NoGraspReason(o));
      const char* reason = text;
      if (std::strncmp(text, "no grasp: no grasp", 18) == 0) reason = text + 10;
      Truncate(reason, (w - lu - 4) / kGlyphWidth, cut, sizeof(cut));
      DrawLabel(&image_, lu, std::clamp(bottom, 2, h - kGlyphHeight - 2), cut, kWhite, kDark);
    }
  }

  // Caption (top) and, with the rejected candidates, a legend of reasons (bottom left).
  if (frame.best_object >= 0) {
    const DetectedObject& o = frame.objects[frame.best_object];
    const Grasp& g = o.grasps.grasps[frame.best_grasp];
    std::snprintf(text, sizeof(text),
                  "best: object #%d, grasp %d of %d, score %.2f, width %.0f mm, fit rms %.1f mm",
                  o.id, frame.best_grasp + 1, o.grasps.count, g.score, 1000.0 * g.width,
                  1000.0 * o.fit.rms_residual);
  } else {
    std::snprintf(text, sizeof(text), "%s", frame.best_status.reason());
  }
  if (options.timing) {
    const std::size_t used = std::strlen(text);
    std::snprintf(text + used, sizeof(text) - used, " | frame %.1f ms", frame.timing.total_ms);
  }
  Truncate(text, (w - 8) / kGlyphWidth, cut, sizeof(cut));
  for (int v = 0; v < kGlyphHeight + 5 && v < h; ++v) {
    for (int u = 0; u < w; ++u) Blend(&image_, u, v, kDark, 0.8);
  }
  DrawText(&image_, 4, 3, cut, frame.best_object >= 0 ? kBestGraspColor : Rgb{255, 120, 120});
  if (options.rejected) {
    int counts[kRejectReasonCount] = {};
    int total = 0;
    for (int k = 0; k < frame.object_count; ++k) {
      for (int r = 0; r < kRejectReasonCount; ++r) {
        counts[r] += frame.objects[k].grasps.rejected[r];
        total += frame.objects[k].grasps.rejected[r];
      }
    }
    int lines = 1;
    for (int r = 0; r < kRejectReasonCount; ++r) lines += counts[r] > 0 ? 1 : 0;
    int v = h - lines * (kGlyphHeight + 2) - 4;
    std::snprintf(text, sizeof(text), "rejected candidates: %d", total);
    DrawLabel(&image_, 6, v, text, kRejectedColor, kDark);
    for (int r = 0; r < kRejectReasonCount; ++r) {
      if (counts[r] == 0) continue;
      v += kGlyphHeight + 2;
      std::snprintf(text, sizeof(text), "  %-22s %d", ToString(static_cast<RejectReason>(r)),
                    counts[r]);
      DrawLabel(&image_, 6, v, text, kRejectedColor, kDark);
    }
  }
  return Status::Ok();
}

std::vector<RejectedGrasp> ReplanRejected(const PipelineOptions& options,
                                          const FrameResult& frame) {
  std::vector<RejectedGrasp> out;
  const int n = frame.object_count;
  if (n == 0 || !frame.plane.found) return out;
  GraspPlanner planner(options.gripper, options.grasp, options.capacities);
  std::vector<Superquadric> objects(static_cast<std::size_t>(n));
  std::unique_ptr<bool[]> enabled(new bool[static_cast<std::size_t>(n)]);
  for (int k = 0; k < n; ++k) {
    const DetectedObject& o = frame.objects[k];
    objects[k] = o.sq_F;
    enabled[k] = o.status.ok() && o.fit.status.ok();
  }
  const Eigen::Vector3d up = frame.output_in_world ? Eigen::Vector3d::UnitZ() : frame.plane_F.n;
  if (!planner.SetScene(objects.data(), n, frame.plane_F, up, enabled.get()).ok()) return out;
  planner.SetViewpoint(frame.X_FC.translation());
  for (int k = 0; k < n; ++k) {
    const ObjectCloud& c = frame.objects[k].cloud;
    if (enabled[k]) {
      planner.SetObjectPoints(k, c.points.data(), c.total, frame.X_FC, c.visible).IgnoreError();
    }
  }
  GraspSet set;
  for (int k = 0; k < n; ++k) {
    if (!enabled[k]) continue;
    planner.Plan(k, &set).IgnoreError();
    for (int i = 0; i < planner.candidate_count(); ++i) {
      if (!planner.candidate(i).accepted()) out.push_back({k, planner.candidate(i)});
    }
  }
  return out;
}

}  // namespace sqgrasp::draw
