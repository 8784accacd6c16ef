// VFN+P's parts (docs/prediction.md): the HPN trained by the learner (its update, its weights on
// the weights topic, its state in the checkpoint), the replay's K rows and predicted frames (the
// VFN+P input order, the HPN's training pairs), the batched chain and its look-ahead.
#include "foresight/common/chunks.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/dqn_trainer.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "foresight/nets/hpn_weights.hpp"
#include "foresight/nets/weights.hpp"
#include "foresight/predictor/env_chain.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/look_ahead.hpp"
#include "hpn_trainee.hpp"
#include "learner_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

using namespace foresight;
using namespace foresight::learner;
using namespace foresight::learner::testing;

namespace {

predictor::HpnShape small_hpn() {
  return predictor::HpnShape{/*channels*/ 2, /*height*/ 8, /*width*/ 16, /*k_rows*/ 3, /*window*/ 2, /*latent*/ 16, /*maps*/ 32};
}

struct HpnData {
  std::vector<float> vm_in, k_in, vm_out, k_out;
  predictor::HpnBatch batch(int size) const {
    return predictor::HpnBatch{size, vm_in.data(), k_in.data(), vm_out.data(), k_out.data()};
  }
};

HpnData hpn_data(const predictor::HpnShape& s, int size, uint64_t seed) {
  RandomStream rng(seed, 2);
  HpnData d;
  d.vm_in = random_floats(static_cast<size_t>(size) * s.window * s.frame_floats(), rng);
  d.k_in = random_floats(static_cast<size_t>(size) * s.window * s.k_floats(), rng);
  d.vm_out = random_floats(static_cast<size_t>(size) * s.frame_floats(), rng);
  d.k_out = random_floats(static_cast<size_t>(size) * s.k_floats(), rng);
  return d;
}

std::vector<float> predict_one(predictor::HybridPredictiveNetwork& net, const HpnData& d) {
  const auto& s = net.shape();
  std::vector<float> vm(s.frame_floats()), k(s.k_floats());
  net.predict(d.vm_in.data(), d.k_in.data(), 1, vm.data(), k.data());
  vm.insert(vm.end(), k.begin(), k.end());
  return vm;
}

}  // namespace

TEST(HpnUpdate, lowersItsLossOnAFixedBatch) {
  predictor::HybridPredictiveNetwork net(small_hpn(), 1e-3, 7);
  const HpnData d = hpn_data(net.shape(), 8, 1);
  const double before = net.evaluate(d.batch(8)).total;
  for (int i = 0; i < 60; ++i) net.train_step(d.batch(8));
  const double after = net.evaluate(d.batch(8)).total;
  EXPECT_LT(after, 0.7 * before) << "before " << before << ", after " << after;
}

TEST(HpnUpdate, nonFiniteTargetsTakeNoStep) {
  predictor::HybridPredictiveNetwork net(small_hpn(), 1e-3, 7);
  HpnData d = hpn_data(net.shape(), 4, 1);
  const std::vector<float> before = predict_one(net, d);
  d.k_out[3] = std::nanf("");
  EXPECT_THROW(net.train_step(d.batch(4)), predictor::HpnNonFiniteLoss);
  EXPECT_EQ(predict_one(net, d), before);
}

TEST(HpnWeights, roundTripThroughChunksAndChecksum) {
  predictor::HybridPredictiveNetwork trained(small_hpn(), 1e-3, 1), receiver(small_hpn(), 1e-3, 2);
  const HpnData d = hpn_data(trained.shape(), 4, 3);
  for (int i = 0; i < 5; ++i) trained.train_step(d.batch(4));
  ASSERT_NE(predict_one(trained, d), predict_one(receiver, d));
  const std::vector<uint8_t> blob = nets::hpn_weights(trained, 5);

  // the weights topic's path: cut into chunks, reassembled out of order, checksum verified
  net::ChunkSplitter split(blob, 1000);
  ASSERT_GT(split.chunks(), 3u);
  net::ChunkAssembler assembler;
  std::vector<uint8_t> out;
  bool complete = false;
  for (uint32_t i = split.chunks(); i-- > 0;) {
    const auto [p, n] = split.chunk(i);
    complete = assembler.add(5, i, split.chunks(), split.total_bytes(), split.checksum(), std::vector<uint8_t>(p, p + n), &out);
  }
  ASSERT_TRUE(complete);
  EXPECT_EQ(nets::load_hpn_weights(receiver, out), 5);
  EXPECT_EQ(predict_one(receiver, d), predict_one(trained, d));

  // a flipped byte fails the chunks' checksum, and the blob's own checksum too
  std::vector<uint8_t> bad = blob;
  bad[bad.size() / 2] ^= 0x10;
  net::ChunkAssembler second;
  const auto [p0, n0] = split.chunk(0);
  std::vector<uint8_t> all(bad);
  EXPECT_FALSE(second.add(6, 0, 1, bad.size(), split.checksum(), all, &out));
  EXPECT_EQ(second.corrupt, 1u);
  (void)p0;
  (void)n0;
  EXPECT_THROW(nets::load_hpn_weights(receiver, bad), std::runtime_error);
}

TEST(HpnWeights, aBlobOfAnotherShapeChangesNothing) {
  predictor::HpnShape other = small_hpn();
  other.latent = 24;
  predictor::HybridPredictiveNetwork a(small_hpn(), 1e-3, 1), b(other, 1e-3, 2);
  const HpnData d = hpn_data(a.shape(), 1, 3);
  const std::vector<float> before = predict_one(a, d);
  EXPECT_THROW(nets::load_hpn_weights(a, nets::hpn_weights(b, 1)), std::runtime_error);
  EXPECT_EQ(predict_one(a, d), before);
}

TEST(HpnState, roundTripsTheNetworkAndItsAdamMoments) {
  predictor::HybridPredictiveNetwork a(small_hpn(), 1e-3, 1), b(small_hpn(), 1e-3, 2);
  const HpnData d = hpn_data(a.shape(), 4, 3);
  for (int i = 0; i < 4; ++i) a.train_step(d.batch(4));
  b.load_state(a.save_state());
  EXPECT_EQ(predict_one(b, d), predict_one(a, d));
  // the same moments: the next step moves both networks alike
  a.train_step(d.batch(4));
  b.train_step(d.batch(4));
  const auto pa = predict_one(a, d), pb = predict_one(b, d);
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_NEAR(pa[i], pb[i], 1e-6);
  EXPECT_THROW(b.load_state("not a torch archive"), std::runtime_error);
  EXPECT_EQ(predict_one(b, d), pb);
}

TEST(HpnChain, batchedChainEqualsOneWindowAtATime) {
  predictor::HybridPredictiveNetwork net(small_hpn(), 1e-3, 5);
  const auto& s = net.shape();
  const int batch = 3, steps = 3;
  const HpnData d = hpn_data(s, batch, 8);
  // a correction for window 1 only (rows 0 and 2 at every step)
  predictor::KCorrection c;
  c.steps = steps;
  c.rows = s.k_rows;
  c.k.assign(static_cast<size_t>(steps) * s.k_rows * 5, 0.25f);
  c.mask.assign(static_cast<size_t>(steps) * s.k_rows, 0);
  for (int m = 0; m < steps; ++m) c.mask[static_cast<size_t>(m) * s.k_rows] = c.mask[static_cast<size_t>(m) * s.k_rows + 2] = 1;
  const predictor::KCorrection* corrections[] = {nullptr, &c, nullptr};
  std::vector<predictor::ChainResult> batched;
  net.predict_chain_batch(d.vm_in.data(), d.k_in.data(), batch, steps, corrections, &batched);
  ASSERT_EQ(batched.size(), 3u);
  for (int b = 0; b < batch; ++b) {
    const predictor::ChainResult one = net.predict_chain(d.vm_in.data() + b * s.window * s.frame_floats(),
                                                         d.k_in.data() + b * s.window * s.k_floats(), steps, corrections[b]);
    ASSERT_EQ(one.vm.size(), batched[b].vm.size());
    for (size_t i = 0; i < one.vm.size(); ++i) ASSERT_NEAR(one.vm[i], batched[b].vm[i], 1e-5) << "window " << b;
    for (size_t i = 0; i < one.k.size(); ++i) ASSERT_NEAR(one.k[i], batched[b].k[i], 1e-5) << "window " << b;
  }
  EXPECT_FLOAT_EQ(batched[1].k[0], 0.25f);  // the corrected rows are the correction's
}

namespace {

/// A replay for VFN+P: `history` frames + `predicted` frames per stack, K of 2 rows.
ReplayBuffer vfnp_replay(int history, int predicted, int capacity = 64) {
  ReplayConfig rc;
  rc.capacity = capacity;
  rc.predicted_frames = predicted;
  rc.k_floats = 10;
  return ReplayBuffer(nets::NetworkShape{1, history + predicted, 8, 8, 5}, rc);
}

/// Frame t of stream s: every pixel (t + 1) * 10 (coded bytes); predicted frame m of it:
/// 100 + 10 * t + m; K: t + 0.5 everywhere.
PushResult push_step(ReplayBuffer& r, uint64_t stream, int t, int predicted, bool done = false) {
  std::vector<uint8_t> frame(64, static_cast<uint8_t>((t + 1) * 10));
  std::vector<uint8_t> pred(64 * static_cast<size_t>(predicted));
  for (int m = 0; m < predicted; ++m)
    std::fill(pred.begin() + 64 * m, pred.begin() + 64 * (m + 1), static_cast<uint8_t>(100 + 10 * t + m));
  std::vector<float> k(10, static_cast<float>(t) + 0.5f);
  const FrameExtras extras{k.data(), k.size(), pred.data(), pred.size()};
  return r.push_encoded(stream, t, frame.data(), frame.size(), extras, 1, 0.5f, done, false, false);
}

}  // namespace

TEST(VfnPlusPInput, stacksTheHistoryOldestFirstThenThePredictedFramesInTimeOrder) {
  ReplayBuffer r = vfnp_replay(3, 2);
  for (int t = 0; t < 4; ++t) ASSERT_EQ(push_step(r, 7, t, 2), PushResult::kStored);
  RandomStream rng(1, 1);
  Batch b;
  ASSERT_TRUE(r.sample(16, rng, &b));
  const double scale = r.codec().value_max() / 255.0;
  for (int i = 0; i < b.size; ++i) {
    const int t = b.info[i].t;
    const float* s = b.states.data() + static_cast<size_t>(i) * 5 * 64;
    // history t-2, t-1, t (an episode start repeats frame 0), then o'_{t+1}, o'_{t+2}
    const int expect[5] = {(std::max(t - 2, 0) + 1) * 10, (std::max(t - 1, 0) + 1) * 10, (t + 1) * 10, 100 + 10 * t,
                           101 + 10 * t};
    for (int f = 0; f < 5; ++f) EXPECT_NEAR(s[f * 64 + 5], expect[f] * scale, 1e-6) << "t " << t << " frame " << f;
    const float* n = b.next_states.data() + static_cast<size_t>(i) * 5 * 64;  // s_{t+1} with its own predictions
    EXPECT_NEAR(n[2 * 64], (t + 2) * 10 * scale, 1e-6);
    EXPECT_NEAR(n[3 * 64], (100 + 10 * (t + 1)) * scale, 1e-6);
  }
}

TEST(VfnPlusPInput, envInputIsTheHistoryThenTheChainFrames) {
  auto cfg = env::default_env_config(sim::scenario_kind("highway"));
  cfg.scenario.n_avs = 2;
  env::MultiAgentEnv en(cfg);
  en.reset(3);
  en.step(std::vector<sim::MetaAction>(2, sim::MetaAction::kIdle).data());
  predictor::ChainPrediction p;
  p.steps = 2;
  const size_t ff = cfg.observation.frame_floats();
  p.vm.resize(2 * ff);
  for (size_t i = 0; i < p.vm.size(); ++i) p.vm[i] = i < ff ? 0.25f : 0.75f;
  const int h = en.history_length();
  std::vector<float> input((h + 2) * ff), history(h * ff);
  predictor::write_vfn_input(en, 1, p, input.data());
  en.copy_vm_stack(1, history.data());
  EXPECT_TRUE(std::equal(history.begin(), history.end(), input.begin()));
  EXPECT_EQ(input[h * ff + 3], 0.25f);
  EXPECT_EQ(input[(h + 1) * ff + 3], 0.75f);
  p.vm.pop_back();
  EXPECT_THROW(predictor::write_vfn_input(en, 1, p, input.data()), std::invalid_argument);
}

TEST(VfnPlusPReplay, aPushWithoutKOrPredictedFramesIsRejected) {
  ReplayBuffer r = vfnp_replay(2, 2);
  std::vector<uint8_t> frame(64, 1);
  EXPECT_EQ(r.push_encoded(1, 0, frame.data(), frame.size(), 1, 0.f, false, false), PushResult::kBadExtras);
  std::vector<float> k(9, 0.f);  // one float short
  std::vector<uint8_t> pred(128, 0);
  EXPECT_EQ(r.push_encoded(1, 0, frame.data(), frame.size(), FrameExtras{k.data(), k.size(), pred.data(), pred.size()}, 1,
                           0.f, false, false, false),
            PushResult::kBadExtras);
  k.push_back(std::nanf(""));
  EXPECT_EQ(r.push_encoded(1, 0, frame.data(), frame.size(), FrameExtras{k.data(), k.size(), pred.data(), pred.size()}, 1,
                           0.f, false, false, false),
            PushResult::kNonFinite);
  EXPECT_EQ(r.size(), 0u);
  EXPECT_EQ(r.stats().rejected[static_cast<int>(PushResult::kBadExtras)], 2u);
}

TEST(VfnPlusPReplay, hpnPairsAreAWindowOfAStreamAndItsNextFrame) {
  ReplayBuffer r = vfnp_replay(2, 1);
  for (uint64_t stream : {11u, 12u})
    for (int t = 0; t < 5; ++t) ASSERT_EQ(push_step(r, stream, t, 1, t == 4), PushResult::kStored);
  RandomStream rng(3, 1);
  PredictionBatch b;
  ASSERT_TRUE(r.sample_prediction(20, 2, rng, [](uint64_t s) { return s == 11; }, &b));
  const double scale = r.codec().value_max() / 255.0;
  for (int i = 0; i < b.size; ++i) {
    // vm_out frame t+1 = (t + 2) * 10, k_out t + 1.5; the window t-1, t
    const float k_next = b.k_out[static_cast<size_t>(i) * 10];
    const int t = static_cast<int>(std::lround(k_next - 1.5f));
    ASSERT_GE(t, 0);
    ASSERT_LE(t, 3);  // the terminal step 4 has no next frame
    EXPECT_NEAR(b.vm_out[static_cast<size_t>(i) * 64], (t + 2) * 10 * scale, 1e-6);
    EXPECT_FLOAT_EQ(b.k_in[(static_cast<size_t>(i) * 2 + 1) * 10], t + 0.5f);
    EXPECT_FLOAT_EQ(b.k_in[(static_cast<size_t>(i) * 2) * 10], std::max(t - 1, 0) + 0.5f);
    EXPECT_NEAR(b.vm_in[(static_cast<size_t>(i) * 2) * 64], (std::max(t - 1, 0) + 1) * 10 * scale, 1e-6);
  }
  EXPECT_FALSE(r.sample_prediction(4, 2, rng, [](uint64_t) { return false; }, &b));
  EXPECT_EQ(b.size, 0);
}

TEST(HeldOutStreams, aboutTheConfiguredShareAndStable) {
  int held = 0;
  for (uint64_t s = 0; s < 20000; ++s) held += learner_app::held_out_stream(s << 30, 0.1);
  EXPECT_NEAR(held / 20000.0, 0.1, 0.01);
  EXPECT_EQ(learner_app::held_out_stream(12345, 0.1), learner_app::held_out_stream(12345, 0.1));
  EXPECT_FALSE(learner_app::held_out_stream(12345, 0.0));
}

namespace {

fleet::FleetConfig vfnp_config(const std::string& dir) {
  nlohmann::json j{{"approach", "vfn-p"},
                   {"highway", {{"n_avs", 2}, {"n_hvs", 4}}},
                   {"observation", {{"preset", "fast"}}},
                   {"prediction", {{"latent", 16}, {"batch_size", 4}, {"updates_per_vfn_update", 1.0}}},
                   {"learner", {{"replay_capacity", 64}, {"prefill", 8}, {"checkpoint_dir", dir}}}};
  return fleet::read_fleet_config(j, "test.json");
}

}  // namespace

TEST(VfnPlusPCheckpoint, holdsBothNetworksAndResumesBothOrNeither) {
  TempDir dir("vfnp_ckpt");
  const fleet::FleetConfig fc = vfnp_config(dir.str());
  const nets::NetworkShape shape = fleet::network_shape(fc);
  EXPECT_EQ(shape.frames, 3 + 4);  // 2 s of history at 1 Hz + the current frame, then M = 4
  DqnTrainer dqn(shape, fc.learner.dqn, "cpu", 1);
  learner_app::HpnTrainee hpn(fc);
  const auto& s = hpn.network().shape();
  const HpnData d = hpn_data(s, 4, 5);
  for (int i = 0; i < 3; ++i) hpn.network().train_step(d.batch(4));
  const std::vector<float> trained = predict_one(hpn.network(), d);
  dqn.save_checkpoint(dir.str(), nlohmann::json{{"version", 0}}, hpn.checkpoint_blocks());

  // a fresh pair resumes both from the one file
  DqnTrainer dqn2(shape, fc.learner.dqn, "cpu", 2);
  learner_app::HpnTrainee hpn2(fc);
  ASSERT_NE(predict_one(hpn2.network(), d), trained);
  ASSERT_TRUE(dqn2.load_latest_checkpoint(dir.str(), nullptr,
                                          [&](const nets::CheckpointContents& c) { hpn2.stage(c); }));
  hpn2.apply_staged();
  EXPECT_EQ(predict_one(hpn2.network(), d), trained);
  EXPECT_EQ(dqn2.online_weights(), dqn.online_weights());

  // a checkpoint without the HPN is unusable for VFN+P: nothing of it is applied
  TempDir plain("vfnp_plain");
  DqnTrainer other(shape, fc.learner.dqn, "cpu", 3);
  other.save_checkpoint(plain.str(), nlohmann::json{{"version", 0}});
  DqnTrainer dqn3(shape, fc.learner.dqn, "cpu", 4);
  learner_app::HpnTrainee hpn3(fc);
  const auto before = dqn3.online_weights();
  EXPECT_FALSE(dqn3.load_latest_checkpoint(plain.str(), nullptr,
                                           [&](const nets::CheckpointContents& c) { hpn3.stage(c); }));
  EXPECT_EQ(dqn3.online_weights(), before);
}

TEST(VfnPlusPConfig, lookAheadHpnGpNeedsPrediction) {
  nlohmann::json j{{"approach", "vfn"}, {"safety", {{"look_ahead", "hpn-gp"}}}};
  EXPECT_THROW(fleet::read_fleet_config(j, "test.json"), ConfigError);
  j["prediction"] = {{"enabled", true}};
  EXPECT_EQ(fleet::network_shape(fleet::read_fleet_config(j, "test.json")).frames, 7);
}

TEST(ChainLookAhead, putsTheRowsWhereKPrimeDoesAndInterpolatesBetween) {
  auto cfg = env::default_env_config(sim::scenario_kind("highway"));
  cfg.scenario.n_avs = 2;
  env::MultiAgentEnv en(cfg);
  en.reset(11);
  for (int i = 0; i < 3; ++i) en.step(std::vector<sim::MetaAction>(2, sim::MetaAction::kIdle).data());
  predictor::EnvChain chain(4, 1.0, predictor::default_look_ahead_options());
  chain.run(en, nullptr, {0, 1});  // persistence frames, K' = the GP correction
  auto look = predictor::make_chain_look_ahead(&chain.predictions());
  const double now = en.simulation().time();
  std::vector<predictor::PerceivedFuture> out;
  look->predict(en, 0, {now + 0.5, now + 1.0, now + 4.0, now + 5.0}, &out);
  ASSERT_FALSE(out.empty());
  const predictor::ChainPrediction& p = chain.predictions()[0];
  const int* ids = en.k_row_ids(0);
  size_t f = 0;
  for (int r = 1; r < cfg.observation.k_rows() && f < out.size(); ++r) {
    if (ids[r] < 0) continue;
    ASSERT_EQ(out[f].vehicle_id, ids[r]);
    ASSERT_EQ(p.rows[r].states.size(), 4u) << "every vehicle has a track after 3 steps";
    EXPECT_NEAR(out[f].states[1].x, p.rows[r].states[0].x, 1e-9);  // t+1: the chain's state
    EXPECT_NEAR(out[f].states[2].y, p.rows[r].states[3].y, 1e-9);  // t+4
    // t+0.5: halfway between now and t+1
    const sim::Vehicle& v = en.simulation().road().vehicles()[en.simulation().road().index_of_id(ids[r])];
    EXPECT_NEAR(out[f].states[0].x, 0.5 * (v.position.x + p.rows[r].states[0].x), 1e-9);
    // t+5: one more second at the last state's velocity
    const auto& last = p.rows[r].states[3];
    EXPECT_NEAR(out[f].states[3].x, last.x + last.v * std::cos(last.psi), 1e-9);
    ++f;
  }
  en.step(std::vector<sim::MetaAction>(2, sim::MetaAction::kIdle).data());
  EXPECT_THROW(look->predict(en, 0, {en.simulation().time() + 1}, &out), std::logic_error);  // stale chain
}

// Just after a reset no vehicle has a track of 2 samples, so the GP has no future for any row; the
// look-ahead then moves them at constant speed whatever the HPN's K' says (its input window is the
// reset frame repeated): a trained HPN's K' there made always-IDLE crash in 80 % of 20 exit
// episodes against 30 % (docs/results-discussion.md).
TEST(ChainLookAhead, rowsWithoutAGpFutureMoveAtConstantSpeedWhateverTheHpnSays) {
  auto cfg = env::default_env_config(sim::scenario_kind("highway"));
  cfg.scenario.n_avs = 2;
  env::MultiAgentEnv en(cfg);
  en.reset(11);
  const double now = en.simulation().time();
  const int rows = cfg.observation.k_rows();
  const int* ids = en.k_row_ids(0);
  // agent 0's chain as an HPN would leave it: every K' row present, 30 m ahead of the ego and at
  // 2 m/s, and no GP future for any row (no track of 2 samples yet)
  std::vector<predictor::ChainPrediction> chain(2);
  predictor::ChainPrediction& p = chain[0];
  p.time = now, p.steps = 2, p.interval = 1.0, p.hpn_version = 3;
  p.k.assign(static_cast<size_t>(p.steps * rows * env::ObservationConfig::kColumns), 0.0f);
  for (int m = 0; m < p.steps; ++m)
    for (int r = 0; r < rows; ++r) {
      float* row = p.k.data() + (static_cast<size_t>(m) * rows + r) * env::ObservationConfig::kColumns;
      row[0] = 1.0f, row[1] = static_cast<float>(30.0 / cfg.observation.k_position_scale);
      row[3] = static_cast<float>(2.0 / sim::Vehicle::kMaxSpeed);
    }
  p.rows.resize(static_cast<size_t>(rows));
  for (int r = 0; r < rows; ++r) p.rows[r].vehicle_id = ids[r];
  auto look = predictor::make_chain_look_ahead(&chain);
  std::vector<predictor::PerceivedFuture> out;
  look->predict(en, 0, {now + 1.0, now + 2.0}, &out);
  ASSERT_FALSE(out.empty());
  for (const predictor::PerceivedFuture& f : out) {
    const sim::Vehicle& v = en.simulation().road().vehicles()[en.simulation().road().index_of_id(f.vehicle_id)];
    for (int k = 0; k < 2; ++k) {
      EXPECT_NEAR(f.states[k].x, v.position.x + (k + 1) * v.speed * std::cos(v.heading), 1e-9) << f.vehicle_id;
      EXPECT_NEAR(f.states[k].y, v.position.y + (k + 1) * v.speed * std::sin(v.heading), 1e-9) << f.vehicle_id;
      EXPECT_EQ(f.states[k].v, v.speed);
    }
  }
}

TEST(VfnPlusPInitModel, anOfflineHpnIsTheStartingPointAndAMismatchIsAnError) {
  TempDir dir("vfnp_init");
  fleet::FleetConfig fc = vfnp_config(dir.str());
  // an HPN as `foresight-predict train` writes it, for the fleet's observation
  predictor::HybridPredictiveNetwork offline(
      predictor::hpn_shape_for(fc.env.observation, 3, fc.prediction.latent, fc.prediction.maps), 1e-3, 99);
  const std::string model = dir.str() + "/offline.pt";
  offline.save(model);
  fc.prediction.init_model = model;
  learner_app::HpnTrainee hpn(fc);
  const HpnData d = hpn_data(hpn.network().shape(), 1, 4);
  EXPECT_EQ(predict_one(hpn.network(), d), predict_one(offline, d));
  // another latent: a clear error naming the keys
  fc.prediction.latent = 32;
  try {
    learner_app::HpnTrainee other(fc);
    FAIL() << "a mismatched init_model was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("prediction.latent"), std::string::npos) << e.what();
  }
}
