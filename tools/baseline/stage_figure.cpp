#include "stage_figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/io/png.hpp"

namespace sqgrasp::baseline {
namespace {

// 5x7 glyphs, rows top to bottom, '1' = ink.
struct Glyph {
  char c;
  const char* rows;  // 35 characters
};
constexpr Glyph kFont[] = {
    {'A', "01110100011000111111100011000110001"}, {'B', "11110100011000111110100011000111110"},
    {'C', "01110100011000010000100001000101110"}, {'D', "11110100011000110001100011000111110"},
    {'E', "11111100001000011110100001000011111"}, {'F', "11111100001000011110100001000010000"},
    {'G', "01110100011000010111100011000101111"}, {'H', "10001100011000111111100011000110001"},
    {'I', "01110001000010000100001000010001110"}, {'J', "00111000100001000010000101001001100"},
    {'K', "10001100101010011000101001001010001"}, {'L', "10000100001000010000100001000011111"},
    {'M', "10001110111010110101100011000110001"}, {'N', "10001100011100110101100111000110001"},
    {'O', "01110100011000110001100011000101110"}, {'P', "11110100011000111110100001000010000"},
    {'Q', "01110100011000110001101011001001101"}, {'R', "11110100011000111110101001001010001"},
    {'S', "01111100001000001110000010000111110"}, {'T', "11111001000010000100001000010000100"},
    {'U', "10001100011000110001100011000101110"}, {'V', "10001100011000110001100010101000100"},
    {'W', "10001100011000110101101011010101010"}, {'X', "10001100010101000100010101000110001"},
    {'Y', "10001100010101000100001000010000100"}, {'Z', "11111000010001000100010001000011111"},
    {'0', "01110100011001110101110011000101110"}, {'1', "00100011000010000100001000010001110"},
    {'2', "01110100010000100010001000100011111"}, {'3', "11111000100010000010000011000101110"},
    {'4', "00010001100101010010111110001000010"}, {'5', "11111100001111000001000011000101110"},
    {'6', "00110010001000011110100011000101110"}, {'7', "11111000010001000100010000100001000"},
    {'8', "01110100011000101110100011000101110"}, {'9', "01110100011000101111000010001001100"},
    {'.', "00000000000000000000000000110001100"}, {'-', "00000000000000011111000000000000000"},
    {'(', "00010001000100001000010000010000010"}, {')', "01000001000001000010000100010001000"},
    {'/', "00001000100001000100010000100010000"}, {':', "00000011000110000000011000110000000"},
    {',', "00000000000000000000011000010001000"},
};

constexpr int kScale = 2;             // pixels per font dot
constexpr int kAdvance = 6 * kScale;  // glyph + one dot of space
constexpr int kTextHeight = 7 * kScale;

const Rgb kStageColours[] = {{141, 160, 203}, {252, 141, 98}, {102, 194, 165}, {231, 138, 195},
                             {166, 216, 84},  {255, 217, 47}, {229, 196, 148}, {179, 179, 179}};

class Canvas {
 public:
  Canvas(int w, int h) : w_(w), h_(h), pixels_(static_cast<std::size_t>(w) * h, {255, 255, 255}) {}
  void Fill(int x0, int y0, int x1, int y1, Rgb c) {
    for (int y = std::max(0, y0); y < std::min(h_, y1); ++y)
      for (int x = std::max(0, x0); x < std::min(w_, x1); ++x) pixels_[y * w_ + x] = c;
  }
  void Text(int x, int y, const std::string& s, Rgb c = {0, 0, 0}) {
    for (char ch : s) {
      for (const Glyph& g : kFont) {
        if (g.c != ch) continue;
        for (int r = 0; r < 7; ++r)
          for (int k = 0; k < 5; ++k)
            if (g.rows[r * 5 + k] == '1')
              Fill(x + k * kScale, y + r * kScale, x + (k + 1) * kScale, y + (r + 1) * kScale, c);
        break;
      }
      x += kAdvance;
    }
  }
  void Write(const std::string& path) const { io::WritePngRgb(path, w_, h_, pixels_); }

 private:
  int w_, h_;
  std::vector<Rgb> pixels_;
};

std::string Number(double v) {
  char buf[32];
  if (v >= 100.0) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else if (v >= 1.0) {
    std::snprintf(buf, sizeof buf, "%.1f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.2f", v);
  }
  return buf;
}

}  // namespace

void WriteStageFigure(const std::string& path, const FigureSpec& spec) {
  std::size_t label_chars = 0;
  double lo = HUGE_VAL, hi = 0.0;
  for (const FigureBar& b : spec.bars) {
    label_chars = std::max(label_chars, b.label.size());
    if (b.total_ms > 0.0) lo = std::min(lo, b.total_ms), hi = std::max(hi, b.total_ms);
  }
  if (!(hi > 0.0)) lo = 1.0, hi = 10.0;
  const int decade_lo = static_cast<int>(std::floor(std::log10(lo))) - 1;
  const int decade_hi = static_cast<int>(std::ceil(std::log10(hi)));
  const int left = 20 + static_cast<int>(label_chars) * kAdvance;
  const int right_margin = 110;
  const int plot_w = 720;
  const int bar_h = 22, bar_gap = 14;
  const int top = 50;
  const int plot_h = static_cast<int>(spec.bars.size()) * (bar_h + bar_gap);
  const int legend_rows = (static_cast<int>(spec.stages.size()) + 3) / 4;
  const int width = left + plot_w + right_margin;
  const int height = top + plot_h + 50 + legend_rows * 26 + 10;
  Canvas canvas(width, height);
  canvas.Text(20, 16, spec.title);
  const auto x_of = [&](double ms) {
    const double f = (std::log10(std::max(ms, 1e-9)) - decade_lo) / (decade_hi - decade_lo);
    return left + static_cast<int>(std::lround(std::clamp(f, 0.0, 1.0) * plot_w));
  };
  // Decade grid and labels.
  for (int d = decade_lo; d <= decade_hi; ++d) {
    const int x = x_of(std::pow(10.0, d));
    canvas.Fill(x, top - 6, x + 1, top + plot_h, {200, 200, 200});
    const std::string s = Number(std::pow(10.0, d));
    canvas.Text(x - static_cast<int>(s.size()) * kAdvance / 2, top + plot_h + 6, s, {60, 60, 60});
  }
  canvas.Text(left + plot_w / 2 - 9 * kAdvance, top + plot_h + 26, "MS PER FRAME, LOG",
              {60, 60, 60});
  // Bars.
  for (std::size_t i = 0; i < spec.bars.size(); ++i) {
    const FigureBar& b = spec.bars[i];
    const int y = top + static_cast<int>(i) * (bar_h + bar_gap);
    canvas.Text(20, y + (bar_h - kTextHeight) / 2, b.label);
    const int x0 = left, x1 = x_of(b.total_ms);
    double sum = 0.0;
    for (double v : b.stage_ms) sum += std::max(v, 0.0);
    double acc = 0.0;
    for (std::size_t s = 0; s < b.stage_ms.size(); ++s) {
      const double v = std::max(b.stage_ms[s], 0.0);
      const int xa = x0 + static_cast<int>(std::lround(sum > 0 ? acc / sum * (x1 - x0) : 0));
      acc += v;
      const int xb = x0 + static_cast<int>(std::lround(sum > 0 ? acc / sum * (x1 - x0) : 0));
      canvas.Fill(xa, y, xb, y + bar_h, kStageColours[s % 8]);
    }
    canvas.Text(x1 + 6, y + (bar_h - kTextHeight) / 2, Number(b.total_ms));
  }
  // Legend.
  const int ly = top + plot_h + 50;
  for (std::size_t s = 0; s < spec.stages.size(); ++s) {
    const int col = static_cast<int>(s % 4), row = static_cast<int>(s / 4);
    const int x = 20 + col * 200, y = ly + row * 26;
    canvas.Fill(x, y, x + 18, y + 16, kStageColours[s % 8]);
    canvas.Text(x + 26, y + 1, spec.stages[s]);
  }
  canvas.Write(path);
}

}  // namespace sqgrasp::baseline
