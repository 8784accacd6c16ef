# Module actors/decision (layer 5, decision; README.md).
# The safety prioritizer (paper Algorithms 2 and 3): TTC, the ego rollout's checks, Q-order action
# selection. Torch-free and DDS-free; the look-ahead comes from predictor/ (foresight_predict_data).
add_library(foresight_safety src/ttc.cpp src/prioritizer.cpp)
target_include_directories(foresight_safety PUBLIC include)
target_link_libraries(foresight_safety PUBLIC foresight_env foresight_predict_data)

# foresight_decision: the one decision policy of the actor and the evaluator (the chain, the
# Q-values, the exploration order, the prioritizer, the baselines). Torch stays in foresight_nets'
# sources; DDS-free.
add_library(foresight_decision src/policy.cpp)
target_include_directories(foresight_decision PUBLIC include)
target_link_libraries(foresight_decision PUBLIC foresight_env foresight_nets foresight_safety foresight_env_chain)
