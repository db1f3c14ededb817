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

NormalsWorkspace::NormalsWorkspace(const NormalsOptions& options, int max_width, int max_height)
    : max_width_(max_width),
      max_height_(max_height),
      sum_rows_(2 * std::max(options.smoothing_radius, 1) + 2) {
  const std::size_t table = static_cast<std::size_t>(max_width + 1) * sum_rows_;
  const std::size_t pixels = static_cast<std::size_t>(max_width) * max_height;
  sums_.assign(table, SumCell{0.0, 0.0, 0.0, 0});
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

// Tangent along (DU, DV) (one of them 1, the other 0) at pixel (u, v) of a W x H frame from
// the smoothed points `s` (NaN: none) on the same surface as s[v W + u]: for the offsets o
// from T down to 1, the central difference when both ends lie within step z o in depth of
// it, else the one-sided difference to the end that does; false when no offset has one.
// Pixels whose every offset lies inside the frame skip the bounds tests.
template <int DU, int DV>
inline bool Tangent(const Point3f* s, int W, int H, int u, int v, int T, float step,
                    Eigen::Vector3f* t) {
  const int i = v * W + u;
  const Point3f& s0 = s[i];
  const float z = s0.z();
  const int at = DU ? u : v;
  const int size = DU ? W : H;
  const int stride = DU + DV * W;
  const bool inside = at - T >= 0 && at + T < size;
  for (int o = T; o >= 1; --o) {
    const Point3f* plus = nullptr;
    const Point3f* minus = nullptr;
    if (inside || at + o < size) {
      const Point3f& q = s[i + o * stride];
      if (!std::isnan(q.z()) && std::abs(q.z() - z) <= step * z * o) plus = &q;
    }
    if (inside || at - o >= 0) {
      const Point3f& q = s[i - o * stride];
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
  if (2 * std::max(options.smoothing_radius, 1) + 2 > ws.sum_rows_) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "normals: workspace sized for a smoothing radius below %d",
                              options.smoothing_radius));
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

  // Summed-area tables over the box: row j, cell u + 1 holds the sums over the pixels
  // [0..u] x [0..j-1] in box coordinates (pixel (bu0 + u, bv0 + v)); row 0 and cell 0 are
  // zero. The smoothing of box row v reads rows v - R to v + R + 1 only, so the rows are
  // built as the smoothing goes and kept in a ring of sum_rows_ (2 R + 2) rows.
  const int stride = BW + 1;
  const int ring = ws.sum_rows_;
  NormalsWorkspace::SumCell* const sums = ws.sums_.data();
  auto sum_row = [&](int j) { return sums + static_cast<std::size_t>(j % ring) * stride; };
  for (int u = 0; u <= BW; ++u) sums[u] = NormalsWorkspace::SumCell{0.0, 0.0, 0.0, 0};
  int built = 0;  // rows [0, built] are (or were) in the ring
  // Builds row j + 1 from row j. Only the row's mask span adds points: left of it the
  // running sums are zero (the row above is copied: +0.0 added changes no sum, and no sum
  // is -0.0), right of it they are the span's totals, added to the row above cell by cell.
  auto build_row = [&](int j) {
    double rx = 0.0, ry = 0.0, rz = 0.0;
    std::int32_t rn = 0;
    const NormalsWorkspace::SumCell* const up = sum_row(j);
    NormalsWorkspace::SumCell* const row = sum_row(j + 1);
    row[0] = NormalsWorkspace::SumCell{0.0, 0.0, 0.0, 0};
    const int i0 = (bv0 + j) * W + bu0;
    const int s0 = span_u0[bv0 + j] - bu0, s1 = span_u1[bv0 + j] - bu0;
    const int left = s1 < s0 ? BW : s0;  // cells [1, left] take the row above as it is
    std::memcpy(static_cast<void*>(row + 1), up + 1,
                sizeof(NormalsWorkspace::SumCell) * static_cast<std::size_t>(left));
    for (int u = left; u <= s1; ++u) {
      const int i = i0 + u;
      if (used(i)) {
        const Point3f& p = cloud[i];
        rx += p.x();
        ry += p.y();
        rz += p.z();
        ++rn;
      }
      row[u + 1] = NormalsWorkspace::SumCell{up[u + 1].x + rx, up[u + 1].y + ry, up[u + 1].z + rz,
                                             up[u + 1].n + rn};
    }
    for (int u = std::max(left, s1 + 1); u < BW; ++u) {
      row[u + 1] = NormalsWorkspace::SumCell{up[u + 1].x + rx, up[u + 1].y + ry, up[u + 1].z + rz,
                                             up[u + 1].n + rn};
    }
  };
  // Mean of the used points in the box of half-size r around (u, v) (box coordinates),
  // clamped to the work box: no pixel outside it is used. `top` and `bottom` are the table
  // rows of the box's first row and of the row after its last (sum_row(v0), sum_row(v1 + 1)).
  auto box_mean = [&](int u, int r, const NormalsWorkspace::SumCell* top,
                      const NormalsWorkspace::SumCell* bottom, Point3f* out) {
    const int u0 = std::max(0, u - r), u1 = std::min(BW - 1, u + r);
    const NormalsWorkspace::SumCell& a = top[u0];
    const NormalsWorkspace::SumCell& b = top[u1 + 1];
    const NormalsWorkspace::SumCell& c = bottom[u0];
    const NormalsWorkspace::SumCell& d = bottom[u1 + 1];
    const int n = d.n - b.n - c.n + a.n;
    if (n <= 0) return false;
    const double inv = 1.0 / n;
    *out = Point3f(static_cast<float>((d.x - b.x - c.x + a.x) * inv),
                   static_cast<float>((d.y - b.y - c.y + a.y) * inv),
                   static_cast<float>((d.z - b.z - c.z + a.z) * inv));
    return true;
  };

  const float step = static_cast<float>(options.max_depth_step);
  const int R = options.smoothing_radius;
  const int reach = std::max(R, 1);  // the largest box the smoothing takes
  for (int v = 0; v < BH; ++v) {
    for (const int last = std::min(BH, v + reach + 1); built < last; ++built) build_row(built);
    // The table rows of this row's boxes, half-size R and 1.
    const NormalsWorkspace::SumCell* const top_r = sum_row(std::max(0, v - R));
    const NormalsWorkspace::SumCell* const bottom_r = sum_row(std::min(BH - 1, v + R) + 1);
    const NormalsWorkspace::SumCell* const top_1 = sum_row(std::max(0, v - 1));
    const NormalsWorkspace::SumCell* const bottom_1 = sum_row(std::min(BH - 1, v + 1) + 1);
    for (int u = span_u0[bv0 + v] - bu0; u <= span_u1[bv0 + v] - bu0; ++u) {
      const int i = (bv0 + v) * W + bu0 + u;
      ws.smoothed_[i] = NanPoint();
      ws.normals_[i] = NanPoint();
      if (!used(i)) continue;
      const Point3f& p = cloud[i];
      // A box that straddles a depth edge drags the mean off the surface: shrink it.
      const float tolerance = 0.5f * step * p.z();
      Point3f s;
      if (R > 1 && box_mean(u, R, top_r, bottom_r, &s) && std::abs(s.z() - p.z()) <= tolerance) {
        ws.smoothed_[i] = s;
      } else if (R >= 1 && box_mean(u, 1, top_1, bottom_1, &s) &&
                 std::abs(s.z() - p.z()) <= tolerance) {
        ws.smoothed_[i] = s;
      } else {
        ws.smoothed_[i] = p;
      }
    }
  }

  const int T = options.tangent_offset;
  const Point3f* const smoothed = ws.smoothed_.data();
  for (int v = bv0; v <= bv1; ++v) {
    for (int u = span_u0[v]; u <= span_u1[v]; ++u) {
      const int i = v * W + u;
      if (std::isnan(smoothed[i].z())) continue;
      Eigen::Vector3f tu, tv;
      if (!Tangent<1, 0>(smoothed, W, H, u, v, T, step, &tu) ||
          !Tangent<0, 1>(smoothed, W, H, u, v, T, step, &tv)) {
        continue;
      }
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
