// Line plots as PNG (OpenCV) for foresight-predict's reports: PE against horizon, loss curves.
// Panels side by side, one legend per panel, linear axes from 0 (or the data's minimum) to the
// data's maximum.
#pragma once

#include <string>
#include <vector>

namespace foresight::predictor::plot {

struct Series {
  std::string label;
  std::vector<double> x, y;  ///< same length; non-finite y values are skipped
  bool dashed = false;
  int colour = -1;  ///< index into the palette; -1: the series' position in its panel
};

struct Panel {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  bool y_from_zero = true;
};

/// Writes `panels` into one PNG, `columns` panels per row, each panel_width x panel_height px.
/// Throws std::runtime_error if the file cannot be written or a series has x/y of unequal length.
void write_png(const std::string& path, const std::vector<Panel>& panels, int columns = 3, int panel_width = 520,
               int panel_height = 380);

}  // namespace foresight::predictor::plot
