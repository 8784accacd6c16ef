# foresight_decision (layer 5, decision; docs/architecture.md): the one decision policy of the
# actor and the evaluator (the chain, the Q-values, the exploration order, the prioritizer,
# the baselines). Torch stays in foresight_nets' sources; DDS-free.
add_library(foresight_decision src/policy.cpp)
target_include_directories(foresight_decision PUBLIC include)
target_link_libraries(foresight_decision PUBLIC foresight_env foresight_nets foresight_safety foresight_env_chain)
