// The drawing room's primitives: an RGB image sized once, lines (solid or dashed, of a
// given thickness), circles, filled polygons, text from a built-in 5x7 bitmap font, and
// the pinhole projection of camera-frame points into pixels.
//
// Pixel (u, v) covers [u - 0.5, u + 0.5] x [v - 0.5, v + 0.5]: its centre is at (u, v), as
// in core/cloud.hpp's Intrinsics. Everything outside the image is clipped. Nothing here
// allocates after the Image is constructed, so a frame loop may draw into one image forever.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp::draw {

class Image {
 public:
  Image() = default;
  // Storage for max_width x max_height pixels, allocated once; shaped as that size, black.
  Image(int max_width, int max_height);

  // Reshapes within the capacity (no allocation) and fills with `fill`; false (unchanged)
  // when width * height exceeds it or a side is not positive.
  [[nodiscard]] bool Reset(int width, int height, Rgb fill = {});

  int width() const { return width_; }
  int height() const { return height_; }
  bool Inside(int u, int v) const { return u >= 0 && v >= 0 && u < width_ && v < height_; }
  Rgb& at(int u, int v) { return pixels_[static_cast<std::size_t>(v) * width_ + u]; }
  const Rgb& at(int u, int v) const { return pixels_[static_cast<std::size_t>(v) * width_ + u]; }
  // Row-major, width() * height() pixels of 3 bytes (r, g, b).
  const Rgb* data() const { return pixels_.data(); }

 private:
  std::vector<Rgb> pixels_;  // sized at construction, never resized
  int width_{0};
  int height_{0};
};

// Mixes `color` into pixel (u, v) with weight opacity in [0, 1] (1 replaces it); outside
// the image nothing happens.
void Blend(Image* image, int u, int v, Rgb color, double opacity = 1.0);

// How a line is drawn: a square brush `thickness` pixels wide; when dash_on > 0, dashes of
// dash_on pixels separated by dash_off pixels of gap, counted along the line.
struct Stroke {
  Rgb color{255, 255, 255};
  int thickness{1};
  int dash_on{0};
  int dash_off{0};
  double opacity{1.0};
};

// The segment from a to b (pixel coordinates), clipped to the image: every pixel whose
// centre is nearest to the segment's one-pixel steps is painted. `dash_phase` (optional)
// carries the dash position from one segment to the next of a polyline.
void DrawLine(Image* image, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
              const Stroke& stroke, double* dash_phase = nullptr);

// The circle of `radius` pixels around `centre`, drawn as a closed polyline of about one
// pixel per step; FillCircle paints every pixel whose centre lies within the radius.
void DrawCircle(Image* image, const Eigen::Vector2d& centre, double radius, const Stroke& stroke);
void FillCircle(Image* image, const Eigen::Vector2d& centre, double radius, Rgb color,
                double opacity = 1.0);

// Paints every pixel whose centre lies inside the polygon (even-odd rule; any simple or
// self-intersecting polygon of n <= kMaxPolygonVertices vertices, either orientation).
inline constexpr int kMaxPolygonVertices = 64;
void FillPolygon(Image* image, const Eigen::Vector2d* vertices, int n, Rgb color,
                 double opacity = 1.0);
// The scan conversion FillPolygon uses: paint(u, v) for every pixel of a width x height
// grid whose centre lies inside the polygon (nothing for n outside [3, kMaxPolygonVertices]
// or a non-finite vertex).
template <class Paint>
void ScanPolygon(const Eigen::Vector2d* vertices, int n, int width, int height, Paint&& paint);

// Text in the built-in 5x7 font (printable ASCII; anything else is drawn as '?'), each
// glyph cell 6 x 8 pixels times `scale`, top-left corner of the first cell at (u, v).
// '\n' starts a new line. Returns the width in pixels of the longest line.
inline constexpr int kGlyphWidth = 6;
inline constexpr int kGlyphHeight = 8;
int DrawText(Image* image, int u, int v, const char* text, Rgb color, int scale = 1);
// The width DrawText would cover: that of the longest line, pixels.
int TextWidth(const char* text, int scale = 1);
// The 5 columns of a glyph, left to right, bit 0 = top row of 7 (for tests).
const unsigned char* GlyphColumns(char c);

// Text on a filled box of `background` (opacity `background_opacity`), `pad` pixels around.
void DrawLabel(Image* image, int u, int v, const char* text, Rgb color, Rgb background,
               double background_opacity = 0.75, int scale = 1, int pad = 2);

// p_C -> pixel with the intrinsics; false (uv untouched) for points with z below 1 mm,
// which have no image.
bool Project(const Intrinsics& intrinsics, const Eigen::Vector3d& p_C, Eigen::Vector2d* uv);

template <class Paint>
void ScanPolygon(const Eigen::Vector2d* vertices, int n, int width, int height, Paint&& paint) {
  if (n < 3 || n > kMaxPolygonVertices) return;
  double lo = vertices[0].y();
  double hi = lo;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(vertices[i].x()) || !std::isfinite(vertices[i].y())) return;
    lo = std::min(lo, vertices[i].y());
    hi = std::max(hi, vertices[i].y());
  }
  const int v0 = std::max(0, static_cast<int>(std::ceil(lo)));
  const int v1 = std::min(height - 1, static_cast<int>(std::floor(hi)));
  double crossings[kMaxPolygonVertices];
  for (int v = v0; v <= v1; ++v) {
    int count = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d& p = vertices[i];
      const Eigen::Vector2d& q = vertices[(i + 1) % n];
      // Half-open in y, so a vertex on the scanline is counted once.
      if ((p.y() <= v && q.y() > v) || (q.y() <= v && p.y() > v)) {
        crossings[count++] = p.x() + (v - p.y()) * (q.x() - p.x()) / (q.y() - p.y());
      }
    }
    std::sort(crossings, crossings + count);
    for (int k = 0; k + 1 < count; k += 2) {
      const int u0 = std::max(0, static_cast<int>(std::ceil(crossings[k])));
      const int u1 = std::min(width - 1, static_cast<int>(std::floor(crossings[k + 1])));
      for (int u = u0; u <= u1; ++u) paint(u, v);
    }
  }
}

}  // namespace sqgrasp::draw
