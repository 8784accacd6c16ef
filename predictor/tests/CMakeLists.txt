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
  # measured seconds, so that a fresh build's CTest starts them first (tests/CMakeLists.txt, COST)
  set_tests_properties(predictor.cli PROPERTIES COST 31)
  set_tests_properties(predictor.cli_record_train PROPERTIES COST 18)

  # Accuracy on highway-env recordings (prints a report; see docs/predictor.md).
  add_executable(foresight_predictor_accuracy accuracy_predictor.cpp)
  target_link_libraries(foresight_predictor_accuracy PRIVATE foresight_predictor)
  add_test(NAME predictor.accuracy_smoke COMMAND foresight_predictor_accuracy --quick ${FORESIGHT_PREDICTOR_SCENES})

  # Many windows in one process, for tests/bench/gp_sklearn_compare.py (GP-indirect vs scikit-learn).
  add_executable(foresight_predictor_windows predict_windows.cpp)
  target_link_libraries(foresight_predictor_windows PRIVATE foresight_predictor)
  # GP-indirect at most 1.1x scikit-learn's 4 s error on one window per vehicle of the three scenes
  # (~10 s; the full side-by-side is in docs/predictor.md). Needs Debian's python3-sklearn.
  execute_process(COMMAND /usr/bin/python3 -c "import sklearn, numpy" RESULT_VARIABLE FORESIGHT_NO_SKLEARN
                  OUTPUT_QUIET ERROR_QUIET)
  if(FORESIGHT_NO_SKLEARN EQUAL 0)
    add_test(NAME predictor.gp_sklearn_compare
             COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/bench/gp_sklearn_compare.py
                     --cli $<TARGET_FILE:foresight-predict> --windows-tool $<TARGET_FILE:foresight_predictor_windows>
                     --scenes ${FORESIGHT_PREDICTOR_SCENES} --stride 30 --cli-windows 2 --assert-ratio 1.1)
    set_tests_properties(predictor.gp_sklearn_compare PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1"
                         TIMEOUT 120)
  else()
    message(STATUS "predictor.gp_sklearn_compare not added: /usr/bin/python3 lacks sklearn (python3-sklearn)")
  endif()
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

# .npy against HDF5 for the recorded datasets (the figures in predictor/README.md "Dataset files").
if(FORESIGHT_BUILD_BENCHMARKS)
  add_executable(foresight_bench_dataset_io bench_dataset_io.cpp)
  target_link_libraries(foresight_bench_dataset_io PRIVATE foresight_predict_data)
endif()
