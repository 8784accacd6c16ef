# The traffic simulator: no DDS, no libtorch, no learning (see DESIGN.md "Dependency rules").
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

add_executable(foresight-sim tools/foresight_sim.cpp)
target_link_libraries(foresight-sim PRIVATE foresight_sim foresight_render)

# Observations, rewards and the multi-agent environment (own rasteriser: no OpenCV in actors).
add_library(foresight_env src/env/observation.cpp src/env/reward.cpp src/env/env.cpp)
target_include_directories(foresight_env PUBLIC include)
target_link_libraries(foresight_env PUBLIC foresight_sim)
target_link_libraries(foresight-sim PRIVATE foresight_env)

# The safety prioritizer (paper Algorithms 2 and 3): TTC, the ego rollout's checks, Q-order action
# selection. Torch-free and DDS-free; the look-ahead comes from predictor/ (foresight_predict_data).
add_library(foresight_safety src/safety/ttc.cpp src/safety/prioritizer.cpp)
target_include_directories(foresight_safety PUBLIC include)
target_link_libraries(foresight_safety PUBLIC foresight_env foresight_predict_data)

# The fleet as Prometheus metrics (the text exposition, testable without HTTP); the monitor serves
# it with cpp-httplib (Debian libcpp-httplib-dev), which only monitor.cpp includes.
add_library(foresight_prometheus src/monitor/prometheus.cpp)
target_include_directories(foresight_prometheus PUBLIC src/monitor)
target_link_libraries(foresight_prometheus PUBLIC foresight_idl)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)
# the page (issue 26): page.html embedded in the binary, so that the monitor serves it from anywhere
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/src/monitor/page.html FORESIGHT_MONITOR_PAGE)
configure_file(src/monitor/page_html.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/page_html.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/monitor/page.html)
add_library(foresight_monitor_web src/monitor/web.cpp ${CMAKE_CURRENT_BINARY_DIR}/page_html.cpp)
target_include_directories(foresight_monitor_web PUBLIC src/monitor)
target_link_libraries(foresight_monitor_web PUBLIC foresight_prometheus foresight_idl foresight_common)
add_executable(foresight-monitor tools/monitor.cpp)
target_link_libraries(foresight-monitor PRIVATE foresight_monitor_web foresight_dds foresight_idl PkgConfig::HTTPLIB Threads::Threads)

add_executable(foresight-curve tools/curve.cpp)
target_link_libraries(foresight-curve PRIVATE foresight_common foresight_plot)

# The experiment's report (deploy/experiment.sh's cell records -> docs/results.md and its PNGs).
add_executable(foresight-report tools/report.cpp tools/report_verdicts.cpp)
target_link_libraries(foresight-report PRIVATE foresight_common foresight_plot)
target_compile_definitions(foresight-report PRIVATE
  FORESIGHT_PAPER_TABLE="${CMAKE_SOURCE_DIR}/deploy/config/experiment/paper-table3.json"
  FORESIGHT_RECORD_SCHEMA="${CMAKE_SOURCE_DIR}/deploy/config/experiment/record.schema.json")

# The actor process and the evaluator (transport edge: DDS; the actor links only the networks).
# Its parts are a library so that unit tests use the product's code.
add_library(foresight_actor_process src/actor/transition_publisher.cpp src/actor/weights_inbox.cpp
                                    src/actor/policy_runner.cpp src/actor/step_recorder.cpp src/actor/actor_reporter.cpp
                                    src/actor/credit_gate.cpp src/actor/av_watch.cpp)
target_include_directories(foresight_actor_process PUBLIC src/actor)
target_link_libraries(foresight_actor_process PUBLIC foresight_decision foresight_dds foresight_idl foresight_fleet_msg)
add_executable(foresight-actor src/actor/actor_main.cpp src/actor/actor_app.cpp)
target_link_libraries(foresight-actor PRIVATE foresight_actor_process foresight_fleet_config)
add_executable(foresight-eval tools/eval.cpp tools/checkpoint_pull.cpp)
target_link_libraries(foresight-eval PRIVATE foresight_decision foresight_fleet_config foresight_dds foresight_idl foresight_fleet_msg)
