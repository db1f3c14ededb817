// Drawing primitives (see draw/image.hpp).
#include "sqgrasp/draw/image.hpp"

#include <algorithm>
#include <cmath>

namespace sqgrasp::draw {
namespace {

// 5x7 glyphs of printable ASCII 32..126, column-major, bit 0 = top row.
constexpr unsigned char kFont[95][5] = {
    {0x00, 0x00, 0x00, 0x00, 0x00}, {0x00, 0x00, 0x5F, 0x00, 0x00}, {0x00, 0x07, 0x00, 0x07, 0x00},
    {0x14, 0x7F, 0x14, 0x7F, 0x14}, {0x24, 0x2A, 0x7F, 0x2A, 0x12}, {0x23, 0x13, 0x08, 0x64, 0x62},
    {0x36, 0x49, 0x56, 0x20, 0x50}, {0x00, 0x05, 0x03, 0x00, 0x00}, {0x00, 0x1C, 0x22, 0x41, 0x00},
    {0x00, 0x41, 0x22, 0x1C, 0x00}, {0x2A, 0x1C, 0x7F, 0x1C, 0x2A}, {0x08, 0x08, 0x3E, 0x08, 0x08},
    {0x00, 0x50, 0x30, 0x00, 0x00}, {0x08, 0x08, 0x08, 0x08, 0x08}, {0x00, 0x60, 0x60, 0x00, 0x00},
    {0x20, 0x10, 0x08, 0x04, 0x02}, {0x3E, 0x51, 0x49, 0x45, 0x3E}, {0x00, 0x42, 0x7F, 0x40, 0x00},
    {0x42, 0x61, 0x51, 0x49, 0x46}, {0x21, 0x41, 0x45, 0x4B, 0x31}, {0x18, 0x14, 0x12, 0x7F, 0x10},
    {0x27, 0x45, 0x45, 0x45, 0x39}, {0x3C, 0x4A, 0x49, 0x49, 0x30}, {0x01, 0x71, 0x09, 0x05, 0x03},
    {0x36, 0x49, 0x49, 0x49, 0x36}, {0x06, 0x49, 0x49, 0x29, 0x1E}, {0x00, 0x36, 0x36, 0x00, 0x00},
    {0x00, 0x56, 0x36, 0x00, 0x00}, {0x08, 0x14, 0x22, 0x41, 0x00}, {0x14, 0x14, 0x14, 0x14, 0x14},
    {0x00, 0x41, 0x22, 0x14, 0x08}, {0x02, 0x01, 0x51, 0x09, 0x06}, {0x3E, 0x41, 0x5D, 0x59, 0x4E},
    {0x7C, 0x12, 0x11, 0x12, 0x7C}, {0x7F, 0x49, 0x49, 0x49, 0x36}, {0x3E, 0x41, 0x41, 0x41, 0x22},
    {0x7F, 0x41, 0x41, 0x41, 0x3E}, {0x7F, 0x49, 0x49, 0x49, 0x41}, {0x7F, 0x09, 0x09, 0x09, 0x01},
    {0x3E, 0x41, 0x41, 0x51, 0x73}, {0x7F, 0x08, 0x08, 0x08, 0x7F}, {0x00, 0x41, 0x7F, 0x41, 0x00},
    {0x20, 0x40, 0x41, 0x3F, 0x01}, {0x7F, 0x08, 0x14, 0x22, 0x41}, {0x7F, 0x40, 0x40, 0x40, 0x40},
    {0x7F, 0x02, 0x1C, 0x02, 0x7F}, {0x7F, 0x04, 0x08, 0x10, 0x7F}, {0x3E, 0x41, 0x41, 0x41, 0x3E},
    {0x7F, 0x09, 0x09, 0x09, 0x06}, {0x3E, 0x41, 0x51, 0x21, 0x5E}, {0x7F, 0x09, 0x19, 0x29, 0x46},
    {0x26, 0x49, 0x49, 0x49, 0x32}, {0x03, 0x01, 0x7F, 0x01, 0x03}, {0x3F, 0x40, 0x40, 0x40, 0x3F},
    {0x1F, 0x20, 0x40, 0x20, 0x1F}, {0x3F, 0x40, 0x38, 0x40, 0x3F}, {0x63, 0x14, 0x08, 0x14, 0x63},
    {0x03, 0x04, 0x78, 0x04, 0x03}, {0x61, 0x59, 0x49, 0x4D, 0x43}, {0x00, 0x7F, 0x41, 0x41, 0x41},
    {0x02, 0x04, 0x08, 0x10, 0x20}, {0x00, 0x41, 0x41, 0x41, 0x7F}, {0x04, 0x02, 0x01, 0x02, 0x04},
    {0x40, 0x40, 0x40, 0x40, 0x40}, {0x00, 0x01, 0x02, 0x04, 0x00}, {0x20, 0x54, 0x54, 0x78, 0x40},
    {0x7F, 0x28, 0x44, 0x44, 0x38}, {0x38, 0x44, 0x44, 0x44, 0x28}, {0x38, 0x44, 0x44, 0x28, 0x7F},
    {0x38, 0x54, 0x54, 0x54, 0x18}, {0x00, 0x08, 0x7E, 0x09, 0x02}, {0x0C, 0x52, 0x52, 0x52, 0x3E},
    {0x7F, 0x08, 0x04, 0x04, 0x78}, {0x00, 0x44, 0x7D, 0x40, 0x00}, {0x20, 0x40, 0x40, 0x3D, 0x00},
    {0x7F, 0x10, 0x28, 0x44, 0x00}, {0x00, 0x41, 0x7F, 0x40, 0x00}, {0x7C, 0x04, 0x78, 0x04, 0x78},
    {0x7C, 0x08, 0x04, 0x04, 0x78}, {0x38, 0x44, 0x44, 0x44, 0x38}, {0x7C, 0x14, 0x14, 0x14, 0x08},
    {0x08, 0x14, 0x14, 0x18, 0x7C}, {0x7C, 0x08, 0x04, 0x04, 0x08}, {0x48, 0x54, 0x54, 0x54, 0x24},
    {0x04, 0x04, 0x3F, 0x44, 0x24}, {0x3C, 0x40, 0x40, 0x20, 0x7C}, {0x1C, 0x20, 0x40, 0x20, 0x1C},
    {0x3C, 0x40, 0x30, 0x40, 0x3C}, {0x44, 0x28, 0x10, 0x28, 0x44}, {0x0C, 0x50, 0x50, 0x50, 0x3C},
    {0x44, 0x64, 0x54, 0x4C, 0x44}, {0x00, 0x08, 0x36, 0x41, 0x00}, {0x00, 0x00, 0x7F, 0x00, 0x00},
    {0x00, 0x41, 0x36, 0x08, 0x00}, {0x08, 0x04, 0x08, 0x10, 0x08},
};

std::uint8_t Mix(std::uint8_t under, std::uint8_t over, double opacity) {
  return static_cast<std::uint8_t>(std::lround(under + (over - under) * opacity));
}

void Brush(Image* image, int u, int v, const Stroke& s) {
  const int lo = -(s.thickness - 1) / 2;
  for (int dv = lo; dv < lo + s.thickness; ++dv) {
    for (int du = lo; du < lo + s.thickness; ++du) Blend(image, u + du, v + dv, s.color, s.opacity);
  }
}

// Liang-Barsky: clips a + t (b - a), t in [t0, t1], to the box; false when nothing is left.
bool Clip(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double lo_u, double lo_v, double hi_u,
          double hi_v, double* t0, double* t1) {
  const Eigen::Vector2d d = b - a;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - lo_u, hi_u - a.x(), a.y() - lo_v, hi_v - a.y()};
  *t0 = 0.0;
  *t1 = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0.0) {
      *t0 = std::max(*t0, r);
    } else {
      *t1 = std::min(*t1, r);
    }
  }
  return *t0 <= *t1;
}

}  // namespace

Image::Image(int max_width, int max_height)
    : pixels_(static_cast<std::size_t>(std::max(max_width, 1)) * std::max(max_height, 1)),
      width_(std::max(max_width, 1)),
      height_(std::max(max_height, 1)) {}

bool Image::Reset(int width, int height, Rgb fill) {
  if (width <= 0 || height <= 0 || static_cast<std::size_t>(width) * height > pixels_.size())
    return false;
  width_ = width;
  height_ = height;
  std::fill(pixels_.begin(), pixels_.begin() + static_cast<std::ptrdiff_t>(width) * height, fill);
  return true;
}

void Blend(Image* image, int u, int v, Rgb color, double opacity) {
  if (!image->Inside(u, v)) return;
  Rgb& p = image->at(u, v);
  if (opacity >= 1.0) {
    p = color;
    return;
  }
  if (opacity <= 0.0) return;
  p = {Mix(p.r, color.r, opacity), Mix(p.g, color.g, opacity), Mix(p.b, color.b, opacity)};
}

void DrawLine(Image* image, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
              const Stroke& stroke, double* dash_phase) {
  const double length = (b - a).norm();
  double local_phase = 0.0;
  double& phase = dash_phase != nullptr ? *dash_phase : local_phase;
  if (!std::isfinite(length)) return;
  const double margin = stroke.thickness + 1.0;
  double t0 = 0.0;
  double t1 = 1.0;
  if (!Clip(a, b, -margin, -margin, image->width() - 1 + margin, image->height() - 1 + margin, &t0,
            &t1)) {
    phase += length;
    return;
  }
  const int steps = std::max(1, static_cast<int>(std::ceil(length * (t1 - t0))));
  const int period = stroke.dash_on + stroke.dash_off;
  const double start = phase + length * t0;
  for (int i = 0; i <= steps; ++i) {
    const double t = t0 + (t1 - t0) * i / steps;
    if (stroke.dash_on > 0 && period > 0) {
      const double along = start + (length * (t1 - t0)) * i / steps;
      if (std::fmod(along, period) >= stroke.dash_on) continue;
    }
    const Eigen::Vector2d p = a + t * (b - a);
    Brush(image, static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())),
          stroke);
  }
  phase += length;
}

void DrawCircle(Image* image, const Eigen::Vector2d& centre, double radius, const Stroke& stroke) {
  if (!(radius > 0.0)) return;
  const int n = std::clamp(static_cast<int>(std::ceil(2.0 * kPi * radius)), 8, 4096);
  double phase = 0.0;
  Eigen::Vector2d previous = centre + Eigen::Vector2d(radius, 0.0);
  for (int i = 1; i <= n; ++i) {
    const double t = 2.0 * kPi * i / n;
    const Eigen::Vector2d p = centre + radius * Eigen::Vector2d(std::cos(t), std::sin(t));
    DrawLine(image, previous, p, stroke, &phase);
    previous = p;
  }
}

void FillCircle(Image* image, const Eigen::Vector2d& centre, double radius, Rgb color,
                double opacity) {
  if (!(radius > 0.0)) return;
  const int u0 = std::max(0, static_cast<int>(std::floor(centre.x() - radius)));
  const int u1 = std::min(image->width() - 1, static_cast<int>(std::ceil(centre.x() + radius)));
  const int v0 = std::max(0, static_cast<int>(std::floor(centre.y() - radius)));
  const int v1 = std::min(image->height() - 1, static_cast<int>(std::ceil(centre.y() + radius)));
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      if ((Eigen::Vector2d(u, v) - centre).squaredNorm() <= radius * radius)
        Blend(image, u, v, color, opacity);
    }
  }
}

void FillPolygon(Image* image, const Eigen::Vector2d* vertices, int n, Rgb color, double opacity) {
  ScanPolygon(vertices, n, image->width(), image->height(),
              [&](int u, int v) { Blend(image, u, v, color, opacity); });
}

const unsigned char* GlyphColumns(char c) {
  const int index = (c >= 32 && c <= 126) ? c - 32 : '?' - 32;
  return kFont[index];
}

int DrawText(Image* image, int u, int v, const char* text, Rgb color, int scale) {
  int widest = 0;
  int column = 0;
  int line = 0;
  for (const char* c = text; *c != '\0'; ++c) {
    if (*c == '\n') {
      ++line;
      column = 0;
      continue;
    }
    const unsigned char* glyph = GlyphColumns(*c);
    const int x0 = u + column * kGlyphWidth * scale;
    const int y0 = v + line * kGlyphHeight * scale;
    for (int x = 0; x < 5; ++x) {
      for (int y = 0; y < 7; ++y) {
        if (((glyph[x] >> y) & 1) == 0) continue;
        for (int sy = 0; sy < scale; ++sy) {
          for (int sx = 0; sx < scale; ++sx) {
            Blend(image, x0 + x * scale + sx, y0 + y * scale + sy, color);
          }
        }
      }
    }
    ++column;
    widest = std::max(widest, column * kGlyphWidth * scale);
  }
  return widest;
}

int TextWidth(const char* text, int scale) {
  int widest = 0;
  int column = 0;
  for (const char* c = text; *c != '\0'; ++c) {
    column = *c == '\n' ? 0 : column + 1;
    widest = std::max(widest, column * kGlyphWidth * scale);
  }
  return widest;
}

void DrawLabel(Image* image, int u, int v, const char* text, Rgb color, Rgb background,
               double background_opacity, int scale, int pad) {
  int lines = 1;
  for (const char* c = text; *c != '\0'; ++c) lines += *c == '\n' ? 1 : 0;
  const int w = TextWidth(text, scale);
  const int h = lines * kGlyphHeight * scale;
  for (int y = v - pad; y < v + h + pad - scale; ++y) {
    for (int x = u - pad; x < u + w + pad - scale; ++x)
      Blend(image, x, y, background, background_opacity);
  }
  DrawText(image, u, v, text, color, scale);
}

bool Project(const Intrinsics& intrinsics, const Eigen::Vector3d& p_C, Eigen::Vector2d* uv) {
  if (!(p_C.z() >= 1e-3)) return false;
  *uv = intrinsics.Project(p_C);
  return true;
}

}  // namespace sqgrasp::draw
