// The handshake's wire form: a FleetContract in and out of a LearnerAnnouncement (idl/), shared by
// the learner (which announces) and the actors (which check that they fit).
#pragma once

#include "foresight/fleet/fleet_config.hpp"

#include "foresightPubSubTypes.h"

namespace foresight::fleet {

/// The contract fields of the announcement (identity, versions and sizes are the caller's).
void write_contract(const FleetContract& contract, foresight::msg::LearnerAnnouncement* out);
FleetContract read_contract(const foresight::msg::LearnerAnnouncement& announcement);
/// "host pid N, started at ISO time, checkpoints in DIR": who a learner is, for messages.
std::string describe_learner(const foresight::msg::LearnerAnnouncement& announcement);

}  // namespace foresight::fleet
