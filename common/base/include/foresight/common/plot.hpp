// Line plots as PNG (OpenCV, kept out of this header): the one plotting code of the tree, for
// foresight-predict's reports (PE against horizon, loss curves) and foresight-curve's learning
// curve. Panels in a grid, one legend per panel, both axes with labelled ticks at round values.
#pragma once

#include <cmath>
#include <string>
#include <vector>

namespace foresight::plot {

struct Series {
  std::string label;         ///< legend text; empty: no legend entry
  std::vector<double> x, y;  ///< same length; points with a non-finite x or y are skipped (a gap)
  bool dashed = false;
  int colour = -1;  ///< index into the palette; -1: the series' position in its panel
  /// Error bars: where both have x's length, a whisker from y_lo[i] to y_hi[i] at each point
  /// (a non-finite end: none at that point). Their ends count in the y range.
  std::vector<double> y_lo{}, y_hi{};
  /// Where true and the series has no more than 40 points: markers only, no line between them.
  bool points_only = false;
};

struct Panel {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  bool y_from_zero = true;  ///< the y axis includes 0
  bool x_from_zero = false;  ///< the x axis includes 0 (time axes)
  double y_min = NAN, y_max = NAN;  ///< a fixed y range where both are finite (e.g. 0..100 for %)
  /// Categories: where not empty, the x axis runs from -0.5 to n - 0.5 with these labels at 0 .. n-1
  /// instead of numeric ticks (x values are category indices; a series may offset them a little).
  std::vector<std::string> x_categories{};
};

/// Writes `panels` into one PNG, `columns` panels per row, each panel_width x panel_height px.
/// Throws std::runtime_error if the file cannot be written or a series has x/y of unequal length.
void write_png(const std::string& path, const std::vector<Panel>& panels, int columns = 3, int panel_width = 520,
               int panel_height = 380);

/// Tick positions for the range [lo, hi]: about `target` round values (1, 2, 2.5 or 5 x 10^k apart)
/// from the first multiple of the step at or above lo to the last at or below hi.
std::vector<double> ticks(double lo, double hi, int target = 5);
/// A tick's text with as many decimals as the step needs ("0.25", "1500", "1e-05").
std::string tick_label(double value, double step);

}  // namespace foresight::plot
