#include "foresight/learner/dqn_config.hpp"

#include "foresight/common/checksum.hpp"

namespace foresight::learner {

DqnConfig read_dqn_config(ConfigSection s) {
  DqnConfig c;
  c.learning_rate = s.number("learning_rate", c.learning_rate, 1e-8, 1.0);
  c.adam_epsilon = s.number("adam_epsilon", c.adam_epsilon, 1e-12, 1.0);
  c.batch_size = s.integer("batch_size", c.batch_size, 1, 65536);
  c.gamma = s.number("gamma", c.gamma, 0.0, 1.0);
  c.target_update = s.integer("target_update", c.target_update, 1, 1000000000);
  c.loss = s.choice("loss", "mse", {"mse", "huber"}) == "mse" ? DqnLoss::kMse : DqnLoss::kHuber;
  c.huber_delta = s.number("huber_delta", c.huber_delta, 1e-6, 1e6);
  c.grad_clip_norm = s.number("grad_clip_norm", c.grad_clip_norm, 0.0, 1e9);
  c.double_dqn = s.boolean("double_dqn", c.double_dqn);
  c.keep_checkpoints = s.integer("keep_checkpoints", c.keep_checkpoints, 1, 1000000);
  s.finish();
  return c;
}

nlohmann::json to_json(const DqnConfig& c) {
  return nlohmann::json{{"learning_rate", c.learning_rate},
                        {"adam_epsilon", c.adam_epsilon},
                        {"batch_size", c.batch_size},
                        {"gamma", c.gamma},
                        {"target_update", c.target_update},
                        {"loss", c.loss == DqnLoss::kMse ? "mse" : "huber"},
                        {"huber_delta", c.huber_delta},
                        {"grad_clip_norm", c.grad_clip_norm},
                        {"double_dqn", c.double_dqn},
                        {"keep_checkpoints", c.keep_checkpoints}};
}

uint64_t config_hash(const DqnConfig& c, const nets::NetworkShape& shape) {
  nlohmann::json j = to_json(c);
  j.erase("keep_checkpoints");
  j["shape"] = {shape.channels, shape.frames, shape.height, shape.width, shape.actions};
  const std::string s = j.dump();  // keys sorted: a stable text
  return fnv1a64(s.data(), s.size());
}

}  // namespace foresight::learner
