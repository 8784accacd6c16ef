# Module actors/actor (layer 8, applications; README.md): the actor process. Its parts are a
# library so that unit tests use the product's code; transport edge (DDS), the networks only.
add_library(foresight_actor_process src/transition_publisher.cpp src/weights_inbox.cpp
                                    src/policy_runner.cpp src/step_recorder.cpp src/actor_reporter.cpp
                                    src/credit_gate.cpp src/av_watch.cpp)
target_include_directories(foresight_actor_process PUBLIC include)
target_link_libraries(foresight_actor_process PUBLIC foresight_decision foresight_dds foresight_idl foresight_fleet_msg)
add_executable(foresight-actor src/actor_main.cpp src/actor_app.cpp)
target_link_libraries(foresight-actor PRIVATE foresight_actor_process foresight_fleet_config)
set_target_properties(foresight-actor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/actors)
