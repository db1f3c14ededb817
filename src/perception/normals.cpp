// Grid normals from integral images: box-smoothed points, then crossed central differences.
#include "sqgrasp/perception/normals.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace sqgrasp {

Status NormalsOptions::Validate() const {
  if (smoothing_radius < 0 || smoothing_radius > 32) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "normals.smoothing_radius must be in [0, 32], got %d", smoothing_radius);
  }
  if (tangent_offset < 1 || tangent_offset > 32) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "normals.tangent_offset must be in [1, 32], got %d", tangent_offset);
  }
  if (!(max_depth_step > 0.0 && max_depth_step < 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "normals.max_depth_step must be in (0, 1), got %g", max_depth_step);
  }
  return Status::Ok();
}

NormalsWorkspace::NormalsWorkspace(const NormalsOptions& /*options*/, int max_width, int max_height)
    : max_width_(max_width), max_height_(max_height) {
  const std::size_t table = static_cast<std::size_t>(max_width + 1) * (max_height + 1);
  const std::size_t pixels = static_cast<std::size_t>(max_width) * max_height;
  sx_.assign(table, 0.0);
  sy_.assign(table, 0.0);
  sz_.assign(table, 0.0);
  sn_.assign(table, 0);
  smoothed_.assign(pixels, NanPoint());
  normals_.assign(pixels, NanPoint());
  span_u0_.assign(static_cast<std::size_t>(max_height), 0);
  span_u1_.assign(static_cast<std::size_t>(max_height), -1);
  written_u0_.assign(static_cast<std::size_t>(max_height), 0);
  written_u1_.assign(static_cast<std::size_t>(max_height), -1);
}

namespace {

// Inclusive bounds of the nonzero bytes of a W x H mask (u1 < u0 when there are none), and
// per row v the span [row_u0[v], row_u1[v]] of its nonzero bytes (row_u1 < row_u0: none),
// eight bytes at a time.
void MaskBounds(const std::uint8_t* mask, int W, int H, int* u0, int* v0, int* u1, int* v1,
                std::int32_t* row_u0, std::int32_t* row_u1) {
  *u0 = W;
  *v0 = H;
  *u1 = -1;
  *v1 = -1;
  for (int v = 0; v < H; ++v) {
    const std::uint8_t* row = mask + static_cast<std::size_t>(v) * W;
    int first = -1, last = -1;
    int u = 0;
    for (; u + 8 <= W; u += 8) {
      std::uint64_t word;
      std::memcpy(&word, row + u, sizeof(word));
      if (word == 0) continue;
      for (int k = 0; k < 8; ++k) {
        if (row[u + k] == 0) continue;
        if (first < 0) first = u + k;
        last = u + k;
      }
    }
    for (; u < W; ++u) {
      if (row[u] == 0) continue;
      if (first < 0) first = u;
      last = u;
    }
    row_u0[v] = first < 0 ? 0 : first;
    row_u1[v] = first < 0 ? -1 : last;
    if (first < 0) continue;
    *u0 = std::min(*u0, first);
    *u1 = std::max(*u1, last);
    if (*v1 < 0) *v0 = v;
    *v1 = v;
  }
}

}  // namespace

void NormalsWorkspace::ResetOutside(int W, int H) {
  const int ww = written_width_;
  for (int v = 0; v < written_height_; ++v) {
    const int w0 = written_u0_[v], w1 = written_u1_[v];
    // What stays written: the new span of the same row, in a frame of the same shape.
    const bool same = ww == W && v < H;
    const int keep0 = same ? span_u0_[v] : 0, keep1 = same ? span_u1_[v] : -1;
    const std::size_t row = static_cast<std::size_t>(v) * ww;
    for (int u = w0; u <= w1; ++u) {
      if (u >= keep0 && u <= keep1) continue;
      smoothed_[row + u] = NanPoint();
      normals_[row + u] = NanPoint();
    }
  }
  for (int v = 0; v < H; ++v) {
    written_u0_[v] = span_u0_[v];
    written_u1_[v] = span_u1_[v];
  }
  written_width_ = W;
  written_height_ = H;
}

Status RunNormals(const NormalsOptions& options, const NormalsInput& input, NormalsWorkspace& ws,
                  NormalsResult* result) {
  *result = NormalsResult{};
  auto fail = [result](Status s) {
    result->status = s;
    return s;
  };
  if (input.cloud == nullptr) {
    return fail(Status::Error(StatusCode::kInvalidArgument, "normals: no input cloud"));
  }
  const OrganizedCloud& cloud = *input.cloud;
  const int W = cloud.width();
  const int H = cloud.height();
  if (!cloud.organized()) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "normals need an organized cloud, got %dx%d", W, H));
  }
  if (W > ws.max_width_ || H > ws.max_height_) {
    return fail(Status::Error(StatusCode::kCapacityExceeded,
                              "normals: frame %dx%d exceeds the workspace's %dx%d", W, H,
                              ws.max_width_, ws.max_height_));
  }
  const std::uint8_t* mask = input.mask;
  auto used = [&](int i) { return (mask == nullptr || mask[i] != 0) && IsFinite(cloud[i]); };

  // The box of the work: the mask's bounding box (the whole frame without a mask), and per
  // row the span of the mask's pixels: only those are smoothed and get normals.
  int bu0 = 0, bv0 = 0, bu1 = W - 1, bv1 = H - 1;
  std::int32_t* const span_u0 = ws.span_u0_.data();
  std::int32_t* const span_u1 = ws.span_u1_.data();
  if (mask != nullptr) {
    MaskBounds(mask, W, H, &bu0, &bv0, &bu1, &bv1, span_u0, span_u1);
  } else {
    for (int v = 0; v < H; ++v) span_u0[v] = 0, span_u1[v] = W - 1;
  }
  // Back to NaN what the last run wrote outside this run's spans (this run rewrites them).
  ws.ResetOutside(W, H);
  int computed = 0;
  if (bu1 < bu0 || bv1 < bv0) {
    result->normals = ws.normals_.data();
    result->width = W;
    result->height = H;
    result->computed = 0;
    result->status = Status::Ok();
    return result->status;
  }
  const int BW = bu1 - bu0 + 1, BH = bv1 - bv0 + 1;

  // Summed-area tables over the box: S[(v+1)*stride + u+1] = sum over [0..u] x [0..v] in
  // box coordinates (pixel (bu0 + u, bv0 + v)).
  const int stride = BW + 1;
  for (int u = 0; u <= BW; ++u) {
    ws.sx_[u] = ws.sy_[u] = ws.sz_[u] = 0.0;
    ws.sn_[u] = 0;
  }
  for (int v = 0; v < BH; ++v) {
    double rx = 0.0, ry = 0.0, rz = 0.0;
    std::int32_t rn = 0;
    const std::size_t up = static_cast<std::size_t>(v) * stride;
    const std::size_t row = up + stride;
    ws.sx_[row] = ws.sy_[row] = ws.sz_[row] = 0.0;
    ws.sn_[row] = 0;
    const int i0 = (bv0 + v) * W + bu0;
    for (int u = 0; u < BW; ++u) {
      const int i = i0 + u;
      if (used(i)) {
        const Point3f& p = cloud[i];
        rx += p.x();
        ry += p.y();
        rz += p.z();
        ++rn;
      }
      ws.sx_[row + u + 1] = ws.sx_[up + u + 1] + rx;
      ws.sy_[row + u + 1] = ws.sy_[up + u + 1] + ry;
      ws.sz_[row + u + 1] = ws.sz_[up + u + 1] + rz;
      ws.sn_[row + u + 1] = ws.sn_[up + u + 1] + rn;
    }
  }
  // Mean of the used points in the box of half-size r around (u, v) (box coordinates),
  // clamped to the work box: no pixel outside it is used.
  auto box_mean = [&](int u, int v, int r, Point3f* out) {
    const int u0 = std::max(0, u - r), u1 = std::min(BW - 1, u + r);
    const int v0 = std::max(0, v - r), v1 = std::min(BH - 1, v + r);
    const std::size_t a = static_cast<std::size_t>(v0) * stride + u0;
    const std::size_t b = static_cast<std::size_t>(v0) * stride + u1 + 1;
    const std::size_t c = static_cast<std::size_t>(v1 + 1) * stride + u0;
    const std::size_t d = static_cast<std::size_t>(v1 + 1) * stride + u1 + 1;
    const int n = ws.sn_[d] - ws.sn_[b] - ws.sn_[c] + ws.sn_[a];
    if (n <= 0) return false;
    const double inv = 1.0 / n;
    *out = Point3f(static_cast<float>((ws.sx_[d] - ws.sx_[b] - ws.sx_[c] + ws.sx_[a]) * inv),
                   static_cast<float>((ws.sy_[d] - ws.sy_[b] - ws.sy_[c] + ws.sy_[a]) * inv),
                   static_cast<float>((ws.sz_[d] - ws.sz_[b] - ws.sz_[c] + ws.sz_[a]) * inv));
    return true;
  };

  const float step = static_cast<float>(options.max_depth_step);
  const int R = options.smoothing_radius;
  for (int v = 0; v < BH; ++v) {
    for (int u = span_u0[bv0 + v] - bu0; u <= span_u1[bv0 + v] - bu0; ++u) {
      const int i = (bv0 + v) * W + bu0 + u;
      ws.smoothed_[i] = NanPoint();
      ws.normals_[i] = NanPoint();
      if (!used(i)) continue;
      const Point3f& p = cloud[i];
      // A box that straddles a depth edge drags the mean off the surface: shrink it.
      const float tolerance = 0.5f * step * p.z();
      Point3f s;
      if (R > 1 && box_mean(u, v, R, &s) && std::abs(s.z() - p.z()) <= tolerance) {
        ws.smoothed_[i] = s;
      } else if (R >= 1 && box_mean(u, v, 1, &s) && std::abs(s.z() - p.z()) <= tolerance) {
        ws.smoothed_[i] = s;
      } else {
        ws.smoothed_[i] = p;
      }
    }
  }

  const int T = options.tangent_offset;
  // Tangent along (du, dv) at pixel (u, v) (image coordinates) from smoothed points on the
  // same surface; smoothed_ is NaN outside the row spans.
  auto tangent = [&](int u, int v, int du, int dv, Eigen::Vector3f* t) {
    const int i = v * W + u;
    const Point3f& s0 = ws.smoothed_[i];
    const float z = s0.z();
    for (int o = T; o >= 1; --o) {
      const int up = u + o * du, vp = v + o * dv, um = u - o * du, vm = v - o * dv;
      const Point3f* plus = nullptr;
      const Point3f* minus = nullptr;
      if (up >= 0 && up < W && vp >= 0 && vp < H) {
        const Point3f& q = ws.smoothed_[vp * W + up];
        if (!std::isnan(q.z()) && std::abs(q.z() - z) <= step * z * o) plus = &q;
      }
      if (um >= 0 && um < W && vm >= 0 && vm < H) {
        const Point3f& q = ws.smoothed_[vm * W + um];
        if (!std::isnan(q.z()) && std::abs(q.z() - z) <= step * z * o) minus = &q;
      }
      if (plus != nullptr && minus != nullptr) {
        *t = *plus - *minus;
        return true;
      }
      if (plus != nullptr) {
        *t = *plus - s0;
        return true;
      }
      if (minus != nullptr) {
        *t = s0 - *minus;
        return true;
      }
    }
    return false;
  };

  for (int v = bv0; v <= bv1; ++v) {
    for (int u = span_u0[v]; u <= span_u1[v]; ++u) {
      const int i = v * W + u;
      if (std::isnan(ws.smoothed_[i].z())) continue;
      Eigen::Vector3f tu, tv;
      if (!tangent(u, v, 1, 0, &tu) || !tangent(u, v, 0, 1, &tv)) continue;
      Eigen::Vector3f n = tu.cross(tv);
      const float len = n.norm();
      if (!(len > 1e-12f)) continue;
      n /= len;
      if (n.dot(cloud[i]) > 0.0f) n = -n;  // towards the camera at the origin
      ws.normals_[i] = n;
      ++computed;
    }
  }
  result->normals = ws.normals_.data();
  result->width = W;
  result->height = H;
  result->computed = computed;
  result->status = Status::Ok();
  return result->status;
}

}  // namespace sqgrasp
