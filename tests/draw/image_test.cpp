// The drawing primitives: image reshaping, blending, lines (thick, dashed, clipped),
// circles, polygons, the bitmap font, projection.
#include "sqgrasp/draw/image.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"

namespace sqgrasp::testing {
namespace {

using draw::Image;
using draw::Stroke;

constexpr Rgb kRed{255, 0, 0};

int CountColour(const Image& image, Rgb colour) {
  int n = 0;
  for (int v = 0; v < image.height(); ++v) {
    for (int u = 0; u < image.width(); ++u) n += image.at(u, v) == colour ? 1 : 0;
  }
  return n;
}

TEST(ImageTest, ResetsWithinItsCapacityOnly) {
  Image image(40, 30);
  EXPECT_TRUE(image.Reset(20, 10, kRed));
  EXPECT_EQ(image.width(), 20);
  EXPECT_EQ(image.height(), 10);
  EXPECT_EQ(CountColour(image, kRed), 200);
  EXPECT_FALSE(image.Reset(41, 30));
  EXPECT_FALSE(image.Reset(0, 5));
  EXPECT_EQ(image.width(), 20);
}

TEST(ImageTest, BlendMixesAndIgnoresPixelsOutside) {
  Image image(4, 4);
  ASSERT_TRUE(image.Reset(4, 4, {0, 0, 0}));
  draw::Blend(&image, 1, 1, {200, 100, 50}, 0.5);
  EXPECT_EQ(image.at(1, 1), (Rgb{100, 50, 25}));
  draw::Blend(&image, -1, 2, kRed);
  draw::Blend(&image, 4, 0, kRed);
  EXPECT_EQ(CountColour(image, kRed), 0);
}

TEST(ImageTest, HorizontalLinePaintsEveryPixelBetweenItsEnds) {
  Image image(20, 10);
  ASSERT_TRUE(image.Reset(20, 10));
  draw::DrawLine(&image, {2.0, 5.0}, {12.0, 5.0}, Stroke{kRed});
  for (int u = 2; u <= 12; ++u) EXPECT_EQ(image.at(u, 5), kRed) << u;
  EXPECT_EQ(CountColour(image, kRed), 11);
}

TEST(ImageTest, DiagonalLineStaysWithinHalfAPixelOfTheSegment) {
  Image image(50, 50);
  ASSERT_TRUE(image.Reset(50, 50));
  const Eigen::Vector2d a(3.0, 7.0);
  const Eigen::Vector2d b(41.0, 29.0);
  draw::DrawLine(&image, a, b, Stroke{kRed});
  const Eigen::Vector2d d = (b - a).normalized();
  int painted = 0;
  for (int v = 0; v < 50; ++v) {
    for (int u = 0; u < 50; ++u) {
      if (!(image.at(u, v) == kRed)) continue;
      ++painted;
      const Eigen::Vector2d p(u, v);
      const double off = std::abs(d.x() * (p - a).y() - d.y() * (p - a).x());
      EXPECT_LE(off, 0.75) << u << "," << v;
    }
  }
  EXPECT_GE(painted, 38);  // at least one pixel per column
}

TEST(ImageTest, ThickLineCoversItsWidth) {
  Image image(20, 20);
  ASSERT_TRUE(image.Reset(20, 20));
  draw::DrawLine(&image, {5.0, 10.0}, {14.0, 10.0}, Stroke{kRed, 3});
  // The square brush reaches (thickness - 1) / 2 beyond the ends too.
  for (int u = 4; u <= 15; ++u) {
    for (int v = 9; v <= 11; ++v) EXPECT_EQ(image.at(u, v), kRed) << u << "," << v;
  }
  EXPECT_EQ(CountColour(image, kRed), 36);
}

TEST(ImageTest, DashedLineAlternatesDashesAndGaps) {
  Image image(40, 3);
  ASSERT_TRUE(image.Reset(40, 3));
  draw::DrawLine(&image, {0.0, 1.0}, {39.0, 1.0}, Stroke{kRed, 1, 4, 3});
  for (int u = 0; u < 40; ++u) {
    EXPECT_EQ(image.at(u, 1) == kRed, u % 7 < 4) << u;
  }
}

TEST(ImageTest, LinesFarOutsideAreClippedWithoutWalkingThem) {
  Image image(30, 30);
  ASSERT_TRUE(image.Reset(30, 30));
  AllocationScope scope;
  draw::DrawLine(&image, {-1e9, 15.0}, {1e9, 15.0}, Stroke{kRed});
  draw::DrawLine(&image, {-1e9, -1e9}, {-1e8, 5.0}, Stroke{kRed});
  draw::DrawLine(&image, {NAN, 1.0}, {3.0, 1.0}, Stroke{kRed});
  EXPECT_EQ(scope.count(), 0u);
  for (int u = 0; u < 30; ++u) EXPECT_EQ(image.at(u, 15), kRed) << u;
  EXPECT_EQ(CountColour(image, kRed), 30);
}

TEST(ImageTest, CircleLiesAtItsRadius) {
  Image image(60, 60);
  ASSERT_TRUE(image.Reset(60, 60));
  const Eigen::Vector2d c(30.2, 29.7);
  draw::DrawCircle(&image, c, 20.0, Stroke{kRed});
  int painted = 0;
  for (int v = 0; v < 60; ++v) {
    for (int u = 0; u < 60; ++u) {
      if (!(image.at(u, v) == kRed)) continue;
      ++painted;
      EXPECT_NEAR((Eigen::Vector2d(u, v) - c).norm(), 20.0, 0.75);
    }
  }
  EXPECT_GT(painted, 100);  // about 2 pi 20 / sqrt(2) at least
}

TEST(ImageTest, FilledCircleCoversItsArea) {
  Image image(60, 60);
  ASSERT_TRUE(image.Reset(60, 60));
  draw::FillCircle(&image, {30.0, 30.0}, 15.0, kRed);
  EXPECT_NEAR(CountColour(image, kRed), kPi * 15.0 * 15.0, 40.0);
  EXPECT_EQ(image.at(30, 30), kRed);
  EXPECT_EQ(image.at(30, 15), kRed);
  EXPECT_FALSE(image.at(30, 14) == kRed);
}

TEST(ImageTest, PolygonFillPaintsThePixelCentresInside) {
  Image image(30, 30);
  ASSERT_TRUE(image.Reset(30, 30));
  const Eigen::Vector2d square[4] = {{4.5, 4.5}, {14.5, 4.5}, {14.5, 9.5}, {4.5, 9.5}};
  draw::FillPolygon(&image, square, 4, kRed);
  EXPECT_EQ(CountColour(image, kRed), 50);  // u 5..14, v 5..9
  EXPECT_EQ(image.at(5, 5), kRed);
  EXPECT_FALSE(image.at(4, 5) == kRed);
  // Clockwise or not, the same pixels; a triangle covers about half its box.
  ASSERT_TRUE(image.Reset(30, 30));
  const Eigen::Vector2d triangle[3] = {{0.0, 0.0}, {0.0, 20.0}, {20.0, 20.0}};
  draw::FillPolygon(&image, triangle, 3, kRed);
  EXPECT_NEAR(CountColour(image, kRed), 200.0, 25.0);
  EXPECT_EQ(image.at(2, 18), kRed);
  EXPECT_FALSE(image.at(18, 2) == kRed);
}

TEST(ImageTest, SelfIntersectingPolygonFollowsTheEvenOddRule) {
  Image image(30, 30);
  ASSERT_TRUE(image.Reset(30, 30));
  // A bow tie: two triangles meeting at (10, 10).
  const Eigen::Vector2d bow[4] = {{0.5, 0.5}, {19.5, 19.5}, {19.5, 0.5}, {0.5, 19.5}};
  draw::FillPolygon(&image, bow, 4, kRed);
  EXPECT_EQ(image.at(2, 10), kRed);
  EXPECT_EQ(image.at(17, 10), kRed);
  EXPECT_FALSE(image.at(10, 3) == kRed);
  EXPECT_FALSE(image.at(10, 17) == kRed);
}

TEST(ImageTest, TextDrawsTheGlyphBitsAndMeasuresItself) {
  Image image(40, 20);
  ASSERT_TRUE(image.Reset(40, 20));
  const int width = draw::DrawText(&image, 1, 2, "H1", kRed);
  EXPECT_EQ(width, 12);
  EXPECT_EQ(draw::TextWidth("H1"), 12);
  EXPECT_EQ(draw::TextWidth("abc\nH"), 18);
  // Every pixel of the two cells is the glyph's bit.
  const char text[] = "H1";
  for (int c = 0; c < 2; ++c) {
    const unsigned char* columns = draw::GlyphColumns(text[c]);
    for (int x = 0; x < 5; ++x) {
      for (int y = 0; y < 7; ++y) {
        EXPECT_EQ(image.at(1 + 6 * c + x, 2 + y) == kRed, ((columns[x] >> y) & 1) != 0)
            << text[c] << " " << x << "," << y;
      }
    }
  }
  // 'H': two full columns joined by a bar in the middle row.
  const unsigned char* h = draw::GlyphColumns('H');
  EXPECT_EQ(h[0], 0x7F);
  EXPECT_EQ(h[4], 0x7F);
  EXPECT_EQ(h[2], 0x08);
  // Unknown characters are '?'; scale 2 doubles every bit.
  EXPECT_EQ(draw::GlyphColumns('\x01'), draw::GlyphColumns('?'));
  ASSERT_TRUE(image.Reset(40, 20));
  draw::DrawText(&image, 0, 0, "I", kRed, 2);
  EXPECT_EQ(CountColour(image, kRed), 4 * 11);  // 'I': a bar of 7 and two serifs of 2
}

TEST(ImageTest, EveryPrintableGlyphHasInkExceptTheSpace) {
  for (char c = 33; c < 127; ++c) {
    const unsigned char* g = draw::GlyphColumns(c);
    EXPECT_NE(g[0] | g[1] | g[2] | g[3] | g[4], 0) << c;
    for (int x = 0; x < 5; ++x) EXPECT_EQ(g[x] & 0x80, 0) << c;  // 7 rows only
  }
  const unsigned char* space = draw::GlyphColumns(' ');
  EXPECT_EQ(space[0] | space[1] | space[2] | space[3] | space[4], 0);
}

TEST(ImageTest, ProjectionUsesTheIntrinsicsAndRefusesPointsBehind) {
  Intrinsics k;
  k.fx = 500.0;
  k.fy = 400.0;
  k.cx = 320.0;
  k.cy = 240.0;
  Eigen::Vector2d uv(-1.0, -1.0);
  ASSERT_TRUE(draw::Project(k, {0.1, -0.2, 2.0}, &uv));
  EXPECT_DOUBLE_EQ(uv.x(), 345.0);
  EXPECT_DOUBLE_EQ(uv.y(), 200.0);
  EXPECT_FALSE(draw::Project(k, {0.1, 0.1, -1.0}, &uv));
  EXPECT_FALSE(draw::Project(k, {0.1, 0.1, 0.0}, &uv));
  EXPECT_DOUBLE_EQ(uv.x(), 345.0);
}

TEST(ImageTest, DrawingAllocatesNothing) {
  Image image(100, 100);
  ASSERT_TRUE(image.Reset(100, 100));
  AllocationScope scope;
  draw::DrawLine(&image, {0.0, 0.0}, {99.0, 60.0}, Stroke{kRed, 2, 5, 2, 0.5});
  draw::DrawCircle(&image, {50.0, 50.0}, 30.0, Stroke{kRed});
  draw::FillCircle(&image, {50.0, 50.0}, 10.0, kRed, 0.3);
  const Eigen::Vector2d poly[5] = {{1, 1}, {50, 5}, {90, 40}, {40, 90}, {5, 50}};
  draw::FillPolygon(&image, poly, 5, kRed, 0.2);
  draw::DrawLabel(&image, 3, 3, "no grasp: too_wide 12", kRed, {0, 0, 0});
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace sqgrasp::testing
