#include "policy_runner.hpp"

#include "foresight/common/log.hpp"

namespace foresight::actor {

PolicyRunner::PolicyRunner(const nets::NetworkShape& shape, const std::string& device, uint32_t actor_id)
    : decision::Policy(shape, device), actor_id_(actor_id) {}

void PolicyRunner::load_new_weights(WeightsInbox& inbox) {
  auto load = [&](int model) {
    const int64_t v = inbox.take_weights(model, &blob_);
    if (v < 0) return;
    try {
      if (model == 0) {
        const bool first = hpn_version() < 0;
        load_hpn_weights(blob_, v);
        log::info("actor ", actor_id_, ": HPN weights v", v, first ? " arrived: the chain predicts with them" : "");
      } else {
        load_weights(model == 2, blob_, v);
      }
      inbox.loaded(model, v, true);
    } catch (const std::exception& e) {
      log::warn("actor ", actor_id_, ": rejected ", model == 0 ? "HPN" : model == 1 ? "online" : "frozen", " weights v", v, ": ",
                e.what());
      inbox.loaded(model, v, false);
    }
  };
  load(1);
  load(2);
  if (has_hpn()) load(0);
}

}  // namespace foresight::actor
