# Module learner/learning (layer 6, learning; README.md): replay, double DQN, the on-policy buffer
# and A2C, the semi-sequential schedule, the rate limiter; and the algorithms' own config sections.
# libtorch is PRIVATE with SYSTEM includes: no public header but foresight/nets/vfn.hpp (which only
# torch-side sources include) includes a torch header.
find_package(Torch REQUIRED)

# The learning algorithms' config sections (learner.dqn, learner.a2c: readers, defaults, ranges,
# hashes), torch-free: the fleet config composes them, the trainers read them.
add_library(foresight_learn_config src/dqn_config.cpp src/a2c_config.cpp src/algorithm_family.cpp)
target_include_directories(foresight_learn_config PUBLIC include)
target_link_libraries(foresight_learn_config PUBLIC foresight_nets foresight_common)

add_library(foresight_learn
  src/replay_buffer.cpp
  src/dqn_trainer.cpp
  src/trainer.cpp
  src/on_policy_buffer.cpp
  src/a2c_trainer.cpp
  src/schedule.cpp
  src/rate_limiter.cpp
)
target_include_directories(foresight_learn PUBLIC include PRIVATE src)
target_include_directories(foresight_learn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(foresight_learn PUBLIC foresight_nets foresight_learn_config foresight_common nlohmann_json::nlohmann_json
                                      PRIVATE ${TORCH_LIBRARIES})
