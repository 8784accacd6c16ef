// The plotting library (common/plot.hpp): ticks at round values with labels that show the step,
// and a PNG written for panels with fixed and data ranges.
#include "foresight/common/plot.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

using namespace foresight;
namespace fs = std::filesystem;

TEST(Plot, TicksAtRoundValues) {
  EXPECT_EQ(plot::ticks(0, 100, 5), (std::vector<double>{0, 25, 50, 75, 100}));
  EXPECT_EQ(plot::ticks(0.3, 10, 6), (std::vector<double>{2, 4, 6, 8, 10}));
  const std::vector<double> t = plot::ticks(-0.13, 0.11, 5);  // step 0.06 rounds up to 0.1
  ASSERT_EQ(t.size(), 3u);
  EXPECT_NEAR(t.front(), -0.1, 1e-12);
  EXPECT_EQ(t[1], 0.0);  // no "-0"
  EXPECT_NEAR(t.back(), 0.1, 1e-12);
  EXPECT_EQ(plot::ticks(3, 3), (std::vector<double>{3}));
}

TEST(Plot, TickLabelsShowTheStep) {
  EXPECT_EQ(plot::tick_label(1500, 500), "1500");
  EXPECT_EQ(plot::tick_label(0.5, 0.5), "0.5");
  EXPECT_EQ(plot::tick_label(0.75, 0.25), "0.75");
  EXPECT_EQ(plot::tick_label(2, 0.5), "2.0");
  EXPECT_EQ(plot::tick_label(2e-5, 1e-5), "2e-05");
}

TEST(Plot, WritesAPngAndRejectsUnequalSeries) {
  const fs::path d = fs::temp_directory_path() / ("foresight_plot_" + std::to_string(::getpid()));
  fs::create_directories(d);
  // Generate
  plot::Panel a{"loss", "epoch", "MSE", {{"train", {0, 1, 2}, {3, 2, 1.5}, true}, {"validation", {0, 1, 2}, {3.2, 2.5, 2}}}};
  plot::Panel b{"C", "time [min]", "C [%]", {{"", {1, 2, 3}, {90, 40, 30}}}};
  b.y_min = 0, b.y_max = 100, b.x_from_zero = true;
  plot::write_png((d / "p.png").string(), {a, b}, 2, 400, 300);
  // Check
  std::ifstream in(d / "p.png", std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  plot::Panel bad{"bad", "x", "y", {{"s", {0, 1}, {1}}}};
  EXPECT_THROW(plot::write_png((d / "q.png").string(), {bad}), std::runtime_error);
  EXPECT_THROW(plot::write_png((d / "no_such_dir/p.png").string(), {a}), std::runtime_error);
  fs::remove_all(d);
}
