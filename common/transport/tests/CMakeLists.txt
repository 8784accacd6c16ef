# Unit tests of common/transport: every IDL type's round trip through the DDS helpers.
if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_dds_unit_tests test_dds_types.cpp)
  target_link_libraries(foresight_dds_unit_tests PRIVATE foresight_dds foresight_idl GTest::gtest GTest::gtest_main)
  gtest_discover_tests(foresight_dds_unit_tests DISCOVERY_TIMEOUT 60)
endif()
