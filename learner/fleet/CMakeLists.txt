# Module learner/fleet (layer 7, configuration; README.md). foresight_fleet_config: the one reader
# of a fleet config file (it composes every module's section, its defaults and ranges), shared by
# the learner, the actor, the evaluator and `deploy/run-fleet.sh` (through
# `foresight-learner --check-config`). Torch-free and DDS-free.
add_library(foresight_fleet_config src/fleet_config.cpp src/approach.cpp src/decision_config.cpp src/seeds.cpp)
target_include_directories(foresight_fleet_config PUBLIC include)
target_link_libraries(foresight_fleet_config PUBLIC foresight_env foresight_nets foresight_safety foresight_decision foresight_env_chain
                                                    foresight_learn_config foresight_common)

# foresight_fleet_msg: the fleet contract on the wire (LearnerAnnouncement), for learner and actors.
add_library(foresight_fleet_msg src/contract_msg.cpp src/learner_choice.cpp)
target_link_libraries(foresight_fleet_msg PUBLIC foresight_fleet_config foresight_idl)
