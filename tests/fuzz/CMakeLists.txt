# libFuzzer targets (docs/fuzzing.md): one per parser or handler of untrusted input. Only with
# -DFORESIGHT_FUZZ=ON and clang++; the top-level CMakeLists.txt then instruments every project
# target with -fsanitize=fuzzer-no-link,address,undefined, and these link libFuzzer's main.
# Build them alone: cmake --build build-fuzz --target foresight_fuzz (deploy/fuzz.sh runs them).
set(FORESIGHT_FUZZ_CORPUS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/corpus")
add_custom_target(foresight_fuzz)

function(foresight_fuzz_target name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS;OPTIONS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(foresight_fuzz ${name})
  # The corpus replays once (every seed, regression inputs included): a crash fails the test.
  add_test(NAME fuzz.${name} COMMAND ${name} ${F_OPTIONS} -runs=0 ${FORESIGHT_FUZZ_CORPUS_DIR}/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz
                       ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1;FORESIGHT_LOG=error;ASAN_OPTIONS=detect_leaks=0")
endfunction()

foresight_fuzz_target(fuzz_fixture SOURCES fuzz_fixture.cpp LIBS foresight_sim)
foresight_fuzz_target(fuzz_config SOURCES fuzz_config.cpp LIBS foresight_fleet_config foresight_predictor)
foresight_fuzz_target(fuzz_track_csv SOURCES fuzz_track_csv.cpp LIBS foresight_predictor)
foresight_fuzz_target(fuzz_checkpoint SOURCES fuzz_checkpoint.cpp LIBS foresight_nets)
foresight_fuzz_target(fuzz_npy SOURCES fuzz_npy.cpp LIBS foresight_common)
foresight_fuzz_target(fuzz_chunks SOURCES fuzz_chunks.cpp LIBS foresight_common)
foresight_fuzz_target(fuzz_ingest SOURCES fuzz_ingest.cpp LIBS foresight_learner_process)
# Forged chunks may announce up to ChunkAssembler::kDefaultMaxTotalBytes (1 GiB) per model.
foresight_fuzz_target(fuzz_weights_inbox SOURCES fuzz_weights_inbox.cpp LIBS foresight_actor_process
                      OPTIONS -rss_limit_mb=4096)

find_package(Torch REQUIRED)  # fuzz_weights builds a VFN (foresight/nets/vfn.hpp) for its valid blob
foresight_fuzz_target(fuzz_weights SOURCES fuzz_weights.cpp LIBS foresight_nets ${TORCH_LIBRARIES})
target_include_directories(fuzz_weights SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
foreach(t fuzz_ingest fuzz_weights_inbox)
  target_link_libraries(${t} PRIVATE foresight_idl fastrtps fastcdr)
endforeach()
