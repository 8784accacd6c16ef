find_package(GTest REQUIRED)
set(FORESIGHT_REFERENCE_DIR "${CMAKE_SOURCE_DIR}/../shared/reference/highway_env" CACHE PATH
    "highway-env reference scenes (shared/reference/highway_env)")
set(FORESIGHT_TEST_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

# Each library module's unit tests are in its own tests/ folder, added here (after the variables
# above) and built under build/tests/<name>: common/base, common/transport, actors/simulation,
# actors/environment, actors/decision, actors/monitor, predictor, learner/learning (with
# learner/nets). What stays in tests/: the applications' parts (unit/), the CLI, integration, fuzz
# and benchmark tests, which span modules.
include(GoogleTest)
foreach(m common/base:common common/transport:transport actors/simulation:simulation
          actors/environment:environment actors/decision:decision actors/monitor:monitor)
  string(REPLACE ":" ";" m "${m}")
  list(GET m 0 folder)
  list(GET m 1 name)
  add_subdirectory(${CMAKE_SOURCE_DIR}/${folder}/tests ${CMAKE_BINARY_DIR}/tests/${name})
endforeach()

if(FORESIGHT_BUILD_TESTS)
  # The applications' parts: the actor's and the learner's pieces, the fleet config, the
  # checkpoint server, the HPN trainee (VFN+P: its weights, checkpoint, the replay's K and
  # predicted frames, the batched chain and its look-ahead).
  add_executable(foresight_process_tests unit/test_process_parts.cpp unit/test_checkpoint_server.cpp)
  target_link_libraries(foresight_process_tests PRIVATE foresight_actor_process foresight_learner_process foresight_fleet_config
                                                      foresight_monitor_web GTest::gtest GTest::gtest_main)
  target_compile_definitions(foresight_process_tests PRIVATE FORESIGHT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(foresight_process_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1;FORESIGHT_LOG=error")
  add_executable(foresight_prediction_tests unit/test_prediction.cpp)
  target_include_directories(foresight_prediction_tests PRIVATE ${CMAKE_SOURCE_DIR}/learner/learning/tests)
  target_link_libraries(foresight_prediction_tests PRIVATE foresight_learner_process foresight_env_chain
                                                           GTest::gtest GTest::gtest_main)
  gtest_discover_tests(foresight_prediction_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1;FORESIGHT_LOG=error")

  # The CLI end to end: replay a reference scene, bad input, a video of each scenario.
  add_test(NAME cli_sim COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_foresight_sim.sh
           $<TARGET_FILE:foresight-sim> ${FORESIGHT_REFERENCE_DIR} ${FORESIGHT_TEST_DATA_DIR})
endif()

# The command-line conventions of the small programs: --help, exit codes, range messages.
if(FORESIGHT_BUILD_TESTS)
  add_test(NAME cli_tools COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_tools_cli.sh ${CMAKE_BINARY_DIR})
  # docs/results.md regenerated from its records equals the committed one (no stale verdict).
  add_test(NAME results_report_current COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_results_current.sh ${CMAKE_BINARY_DIR})
endif()

# Real processes over DDS: learner + actors, kills and restarts, malformed samples, /dev/shm.
# One decision, here: where the configure can give it a /dev/shm of its own (root and unshare:
# integration/private_shm.sh --own) it runs beside the other tests; otherwise alone (--shared), since
# it checks that nothing of it is left in the host's /dev/shm. A run that cannot honour --own fails.
execute_process(COMMAND id -u OUTPUT_VARIABLE FORESIGHT_TEST_UID OUTPUT_STRIP_TRAILING_WHITESPACE)
execute_process(COMMAND unshare --mount --propagation private true RESULT_VARIABLE FORESIGHT_UNSHARE_RC
                OUTPUT_QUIET ERROR_QUIET)
if(FORESIGHT_TEST_UID STREQUAL "0" AND FORESIGHT_UNSHARE_RC EQUAL 0)
  set(FORESIGHT_SHM_MODE --own)
else()
  set(FORESIGHT_SHM_MODE --shared)
endif()
add_test(NAME fleet_integration COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/private_shm.sh ${FORESIGHT_SHM_MODE}
         bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_fleet.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
if(FORESIGHT_SHM_MODE STREQUAL "--own")
  set_tests_properties(fleet_integration PROPERTIES TIMEOUT 600)
else()
  set_tests_properties(fleet_integration PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
endif()

# The library graph in layers (docs/architecture.md): no library links one of a higher layer
add_test(NAME architecture_layers COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${CMAKE_SOURCE_DIR})
# ... and the check catches a deliberate back-edge (a copy of the tree with a link and an include that go up)
add_test(NAME architecture_layers_back_edge COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py --back-edge ${CMAKE_SOURCE_DIR})
# No function over 80 lines and no program's main over 60 outside the tests (issue 24), and the
# scanner catches a long function and a long main in a synthetic tree
add_test(NAME architecture_function_lengths COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_functions.py ${CMAKE_SOURCE_DIR})
add_test(NAME architecture_function_lengths_self_test COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_functions.py --self-test)

# Hostile peers without DDS-Security (issue 23): a fitting impostor heard first, a reader that never
# takes its samples (its own domain: runs beside the unit tests)
add_test(NAME fleet_hostile_peers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_hostile_peers.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
set_tests_properties(fleet_hostile_peers PROPERTIES TIMEOUT 300)

# The rate limiter over DDS (its own domain: runs beside the unit tests): a step budget met without a stall, the ratio held, credit to late
# and waiting actors from a restarted learner
add_test(NAME fleet_rate_limiter COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_rate_limiter.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
set_tests_properties(fleet_rate_limiter PROPERTIES TIMEOUT 300)

# foresight-monitor --prometheus-port: a learner and an actor for seconds, /metrics scraped and
# checked, `promtool check metrics` (Debian prometheus; skipped, code 77, without it or curl)
add_test(NAME monitor_prometheus COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_monitor_prometheus.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
set_tests_properties(monitor_prometheus PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)

# foresight-monitor --http-port: the fleet's page in headless Chromium (DevTools protocol) against
# --json, its charts, one AV's view, checkpoints with evaluations, bad requests (skipped, code 77,
# without Chromium or curl); the screenshot is kept in Testing/artefacts/monitor_page.png
add_test(NAME monitor_page COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_monitor_page.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
set_tests_properties(monitor_page PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 240 RUN_SERIAL TRUE)

# Checkpoints pulled over DDS by foresight-eval --from-fleet: newest, a version, an unknown one, the
# learner killed (and restarted) during a pull, corrupt chunks; no partial file left
add_test(NAME checkpoint_pull COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_checkpoint_pull.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
set_tests_properties(checkpoint_pull PROPERTIES TIMEOUT 240)

# Each built approach preset (conv2d-dqn, conv3d-a2c, conv3d-dqn, safe-dqn, vfn, vfn-p) trains for seconds and is evaluated
add_test(NAME fleet_approaches COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_approaches.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data/fleet_test.json)
set_tests_properties(fleet_approaches PROPERTIES TIMEOUT 400 RUN_SERIAL TRUE)

# test utility: malformed samples for the learner's fault tests
add_executable(foresight-inject tools/inject.cpp)
target_link_libraries(foresight-inject PRIVATE foresight_dds foresight_idl foresight_common)

if(FORESIGHT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(foresight_bench_dds bench/bench_dds.cpp)
  target_link_libraries(foresight_bench_dds PRIVATE foresight_learner_process foresight_dds foresight_idl)
  add_executable(foresight_bench_sim bench/bench_sim.cpp)
  target_link_libraries(foresight_bench_sim PRIVATE foresight_env benchmark::benchmark)
  target_compile_definitions(foresight_bench_sim PRIVATE FORESIGHT_TEST_DATA_DIR="${FORESIGHT_TEST_DATA_DIR}")
  # The safety prioritizer in an actor's policy step (VFN forward + checks + env.step): docs/safety.md.
  add_executable(foresight_bench_vfnp bench/bench_vfnp.cpp)
  target_link_libraries(foresight_bench_vfnp PRIVATE foresight_safety foresight_nets foresight_env_chain benchmark::benchmark)
  add_executable(foresight_bench_watch bench/bench_watch.cpp)
  target_link_libraries(foresight_bench_watch PRIVATE foresight_actor_process foresight_fleet_config benchmark::benchmark)
  add_executable(foresight_bench_safety bench/bench_safety.cpp)
  target_link_libraries(foresight_bench_safety PRIVATE foresight_safety foresight_nets benchmark::benchmark)
endif()

add_subdirectory(${CMAKE_SOURCE_DIR}/learner/learning/tests ${CMAKE_BINARY_DIR}/tests/learner)
add_subdirectory(${CMAKE_SOURCE_DIR}/predictor/tests ${CMAKE_BINARY_DIR}/tests/predictor)

# The launcher refuses a fleet config with a misspelt key before starting anything.
add_test(NAME fleet_config_check COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_fleet_config.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})

# No result lost: a full disk (a small tmpfs; root) and a missing folder make every result writer
# exit non-zero naming its file, with no partial file left (skipped, code 77, without root).
add_test(NAME no_result_lost COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_no_result_lost.sh
         ${CMAKE_BINARY_DIR} ${FORESIGHT_TEST_DATA_DIR}/fleet_test.json)
set_tests_properties(no_result_lost PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# A fleet across network namespaces (hosts with their own addresses and /dev/shm): DDS-Security,
# the discovery server and its backup, link cuts, netem, a killed learner, intruders, the metrics
# endpoint and a checkpoint pulled over DDS (root only; skipped, code 77, otherwise).
add_test(NAME fleet_hosts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_hosts.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(fleet_hosts PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)  # its hosts' /dev/shm are its own

# run-hosts.sh and a hostile hosts file: bad types and ranges refused (exit 2, the key named), and
# (root) a fleet over namespaces whose paths and env values hold $(...), `;`, quotes and spaces
add_test(NAME hosts_hostile COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_hosts_hostile.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(hosts_hostile PROPERTIES TIMEOUT 240)  # its own namespaces and domain: runs beside the unit tests

# run-hosts.sh over real ssh (an sshd per namespace, keys made by the test), the hostile values
# proven inert on that path too (root and openssh-server; skipped, code 77, otherwise)
add_test(NAME hosts_ssh COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_hosts_ssh.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(hosts_ssh PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 240)  # the same

# The experiment (deploy/experiment.sh) on a tiny budget with real fleets: killed while its second
# cell trains and run again (finished cells not rerun, the killed one resumed from its
# checkpoint), a changed setting redoing only its cell, the report with every cell.
add_test(NAME experiment_resume COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_experiment.sh
         ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(experiment_resume PROPERTIES TIMEOUT 900)

# A fresh build has no CTest cost data, so -j would start the long tests in the order they are
# declared, the longest last. Their measured seconds (2-core machine, the suite on -j2) make CTest
# start them first; CTest replaces these with its own measurements after a run.
foreach(cost experiment_resume:250 fleet_hosts:165 fleet_integration:150 fleet_approaches:105
             fleet_hostile_peers:60 checkpoint_pull:58 fleet_rate_limiter:35 no_result_lost:31 monitor_page:30
             hosts_hostile:21 hosts_ssh:19 fleet_config_check:19 monitor_prometheus:17 cli_tools:16)
  string(REPLACE ":" ";" cost "${cost}")
  list(GET cost 0 name)
  list(GET cost 1 seconds)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${seconds})
  endif()
endforeach()
