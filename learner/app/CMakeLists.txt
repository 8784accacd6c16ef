# The learner process (transport edge: DDS types and participants live here, not in the core).
# Its parts are a library so that unit tests and the DDS benchmark use the product's code.
add_library(foresight_learner_process ingest.cpp weight_broadcaster.cpp checkpointer.cpp checkpoint_server.cpp episode_log.cpp trainee.cpp algorithm.cpp hpn_trainee.cpp learner_presence.cpp
                                      on_policy_trainee.cpp
                                      learner_status.cpp training_loop.cpp)
target_include_directories(foresight_learner_process PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(foresight_learner_process PUBLIC foresight_learn foresight_fleet_config foresight_fleet_msg foresight_dds foresight_idl foresight_env_chain)

add_executable(foresight-learner learner_main.cpp learner_app.cpp)
target_link_libraries(foresight-learner PRIVATE foresight_learner_process)
set_target_properties(foresight-learner PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/learner)
