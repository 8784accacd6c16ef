// foresight-curve: draws the learning curve from the learner's episode log (CSV written with
// --episodes-log): mean return and C (%) per block of episodes, against training time.
#include "foresight/common/cli.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  CLI::App app{"Draws the learning curve (mean return and C (%) per block of episodes against training time)\n"
               "from the learner's --episodes-log CSV.",
               "foresight-curve"};
  std::string csv_path, png_path;
  int block = 50;
  app.add_option("episodes", csv_path, "episode log of the learner")->required()->type_name("EPISODES.csv");
  app.add_option("out", png_path, "picture")->required()->type_name("OUT.png");
  foresight::cli::add_integer(app, "block", block, 1, 100000, "episodes per point");
  if (const auto code = foresight::cli::parse_args("foresight-curve", app, argc, argv)) return *code;
  std::ifstream in(csv_path);
  if (!in) {
    std::fprintf(stderr, "foresight-curve: error: cannot open %s\n", csv_path.c_str());
    return 1;
  }
  std::string line;
  std::getline(in, line);  // header
  struct Row { double t, crashed, ret, dt; };
  std::vector<Row> rows;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) v.push_back(std::atof(cell.c_str()));
    if (v.size() < 9) {
      std::fprintf(stderr, "foresight-curve: error: %s:%d: expected 9 columns\n", csv_path.c_str(), lineno);
      return 1;
    }
    rows.push_back({v[0], v[5], v[7], v[6]});
  }
  if (rows.size() < 2) {
    std::fprintf(stderr, "foresight-curve: error: %s has fewer than 2 episodes\n", csv_path.c_str());
    return 1;
  }
  struct Point { double t, ret, crash, dt; int n; };
  std::vector<Point> pts;
  const int b = std::min<int>(block, std::max<int>(1, static_cast<int>(rows.size()) / 4));
  for (size_t i = 0; i < rows.size(); i += b) {
    Point p{0, 0, 0, 0, 0};
    for (size_t j = i; j < std::min(rows.size(), i + b); ++j) {
      p.t = rows[j].t;
      p.ret += rows[j].ret;
      p.crash += rows[j].crashed;
      p.dt += rows[j].dt;
      ++p.n;
    }
    p.ret /= p.n;
    p.crash = 100.0 * p.crash / p.n;
    p.dt /= p.n;
    pts.push_back(p);
  }
  const int W = 900, H = 600, pad = 70;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double rmin = pts[0].ret, rmax = pts[0].ret, tmax = pts.back().t;
  for (const auto& p : pts) {
    rmin = std::min(rmin, p.ret);
    rmax = std::max(rmax, p.ret);
  }
  if (rmax - rmin < 1e-9) rmax = rmin + 1;
  auto panel = [&](int top, int height, auto value, double lo, double hi, cv::Scalar colour, const std::string& label) {
    cv::rectangle(img, {pad, top}, {W - 20, top + height}, cv::Scalar(0, 0, 0), 1);
    cv::putText(img, label, {pad, top - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv::LINE_AA);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f", hi);
    cv::putText(img, buf, {5, top + 12}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::snprintf(buf, sizeof buf, "%.1f", lo);
    cv::putText(img, buf, {5, top + height}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    std::vector<cv::Point> poly;
    for (const auto& p : pts) {
      const double x = pad + (W - 20 - pad) * (tmax > 0 ? p.t / tmax : 0);
      const double y = top + height - height * (value(p) - lo) / (hi - lo);
      poly.emplace_back(static_cast<int>(x), static_cast<int>(y));
      cv::circle(img, poly.back(), 3, colour, -1, cv::LINE_AA);
    }
    cv::polylines(img, poly, false, colour, 2, cv::LINE_AA);
  };
  const int ph = (H - 2 * pad) / 2 - 10;
  panel(pad / 2 + 10, ph, [](const Point& p) { return p.ret; }, rmin, rmax, cv::Scalar(180, 80, 0),
        "mean return per episode (block of " + std::to_string(b) + " episodes)");
  panel(pad / 2 + ph + 45, ph, [](const Point& p) { return p.crash; }, 0, 100, cv::Scalar(40, 40, 220),
        "C (%): episodes with a crash, per block");
  char buf[96];
  std::snprintf(buf, sizeof buf, "training time [s] (0 .. %.0f), %zu episodes", tmax, rows.size());
  cv::putText(img, buf, {pad, H - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, img)) {
    std::fprintf(stderr, "foresight-curve: error: cannot write %s\n", png_path.c_str());
    return 1;
  }
  std::printf("learning curve: %s (%zu blocks)\n", png_path.c_str(), pts.size());
  return 0;
}
