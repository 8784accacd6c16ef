// foresight-curve: draws the learning curve from the learner's episode log (CSV written with
// --episodes-log): mean return and C (%) per block of episodes, against training time.
#include "foresight/common/cli.hpp"

#include "foresight/common/plot.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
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
      std::fprintf(stderr, "foresight-curve: error: %s:%d: expected at least 9 columns\n", csv_path.c_str(), lineno);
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
  // Time in the unit that keeps the tick labels short.
  const double tmax = pts.back().t;
  const double unit = tmax >= 3 * 3600 ? 3600 : tmax >= 180 ? 60 : 1;
  const char* unit_name = unit == 3600 ? "h" : unit == 60 ? "min" : "s";
  foresight::plot::Series ret{"", {}, {}, false, 4}, crash{"", {}, {}, false, 5};  // one series: no legend
  for (const auto& p : pts) {
    ret.x.push_back(p.t / unit), ret.y.push_back(p.ret);
    crash.x.push_back(p.t / unit), crash.y.push_back(p.crash);
  }
  const std::string time_label = std::string("training time [") + unit_name + "], " + std::to_string(rows.size()) +
                                 " episodes";
  foresight::plot::Panel top{"mean return per episode (blocks of " + std::to_string(b) + " episodes)", time_label,
                             "return", {ret}, false};
  foresight::plot::Panel bottom{"C: episodes with a crash, per block", time_label, "C [%]", {crash}, true};
  bottom.y_min = 0, bottom.y_max = 100;
  top.x_from_zero = bottom.x_from_zero = true;
  try {
    foresight::plot::write_png(png_path, {top, bottom}, 1, 900, 300);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "foresight-curve: error: %s\n", e.what());
    return 1;
  }
  std::printf("learning curve: %s (%zu blocks)\n", png_path.c_str(), pts.size());
  return 0;
}
