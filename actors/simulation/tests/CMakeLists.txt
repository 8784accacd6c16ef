# Unit tests of actors/simulation: lanes, the scenarios, fidelity against highway-env's recorded
# trajectories (FORESIGHT_REFERENCE_DIR, tests/data).
if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_sim_tests test_lane.cpp test_fidelity.cpp test_scenarios.cpp)
  target_link_libraries(foresight_sim_tests PRIVATE foresight_sim GTest::gtest GTest::gtest_main)
  target_compile_definitions(foresight_sim_tests PRIVATE FORESIGHT_REFERENCE_DIR="${FORESIGHT_REFERENCE_DIR}"
                                                         FORESIGHT_TEST_DATA_DIR="${FORESIGHT_TEST_DATA_DIR}")
  gtest_discover_tests(foresight_sim_tests DISCOVERY_TIMEOUT 60)
endif()
