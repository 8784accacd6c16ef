# Unit tests of the monitor: the Prometheus exposition and the page's parts, without HTTP.
if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_monitor_tests test_prometheus.cpp test_monitor_web.cpp)
  target_link_libraries(foresight_monitor_tests PRIVATE foresight_monitor_web GTest::gtest GTest::gtest_main)
  gtest_discover_tests(foresight_monitor_tests DISCOVERY_TIMEOUT 60)
endif()
