# Tests and benchmarks of the learning module (and of learner/nets, whose tests share this folder's
# fixtures, learner_test_util.hpp); added from tests/CMakeLists.txt, built in build/tests/learner. The tests include foresight/nets/vfn.hpp (the torch module), so
# they get libtorch's headers as SYSTEM includes like the libraries do.
if(FORESIGHT_BUILD_TESTS)
  find_package(Torch REQUIRED)  # variables and imported targets are per directory
  add_executable(foresight_learner_tests
    test_network.cpp
    test_q_policy.cpp
    test_replay_buffer.cpp
    test_dqn_trainer.cpp
    test_checkpoint.cpp
    test_schedule.cpp
    test_rate_limiter.cpp
    test_a2c.cpp)
  target_include_directories(foresight_learner_tests PRIVATE ${CMAKE_SOURCE_DIR}/learner/learning/src)
  target_include_directories(foresight_learner_tests SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(foresight_learner_tests PRIVATE foresight_learn foresight_nets ${TORCH_LIBRARIES}
                                                        GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  # Pinned threads: the suite runs on 2-core machines beside other tests.
  gtest_discover_tests(foresight_learner_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1;FORESIGHT_LOG=error")
endif()

if(FORESIGHT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(foresight_bench_learner bench_learner.cpp)
  target_link_libraries(foresight_bench_learner PRIVATE foresight_learn foresight_nets benchmark::benchmark)
endif()
