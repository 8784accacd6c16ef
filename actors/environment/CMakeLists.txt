# Module actors/environment (layer 3; README.md): observations, rewards and the multi-agent
# environment (own rasteriser: no OpenCV here).
add_library(foresight_env src/observation.cpp src/reward.cpp src/env.cpp)
target_include_directories(foresight_env PUBLIC include)
target_link_libraries(foresight_env PUBLIC foresight_sim)
