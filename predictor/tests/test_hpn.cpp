// HPN and prediction chain: shapes, overfitting a tiny synthetic batch, chain = repeated HPN calls.
#include "foresight/predictor/hpn.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

using namespace foresight::predictor;

namespace {

// width 30 is not a power of two: the decoder must restore the exact size
HpnShape small_shape(int window) {
  return HpnShape{/*channels*/ 2, /*height*/ 16, /*width*/ 30, /*k_rows*/ 3, window, /*latent*/ 512, /*maps*/ 32};
}

struct Synthetic {
  std::vector<float> vi, ki, vo, ko;
  HpnBatch batch(int n) const { return HpnBatch{n, vi.data(), ki.data(), vo.data(), ko.data()}; }
};

Synthetic synthetic(const HpnShape& s, int n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Synthetic d;
  for (size_t i = 0; i < static_cast<size_t>(n) * s.window * s.frame_floats(); ++i) d.vi.push_back(u(g) < 0.1f ? u(g) : 0.f);
  for (size_t i = 0; i < static_cast<size_t>(n) * s.window * s.k_floats(); ++i) d.ki.push_back(u(g) - 0.5f);
  for (size_t i = 0; i < static_cast<size_t>(n) * s.frame_floats(); ++i) d.vo.push_back(u(g) < 0.1f ? u(g) : 0.f);
  for (size_t i = 0; i < static_cast<size_t>(n) * s.k_floats(); ++i) d.ko.push_back(u(g) - 0.5f);
  return d;
}

}  // namespace

TEST(Hpn, ShapesAndFlatWidth) {
  for (int window : {1, 3}) {
    const HpnShape s = small_shape(window);
    HybridPredictiveNetwork net(s);
    // 16x30 -> 8x15 -> 4x8 -> 2x4 with 64 maps.
    EXPECT_EQ(net.flat_features(), 64 * 2 * 4);
    const Synthetic d = synthetic(s, 5, 1);
    std::vector<float> vm(5 * s.frame_floats(), -1.f), k(5 * s.k_floats(), std::nanf(""));
    net.predict(d.vi.data(), d.ki.data(), 5, vm.data(), k.data());
    for (float v : vm) {
      ASSERT_GE(v, 0.f);
      ASSERT_LE(v, 1.f);
    }
    for (float v : k) ASSERT_TRUE(std::isfinite(v));
  }
  // The fast observation: 4 x 32 x 128, K 9 x 5.
  HybridPredictiveNetwork fast(HpnShape{});
  EXPECT_EQ(fast.flat_features(), 64 * 4 * 16);
}

TEST(Hpn, OverfitsTinyBatch) {
  const HpnShape s = small_shape(3);
  HybridPredictiveNetwork net(s, 1e-3, 7);
  const Synthetic d = synthetic(s, 8, 2);
  const auto t0 = std::chrono::steady_clock::now();
  const HpnLoss first = net.evaluate(d.batch(8));
  HpnLoss last;
  for (int i = 0; i < 100; ++i) last = net.train_step(d.batch(8));
  last = net.evaluate(d.batch(8));
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(last.total, 0.5 * first.total) << "first " << first.total << " last " << last.total;
  EXPECT_LT(last.k, 0.5 * first.k);
  EXPECT_LT(last.vm, first.vm);
  EXPECT_LT(secs, 10.0);
}

TEST(Hpn, ChainShapesAndFirstStepIsOneCall) {
  const HpnShape s = small_shape(3);
  HybridPredictiveNetwork net(s, 1e-3, 3);
  const Synthetic d = synthetic(s, 1, 4);
  const ChainResult r = net.predict_chain(d.vi.data(), d.ki.data(), 4);
  EXPECT_EQ(r.vm.size(), 4 * s.frame_floats());
  EXPECT_EQ(r.k.size(), 4 * s.k_floats());
  std::vector<float> vm(s.frame_floats()), k(s.k_floats());
  net.predict(d.vi.data(), d.ki.data(), 1, vm.data(), k.data());
  for (size_t i = 0; i < vm.size(); ++i) ASSERT_EQ(r.vm[i], vm[i]);
  for (size_t i = 0; i < k.size(); ++i) ASSERT_EQ(r.k[i], k[i]);
  // Step 2 is the HPN on the window shifted by one with step 1's output as the newest frame.
  const size_t ff = s.frame_floats(), kf = s.k_floats();
  std::vector<float> vw(d.vi.begin() + static_cast<std::ptrdiff_t>(ff), d.vi.end());
  vw.insert(vw.end(), vm.begin(), vm.end());
  std::vector<float> kw(d.ki.begin() + static_cast<std::ptrdiff_t>(kf), d.ki.end());
  kw.insert(kw.end(), k.begin(), k.end());
  std::vector<float> vm2(ff), k2(kf);
  net.predict(vw.data(), kw.data(), 1, vm2.data(), k2.data());
  for (size_t i = 0; i < ff; ++i) ASSERT_EQ(r.vm[ff + i], vm2[i]);
  for (size_t i = 0; i < kf; ++i) ASSERT_EQ(r.k[kf + i], k2[i]);
}

TEST(Hpn, SaveLoadRoundTrip) {
  const HpnShape s = small_shape(1);
  HybridPredictiveNetwork net(s, 1e-3, 5);
  const Synthetic d = synthetic(s, 2, 6);
  net.train_step(d.batch(2));
  const auto path = (std::filesystem::temp_directory_path() / ("foresight_hpn_" + std::to_string(::getpid()) + ".pt")).string();
  net.save(path);
  auto loaded = HybridPredictiveNetwork::load(path);
  EXPECT_EQ(loaded->shape().window, 1);
  std::vector<float> a(2 * s.frame_floats()), ka(2 * s.k_floats()), b(a.size()), kb(ka.size());
  net.predict(d.vi.data(), d.ki.data(), 2, a.data(), ka.data());
  loaded->predict(d.vi.data(), d.ki.data(), 2, b.data(), kb.data());
  EXPECT_EQ(a, b);
  EXPECT_EQ(ka, kb);
  // issue 12, item 12: flipped bytes in the weights are refused at load, naming the file
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    const auto middle = static_cast<std::streamoff>(std::filesystem::file_size(path) / 2);
    f.seekg(middle);
    const char byte = static_cast<char>(f.get());
    f.seekp(middle);
    f.put(static_cast<char>(byte ^ 0x7f));
  }
  try {
    HybridPredictiveNetwork::load(path);
    ADD_FAILURE() << "a damaged weights file loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("do not match " + path + ".json"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".json");
  EXPECT_THROW(HybridPredictiveNetwork::load(path), std::exception);
}

namespace {

std::string temp_model_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("foresight_hpn_" + name + "_" + std::to_string(::getpid()) + ".pt"))
      .string();
}

}  // namespace

TEST(Hpn, DefaultOptionsAreResidualAndVehicleWeightedLegacyIsOriginal) {
  const HpnOptions d;
  EXPECT_EQ(d.vm_head, VmHead::kResidualVehicles);
  EXPECT_GT(d.vehicle_weight, 1.0);
  const HpnOptions old = HpnOptions::legacy();
  EXPECT_EQ(old.vm_head, VmHead::kSigmoid);
  EXPECT_EQ(old.vehicle_weight, 1.0);
  HybridPredictiveNetwork net(small_shape(1));
  EXPECT_EQ(net.options().vm_head, d.vm_head);
  EXPECT_EQ(net.options().vehicle_weight, d.vehicle_weight);
  for (double bad : {0.0, -1.0, std::nan(""), static_cast<double>(INFINITY)}) {
    EXPECT_THROW(HybridPredictiveNetwork(small_shape(1), 1e-3, 0, HpnOptions{bad, VmHead::kResidual}), std::invalid_argument) << bad;
  }
}

TEST(Hpn, UntrainedResidualHeadIsTheLastFrame) {
  // D starts at 0: every step of the chain reproduces the window's newest frame (persistence).
  const HpnShape s = small_shape(3);
  HybridPredictiveNetwork net(s, 1e-3, 11, HpnOptions{5.0, VmHead::kResidual, 0.0});  // no floor: every cell kept
  const Synthetic d = synthetic(s, 4, 12);
  const size_t ff = s.frame_floats();
  std::vector<float> vm(4 * ff), k(4 * s.k_floats());
  net.predict(d.vi.data(), d.ki.data(), 4, vm.data(), k.data());
  for (size_t b = 0; b < 4; ++b) {
    const float* last = d.vi.data() + (b * s.window + (s.window - 1)) * ff;
    for (size_t i = 0; i < ff; ++i) ASSERT_EQ(vm[b * ff + i], last[i]) << "sample " << b << " cell " << i;
  }
  const ChainResult r = net.predict_chain(d.vi.data(), d.ki.data(), 3);
  const float* last = d.vi.data() + (s.window - 1) * ff;
  for (int m = 0; m < 3; ++m) {
    for (size_t i = 0; i < ff; ++i) ASSERT_EQ(r.vm[static_cast<size_t>(m) * ff + i], last[i]);
  }
  // Residual on the vehicle layers only: those are the last frame, the road layer is a sigmoid.
  HybridPredictiveNetwork veh(s, 1e-3, 11, HpnOptions{5.0, VmHead::kResidualVehicles, 0.0});
  veh.predict(d.vi.data(), d.ki.data(), 4, vm.data(), k.data());
  const size_t per = ff / static_cast<size_t>(s.channels);
  for (size_t b = 0; b < 4; ++b) {
    const float* last_b = d.vi.data() + (b * s.window + (s.window - 1)) * ff;
    for (size_t i = 0; i < per; ++i) {
      ASSERT_GT(vm[b * ff + i], 0.f);
      ASSERT_LT(vm[b * ff + i], 1.f);
    }
    for (size_t i = per; i < ff; ++i) ASSERT_EQ(vm[b * ff + i], last_b[i]) << "sample " << b << " cell " << i;
  }
  EXPECT_STREQ(vm_head_name(VmHead::kResidualVehicles), "residual-vehicles");
  EXPECT_EQ(vm_head_from_name("residual"), VmHead::kResidual);
  EXPECT_THROW(vm_head_from_name("linear"), std::invalid_argument);
  // The original head (sigmoid of a random decoder) does not.
  HybridPredictiveNetwork old(s, 1e-3, 11, HpnOptions::legacy());
  old.predict(d.vi.data(), d.ki.data(), 4, vm.data(), k.data());
  EXPECT_NE(vm[0], d.vi[(s.window - 1) * ff]);
}

TEST(Hpn, ResidualHeadClampsToUnitRange) {
  const HpnShape s = small_shape(2);
  HybridPredictiveNetwork net(s, 1e-2, 13, HpnOptions{1.0, VmHead::kResidual});
  Synthetic d = synthetic(s, 8, 14);
  for (float& v : d.vo) v = v > 0 ? 1.f : 0.f;  // push the change towards the range's ends
  for (int i = 0; i < 30; ++i) net.train_step(d.batch(8));
  std::vector<float> vm(8 * s.frame_floats()), k(8 * s.k_floats());
  net.predict(d.vi.data(), d.ki.data(), 8, vm.data(), k.data());
  bool moved = false;
  for (size_t i = 0; i < vm.size(); ++i) {
    ASSERT_GE(vm[i], 0.f);
    ASSERT_LE(vm[i], 1.f);
  }
  const size_t ff = s.frame_floats();
  for (size_t i = 0; i < ff && !moved; ++i) moved = vm[i] != d.vi[(s.window - 1) * ff + i];
  EXPECT_TRUE(moved) << "training changed nothing";
}

TEST(Hpn, VehicleWeightedLossOnAHandComputedCase) {
  // Untrained residual HPN: the prediction is exactly the last frame, so the loss is known.
  HpnShape s = small_shape(2);  // 2 channels: road (0) and one vehicle layer (1), 16 x 30
  const size_t ff = s.frame_floats(), per = ff / 2;
  std::vector<float> vi(2 * ff, 0.f), ki(2 * s.k_floats(), 0.f), vo(ff, 0.f), ko(s.k_floats(), 0.f);
  // The older frame has a vehicle that neither the last frame nor the target has: not weighted.
  vi[per + 7] = 0.9f;
  // Last frame: a vehicle at cell 0 of layer 1; it moved to cell 1 in the target.
  vi[ff + per + 0] = 0.5f;
  vo[per + 1] = 0.75f;
  // The road layer changes at cell 2 (weight 1 whatever its value).
  vo[2] = 1.0f;
  // Layer 1, cell 3: a vehicle in both (error 0.25, weighted).
  vi[ff + per + 3] = 0.25f;
  vo[per + 3] = 0.5f;
  const double n = static_cast<double>(ff);
  const double w = 4.0;
  const double plain = (0.25 + 0.5625 + 1.0 + 0.0625) / n;
  const double weighted = (w * 0.25 + w * 0.5625 + 1.0 + w * 0.0625) / n;
  HpnBatch batch{1, vi.data(), ki.data(), vo.data(), ko.data()};
  HybridPredictiveNetwork net(s, 1e-3, 0, HpnOptions{w, VmHead::kResidual});
  const HpnLoss l = net.evaluate(batch);
  EXPECT_NEAR(l.vm, weighted, 1e-7);
  EXPECT_NEAR(l.vm_mse, plain, 1e-7);
  EXPECT_NEAR(l.total, l.vm + l.k, 1e-12);
  // Weight 1 is the plain MSE, and the loss train_step reports is the same as evaluate's.
  HybridPredictiveNetwork unweighted(s, 1e-3, 0, HpnOptions{1.0, VmHead::kResidual});
  const HpnLoss u = unweighted.evaluate(batch);
  EXPECT_NEAR(u.vm, plain, 1e-7);
  EXPECT_NEAR(u.vm_mse, plain, 1e-7);
  EXPECT_NEAR(net.train_step(batch).vm, weighted, 1e-7);
  // One channel (summed layers): no vehicle layer, nothing is weighted.
  s.channels = 1;
  std::vector<float> vi1(2 * s.frame_floats(), 0.f), vo1(s.frame_floats(), 0.f);
  vi1[s.frame_floats()] = 0.5f;
  HybridPredictiveNetwork one(s, 1e-3, 0, HpnOptions{w, VmHead::kResidual});
  const HpnLoss o = one.evaluate(HpnBatch{1, vi1.data(), ki.data(), vo1.data(), ko.data()});
  EXPECT_NEAR(o.vm, 0.25 / static_cast<double>(s.frame_floats()), 1e-7);
}

TEST(Hpn, OptionsRoundTripThroughSaveAndLoad) {
  const HpnShape s = small_shape(2);
  for (const HpnOptions& o : {HpnOptions{3.5, VmHead::kResidual, 0.2}, HpnOptions{1.0, VmHead::kSigmoid},
                              HpnOptions{20.0, VmHead::kResidualVehicles}}) {
    HybridPredictiveNetwork net(s, 1e-3, 21, o);
    const Synthetic d = synthetic(s, 2, 22);
    net.train_step(d.batch(2));
    const std::string path = temp_model_path("options");
    net.save(path);
    auto loaded = HybridPredictiveNetwork::load(path);
    EXPECT_EQ(loaded->options().vehicle_weight, o.vehicle_weight);
    EXPECT_EQ(loaded->options().vm_head, o.vm_head);
    EXPECT_EQ(loaded->options().vehicle_floor, o.vehicle_floor);
    std::vector<float> a(2 * s.frame_floats()), ka(2 * s.k_floats()), b(a.size()), kb(ka.size());
    net.predict(d.vi.data(), d.ki.data(), 2, a.data(), ka.data());
    loaded->predict(d.vi.data(), d.ki.data(), 2, b.data(), kb.data());
    EXPECT_EQ(a, b);
    EXPECT_EQ(ka, kb);
    std::filesystem::remove(path);
    std::filesystem::remove(path + ".json");
  }
}

TEST(Hpn, ModelFileWithoutOptionsLoadsAsTheOriginalHpn) {
  // A PATH.json as written before the options existed (version 1, shape only).
  const HpnShape s = small_shape(3);
  HybridPredictiveNetwork net(s, 1e-3, 31, HpnOptions::legacy());
  const Synthetic d = synthetic(s, 2, 32);
  net.train_step(d.batch(2));
  const std::string path = temp_model_path("v1");
  net.save(path);
  {
    std::ofstream json(path + ".json", std::ios::trunc);
    json << R"({"format": "foresight-hpn", "version": 1, "channels": 2, "height": 16, "width": 30, "k_rows": 3,)"
         << R"( "window": 3, "latent": 512})" << "\n";
  }
  auto loaded = HybridPredictiveNetwork::load(path);
  EXPECT_EQ(loaded->options().vm_head, VmHead::kSigmoid);
  EXPECT_EQ(loaded->options().vehicle_floor, 0.0);
  EXPECT_EQ(loaded->options().vehicle_weight, 1.0);
  EXPECT_EQ(loaded->shape().window, 3);
  std::vector<float> a(2 * s.frame_floats()), ka(2 * s.k_floats()), b(a.size()), kb(ka.size());
  net.predict(d.vi.data(), d.ki.data(), 2, a.data(), ka.data());
  loaded->predict(d.vi.data(), d.ki.data(), 2, b.data(), kb.data());
  EXPECT_EQ(a, b);
  EXPECT_EQ(ka, kb);
  // A bad option value in the file is an error naming the file.
  {
    std::ofstream json(path + ".json", std::ios::trunc);
    json << R"({"format": "foresight-hpn", "version": 2, "channels": 2, "height": 16, "width": 30, "k_rows": 3,)"
         << R"( "window": 3, "latent": 512, "vehicle_weight": -2, "vm_head": "sigmoid"})" << "\n";
  }
  EXPECT_THROW(HybridPredictiveNetwork::load(path), std::runtime_error);
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".json");
}

TEST(Hpn, VehicleFloorZeroesFaintVehicleCellsOutsideTraining) {
  // Untrained residual head: the prediction is the last frame, then cells of the vehicle layers
  // below the floor are 0; the road layer and cells at or above the floor are kept.
  const HpnShape s = small_shape(1);
  const size_t ff = s.frame_floats(), per = ff / 2;
  std::vector<float> vi(ff, 0.f), ki(s.k_floats(), 0.f), vo(ff, 0.f), ko(s.k_floats(), 0.f);
  vi[0] = 0.05f;        // road: kept
  vi[per + 0] = 0.05f;  // vehicle layer, below the floor: 0
  vi[per + 1] = 0.1f;   // at the floor: kept
  vi[per + 2] = 0.6f;   // a vehicle: kept
  HybridPredictiveNetwork net(s, 1e-3, 0, HpnOptions{1.0, VmHead::kResidual, 0.1});
  std::vector<float> vm(ff), k(s.k_floats());
  net.predict(vi.data(), ki.data(), 1, vm.data(), k.data());
  EXPECT_EQ(vm[0], 0.05f);
  EXPECT_EQ(vm[per + 0], 0.f);
  EXPECT_EQ(vm[per + 1], 0.1f);
  EXPECT_EQ(vm[per + 2], 0.6f);
  // evaluate() scores the floored prediction: the target is the input without the faint cell.
  vo = vi;
  vo[per + 0] = 0.f;
  EXPECT_EQ(net.evaluate(HpnBatch{1, vi.data(), ki.data(), vo.data(), ko.data()}).vm_mse, 0.0);
  // Training sees the unfloored output (error 0.05^2 on that cell).
  EXPECT_NEAR(net.train_step(HpnBatch{1, vi.data(), ki.data(), vo.data(), ko.data()}).vm_mse,
              0.0025 / static_cast<double>(ff), 1e-9);
  EXPECT_THROW(HybridPredictiveNetwork(s, 1e-3, 0, HpnOptions{1.0, VmHead::kResidual, 1.0}), std::invalid_argument);
  EXPECT_THROW(HybridPredictiveNetwork(s, 1e-3, 0, HpnOptions{1.0, VmHead::kResidual, -0.1}), std::invalid_argument);
}

TEST(Hpn, ModelFileOfTheFirstOptionsVersionLoads) {
  // Files written between the first options and the VM head enum hold "residual": true/false.
  const HpnShape s = small_shape(2);
  HybridPredictiveNetwork net(s, 1e-3, 41, HpnOptions{10.0, VmHead::kResidual, 0.0});
  const std::string path = temp_model_path("residual_bool");
  net.save(path);
  {
    std::ofstream json(path + ".json", std::ios::trunc);
    json << R"({"format": "foresight-hpn", "version": 2, "channels": 2, "height": 16, "width": 30, "k_rows": 3,)"
         << R"( "window": 2, "latent": 512, "maps": 32, "vehicle_weight": 10.0, "residual": true})" << "\n";
  }
  auto loaded = HybridPredictiveNetwork::load(path);
  EXPECT_EQ(loaded->options().vm_head, VmHead::kResidual);
  EXPECT_EQ(loaded->options().vehicle_weight, 10.0);
  EXPECT_EQ(loaded->options().vehicle_floor, 0.0);
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".json");
}
