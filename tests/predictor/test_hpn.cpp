// HPN and prediction chain: shapes, overfitting a tiny synthetic batch, chain = repeated HPN calls.
#include "foresight/predictor/hpn.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include <unistd.h>

using namespace foresight::predictor;

namespace {

HpnShape small_shape(int window) {
  HpnShape s;
  s.channels = 2;
  s.height = 16;
  s.width = 30;  // not a power of two: the decoder must restore the exact size
  s.k_rows = 3;
  s.window = window;
  return s;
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
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".json");
  EXPECT_THROW(HybridPredictiveNetwork::load(path), std::exception);
}
