# Module actors/simulation (layer 2; README.md): the traffic simulator. No DDS, no libtorch, no
# learning (DESIGN.md "Dependency rules").
add_library(foresight_sim
  src/lane.cpp
  src/road_network.cpp
  src/vehicle.cpp
  src/road.cpp
  src/scenario.cpp
  src/fixture.cpp
  src/rollout.cpp)
target_include_directories(foresight_sim PUBLIC include)
target_link_libraries(foresight_sim PUBLIC foresight_common)

add_library(foresight_render src/render.cpp)
target_include_directories(foresight_render PUBLIC include)
target_link_libraries(foresight_render PUBLIC foresight_sim PRIVATE ${OpenCV_LIBS})
target_include_directories(foresight_render SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
