// The GP correction of the prediction chain's K: the chain returns and feeds back K' where the
// mask says so, a zero mask is the plain chain, rows built from kinematic states are the
// environment's own K rows, and every size mismatch is a clear error.
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/k_correction.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

using namespace foresight;
using namespace foresight::predictor;

namespace {

HpnShape small_shape() {
  return HpnShape{/*channels*/ 2, /*height*/ 16, /*width*/ 24, /*k_rows*/ 3, /*window*/ 3, /*latent*/ 64, /*maps*/ 32};
}

struct Window {
  std::vector<float> vm, k;
};

Window random_window(const HpnShape& s, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Window w;
  for (size_t i = 0; i < s.window * s.frame_floats(); ++i) w.vm.push_back(u(g) < 0.2f ? u(g) : 0.f);
  for (size_t i = 0; i < s.window * s.k_floats(); ++i) w.k.push_back(u(g) - 0.5f);
  return w;
}

KCorrection random_correction(const HpnShape& s, int steps, uint8_t mask, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  KCorrection c;
  c.steps = steps;
  c.rows = s.k_rows;
  for (size_t i = 0; i < steps * s.k_floats(); ++i) c.k.push_back(u(g));
  c.mask.assign(static_cast<size_t>(steps) * s.k_rows, mask);
  return c;
}

/// The window shifted by one frame with (vm, k) appended as the newest.
Window shifted(const HpnShape& s, const Window& w, const float* vm, const float* k) {
  const auto ff = static_cast<std::ptrdiff_t>(s.frame_floats()), kf = static_cast<std::ptrdiff_t>(s.k_floats());
  Window out;
  out.vm.assign(w.vm.begin() + ff, w.vm.end());
  out.vm.insert(out.vm.end(), vm, vm + ff);
  out.k.assign(w.k.begin() + kf, w.k.end());
  out.k.insert(out.k.end(), k, k + kf);
  return out;
}

// Held by pointer: the environment's simulation calls back into it, so it must not move.
std::unique_ptr<env::MultiAgentEnv> highway_env(uint64_t seed) {
  auto e = std::make_unique<env::MultiAgentEnv>(env::default_env_config(sim::scenario_kind("highway")));
  e->reset(seed);
  return e;
}

void step_idle(env::MultiAgentEnv* e, int steps) {
  std::vector<sim::MetaAction> idle(static_cast<size_t>(e->agent_count()), sim::MetaAction::kIdle);
  for (int i = 0; i < steps; ++i) e->step(idle.data());
}

/// The newest kinematic sample of a vehicle, as a KinematicState.
KinematicState current_state(const env::MultiAgentEnv& e, int id) {
  std::vector<env::KinematicSample> buf(64);
  const int n = e.kinematic_track(id, buf.data(), static_cast<int>(buf.size()));
  EXPECT_GE(n, 1);
  const env::KinematicSample& s = buf[static_cast<size_t>(n - 1)];
  return KinematicState{s.t, s.x, s.y, s.v, s.psi};
}

}  // namespace

TEST(KCorrection, FullMaskReturnsAndFeedsBackTheCorrection) {
  // Generate
  const HpnShape s = small_shape();
  HybridPredictiveNetwork net(s, 1e-3, 11);
  const Window w = random_window(s, 1);
  const KCorrection c = random_correction(s, 2, 1, 2);
  const ChainResult r = net.predict_chain(w.vm.data(), w.k.data(), 2, &c);
  const ChainResult plain = net.predict_chain(w.vm.data(), w.k.data(), 2);
  // Check: K' is the correction, k_raw the HPN's own output
  ASSERT_EQ(r.k.size(), c.k.size());
  ASSERT_EQ(r.k_raw.size(), c.k.size());
  EXPECT_EQ(r.k, c.k);
  const size_t ff = s.frame_floats(), kf = s.k_floats();
  std::vector<float> vm1(ff), k1(kf);
  net.predict(w.vm.data(), w.k.data(), 1, vm1.data(), k1.data());
  for (size_t i = 0; i < kf; ++i) ASSERT_EQ(r.k_raw[i], k1[i]);
  for (size_t i = 0; i < ff; ++i) ASSERT_EQ(r.vm[i], vm1[i]);
  // Check: step 2 is the HPN on the window with step 1's VM and the corrected K as newest frame
  const Window w2 = shifted(s, w, vm1.data(), c.k.data());
  std::vector<float> vm2(ff), k2(kf);
  net.predict(w2.vm.data(), w2.k.data(), 1, vm2.data(), k2.data());
  for (size_t i = 0; i < ff; ++i) ASSERT_EQ(r.vm[ff + i], vm2[i]);
  for (size_t i = 0; i < kf; ++i) ASSERT_EQ(r.k_raw[kf + i], k2[i]);
  // ... and the feedback matters: the uncorrected chain's step 2 differs
  bool differs = false;
  for (size_t i = 0; i < kf; ++i) differs |= plain.k[kf + i] != r.k_raw[kf + i];
  EXPECT_TRUE(differs);
}

TEST(KCorrection, ZeroMaskIsTheUncorrectedChain) {
  const HpnShape s = small_shape();
  HybridPredictiveNetwork net(s, 1e-3, 12);
  const Window w = random_window(s, 3);
  const KCorrection c = random_correction(s, 3, 0, 4);
  const ChainResult r = net.predict_chain(w.vm.data(), w.k.data(), 3, &c);
  const ChainResult plain = net.predict_chain(w.vm.data(), w.k.data(), 3);
  EXPECT_EQ(r.vm, plain.vm);
  EXPECT_EQ(r.k, plain.k);
  EXPECT_EQ(r.k_raw, plain.k);
  EXPECT_EQ(plain.k_raw, plain.k);
}

TEST(KCorrection, MaskReplacesOnlyItsRows) {
  const HpnShape s = small_shape();
  HybridPredictiveNetwork net(s, 1e-3, 13);
  const Window w = random_window(s, 5);
  KCorrection c = random_correction(s, 2, 0, 6);
  c.mask[1] = 1;                // step 1, row 1
  c.mask[s.k_rows + 2] = 1;     // step 2, row 2
  const ChainResult r = net.predict_chain(w.vm.data(), w.k.data(), 2, &c);
  for (int m = 0; m < 2; ++m) {
    for (int row = 0; row < s.k_rows; ++row) {
      const size_t cell = static_cast<size_t>(m) * s.k_rows + row;
      for (int j = 0; j < 5; ++j) {
        const float expected = c.mask[cell] ? c.k[cell * 5 + j] : r.k_raw[cell * 5 + j];
        EXPECT_EQ(r.k[cell * 5 + j], expected) << "step " << m << " row " << row;
      }
    }
  }
}

TEST(KCorrection, ChainRejectsMismatchedCorrections) {
  const HpnShape s = small_shape();
  HybridPredictiveNetwork net(s, 1e-3, 14);
  const Window w = random_window(s, 7);
  const KCorrection good = random_correction(s, 2, 1, 8);
  KCorrection c = good;
  c.steps = 3;
  EXPECT_THROW(net.predict_chain(w.vm.data(), w.k.data(), 2, &c), std::invalid_argument);
  c = good;
  c.rows = 4;
  EXPECT_THROW(net.predict_chain(w.vm.data(), w.k.data(), 2, &c), std::invalid_argument);
  c = good;
  c.k.pop_back();
  EXPECT_THROW(net.predict_chain(w.vm.data(), w.k.data(), 2, &c), std::invalid_argument);
  c = good;
  c.mask.push_back(1);
  EXPECT_THROW(net.predict_chain(w.vm.data(), w.k.data(), 2, &c), std::invalid_argument);
  try {
    c = good;
    c.steps = 3;
    net.predict_chain(w.vm.data(), w.k.data(), 2, &c);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("covers 3 steps, the chain has 2"), std::string::npos) << e.what();
  }
}

TEST(KCorrection, RowsFromCurrentStatesAreTheEnvironmentsK) {
  // Generate: a few idle steps so that rows and headings are not the reset's
  const auto owner = highway_env(3);
  env::MultiAgentEnv& e = *owner;
  step_idle(&e, 3);
  const env::ObservationConfig& cfg = e.config().observation;
  const int rows = cfg.k_rows();
  for (int a = 0; a < e.agent_count(); ++a) {
    const int* ids = e.k_row_ids(a);
    ASSERT_EQ(ids[0], e.agent(a).vehicle_id);
    ASSERT_GE(ids[1], 0) << "agent " << a << " sees no vehicle: the test would check only the ego row";
    std::vector<RowFuture> futures(static_cast<size_t>(rows));
    for (int r = 0; r < rows; ++r) {
      futures[r].vehicle_id = ids[r];
      if (ids[r] < 0) continue;
      const KinematicState now = current_state(e, ids[r]);
      ASSERT_DOUBLE_EQ(now.t, e.simulation().time());
      futures[r].states = {now};
    }
    const KCorrection c = k_correction_from_futures(cfg, futures, 1);
    // Check
    ASSERT_EQ(c.steps, 1);
    ASSERT_EQ(c.rows, rows);
    const float* k = e.k_frame(a, 0);
    for (int r = 0; r < rows; ++r) {
      EXPECT_EQ(c.mask[r], 1);
      EXPECT_EQ(k[r * 5] == 1.0f, ids[r] >= 0) << "presence of row " << r;
      for (int j = 0; j < 5; ++j) EXPECT_NEAR(c.k[r * 5 + j], k[r * 5 + j], 1e-6) << "agent " << a << " row " << r;
    }
  }
}

TEST(KCorrection, FromEnvPredictsEveryRowAtTheChainTimes) {
  const auto owner = highway_env(5);
  env::MultiAgentEnv& e = *owner;
  const int steps = 4;
  const double interval = 1.0 / e.config().scenario.policy_frequency;
  // Just after reset every track has one sample: nothing can be predicted, nothing corrected.
  auto cs = make_kinematic_predictor("cs");
  KCorrection c = k_correction_from_env(e, 0, steps, interval, cs.get());
  for (uint8_t m : c.mask) EXPECT_EQ(m, 0);

  step_idle(&e, 2);
  const env::ObservationConfig& cfg = e.config().observation;
  const int rows = cfg.k_rows();
  c = k_correction_from_env(e, 0, steps, interval, cs.get());
  ASSERT_EQ(c.steps, steps);
  ASSERT_EQ(c.rows, rows);
  ASSERT_EQ(c.k.size(), static_cast<size_t>(steps * rows * 5));
  // Constant speed and heading: the state at now + m interval is known in closed form.
  const int* ids = e.k_row_ids(0);
  ASSERT_GE(ids[1], 0);
  auto cs_state = [&](int id, int m) {
    KinematicState s = current_state(e, id);
    const double tau = (m + 1) * interval;
    s.x += s.v * std::cos(s.psi) * tau;
    s.y += s.v * std::sin(s.psi) * tau;
    s.t += tau;
    return s;
  };
  for (int m = 0; m < steps; ++m) {
    const KinematicState ego = cs_state(ids[0], m);
    for (int r = 0; r < rows; ++r) {
      const size_t cell = static_cast<size_t>(m) * rows + r;
      EXPECT_EQ(c.mask[cell], 1);
      float expected[5] = {0, 0, 0, 0, 0};
      if (ids[r] >= 0) k_row_from_states(cfg, ego, cs_state(ids[r], m), expected);
      for (int j = 0; j < 5; ++j) EXPECT_NEAR(c.k[cell * 5 + j], expected[j], 1e-5) << "step " << m << " row " << r;
    }
  }
  // GP-indirect by default (a fit per vehicle): every row corrected, the ego at the origin.
  c = k_correction_from_env(e, 1, 2, interval);
  for (uint8_t m : c.mask) EXPECT_EQ(m, 1);
  for (int m = 0; m < 2; ++m) {
    const float* ego = c.k.data() + static_cast<size_t>(m) * rows * 5;
    EXPECT_EQ(ego[0], 1.0f);
    EXPECT_EQ(ego[1], 0.0f);
    EXPECT_EQ(ego[2], 0.0f);
    EXPECT_EQ(ego[4], 0.0f);
    EXPECT_GT(ego[3], 0.0f);
  }
}

TEST(KCorrection, BuildersRejectBadInput) {
  const env::ObservationConfig cfg = env::observation_preset("fast");
  const int rows = cfg.k_rows();
  std::vector<RowFuture> futures(static_cast<size_t>(rows));
  futures[0].vehicle_id = 0;
  futures[0].states = {KinematicState{}, KinematicState{}};
  EXPECT_NO_THROW(k_correction_from_futures(cfg, futures, 2));
  EXPECT_THROW(k_correction_from_futures(cfg, futures, 0), std::invalid_argument);
  EXPECT_THROW(k_correction_from_futures(cfg, futures, 3), std::invalid_argument);  // 2 states for 3 steps
  std::vector<RowFuture> short_rows(futures.begin(), futures.end() - 1);
  EXPECT_THROW(k_correction_from_futures(cfg, short_rows, 2), std::invalid_argument);
  std::vector<RowFuture> padded_ego = futures;
  padded_ego[0].vehicle_id = -1;
  EXPECT_THROW(k_correction_from_futures(cfg, padded_ego, 2), std::invalid_argument);

  const auto owner = highway_env(1);
  const env::MultiAgentEnv& e = *owner;
  EXPECT_THROW(k_correction_from_env(e, -1, 2, 1.0), std::invalid_argument);
  EXPECT_THROW(k_correction_from_env(e, e.agent_count(), 2, 1.0), std::invalid_argument);
  EXPECT_THROW(k_correction_from_env(e, 0, 0, 1.0), std::invalid_argument);
  EXPECT_THROW(k_correction_from_env(e, 0, 2, 0.0), std::invalid_argument);
}
