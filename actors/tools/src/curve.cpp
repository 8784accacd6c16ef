// foresight-curve: draws the learning curve from the learner's episode log (CSV written with
// --episodes-log): mean return and C (%) per block of episodes, against training time; or, with
// --greedy, the greedy learning curves of deploy/curve.sh (C and DT of greedy evaluations on
// held-out seeds, with their 95 % intervals, against environment steps), one series per CSV.
#include "foresight/common/cli.hpp"

#include "foresight/common/plot.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

/// deploy/curve.sh's CSVs: env_steps, updates, crash_percent, crash_lo, crash_hi, dt_mean, dt_lo, dt_hi, ...
int draw_greedy(const std::string& list, const std::string& label_list, const std::string& png_path) {
  const std::vector<std::string> files = split(list), labels = split(label_list);
  if (!labels.empty() && labels.size() != files.size()) {
    std::fprintf(stderr, "foresight-curve: error: %zu labels for %zu files\n", labels.size(), files.size());
    return 2;
  }
  foresight::plot::Panel crash{"C: greedy episodes with a crash (95 % interval)", "environment (AV) steps", "C [%]", {}, true};
  foresight::plot::Panel dt{"DT: mean distance an AV travels (95 % interval)", "environment (AV) steps", "DT [m]", {}, true};
  crash.x_from_zero = dt.x_from_zero = true;
  crash.y_min = 0, crash.y_max = 100;
  for (size_t f = 0; f < files.size(); ++f) {
    std::ifstream in(files[f]);
    if (!in) {
      std::fprintf(stderr, "foresight-curve: error: cannot open %s\n", files[f].c_str());
      return 1;
    }
    std::string name = labels.empty() ? files[f] : labels[f];
    if (labels.empty()) {
      const size_t slash = name.find_last_of('/');
      name = slash == std::string::npos ? name : name.substr(0, slash);
      const size_t up = name.find_last_of('/');
      if (up != std::string::npos) name = name.substr(up + 1);
    }
    foresight::plot::Series c{name, {}, {}, false, static_cast<int>(f)}, d{name, {}, {}, false, static_cast<int>(f)};
    std::string line;
    std::getline(in, line);  // header
    int lineno = 1;
    while (std::getline(in, line)) {
      ++lineno;
      const std::vector<std::string> cells = split(line);
      if (cells.size() < 8) {
        std::fprintf(stderr, "foresight-curve: error: %s:%d: expected at least 8 columns\n", files[f].c_str(), lineno);
        return 1;
      }
      std::vector<double> v;
      for (size_t i = 0; i < 8; ++i) v.push_back(std::atof(cells[i].c_str()));
      c.x.push_back(v[0]), c.y.push_back(v[2]), c.y_lo.push_back(v[3]), c.y_hi.push_back(v[4]);
      d.x.push_back(v[0]), d.y.push_back(v[5]), d.y_lo.push_back(v[6]), d.y_hi.push_back(v[7]);
    }
    if (c.x.empty()) {
      std::fprintf(stderr, "foresight-curve: error: %s has no points\n", files[f].c_str());
      return 1;
    }
    crash.series.push_back(c);
    dt.series.push_back(d);
  }
  try {
    foresight::plot::write_png(png_path, {crash, dt}, 2, 620, 380);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "foresight-curve: error: %s\n", e.what());
    return 1;
  }
  std::printf("greedy learning curve: %s (%zu series)\n", png_path.c_str(), files.size());
  return 0;
}

/// The learner's episode log (--episodes-log): mean return, C and DT per block of `block` episodes
/// against training time.
int draw_episodes(const std::string& csv_path, const std::string& png_path, int block) {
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Draws the learning curve (mean return and C (%) per block of episodes against training time)\n"
               "from the learner's --episodes-log CSV.",
               "foresight-curve"};
  std::string csv_path, png_path;
  int block = 50;
  app.add_option("episodes", csv_path, "episode log of the learner")->required()->type_name("EPISODES.csv");
  app.add_option("out", png_path, "picture")->required()->type_name("OUT.png");
  foresight::cli::add_integer(app, "block", block, 1, 100000, "episodes per point");
  bool greedy = false;
  std::string labels;
  app.add_flag("--greedy", greedy,
               "the first argument is one or more greedy_curve.csv of deploy/curve.sh, comma-separated (one series each)");
  app.add_option("--labels", labels, "--greedy: the series' names, comma-separated (default: the files' folders)");
  if (const auto code = foresight::cli::parse_args("foresight-curve", app, argc, argv)) return *code;
  if (greedy) return draw_greedy(csv_path, labels, png_path);
  return draw_episodes(csv_path, png_path, block);
}
