# Module actors/tools (layer 8, applications; README.md): foresight-sim, foresight-curve and
# foresight-report.
add_executable(foresight-sim src/foresight_sim.cpp)
target_link_libraries(foresight-sim PRIVATE foresight_sim foresight_render foresight_env)

add_executable(foresight-curve src/curve.cpp)
target_link_libraries(foresight-curve PRIVATE foresight_common foresight_plot)

# The experiment's report (deploy/experiment.sh's cell records -> docs/results.md and its PNGs).
add_executable(foresight-report src/report.cpp src/report_verdicts.cpp)
target_link_libraries(foresight-report PRIVATE foresight_common foresight_plot)
target_compile_definitions(foresight-report PRIVATE
  FORESIGHT_PAPER_TABLE="${CMAKE_SOURCE_DIR}/deploy/config/experiment/paper-table3.json"
  FORESIGHT_RECORD_SCHEMA="${CMAKE_SOURCE_DIR}/deploy/config/experiment/record.schema.json")
set_target_properties(foresight-sim foresight-curve foresight-report PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/actors)
