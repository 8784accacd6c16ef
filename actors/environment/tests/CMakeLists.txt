# Unit tests of actors/environment: observations, rewards, metrics, the config readers, the frame
# codec on real frames; foresight_alloc_test counts allocations per step (its own process: it
# replaces the global operator new).
if(FORESIGHT_BUILD_TESTS)
  add_executable(foresight_env_tests test_env.cpp test_config.cpp test_frame_codec.cpp)
  target_link_libraries(foresight_env_tests PRIVATE foresight_env GTest::gtest GTest::gtest_main)
  gtest_discover_tests(foresight_env_tests DISCOVERY_TIMEOUT 60)
  add_executable(foresight_alloc_test test_alloc.cpp)
  target_link_libraries(foresight_alloc_test PRIVATE foresight_env GTest::gtest GTest::gtest_main)
  if(FORESIGHT_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # gcc -O1 -fsanitize=address sees the test's malloc-backed operator new/delete as mismatched
    # (a false positive: both sides are the replacements); the test itself runs under ASan.
    target_compile_options(foresight_alloc_test PRIVATE -Wno-mismatched-new-delete)
  endif()
  gtest_discover_tests(foresight_alloc_test DISCOVERY_TIMEOUT 60)
endif()
