#include "foresight/common/plot.hpp"

#include "foresight/common/atomic_file.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace foresight::plot {

namespace {

// Colour-blind-friendly palette (Okabe-Ito), BGR.
const cv::Scalar kPalette[] = {{0, 159, 230},  {233, 180, 86},  {115, 158, 0}, {66, 228, 240},
                               {178, 114, 0},  {0, 94, 213},    {167, 121, 204}, {0, 0, 0},
                               {128, 128, 128}};
constexpr int kPaletteSize = sizeof(kPalette) / sizeof(kPalette[0]);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

double nice_step(double range, int target) {
  const double raw = range / std::max(1, target - 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0}) {
    if (raw <= m * p * (1 + 1e-9)) return m * p;
  }
  return 10 * p;
}

int text_width(const std::string& s, double scale) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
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

/// A panel's plotting area in pixels and the data range it shows.
struct Frame {
  int px0, px1, py0, py1;
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  int X(double x) const { return px0 + static_cast<int>(std::lround((x - xmin) / (xmax - xmin) * (px1 - px0))); }
  int Y(double y) const { return py1 - static_cast<int>(std::lround((y - ymin) / (ymax - ymin) * (py1 - py0))); }
};

/// The range of the finite points (and their error bars' ends); xmin stays infinite when none.
void data_range(const Panel& p, Frame* f) {
  for (const Series& s : p.series) {
    if (s.x.size() != s.y.size()) throw std::runtime_error("plot: series '" + s.label + "' has x and y of unequal length");
    const bool bars = s.y_lo.size() == s.x.size() && s.y_hi.size() == s.x.size();
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) continue;
      f->xmin = std::min(f->xmin, s.x[i]), f->xmax = std::max(f->xmax, s.x[i]);
      f->ymin = std::min(f->ymin, s.y[i]), f->ymax = std::max(f->ymax, s.y[i]);
      if (!bars) continue;
      for (double e : {s.y_lo[i], s.y_hi[i]}) {
        if (std::isfinite(e)) f->ymin = std::min(f->ymin, e), f->ymax = std::max(f->ymax, e);
      }
    }
  }
}

/// The axes' ranges from the data and the panel's settings (fixed y, from zero, categories).
void settle_range(const Panel& p, Frame* f) {
  if (std::isfinite(p.y_min) && std::isfinite(p.y_max) && p.y_max > p.y_min) {
    f->ymin = p.y_min, f->ymax = p.y_max;
  } else {
    if (p.y_from_zero) f->ymin = std::min(0.0, f->ymin), f->ymax = std::max(0.0, f->ymax);
    if (f->ymax - f->ymin < 1e-12) f->ymin -= 0.5, f->ymax += 0.5;
    // Round the y range out to the ticks, so the top and bottom lines are labelled.
    const double step = nice_step(f->ymax - f->ymin, 5);
    f->ymin = std::floor(f->ymin / step + 1e-9) * step, f->ymax = std::ceil(f->ymax / step - 1e-9) * step;
  }
  const int categories = static_cast<int>(p.x_categories.size());
  if (p.x_from_zero) f->xmin = std::min(0.0, f->xmin), f->xmax = std::max(0.0, f->xmax);
  if (categories > 0) f->xmin = -0.5, f->xmax = categories - 0.5;
  if (f->xmax - f->xmin < 1e-12) f->xmin -= 0.5, f->xmax += 0.5;
}

/// Grid lines, ticks and their labels, the frame and the axis labels.
void draw_axes(cv::Mat& img, const Panel& p, const Frame& f, int ox) {
  const int categories = static_cast<int>(p.x_categories.size());
  const std::vector<double> yt = ticks(f.ymin, f.ymax, 5);
  std::vector<double> xt;
  if (categories > 0) {
    for (int k = 0; k < categories; ++k) xt.push_back(k);
  } else {
    xt = ticks(f.xmin, f.xmax, std::max(4, (f.px1 - f.px0) / 70));
  }
  for (double v : yt) {
    const std::string s = tick_label(v, yt.size() > 1 ? yt[1] - yt[0] : 1);
    cv::line(img, {f.px0, f.Y(v)}, {f.px1, f.Y(v)}, {225, 225, 225}, 1);
    cv::line(img, {f.px0 - 4, f.Y(v)}, {f.px0, f.Y(v)}, {0, 0, 0}, 1);
    cv::putText(img, s, {f.px0 - 7 - text_width(s, 0.38), f.Y(v) + 4}, kFont, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
  }
  for (double v : xt) {
    const std::string s = categories > 0 ? p.x_categories[static_cast<size_t>(v)] : tick_label(v, xt.size() > 1 ? xt[1] - xt[0] : 1);
    cv::line(img, {f.X(v), f.py1}, {f.X(v), f.py1 + 4}, {0, 0, 0}, 1);
    cv::putText(img, s, {f.X(v) - text_width(s, 0.38) / 2, f.py1 + 17}, kFont, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {f.px0, f.py0}, {f.px1, f.py1}, {0, 0, 0}, 1);
  cv::putText(img, p.x_label, {(f.px0 + f.px1) / 2 - text_width(p.x_label, 0.45) / 2, f.py1 + 37}, kFont, 0.45, {0, 0, 0},
              1, cv::LINE_AA);
  // The y label above the y axis (OpenCV draws no rotated text).
  cv::putText(img, p.y_label, {ox + 8, f.py0 - 9}, kFont, 0.42, {60, 60, 60}, 1, cv::LINE_AA);
}

/// One series: its error bars, its line (solid or dashed; none for points_only), its markers.
void draw_series(cv::Mat& img, const Series& s, const Frame& f, const cv::Scalar& c) {
  cv::Point prev{-1, -1};
  const bool bars = s.y_lo.size() == s.x.size() && s.y_hi.size() == s.x.size();
  const bool lines = !(s.points_only && s.x.size() <= 40);
  for (size_t i = 0; i < s.x.size(); ++i) {
    if (!std::isfinite(s.y[i]) || !std::isfinite(s.x[i])) {
      prev = {-1, -1};
      continue;
    }
    const cv::Point q{f.X(s.x[i]), f.Y(std::clamp(s.y[i], f.ymin, f.ymax))};
    if (bars && std::isfinite(s.y_lo[i]) && std::isfinite(s.y_hi[i])) {
      const int lo = f.Y(std::clamp(s.y_lo[i], f.ymin, f.ymax)), hi = f.Y(std::clamp(s.y_hi[i], f.ymin, f.ymax));
      cv::line(img, {q.x, lo}, {q.x, hi}, c, 1, cv::LINE_AA);
      cv::line(img, {q.x - 4, lo}, {q.x + 4, lo}, c, 1, cv::LINE_AA);
      cv::line(img, {q.x - 4, hi}, {q.x + 4, hi}, c, 1, cv::LINE_AA);
    }
    if (prev.x >= 0 && lines) {
      if (s.dashed) {
        dashed_line(img, prev, q, c);
      } else {
        cv::line(img, prev, q, c, 2, cv::LINE_AA);
      }
    }
    if (s.x.size() <= 40) cv::circle(img, q, 3, c, -1, cv::LINE_AA);
    prev = q;
  }
}

void draw_panel(cv::Mat& img, const Panel& p, int ox, int oy, int w, int h) {
  const int left = 66, right = 16, top = 48, bottom = 46;
  Frame f{ox + left, ox + w - right, oy + top, oy + h - bottom};
  data_range(p, &f);
  cv::putText(img, p.title, {ox + 8, oy + 18}, kFont, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  cv::rectangle(img, {f.px0, f.py0}, {f.px1, f.py1}, {0, 0, 0}, 1);
  if (!std::isfinite(f.xmin)) return;  // nothing to draw
  settle_range(p, &f);
  draw_axes(img, p, f, ox);
  int legend_y = f.py0 + 18;
  for (size_t k = 0; k < p.series.size(); ++k) {
    const Series& s = p.series[k];
    const cv::Scalar c = kPalette[(s.colour >= 0 ? s.colour : static_cast<int>(k)) % kPaletteSize];
    draw_series(img, s, f, c);
    if (s.label.empty()) continue;
    const int lx = f.px0 + 10;
    if (s.dashed) {
      dashed_line(img, {lx, legend_y - 4}, {lx + 24, legend_y - 4}, c);
    } else {
      cv::line(img, {lx, legend_y - 4}, {lx + 24, legend_y - 4}, c, 2, cv::LINE_AA);
    }
    cv::putText(img, s.label, {lx + 30, legend_y}, kFont, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
    legend_y += 17;
  }
}

}  // namespace

std::vector<double> ticks(double lo, double hi, int target) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
  const double step = nice_step(hi - lo, std::max(2, target));
  std::vector<double> out;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + 1e-9 * step; k += 1) {
    out.push_back(std::abs(k) < 0.5 ? 0.0 : k * step);  // no "-0"
  }
  return out;
}

std::string tick_label(double value, double step) {
  char buf[32];
  const double a = std::max(std::abs(value), std::abs(step));
  if (a != 0 && (a < 1e-3 || a >= 1e6)) {
    std::snprintf(buf, sizeof buf, "%.2g", value);
  } else {
    // Decimals of the step: 20 -> 0, 0.5 -> 1, 0.25 -> 2.
    int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(std::abs(step)) + 1e-9)));
    const double scaled = std::abs(step) * std::pow(10.0, decimals);
    if (std::abs(scaled - std::round(scaled)) > 1e-6 * scaled) ++decimals;
    std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  }
  return buf;
}

void write_png(const std::string& path, const std::vector<Panel>& panels, int columns, int panel_width,
               int panel_height) {
  const int n = std::max<int>(1, static_cast<int>(panels.size()));
  const int cols = std::clamp(columns, 1, n), rows = (n + cols - 1) / cols;
  cv::Mat img(rows * panel_height, cols * panel_width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < panels.size(); ++i) {
    const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
    draw_panel(img, panels[i], c * panel_width, r * panel_height, panel_width, panel_height);
  }
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) throw std::runtime_error(path + ": cannot encode the PNG");
  write_file_atomic(path, png.data(), png.size());  // whole or absent; a failure names the file
}

}  // namespace foresight::plot
