#include "foresight/common/geometry.hpp"
#include "foresight/common/random.hpp"

#include <gtest/gtest.h>

using namespace foresight;

TEST(Geometry, pythonModuloFollowsDivisorSign) {
  EXPECT_DOUBLE_EQ(py_mod(-1.0, 3.0), 2.0);
  EXPECT_DOUBLE_EQ(py_mod(5.5, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(py_mod(1.0, -3.0), -2.0);
}

TEST(Geometry, wrapToPiCoversHalfOpenInterval) {
  EXPECT_NEAR(wrap_to_pi(3 * kPi / 2), -kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_to_pi(-3 * kPi / 2), kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_to_pi(kPi), -kPi, 1e-12);
}

TEST(Geometry, separatingAxisDetectsOverlapAndPredictedOverlap) {
  // Generate: two 5 x 2 rectangles 6 m apart along x, the first moving 2 m towards the second
  const auto a = rectangle_corners({0, 0}, 5, 2, 0);
  const auto b = rectangle_corners({6, 0}, 5, 2, 0);
  // Check
  const auto still = polygons_intersect(a, b, {0, 0}, {0, 0});
  EXPECT_FALSE(still.intersecting);
  EXPECT_FALSE(still.will_intersect);
  const auto moving = polygons_intersect(a, b, {2, 0}, {0, 0});
  EXPECT_FALSE(moving.intersecting);
  EXPECT_TRUE(moving.will_intersect);
  EXPECT_NEAR(moving.translation.x, -1.0, 1e-12);  // pushes a back by the 1 m of predicted overlap
  EXPECT_NEAR(moving.translation.y, 0.0, 1e-12);
  const auto overlap = polygons_intersect(a, rectangle_corners({4, 0.5}, 5, 2, 0.3), {0, 0}, {0, 0});
  EXPECT_TRUE(overlap.intersecting);
}

TEST(Random, sameSeedAndStreamGiveSameSequence) {
  RandomStream a(42, 1), b(42, 1), c(42, 2);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const double x = a.uniform();
    EXPECT_EQ(x, b.uniform());
    differs |= x != c.uniform();
    EXPECT_GE(x, 0.0);
    EXPECT_LT(x, 1.0);
  }
  EXPECT_TRUE(differs);
}

TEST(Random, normalHasUnitMoments) {
  RandomStream r(7);
  double sum = 0, sq = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sq += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.03);
  EXPECT_NEAR(sq / n, 1.0, 0.04);
}
