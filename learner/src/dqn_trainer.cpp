#include "foresight/learner/dqn_trainer.hpp"

#include "foresight/common/log.hpp"
#include "foresight/common/atomic_file.hpp"
#include "foresight/learner/weights.hpp"
#include "vfn.hpp"

#include <torch/nn/functional/loss.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>
#include <torch/utils.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <mutex>
#include <sstream>

namespace foresight::learner {
namespace {

namespace fs = std::filesystem;

constexpr char kCheckpointMagic[8] = {'F', 'S', 'C', 'K', 'P', 'T', '0', '1'};
constexpr int kCheckpointFormat = 1;

/// A checkpoint made for another network: not corruption, a configuration error.
class ShapeMismatch : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An update allocates and frees tens of MB of activations and gradients. glibc returns such
/// blocks to the OS on free (mmap threshold, heap trimming), so every update page-faults them
/// back in; on the VMs we run on that was 85% of a fast-shape update (trainer update 245 ms
/// against 27 ms for the same arithmetic, docs/learner.md). Keep freed memory in the heap
/// instead: the learner process then stays at its peak footprint, which it needs anyway.
void keep_freed_memory_in_heap() {
#if defined(__GLIBC__)
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the largest glibc accepts; larger blocks stay mmapped
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
  });
#endif
}

std::string checkpoint_stem(int64_t updates) {
  char name[40];
  std::snprintf(name, sizeof(name), "vfn-%012lld", static_cast<long long>(updates));
  return name;
}

/// Checkpoint metadata files in `dir`, newest (most updates) first.
std::vector<std::pair<int64_t, fs::path>> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<int64_t, fs::path>> found;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return found;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string name = entry.path().filename().string();
    long long updates = -1;
    char tail[8] = {0};
    // vfn-<digits>.json exactly (temporary files have a .tmp.* suffix and do not match).
    if (name.size() == 21 && std::sscanf(name.c_str(), "vfn-%12lld.%5s", &updates, tail) == 2 &&
        std::strcmp(tail, "json") == 0 && updates >= 0)
      found.emplace_back(updates, entry.path());
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  return found;
}

void put_block(std::vector<uint8_t>& out, const void* data, uint64_t size) {
  uint8_t length[sizeof(uint64_t)];
  std::memcpy(length, &size, sizeof(uint64_t));
  out.insert(out.end(), length, length + sizeof(uint64_t));
  const auto* p = static_cast<const uint8_t*>(data);
  out.insert(out.end(), p, p + size);
}

struct Container {
  std::vector<uint8_t> online, target;
  std::string optimizer;
};

Container parse_container(const std::vector<uint8_t>& bytes) {
  if (bytes.size() < sizeof(kCheckpointMagic) || std::memcmp(bytes.data(), kCheckpointMagic, 8) != 0)
    throw std::runtime_error("not a checkpoint file (bad magic)");
  size_t at = sizeof(kCheckpointMagic);
  auto block = [&](const char* what) {
    uint64_t n;
    if (bytes.size() - at < sizeof(uint64_t)) throw std::runtime_error(std::string("checkpoint truncated at ") + what);
    std::memcpy(&n, bytes.data() + at, sizeof(uint64_t));
    at += sizeof(uint64_t);
    if (n > bytes.size() - at) throw std::runtime_error(std::string("checkpoint truncated in ") + what);
    const uint8_t* p = bytes.data() + at;
    at += n;
    return std::make_pair(p, static_cast<size_t>(n));
  };
  Container c;
  auto [po, no] = block("online weights");
  c.online.assign(po, po + no);
  auto [pt, nt] = block("target weights");
  c.target.assign(pt, pt + nt);
  auto [pa, na] = block("optimizer state");
  c.optimizer.assign(reinterpret_cast<const char*>(pa), na);
  if (at != bytes.size()) throw std::runtime_error("checkpoint has trailing bytes");
  return c;
}

nlohmann::json shape_json(const NetworkShape& s) {
  return {{"channels", s.channels}, {"frames", s.frames}, {"height", s.height}, {"width", s.width},
          {"actions", s.actions}};
}

}  // namespace

struct DqnTrainer::Impl {
  Impl(const NetworkShape& s, const DqnConfig& c, const std::string& dev, uint64_t seed)
      : shape(s), config(c), device(parse_device(dev)) {
    if (c.target_update < 1 || c.batch_size < 1 || !(c.learning_rate > 0.0) || c.gamma < 0.0 || c.gamma > 1.0)
      throw std::invalid_argument("DqnTrainer: invalid config");
    keep_freed_memory_in_heap();
    torch::manual_seed(seed);
    online = make_vfn(shape, &parameters);
    target = make_vfn(shape);
    online->to(device);
    target->to(device);
    copy_weights(online, target);
    target->eval();
    for (auto& p : target->parameters()) p.set_requires_grad(false);
    adam = make_optimizer();
  }

  std::unique_ptr<torch::optim::Adam> make_optimizer() {
    return std::make_unique<torch::optim::Adam>(
        online->parameters(), torch::optim::AdamOptions(config.learning_rate).eps(config.adam_epsilon));
  }

  void check_batch(const Batch& b) const {
    if (b.shape != shape) throw std::invalid_argument("DqnTrainer::update: batch shape differs from the network's");
    const size_t n = static_cast<size_t>(b.size);
    const size_t stack = static_cast<size_t>(shape.stack_floats());
    if (b.size < 1 || b.states.size() != n * stack || b.next_states.size() != n * stack || b.actions.size() != n ||
        b.rewards.size() != n || b.dones.size() != n)
      throw std::invalid_argument("DqnTrainer::update: batch vectors do not match its size");
    for (int64_t a : b.actions)
      if (a < 0 || a >= shape.actions) throw std::invalid_argument("DqnTrainer::update: action out of range");
  }

  torch::Tensor vector_to_device(const void* data, int64_t n, torch::Dtype type) const {
    return torch::from_blob(const_cast<void*>(data), {n}, torch::TensorOptions().dtype(type)).to(device).clone();
  }

  NetworkShape shape;
  DqnConfig config;
  torch::Device device;
  int64_t parameters = 0;
  Vfn online{nullptr};
  Vfn target{nullptr};
  std::unique_ptr<torch::optim::Adam> adam;
  int64_t updates = 0;
  int64_t skipped = 0;
  int64_t target_version = 0;
  UpdateStats last;
};

DqnTrainer::DqnTrainer(const NetworkShape& shape, const DqnConfig& config, const std::string& device, uint64_t seed)
    : impl_(std::make_unique<Impl>(shape, config, device, seed)) {}
DqnTrainer::~DqnTrainer() = default;
DqnTrainer::DqnTrainer(DqnTrainer&&) noexcept = default;
DqnTrainer& DqnTrainer::operator=(DqnTrainer&&) noexcept = default;

double DqnTrainer::update(const Batch& batch) {
  Impl& m = *impl_;
  m.check_batch(batch);
  const int64_t n = batch.size;
  const torch::Tensor s = stacks_to_input(batch.states.data(), batch.size, m.shape, m.device);
  const torch::Tensor s_next = stacks_to_input(batch.next_states.data(), batch.size, m.shape, m.device);
  const torch::Tensor a = m.vector_to_device(batch.actions.data(), n, torch::kInt64).unsqueeze(1);
  const torch::Tensor r = m.vector_to_device(batch.rewards.data(), n, torch::kFloat32);
  const torch::Tensor done = m.vector_to_device(batch.dones.data(), n, torch::kFloat32);

  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor q_target_next = m.target->forward(s_next);
    torch::Tensor next_value;
    if (m.config.double_dqn) {
      // Double DQN: the online network picks a*, the target network evaluates it.
      const torch::Tensor a_star = m.online->forward(s_next).argmax(1, /*keepdim=*/true);
      next_value = q_target_next.gather(1, a_star).squeeze(1);
    } else {
      next_value = std::get<0>(q_target_next.max(1));
    }
    y = r + m.config.gamma * (1.0 - done) * next_value;
  }
  const torch::Tensor q = m.online->forward(s).gather(1, a).squeeze(1);
  const torch::Tensor loss = m.config.loss == DqnLoss::kHuber
                                 ? torch::huber_loss(q, y, at::Reduction::Mean, m.config.huber_delta)
                                 : torch::mse_loss(q, y);
  const double loss_value = loss.item<double>();
  if (!std::isfinite(loss_value)) {
    ++m.skipped;
    throw NonFiniteLossError("DqnTrainer::update: non-finite loss " + std::to_string(loss_value) +
                             " (update " + std::to_string(m.updates) + " not applied)");
  }
  m.adam->zero_grad();
  loss.backward();
  const double max_norm = m.config.grad_clip_norm > 0.0 ? m.config.grad_clip_norm
                                                         : std::numeric_limits<double>::infinity();
  const double grad_norm = torch::nn::utils::clip_grad_norm_(m.online->parameters(), max_norm);
  if (!std::isfinite(grad_norm)) {
    m.adam->zero_grad();
    ++m.skipped;
    throw NonFiniteLossError("DqnTrainer::update: non-finite gradient norm (update " + std::to_string(m.updates) +
                             " not applied)");
  }
  m.adam->step();
  ++m.updates;
  if (m.updates % m.config.target_update == 0) {
    copy_weights(m.online, m.target);  // hard copy w- = w+
    m.target_version = m.updates;
  }
  m.last.loss = loss_value;
  m.last.grad_norm = grad_norm;
  m.last.mean_q = q.detach().mean().item<double>();
  return loss_value;
}

const UpdateStats& DqnTrainer::last_update() const { return impl_->last; }

void DqnTrainer::q_values(const float* stacks, int batch, float* out) {
  if (batch < 1 || stacks == nullptr || out == nullptr) throw std::invalid_argument("DqnTrainer::q_values: empty batch");
  torch::NoGradGuard no_grad;
  torch::Tensor q = impl_->online->forward(stacks_to_input(stacks, batch, impl_->shape, impl_->device));
  q = q.to(torch::kCPU).contiguous();
  std::memcpy(out, q.data_ptr<float>(), sizeof(float) * static_cast<size_t>(batch) * impl_->shape.actions);
}

std::vector<uint8_t> DqnTrainer::online_weights() const { return serialize_weights(impl_->online, impl_->updates); }
std::vector<uint8_t> DqnTrainer::target_weights() const {
  return serialize_weights(impl_->target, impl_->target_version);
}

void DqnTrainer::set_weights(const std::vector<uint8_t>& online, const std::vector<uint8_t>& target) {
  const StagedWeights so = stage_weights(impl_->online, online);
  const StagedWeights st = stage_weights(impl_->target, target);
  apply_weights(impl_->online, so);
  apply_weights(impl_->target, st);
  impl_->target_version = st.version;
}

int64_t DqnTrainer::updates() const { return impl_->updates; }
int64_t DqnTrainer::skipped_updates() const { return impl_->skipped; }
int64_t DqnTrainer::parameter_count() const { return impl_->parameters; }
const NetworkShape& DqnTrainer::shape() const { return impl_->shape; }
const DqnConfig& DqnTrainer::config() const { return impl_->config; }
std::string DqnTrainer::device() const { return impl_->device.str(); }

std::string DqnTrainer::save_checkpoint(const std::string& dir, const nlohmann::json& metadata) {
  Impl& m = *impl_;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create checkpoint directory " + dir + ": " + ec.message());

  std::vector<uint8_t> bytes(kCheckpointMagic, kCheckpointMagic + sizeof(kCheckpointMagic));
  {
    const std::vector<uint8_t> online = online_weights();
    put_block(bytes, online.data(), online.size());
  }
  {
    const std::vector<uint8_t> target = target_weights();
    put_block(bytes, target.data(), target.size());
  }
  {
    torch::serialize::OutputArchive archive;
    m.adam->save(archive);
    std::ostringstream os;
    archive.save_to(os);
    const std::string optimizer = os.str();
    put_block(bytes, optimizer.data(), optimizer.size());
  }

  const std::string stem = checkpoint_stem(m.updates);
  const fs::path ckpt = fs::path(dir) / (stem + ".ckpt");
  const fs::path meta_path = fs::path(dir) / (stem + ".json");
  nlohmann::json meta = {
      {"format", kCheckpointFormat},
      {"model", "vfn"},
      {"version", m.updates},
      {"updates", m.updates},
      {"target_version", m.target_version},
      {"skipped_updates", m.skipped},
      {"shape", shape_json(m.shape)},
      {"config", to_json(m.config)},
      {"config_hash", hex64(config_hash(m.config, m.shape))},
      {"checkpoint_file", ckpt.filename().string()},
      {"checkpoint_bytes", bytes.size()},
      {"checkpoint_checksum", hex64(fnv1a64(bytes.data(), bytes.size()))},
      {"checksum_algorithm", "fnv1a64"},
      {"created_unix", static_cast<int64_t>(std::time(nullptr))},
      {"metrics", metadata},
  };
  // The data file first, then the metadata that names it: the .json is the commit record.
  write_file_atomic(ckpt.string(), bytes.data(), bytes.size());
  try {
    const std::string text = meta.dump(2) + "\n";
    write_file_atomic(meta_path.string(), text.data(), text.size());
  } catch (...) {
    fs::remove(ckpt, ec);
    throw;
  }

  // Retention: drop the oldest beyond keep_checkpoints (metadata first, so a half-deleted one is
  // simply invisible).
  const auto all = list_checkpoints(dir);
  for (size_t i = static_cast<size_t>(m.config.keep_checkpoints); i < all.size(); ++i) {
    fs::remove(all[i].second, ec);
    fs::path data = all[i].second;
    data.replace_extension(".ckpt");
    fs::remove(data, ec);
  }
  return meta_path.string();
}

bool DqnTrainer::load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata) {
  Impl& m = *impl_;
  for (const auto& [updates, meta_path] : list_checkpoints(dir)) {
    try {
      const std::vector<uint8_t> meta_bytes = read_file(meta_path.string());
      const nlohmann::json meta = nlohmann::json::parse(meta_bytes.begin(), meta_bytes.end());
      if (meta.at("format").get<int>() != kCheckpointFormat)
        throw std::runtime_error("unsupported checkpoint format " + meta.at("format").dump());
      if (meta.at("shape") != shape_json(m.shape))
        throw ShapeMismatch("checkpoint " + meta_path.string() + " is for network shape " + meta.at("shape").dump() +
                            ", this trainer has " + shape_json(m.shape).dump());
      const fs::path data_path = meta_path.parent_path() / meta.at("checkpoint_file").get<std::string>();
      const std::vector<uint8_t> bytes = read_file(data_path.string());
      if (bytes.size() != meta.at("checkpoint_bytes").get<uint64_t>() ||
          hex64(fnv1a64(bytes.data(), bytes.size())) != meta.at("checkpoint_checksum").get<std::string>())
        throw std::runtime_error("checksum mismatch in " + data_path.string());
      const Container c = parse_container(bytes);
      const StagedWeights online = stage_weights(m.online, c.online);
      const StagedWeights target = stage_weights(m.target, c.target);
      // A fresh optimizer over the same parameter tensors takes the saved moments; it replaces
      // the current one only once the whole checkpoint has loaded.
      std::unique_ptr<torch::optim::Adam> adam = m.make_optimizer();
      {
        torch::serialize::InputArchive archive;
        std::istringstream is(c.optimizer);
        archive.load_from(is, m.device);
        adam->load(archive);
      }
      apply_weights(m.online, online);
      apply_weights(m.target, target);
      m.adam = std::move(adam);
      m.updates = meta.at("updates").get<int64_t>();
      m.target_version = meta.at("target_version").get<int64_t>();
      m.skipped = meta.value("skipped_updates", int64_t{0});
      const std::string hash = hex64(config_hash(m.config, m.shape));
      if (meta.value("config_hash", std::string()) != hash)
        log::warn("checkpoint ", meta_path.string(), " was written with another DQN config (hash ",
                  meta.value("config_hash", std::string("?")), ", now ", hash, "); resuming with the current one");
      if (metadata != nullptr) *metadata = meta;
      log::info("resumed VFN trainer from ", meta_path.string(), " at update ", m.updates);
      return true;
    } catch (const ShapeMismatch&) {
      throw;
    } catch (const std::exception& e) {
      log::error("checkpoint ", meta_path.string(), " (update ", updates, ") is unusable: ", e.what(),
                 "; trying the previous one");
    }
  }
  return false;
}

}  // namespace foresight::learner
