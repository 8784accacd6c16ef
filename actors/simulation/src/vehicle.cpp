#include "foresight/sim/vehicle.hpp"

namespace foresight::sim {

const char* action_name(MetaAction a) {
  switch (a) {
    case MetaAction::kLaneLeft: return "LANE_LEFT";
    case MetaAction::kIdle: return "IDLE";
    case MetaAction::kLaneRight: return "LANE_RIGHT";
    case MetaAction::kFaster: return "FASTER";
    case MetaAction::kSlower: return "SLOWER";
  }
  return "?";
}

const char* behaviour_name(Behaviour b) {
  switch (b) {
    case Behaviour::kDefault: return "default";
    case Behaviour::kAggressive: return "aggressive";
    case Behaviour::kModerate: return "moderate";
    case Behaviour::kConservative: return "conservative";
  }
  return "?";
}

void behaviour_params(Behaviour b, IdmParams* idm, MobilParams* mobil) {
  *idm = IdmParams{};
  *mobil = MobilParams{};
  // Paper Table "Computed parameters": d0 is bumper to bumper, highway-env measures centre to
  // centre, so one vehicle length (5 m) is added. acc_des is the comfortable deceleration b.
  struct Preset { double p, a_th, b_safe, t0, d0, acc_max, acc_des; };
  Preset preset{};
  switch (b) {
    case Behaviour::kDefault: return;
    case Behaviour::kAggressive: preset = {0.0, 0.0, 12.0, 0.5, 1.0, 7.0, 12.0}; break;
    case Behaviour::kModerate: preset = {0.3, 0.1, 6.0, 1.0, 2.0, 3.0, 7.0}; break;
    case Behaviour::kConservative: preset = {1.0, 0.4, 2.0, 3.0, 6.0, 1.0, 2.0}; break;
  }
  mobil->politeness = preset.p;
  mobil->min_acc_gain = preset.a_th;
  mobil->max_braking_imposed = preset.b_safe;
  idm->time_wanted = preset.t0;
  idm->distance_wanted = preset.d0 + 5.0;
  idm->comfort_acc_max = preset.acc_max;
  idm->comfort_acc_min = -preset.acc_des;
}

}  // namespace foresight::sim
