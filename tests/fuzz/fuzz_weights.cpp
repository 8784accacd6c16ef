// Fuzz target: the weight-blob loaders (the weights topic's payload once assembled, a checkpoint's
// blocks): QPolicy::load_weights (the actors' and the evaluator's VFN / DQN, through
// parse_weights and the name / shape / finiteness checks) and load_hpn_weights (VFN+P's HPN).
// Input: byte 0 picks the network (bit 0: VFN, HPN), the base (bit 1: the rest of the input is the
// blob; or a valid blob of that network, patched by the rest as records {u32 offset, u8 n, n
// bytes}, n = 255 truncating at offset) and whether the trailing checksum is recomputed (bit 2),
// so that the fuzzer gets past it to the fields. After a load that succeeds, the network runs.
#include "fuzz_util.hpp"

#include "foresight/nets/vfn.hpp"

#include "foresight/common/checksum.hpp"
#include "foresight/nets/hpn_weights.hpp"
#include "foresight/nets/q_policy.hpp"
#include "foresight/nets/weights.hpp"

#include <cstring>
#include <memory>

namespace {
using namespace foresight;
const nets::NetworkShape kShape{1, 3, 8, 8, 5};
const predictor::HpnShape kHpnShape{1, 8, 8, 2, 1, 8, 2};
std::unique_ptr<nets::QPolicy> policy;
std::unique_ptr<predictor::HybridPredictiveNetwork> hpn;
std::vector<uint8_t> vfn_blob, hpn_blob;
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::quiet_log();
  nets::seed_initial_weights(1);
  policy = std::make_unique<nets::QPolicy>(kShape, "cpu");
  nets::Vfn net = nets::make_vfn(kShape);
  vfn_blob = nets::serialize_weights(net, 7);
  hpn = std::make_unique<predictor::HybridPredictiveNetwork>(kHpnShape);
  hpn_blob = nets::hpn_weights(*hpn, 3);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t mode = data[0];
  const bool use_hpn = mode & 1, raw = mode & 2, fix_checksum = mode & 4;
  fuzz::Bytes in(data + 1, size - 1);
  std::vector<uint8_t> blob;
  if (raw) {
    blob = in.rest();
    if (fix_checksum) {
      const uint64_t sum = xxh3_64(blob.data(), blob.size());
      const size_t at = blob.size();
      blob.resize(at + sizeof(sum));
      std::memcpy(blob.data() + at, &sum, sizeof(sum));
    }
  } else {
    blob = use_hpn ? hpn_blob : vfn_blob;
    while (!in.empty() && !blob.empty()) {
      const size_t offset = in.get<uint32_t>() % blob.size();
      const uint8_t n = in.get<uint8_t>();
      if (n == 255) {
        blob.resize(offset);
        continue;
      }
      const std::vector<uint8_t> patch = in.take(n);
      if (offset + patch.size() > blob.size()) blob.resize(offset + patch.size());
      if (!patch.empty()) std::memcpy(blob.data() + offset, patch.data(), patch.size());
    }
    if (fix_checksum && blob.size() >= sizeof(uint64_t)) {
      const size_t body = blob.size() - sizeof(uint64_t);
      const uint64_t sum = xxh3_64(blob.data(), body);
      std::memcpy(blob.data() + body, &sum, sizeof(sum));
    }
  }
  fuzz::expect_clean([&] {
    if (use_hpn) {
      (void)nets::load_hpn_weights(*hpn, blob);
      std::vector<float> vm(kHpnShape.frame_floats() * kHpnShape.window, 0.0f), k(kHpnShape.k_floats() * kHpnShape.window, 0.0f);
      std::vector<float> vm_next(kHpnShape.frame_floats()), k_next(kHpnShape.k_floats());
      hpn->predict(vm.data(), k.data(), 1, vm_next.data(), k_next.data());
    } else {
      policy->load_weights(blob);
      std::vector<float> stack(static_cast<size_t>(kShape.stack_floats()), 0.5f);
      const int a = policy->greedy(stack.data());
      if (a < 0 || a >= kShape.actions) std::abort();
    }
  });
  return 0;
}
