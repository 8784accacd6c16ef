#include "foresight/predictor/prediction_config.hpp"

namespace foresight::predictor {

PredictionConfig read_prediction_config(ConfigSection s) {
  PredictionConfig c;
  c.enabled = s.boolean("enabled", c.enabled);
  c.horizon_steps = s.integer("horizon_steps", c.horizon_steps, 1, 20);
  c.latent = s.integer("latent", c.latent, 8, 8192);
  c.maps = s.integer("maps", c.maps, 1, 256);
  c.learning_rate = s.number("learning_rate", c.learning_rate, 1e-7, 1);
  c.batch_size = s.integer("batch_size", c.batch_size, 1, 4096);
  c.updates_per_vfn_update = s.number("updates_per_vfn_update", c.updates_per_vfn_update, 0, 100);
  c.publish_every = s.integer("publish_every", c.publish_every, 1, 1000000);
  c.validation_share = s.number("validation_share", c.validation_share, 0, 0.5);
  c.validation_every = s.integer("validation_every", c.validation_every, 1, 1000000);
  c.validation_batches = s.integer("validation_batches", c.validation_batches, 1, 1000);
  c.init_model = s.text("init_model", c.init_model);
  c.warmup_updates = s.integer("warmup_updates", c.warmup_updates, 0, 100000000);
  s.finish();
  return c;
}

}  // namespace foresight::predictor
