# Module learner/app (layer 8, applications; README.md): the learner process (transport edge: DDS
# types and participants live here, not in the core). Its parts are a library so that unit tests
# and the DDS benchmark use the product's code.
add_library(foresight_learner_process src/ingest.cpp src/weight_broadcaster.cpp src/checkpointer.cpp src/checkpoint_server.cpp
                                      src/episode_log.cpp src/trainee.cpp src/algorithm.cpp src/hpn_trainee.cpp
                                      src/learner_presence.cpp src/on_policy_trainee.cpp src/learner_status.cpp
                                      src/training_loop.cpp)
target_include_directories(foresight_learner_process PUBLIC include)
target_link_libraries(foresight_learner_process PUBLIC foresight_learn foresight_fleet_config foresight_fleet_msg foresight_dds foresight_idl foresight_env_chain)

add_executable(foresight-learner src/learner_main.cpp src/learner_app.cpp)
target_link_libraries(foresight-learner PRIVATE foresight_learner_process)
set_target_properties(foresight-learner PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/learner)
