# Module learner/nets (layer 5, decision; README.md): the networks that actors and the learner
# share (foresight::nets) — the VFN, QPolicy, the weight-blob format and the checkpoint reader. An
# actor links this and nothing of the learner's replay, optimizer or DDS code. libtorch is PRIVATE
# with SYSTEM includes; of the public headers only foresight/nets/vfn.hpp (the torch module, for the
# trainers) includes a torch header.
find_package(Torch REQUIRED)
add_library(foresight_nets
  src/network_shape.cpp
  src/weights.cpp
  src/vfn.cpp
  src/q_policy.cpp
  src/checkpoint.cpp
  src/hpn_weights.cpp)
target_include_directories(foresight_nets PUBLIC include)
target_include_directories(foresight_nets SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(foresight_nets PUBLIC foresight_common foresight_hpn PRIVATE ${TORCH_LIBRARIES})
