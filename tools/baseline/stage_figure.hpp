// The per-stage time figure of bench_baseline: one horizontal bar per variant, its length
// the median whole-frame time on a logarithmic axis (ms), split into the stages in
// proportion to their median times, with a legend; written through io/png.hpp. Text is
// drawn with a built-in 5x7 capital font, so nothing beyond the project's PNG writer is
// needed.
#pragma once

#include <string>
#include <vector>

namespace sqgrasp::baseline {

struct FigureBar {
  std::string label;             // capitals, digits, " .-()/:,"
  std::vector<double> stage_ms;  // one per FigureSpec::stages entry
  double total_ms{0.0};          // bar length
};

struct FigureSpec {
  std::string title;
  std::vector<std::string> stages;  // legend names, same charset as labels
  std::vector<FigureBar> bars;
};

// Writes the figure as an RGB PNG; throws io::FormatError on a write failure.
void WriteStageFigure(const std::string& path, const FigureSpec& spec);

}  // namespace sqgrasp::baseline
