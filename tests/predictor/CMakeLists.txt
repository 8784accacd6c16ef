# Tests and benchmark of predictor/: GP numerics and fits, kinematic predictors, track CSV, CLI.
set(FORESIGHT_PREDICTOR_SCENES
    "${FORESIGHT_REFERENCE_DIR}/s1_free_4lane_16veh.json;${FORESIGHT_REFERENCE_DIR}/s3_dense_idm_only_20veh.json;${FORESIGHT_TEST_DATA_DIR}/highway_env_extra/d1_dense_51veh.json")

if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_predictor_tests
    test_gaussian_process.cpp
    test_lbfgs.cpp
    test_gp_fit.cpp
    test_kinematic_predictors.cpp
    test_track_csv.cpp)
  target_link_libraries(foresight_predictor_tests PRIVATE foresight_predictor GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(foresight_predictor_tests TEST_PREFIX "predictor." DISCOVERY_TIMEOUT 60)

  # Dataset recorder, HPN and prediction chain (libtorch); threads pinned (2 shared cores).
  add_executable(foresight_predictor_hpn_tests test_dataset.cpp test_hpn.cpp test_k_correction.cpp test_sequence_predictors.cpp)
  target_link_libraries(foresight_predictor_hpn_tests PRIVATE foresight_predict_data foresight_hpn GTest::gtest
                                                              GTest::gtest_main)
  gtest_discover_tests(foresight_predictor_hpn_tests TEST_PREFIX "predictor." DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")
  add_test(NAME predictor.cli_record_train COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_record_train.sh
           $<TARGET_FILE:foresight-predict>)
  set_tests_properties(predictor.cli_record_train PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1")

  add_test(NAME predictor.cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_foresight_predict.sh
           $<TARGET_FILE:foresight-predict>)

  # Accuracy on highway-env recordings (prints a report; see docs/predictor.md).
  add_executable(foresight_predictor_accuracy accuracy_predictor.cpp)
  target_link_libraries(foresight_predictor_accuracy PRIVATE foresight_predictor)
  add_test(NAME predictor.accuracy_smoke COMMAND foresight_predictor_accuracy --quick ${FORESIGHT_PREDICTOR_SCENES})

  # Many windows in one process, for tests/bench/gp_sklearn_compare.py (GP-indirect vs scikit-learn).
  add_executable(foresight_predictor_windows predict_windows.cpp)
  target_link_libraries(foresight_predictor_windows PRIVATE foresight_predictor)
endif()

if(FORESIGHT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(foresight_bench_predictor bench_predictor.cpp)
  target_link_libraries(foresight_bench_predictor PRIVATE foresight_predictor benchmark::benchmark)
  # HPN chain inference per AV per step on the fast preset, with and without the GP correction.
  add_executable(foresight_bench_hpn bench_hpn.cpp)
  find_package(Torch REQUIRED)  # for torch::set_num_threads (variables are per directory)
  target_include_directories(foresight_bench_hpn SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(foresight_bench_hpn PRIVATE foresight_hpn foresight_predict_data benchmark::benchmark
                                                    ${TORCH_LIBRARIES})
endif()
