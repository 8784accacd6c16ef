# The learner process (transport edge: DDS types and participants live here, not in the core).
add_executable(foresight-learner learner_main.cpp)
target_link_libraries(foresight-learner PRIVATE foresight_learn foresight_env foresight_dds foresight_idl)
set_target_properties(foresight-learner PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/learner)
