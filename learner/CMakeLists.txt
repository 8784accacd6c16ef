# Networks and learner core (libtorch): see learner/README.md.
#   foresight_nets  — nets/: what actors and the learner share (foresight::nets): the VFN, QPolicy,
#                     the weight blob format, the checkpoint reader (no replay, no optimizer).
#   foresight_learn — replay, double DQN trainer, on-policy buffer and A2C trainer, checkpoints.
# libtorch is a PRIVATE dependency of both: no public header includes a torch header, and its
# headers are SYSTEM includes (they do not build warning-free under our flags).
find_package(Torch REQUIRED)

add_subdirectory(nets)
# The learning algorithms' own config sections (learner.dqn, learner.a2c: readers, defaults, ranges,
# hashes) as a library of their own, torch-free: the fleet config composes them, the trainers
# read them, and neither the replay nor DQN depends on the fleet config (the simulator) for it.
add_library(foresight_learn_config src/dqn_config.cpp src/a2c_config.cpp)
target_include_directories(foresight_learn_config PUBLIC include)
target_link_libraries(foresight_learn_config PUBLIC foresight_nets foresight_common)
add_subdirectory(fleet)

add_library(foresight_learn
  src/replay_buffer.cpp
  src/dqn_trainer.cpp
  src/trainer.cpp
  src/on_policy_buffer.cpp
  src/a2c_trainer.cpp
  src/schedule.cpp
  src/rate_limiter.cpp
)
target_include_directories(foresight_learn PUBLIC include PRIVATE src nets/src)
target_include_directories(foresight_learn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(foresight_learn PUBLIC foresight_nets foresight_learn_config foresight_common nlohmann_json::nlohmann_json
                                      PRIVATE ${TORCH_LIBRARIES})
