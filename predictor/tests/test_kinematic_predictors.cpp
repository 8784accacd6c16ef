// The kinematic predictors on analytic motions, and the factory.
#include "foresight/predictor/baselines.hpp"
#include "foresight/predictor/gp_predictor.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"

#include "track_builders.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace foresight::predictor;
using namespace foresight::predictor::testing;

namespace {

double position_error(const KinematicState& a, double x, double y) { return std::hypot(a.x - x, a.y - y); }

}  // namespace

TEST(GpDirect, recoversAConstantVelocityStraightTrackAtFourSeconds) {
  for (double psi : {0.0, 0.3, -2.5}) {
    // Generate: 20 samples every 0.1 s at 22 m/s.
    const Track track = straight_track(20, 0.1, 22.0, psi, 100.0, 8.0, 31.0);
    const std::vector<double> times = horizon_times(track, 4.0);
    ASSERT_EQ(times.size(), 40u);
    GpDirectPredictor gp;
    const Track p = gp.predict(track, times);
    // Check: within 1 cm of the straight line at 4 s.
    const double tau = p.back().t - 31.0;
    EXPECT_LT(position_error(p.back(), 100.0 + 22.0 * tau * std::cos(psi), 8.0 + 22.0 * tau * std::sin(psi)), 1e-2)
        << "psi " << psi;
    EXPECT_NEAR(p.back().v, 22.0, 1e-2);
  }
}

TEST(GpIndirect, recoversAConstantVelocityStraightTrackAtFourSeconds) {
  for (double psi : {0.0, 0.3, -2.5}) {
    const Track track = straight_track(20, 0.1, 22.0, psi, 100.0, 8.0, 31.0);
    const std::vector<double> times = horizon_times(track, 4.0);
    GpIndirectPredictor gp;
    const Track p = gp.predict(track, times);
    const double tau = p.back().t - 31.0;
    EXPECT_LT(position_error(p.back(), 100.0 + 22.0 * tau * std::cos(psi), 8.0 + 22.0 * tau * std::sin(psi)), 1e-2)
        << "psi " << psi;
    EXPECT_NEAR(p.back().v, 22.0, 1e-6);
    EXPECT_NEAR(p.back().psi, psi, 1e-9);
  }
}

TEST(GpIndirect, followsALinearSpeedRampLikeTheForwardEulerIntegration) {
  // Generate: speed 15 + 1.5 t (exactly linear, so the GP extrapolates it), heading 0.
  const double dt = 0.1;
  const Track track = constant_acceleration_track(20, dt, 15.0, 1.5, 0.0);
  const std::vector<double> times = horizon_times(track, 4.0);
  GpIndirectPredictor gp;
  const Track p = gp.predict(track, times);
  // Check: v within 1 mm/s at 4 s, x equal to the Euler sum of the predicted speeds.
  double x = track.back().x, v = track.back().v;
  for (const KinematicState& s : p) {
    x += v * dt;
    v = s.v;
    EXPECT_NEAR(s.x, x, 1e-9);
  }
  EXPECT_NEAR(p.back().v, 15.0 + 1.5 * p.back().t, 1e-3);
}

TEST(GpIndirect, continuesHeadingsAcrossPi) {
  // Heading turning through +pi, stored wrapped to [-pi, pi).
  Track track;
  for (int i = 0; i < 20; ++i) {
    const double psi = 3.0 + 0.02 * i;
    track.push_back({0.1 * i, 0.0, 0.0, 10.0, std::remainder(psi, 2.0 * 3.14159265358979323846)});
  }
  GpIndirectPredictor gp;
  const Track p = gp.predict(track, horizon_times(track, 1.0));
  // The prediction continues from the last (wrapped) value instead of jumping by 2 pi.
  EXPECT_NEAR(p.front().psi, track.back().psi + 0.02, 1e-3);
  EXPECT_NEAR(p.back().psi, track.back().psi + 0.2, 1e-2);
}

TEST(ConstantAcceleration, isExactOnAConstantAccelerationTrack) {
  for (double a : {2.0, -0.5}) {
    const Track track = constant_acceleration_track(20, 0.1, 20.0, a, 0.4);
    const std::vector<double> times = horizon_times(track, 4.0);
    ConstantAccelerationPredictor ca;
    const Track p = ca.predict(track, times);
    for (const KinematicState& s : p) {
      const double d = 20.0 * s.t + 0.5 * a * s.t * s.t;
      EXPECT_LT(position_error(s, d * std::cos(0.4), d * std::sin(0.4)), 1e-9);
      EXPECT_NEAR(s.v, 20.0 + a * s.t, 1e-9);
    }
  }
}

TEST(ConstantSpeed, missesAConstantAccelerationTrackByHalfATauSquared) {
  const double a = 2.0;
  const Track track = constant_acceleration_track(20, 0.1, 20.0, a, 0.4);
  const double t0 = track.back().t;
  ConstantSpeedPredictor cs;
  const Track p = cs.predict(track, horizon_times(track, 4.0));
  for (const KinematicState& s : p) {
    const double d = 20.0 * s.t + 0.5 * a * s.t * s.t;
    const double tau = s.t - t0;
    EXPECT_NEAR(position_error(s, d * std::cos(0.4), d * std::sin(0.4)), 0.5 * a * tau * tau, 1e-9);
    EXPECT_DOUBLE_EQ(s.v, track.back().v);
  }
  EXPECT_NEAR(position_error(p.back(), 0, 0) - position_error(track.back(), 0, 0), track.back().v * 4.0, 1e-6);
}

TEST(ConstantAcceleration, aBrakingVehicleStopsInsteadOfReversing) {
  const Track track = constant_acceleration_track(5, 0.1, 2.0, -2.0, 0.0);  // 1.2 m/s at t = 0.4 s
  ConstantAccelerationPredictor ca;
  const Track p = ca.predict(track, horizon_times(track, 4.0));
  EXPECT_DOUBLE_EQ(p.back().v, 0.0);
  EXPECT_NEAR(p.back().x, track.back().x + 1.2 * 1.2 / (2.0 * 2.0), 1e-12);
}

TEST(KinematicPredictorFactory, buildsEveryImplementedMethod) {
  const Track track = straight_track(10, 0.1, 10.0, 0.0);
  for (const char* m : {"cs", "ca", "gp-direct", "gp-indirect"}) {
    auto p = make_kinematic_predictor(m);
    EXPECT_STREQ(p->name(), m);
    EXPECT_EQ(p->predict(track, horizon_times(track, 0.5)).size(), 5u);
  }
}

TEST(KinematicPredictorFactory, libtorchMethodsNeedTheModelFactory) {
  for (const char* m : {"lstm-direct", "lstm-indirect", "ae-direct", "ae-indirect"}) {
    try {
      make_kinematic_predictor(m);
      FAIL() << m << " was built";
    } catch (const NotImplementedError& e) {
      EXPECT_NE(std::string(e.what()).find("needs a trained libtorch model: make it with make_any_kinematic_predictor"),
                std::string::npos);
    }
  }
}

TEST(KinematicPredictorFactory, unknownMethodListsTheKnownOnes) {
  try {
    make_kinematic_predictor("kalman");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown method 'kalman'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("gp-indirect"), std::string::npos);
  }
}

TEST(KinematicPredictor, rejectsShortTracksAndTimesBeforeTheLastSample) {
  ConstantSpeedPredictor cs;
  EXPECT_THROW(cs.predict(straight_track(1, 0.1, 1.0, 0.0), {1.0}), std::invalid_argument);
  EXPECT_THROW(cs.predict(straight_track(5, 0.1, 1.0, 0.0), {0.2}), std::invalid_argument);
}

TEST(KinematicPredictor, historyOptionUsesOnlyTheLastSamples) {
  // The first samples are a different motion; with history 10 only the straight part is seen.
  Track track = straight_track(30, 0.1, 20.0, 0.0);
  for (int i = 0; i < 15; ++i) track[static_cast<size_t>(i)].v = 5.0;
  PredictorOptions o;
  o.history = 10;
  GpIndirectPredictor gp(o);
  const Track p = gp.predict(track, horizon_times(track, 2.0));
  EXPECT_NEAR(p.back().v, 20.0, 1e-6);
}
