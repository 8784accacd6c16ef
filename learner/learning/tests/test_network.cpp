// The VFN's layer plan, the torch module built from it, the input permutation and the weight blob.
#include "foresight/nets/network_shape.hpp"
#include "foresight/nets/weights.hpp"
#include "learner_test_util.hpp"
#include "foresight/nets/vfn.hpp"

#include <gtest/gtest.h>

#include <cstring>

using namespace foresight;
using namespace foresight::learner;
using foresight::learner::testing::tiny_shape;

namespace {

std::array<int, 3> a3(int a, int b, int c) { return {a, b, c}; }

}  // namespace

TEST(VfnPlan, fastShapeKeepsNominalKernelsUntilTheyDoNotFit) {
  // Generate
  const nets::VfnPlan plan = nets::plan_vfn(nets::fast_network_shape());  // 4 x 3 frames x 32 x 128
  // Check: conv1 and conv2 as the authors'; conv3 has 1 frame and 2 rows left, so it clamps there.
  EXPECT_EQ(plan.conv[0].kernel, a3(1, 8, 8));
  EXPECT_EQ(plan.conv[0].stride, a3(1, 4, 4));
  EXPECT_EQ(plan.conv[0].out_size, a3(3, 7, 31));
  EXPECT_FALSE(plan.conv[0].clamped);
  EXPECT_EQ(plan.conv[1].kernel, a3(3, 4, 4));
  EXPECT_EQ(plan.conv[1].out_size, a3(1, 2, 14));
  EXPECT_FALSE(plan.conv[1].clamped);
  EXPECT_EQ(plan.conv[2].kernel, a3(1, 2, 3));
  EXPECT_EQ(plan.conv[2].stride, a3(1, 1, 1));
  EXPECT_EQ(plan.conv[2].out_size, a3(1, 1, 12));
  EXPECT_TRUE(plan.conv[2].clamped);
  EXPECT_EQ(plan.flat_features, 64 * 12);
  // 8,224 + 98,368 + 24,640 + 393,728 + 2,565
  EXPECT_EQ(plan.parameters, 527525);
  EXPECT_EQ(describe(plan),
            "conv1 4->32 k(1,8,8) s(1,4,4) out(3,7,31); conv2 32->64 k(3,4,4) s(1,2,2) out(1,2,14); "
            "conv3 64->64 k(1,2,3) s(1,1,1) out(1,1,12) clamped; fc 768->512; fc 512->5; 527525 parameters");
}

TEST(VfnPlan, paperShapeNeedsNoClamping) {
  const nets::VfnPlan plan = nets::plan_vfn(nets::paper_network_shape());  // 1 x 10 frames x 64 x 500
  for (const auto& c : plan.conv) EXPECT_FALSE(c.clamped);
  EXPECT_EQ(plan.conv[0].out_size, a3(10, 15, 124));
  EXPECT_EQ(plan.conv[1].out_size, a3(8, 6, 61));
  EXPECT_EQ(plan.conv[2].out_size, a3(6, 4, 59));
  EXPECT_EQ(plan.flat_features, 64 * 6 * 4 * 59);
  // 2,080 + 98,368 + 110,656 + 46,400,000 + 2,565: the FC layer is 99.5% of the network.
  EXPECT_EQ(plan.parameters, 46613669);
}

TEST(VfnPlan, tinyInputsClampEveryLayerToOneOutput) {
  const nets::VfnPlan plan = nets::plan_vfn(nets::NetworkShape{2, 1, 3, 5, 5});
  for (const auto& c : plan.conv) EXPECT_EQ(c.out_size, a3(1, 1, 1));
  EXPECT_EQ(plan.conv[0].kernel, a3(1, 3, 5));
  EXPECT_EQ(plan.flat_features, 64);
}

TEST(VfnPlan, rejectsNonPositiveSizes) {
  EXPECT_THROW(nets::plan_vfn(nets::NetworkShape{0, 3, 32, 128, 5}), std::invalid_argument);
  EXPECT_THROW(nets::plan_vfn(nets::NetworkShape{1, 3, 32, 128, 0}), std::invalid_argument);
  EXPECT_THROW(nets::plan_vfn(nets::NetworkShape{1, -1, 32, 128, 5}), std::invalid_argument);
}

TEST(Vfn, fastShapeOutputAndParameterCount) {
  // Generate
  const nets::NetworkShape shape = nets::fast_network_shape();
  int64_t count = 0;
  nets::Vfn net = nets::make_vfn(shape, &count);
  const torch::Tensor x = torch::rand({2, shape.channels, shape.frames, shape.height, shape.width});
  // Check
  const torch::Tensor q = net->forward(x);
  EXPECT_EQ(q.sizes().vec(), (std::vector<int64_t>{2, 5}));
  EXPECT_EQ(count, nets::plan_vfn(shape).parameters);
  EXPECT_EQ(count, 527525);
  EXPECT_TRUE(torch::isfinite(q).all().item<bool>());
}

TEST(Vfn, paperShapeBuildsAndRunsOneSample) {
  const nets::NetworkShape shape = nets::paper_network_shape();
  int64_t count = 0;
  nets::Vfn net = nets::make_vfn(shape, &count);
  EXPECT_EQ(count, 46613669);
  torch::NoGradGuard no_grad;
  const torch::Tensor q = net->forward(torch::rand({1, 1, 10, 64, 500}));
  EXPECT_EQ(q.sizes().vec(), (std::vector<int64_t>{1, 5}));
  EXPECT_TRUE(torch::isfinite(q).all().item<bool>());
}

TEST(Vfn, trainingPathForConv1MatchesTheDirectConvolution) {
  // While gradients are recorded conv1 runs space-to-depth; values and gradients must be those
  // of the direct convolution, also when rows/columns past the last window are cropped (35 x 130).
  for (const nets::NetworkShape& shape : {nets::fast_network_shape(), nets::NetworkShape{2, 2, 35, 130, 5}}) {
    torch::manual_seed(3);
    nets::Vfn net = nets::make_vfn(shape);
    ASSERT_TRUE(net->conv1_space_to_depth);
    const torch::Tensor x = torch::rand({3, shape.channels, shape.frames, shape.height, shape.width});
    const torch::Tensor q = net->forward(x);  // grad mode: space-to-depth
    q.sum().backward();
    const torch::Tensor grad = net->conv1->weight.grad().clone();
    net->zero_grad();
    torch::Tensor direct = net->fc2->forward(torch::relu(net->fc1->forward(
        torch::relu(net->conv3->forward(torch::relu(net->conv2->forward(torch::relu(net->conv1->forward(x))))))
            .flatten(1))));
    direct.sum().backward();
    EXPECT_LT((q - direct).abs().max().item<float>(), 1e-4f);
    EXPECT_LT((grad - net->conv1->weight.grad()).abs().max().item<float>(),
              1e-4f * std::max(1.0f, grad.abs().max().item<float>()));
    torch::NoGradGuard no_grad;
    EXPECT_LT((net->forward(x) - q).abs().max().item<float>(), 1e-4f);
  }
}

TEST(Vfn, inputIsPermutedFromFrameMajorToChannelMajor) {
  // Generate: value = 10000 b + 1000 f + 100 c + 10 h + w, in the environment's (B, F, C, H, W).
  const nets::NetworkShape shape{2, 3, 2, 4, 5};
  std::vector<float> stacks;
  for (int b = 0; b < 2; ++b)
    for (int f = 0; f < 3; ++f)
      for (int c = 0; c < 2; ++c)
        for (int h = 0; h < 2; ++h)
          for (int w = 0; w < 4; ++w) stacks.push_back(10000.0f * b + 1000.0f * f + 100.0f * c + 10.0f * h + w);
  // Check: the network sees (B, C, F, H, W).
  const torch::Tensor x = nets::stacks_to_input(stacks.data(), 2, shape, torch::kCPU);
  ASSERT_EQ(x.sizes().vec(), (std::vector<int64_t>{2, 2, 3, 2, 4}));
  EXPECT_TRUE(x.is_contiguous());
  for (int b = 0; b < 2; ++b)
    for (int c = 0; c < 2; ++c)
      for (int f = 0; f < 3; ++f)
        EXPECT_EQ(x.index({b, c, f, 1, 3}).item<float>(), 10000.0f * b + 1000.0f * f + 100.0f * c + 13.0f);
  EXPECT_EQ(stacks[0], 0.0f);  // the caller's buffer is not written
}

TEST(WeightsFormat, fnv1a64KnownVectors) {
  EXPECT_EQ(fnv1a64("", 0), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a", 1), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar", 6), 0x85944171f73967e8ULL);
  // Chunked hashing equals hashing the whole.
  EXPECT_EQ(fnv1a64("bar", 3, fnv1a64("foo", 3)), fnv1a64("foobar", 6));
  EXPECT_EQ(nets::hex64(0xaf63dc4c8601ec8cULL), "af63dc4c8601ec8c");
}

TEST(WeightsFormat, roundTripsNamesShapesAndValues) {
  // Generate
  nets::WeightsWriter w(42, 2);
  const float a[6] = {1, 2, 3, 4, 5, 6};
  const float b[1] = {-0.5f};
  w.add("conv1.weight", {2, 3}, a);
  w.add("fc.bias", {1}, b);
  const std::vector<uint8_t> blob = w.finish();
  // Check
  const nets::WeightsView v = nets::parse_weights(blob);
  EXPECT_EQ(v.version, 42);
  ASSERT_EQ(v.parameters.size(), 2u);
  EXPECT_EQ(v.parameters[0].name, "conv1.weight");
  EXPECT_EQ(v.parameters[0].shape, (std::vector<int64_t>{2, 3}));
  float back[6];
  std::memcpy(back, v.parameters[0].data, sizeof(back));
  EXPECT_EQ(back[5], 6.0f);
  EXPECT_EQ(v.parameters[1].numel, 1);
}

TEST(WeightsFormat, rejectsTruncatedCorruptedAndForeignBlobs) {
  nets::WeightsWriter w(1, 1);
  const float a[4] = {1, 2, 3, 4};
  w.add("p", {4}, a);
  const std::vector<uint8_t> blob = w.finish();
  // Truncated
  for (size_t n : {size_t{0}, size_t{10}, blob.size() - 1}) {
    std::vector<uint8_t> cut(blob.begin(), blob.begin() + static_cast<long>(n));
    EXPECT_THROW(nets::parse_weights(cut), std::runtime_error) << n;
  }
  // One flipped bit anywhere
  for (size_t i = 0; i < blob.size(); i += 7) {
    std::vector<uint8_t> bad = blob;
    bad[i] ^= 0x10;
    EXPECT_THROW(nets::parse_weights(bad), std::runtime_error) << i;
  }
  // A well-checksummed blob with trailing bytes or a wrong magic
  auto reseal = [](std::vector<uint8_t> body) {
    const uint64_t h = foresight::xxh3_64(body.data(), body.size());
    body.resize(body.size() + 8);
    std::memcpy(body.data() + body.size() - 8, &h, 8);
    return body;
  };
  std::vector<uint8_t> body(blob.begin(), blob.end() - 8);
  std::vector<uint8_t> longer = body;
  longer.push_back(0);
  EXPECT_THROW(nets::parse_weights(reseal(longer)), std::runtime_error);
  std::vector<uint8_t> magic = body;
  magic[0] = 'X';
  EXPECT_THROW(nets::parse_weights(reseal(magic)), std::runtime_error);
  EXPECT_NO_THROW(nets::parse_weights(reseal(body)));
  // Format 1 (written before XXH3, still inside older checkpoints): the same layout, FNV-1a 64
  std::vector<uint8_t> v1 = body;
  const uint32_t one = nets::kWeightsFormatFnv1a;
  std::memcpy(v1.data() + 4, &one, 4);
  const uint64_t h1 = fnv1a64(v1.data(), v1.size());
  v1.resize(v1.size() + 8);
  std::memcpy(v1.data() + v1.size() - 8, &h1, 8);
  EXPECT_NO_THROW(nets::parse_weights(v1));
  EXPECT_THROW(nets::parse_weights(reseal(v1)), std::runtime_error);  // format 1 with an XXH3 trailer
}

TEST(WeightsFormat, moduleBlobCarriesEveryParameterInOrder) {
  nets::Vfn net = nets::make_vfn(tiny_shape());
  const nets::WeightsView v = nets::parse_weights(nets::serialize_weights(net, 7));
  EXPECT_EQ(v.version, 7);
  std::vector<std::string> names;
  for (const auto& p : v.parameters) names.push_back(p.name);
  EXPECT_EQ(names, (std::vector<std::string>{"conv1.weight", "conv1.bias", "conv2.weight", "conv2.bias",
                                             "conv3.weight", "conv3.bias", "fc1.weight", "fc1.bias",
                                             "fc2.weight", "fc2.bias"}));
}
