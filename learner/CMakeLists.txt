# Networks and learner core (libtorch): see learner/README.md.
#   foresight_nets  — what an actor links: the VFN, QPolicy, the weight blob format (no replay,
#                     no optimizer).
#   foresight_learn — replay, double DQN trainer, checkpoints, config readers.
# libtorch is a PRIVATE dependency of both: no public header includes a torch header, and its
# headers are SYSTEM includes (they do not build warning-free under our flags).
find_package(Torch REQUIRED)

add_library(foresight_nets
  src/network_shape.cpp
  src/weights.cpp
  src/vfn.cpp
  src/q_policy.cpp)
target_include_directories(foresight_nets PUBLIC include PRIVATE src)
target_include_directories(foresight_nets SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(foresight_nets PUBLIC foresight_common PRIVATE ${TORCH_LIBRARIES})

add_library(foresight_learn
  src/replay_buffer.cpp
  src/dqn_config.cpp
  src/dqn_trainer.cpp
)
target_include_directories(foresight_learn PUBLIC include PRIVATE src)
target_include_directories(foresight_learn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(foresight_learn PUBLIC foresight_nets foresight_common nlohmann_json::nlohmann_json
                                      PRIVATE ${TORCH_LIBRARIES})
