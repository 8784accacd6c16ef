#include "foresight/learner/a2c_config.hpp"

#include "foresight/common/checksum.hpp"

namespace foresight::learner {

A2cConfig read_a2c_config(ConfigSection s) {
  A2cConfig c;
  c.n_steps = s.integer("n_steps", c.n_steps, 1, 1000);
  c.gamma = s.number("gamma", c.gamma, 0.0, 1.0);
  c.entropy_coef = s.number("entropy_coef", c.entropy_coef, 0.0, 100.0);
  c.value_coef = s.number("value_coef", c.value_coef, 0.0, 100.0);
  c.learning_rate = s.number("learning_rate", c.learning_rate, 1e-8, 1.0);
  c.adam_epsilon = s.number("adam_epsilon", c.adam_epsilon, 1e-12, 1.0);
  c.max_grad_norm = s.number("max_grad_norm", c.max_grad_norm, 0.0, 1e9);
  c.batch_size = s.integer("batch_size", c.batch_size, 1, 65536);
  c.max_policy_lag = s.integer("max_policy_lag", c.max_policy_lag, 0, 1000000);
  c.buffer_capacity = s.integer("buffer_capacity", c.buffer_capacity, 1, 10000000);
  c.keep_checkpoints = s.integer("keep_checkpoints", c.keep_checkpoints, 1, 1000000);
  s.finish();
  if (c.buffer_capacity < c.batch_size)
    s.fail("buffer_capacity", "must be at least batch_size (" + std::to_string(c.batch_size) +
                                "): an update takes batch_size samples at once");
  return c;
}

nlohmann::json to_json(const A2cConfig& c) {
  return nlohmann::json{{"n_steps", c.n_steps},
                        {"gamma", c.gamma},
                        {"entropy_coef", c.entropy_coef},
                        {"value_coef", c.value_coef},
                        {"learning_rate", c.learning_rate},
                        {"adam_epsilon", c.adam_epsilon},
                        {"max_grad_norm", c.max_grad_norm},
                        {"batch_size", c.batch_size},
                        {"max_policy_lag", c.max_policy_lag},
                        {"buffer_capacity", c.buffer_capacity},
                        {"keep_checkpoints", c.keep_checkpoints}};
}

uint64_t config_hash(const A2cConfig& c, const nets::NetworkShape& shape) {
  nlohmann::json j = to_json(c);
  j.erase("keep_checkpoints");
  j["shape"] = {shape.channels, shape.frames, shape.height, shape.width, shape.actions, nets::network_name(shape)};
  const std::string s = j.dump();  // keys sorted: a stable text
  return fnv1a64(s.data(), s.size());
}

}  // namespace foresight::learner
