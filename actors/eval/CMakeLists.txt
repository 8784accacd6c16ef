# Module actors/eval (layer 8, applications; README.md): foresight-eval, the evaluator, with the
# checkpoint pull over DDS (--from-fleet).
add_executable(foresight-eval src/eval.cpp src/checkpoint_pull.cpp)
target_link_libraries(foresight-eval PRIVATE foresight_decision foresight_fleet_config foresight_dds foresight_idl foresight_fleet_msg)
set_target_properties(foresight-eval PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/actors)
