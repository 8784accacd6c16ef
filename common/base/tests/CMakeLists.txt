# Unit tests of common/base: geometry, CLI conventions, .npy, plots, statistics, chunks.
if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_common_tests test_geometry.cpp test_cli.cpp test_npy.cpp test_plot.cpp test_stats.cpp
                                        test_chunks.cpp)
  target_link_libraries(foresight_common_tests PRIVATE foresight_common foresight_plot GTest::gtest GTest::gtest_main)
  gtest_discover_tests(foresight_common_tests DISCOVERY_TIMEOUT 60)
endif()
