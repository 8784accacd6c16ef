#include "foresight/fleet/contract_msg.hpp"

#include "foresight/common/printable.hpp"

#include <algorithm>
#include <ctime>

namespace foresight::fleet {

void write_contract(const FleetContract& k, msg::LearnerAnnouncement* m) {
  m->approach(k.approach);
  m->channels(static_cast<uint16_t>(k.network.channels));
  m->height(static_cast<uint16_t>(k.network.height));
  m->width(static_cast<uint16_t>(k.network.width));
  m->frames(static_cast<uint16_t>(k.network.frames));
  m->actions(static_cast<uint8_t>(k.network.actions));
  m->trunk(static_cast<uint8_t>(k.network.trunk));
  m->head(static_cast<uint8_t>(k.network.head));
  m->frame_value_max(static_cast<float>(k.frame_value_max));
  m->slots(static_cast<uint32_t>(k.slots));
  m->k_floats(static_cast<uint32_t>(k.k_floats));
  m->predicted_frames(static_cast<uint32_t>(k.predicted_frames));
  m->hpn_latent(static_cast<uint32_t>(k.hpn_latent));
  m->hpn_maps(static_cast<uint32_t>(k.hpn_maps));
  m->config_hash(k.config_hash);
  m->network_k_floats(static_cast<uint32_t>(k.network.k_floats));
}

FleetContract read_contract(const msg::LearnerAnnouncement& m) {
  FleetContract k;
  k.approach = m.approach();
  k.network = nets::NetworkShape{m.channels(), m.frames(), m.height(), m.width(), m.actions(),
                                 static_cast<nets::Trunk>(m.trunk()), static_cast<nets::Head>(m.head()),
                                 static_cast<int>(std::min<uint32_t>(m.network_k_floats(), 1u << 20))};
  k.frame_value_max = m.frame_value_max();
  k.slots = static_cast<int>(m.slots());
  k.k_floats = static_cast<int>(m.k_floats());
  k.predicted_frames = static_cast<int>(m.predicted_frames());
  k.hpn_latent = static_cast<int>(m.hpn_latent());
  k.hpn_maps = static_cast<int>(m.hpn_maps());
  k.config_hash = m.config_hash();
  return k;
}

std::string describe_learner(const msg::LearnerAnnouncement& m) {
  // a forged start time may be anything: only a plausible one (years 1970-2100) is converted
  // (a cast of 2.5e184 to time_t was undefined; found by tests/fuzz/fuzz_weights_inbox)
  char when[32] = "an unknown time";
  if (m.started() >= 0 && m.started() < 4102444800.0) {
    const std::time_t t = static_cast<std::time_t>(m.started());
    std::tm utc{};
    gmtime_r(&t, &utc);
    std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", &utc);
  }
  // host and directory come from the wire: escaped before they reach a log or a terminal
  return "the learner on host " + log::printable(m.host(), 64) + " pid " + std::to_string(m.pid()) + " (started " + when +
         ", checkpoints in " + log::printable(m.checkpoint_dir(), 200) + ")";
}

}  // namespace foresight::fleet
