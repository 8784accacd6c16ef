# Unit tests of the safety prioritizer's core (rollout, TTC, look-ahead, Algorithms 2 and 3): no
# torch, no DDS. (DecisionPolicy.* and PolicyRunner.* are in tests/unit/test_process_parts.cpp.)
if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_safety_tests test_safety.cpp)
  target_link_libraries(foresight_safety_tests PRIVATE foresight_safety GTest::gtest GTest::gtest_main)
  target_compile_definitions(foresight_safety_tests PRIVATE FORESIGHT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(foresight_safety_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1;FORESIGHT_LOG=warn")
endif()
