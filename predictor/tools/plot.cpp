#include "plot.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace foresight::predictor::plot {

namespace {

// Colour-blind-friendly palette (Okabe-Ito), BGR.
const cv::Scalar kPalette[] = {{0, 159, 230},  {233, 180, 86},  {115, 158, 0}, {66, 228, 240},
                               {178, 114, 0},  {0, 94, 213},    {167, 121, 204}, {0, 0, 0},
                               {128, 128, 128}};
constexpr int kPaletteSize = sizeof(kPalette) / sizeof(kPalette[0]);

std::string tick(double v) {
  char buf[32];
  const double a = std::abs(v);
  std::snprintf(buf, sizeof buf, a != 0 && (a < 0.01 || a >= 1e4) ? "%.1e" : a < 1 ? "%.3g" : "%.4g", v);
  return buf;
}

void dashed_line(cv::Mat& img, cv::Point a, cv::Point b, const cv::Scalar& c) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int pieces = std::max(1, static_cast<int>(len / 6));
  for (int i = 0; i < pieces; i += 2) {
    const double f0 = static_cast<double>(i) / pieces, f1 = std::min(1.0, static_cast<double>(i + 1) / pieces);
    cv::line(img, {a.x + static_cast<int>((b.x - a.x) * f0), a.y + static_cast<int>((b.y - a.y) * f0)},
             {a.x + static_cast<int>((b.x - a.x) * f1), a.y + static_cast<int>((b.y - a.y) * f1)}, c, 2, cv::LINE_AA);
  }
}

void draw_panel(cv::Mat& img, const Panel& p, int ox, int oy, int w, int h) {
  const int left = 62, right = 16, top = 30, bottom = 44;
  const int px0 = ox + left, px1 = ox + w - right, py0 = oy + top, py1 = oy + h - bottom;
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (const Series& s : p.series) {
    if (s.x.size() != s.y.size()) throw std::runtime_error("plot: series '" + s.label + "' has x and y of unequal length");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) continue;
      xmin = std::min(xmin, s.x[i]), xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, s.y[i]), ymax = std::max(ymax, s.y[i]);
    }
  }
  cv::putText(img, p.title, {ox + left, oy + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  cv::rectangle(img, {px0, py0}, {px1, py1}, {0, 0, 0}, 1);
  if (!std::isfinite(xmin)) return;  // nothing to draw
  if (p.y_from_zero) ymin = std::min(0.0, ymin);
  if (xmax - xmin < 1e-12) xmax = xmin + 1;
  if (ymax - ymin < 1e-12) ymax = ymin + 1;
  ymax += 0.05 * (ymax - ymin);
  auto X = [&](double x) { return px0 + static_cast<int>(std::lround((x - xmin) / (xmax - xmin) * (px1 - px0))); };
  auto Y = [&](double y) { return py1 - static_cast<int>(std::lround((y - ymin) / (ymax - ymin) * (py1 - py0))); };
  for (int i = 0; i <= 4; ++i) {
    const double yv = ymin + (ymax - ymin) * i / 4, xv = xmin + (xmax - xmin) * i / 4;
    cv::line(img, {px0, Y(yv)}, {px1, Y(yv)}, {225, 225, 225}, 1);
    cv::putText(img, tick(yv), {ox + 4, Y(yv) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, tick(xv), {X(xv) - 10, py1 + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::putText(img, p.x_label, {(px0 + px1) / 2 - 30, py1 + 36}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, p.y_label, {px0 + 4, py0 + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {60, 60, 60}, 1, cv::LINE_AA);
  int legend_y = py0 + 32;
  for (size_t k = 0; k < p.series.size(); ++k) {
    const Series& s = p.series[k];
    const cv::Scalar c = kPalette[(s.colour >= 0 ? s.colour : static_cast<int>(k)) % kPaletteSize];
    cv::Point prev{-1, -1};
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) {
        prev = {-1, -1};
        continue;
      }
      const cv::Point q{X(s.x[i]), Y(s.y[i])};
      if (prev.x >= 0) {
        if (s.dashed) {
          dashed_line(img, prev, q, c);
        } else {
          cv::line(img, prev, q, c, 2, cv::LINE_AA);
        }
      }
      if (s.x.size() <= 12) cv::circle(img, q, 3, c, -1, cv::LINE_AA);
      prev = q;
    }
    if (s.label.empty()) continue;
    const int lx = px0 + 10;
    if (s.dashed) {
      dashed_line(img, {lx, legend_y - 4}, {lx + 24, legend_y - 4}, c);
    } else {
      cv::line(img, {lx, legend_y - 4}, {lx + 24, legend_y - 4}, c, 2, cv::LINE_AA);
    }
    cv::putText(img, s.label, {lx + 30, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
    legend_y += 17;
  }
}

}  // namespace

void write_png(const std::string& path, const std::vector<Panel>& panels, int columns, int panel_width,
               int panel_height) {
  const int n = std::max<int>(1, static_cast<int>(panels.size()));
  const int cols = std::clamp(columns, 1, n), rows = (n + cols - 1) / cols;
  cv::Mat img(rows * panel_height, cols * panel_width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < panels.size(); ++i) {
    const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
    draw_panel(img, panels[i], c * panel_width, r * panel_height, panel_width, panel_height);
  }
  if (!cv::imwrite(path, img)) throw std::runtime_error(path + ": cannot write the PNG");
}

}  // namespace foresight::predictor::plot
