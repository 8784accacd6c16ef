cmake_minimum_required(VERSION 3.22)
project(foresight VERSION 0.1.0 LANGUAGES CXX)

# Every dependency comes from Debian packages (deploy/install-deps.sh); nothing is downloaded.
option(FORESIGHT_BUILD_TESTS "Build unit, integration and fidelity tests" ON)
option(FORESIGHT_BUILD_BENCHMARKS "Build benchmarks (Google Benchmark)" ON)
option(FORESIGHT_WERROR "Treat warnings as errors" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)
if(FORESIGHT_WERROR)
  add_compile_options(-Werror)
endif()

# Sanitizers (docs/fuzzing.md, deploy/sanitize.sh): a list such as "address;undefined", or OFF.
# Compile and link flags of every project target; undefined behaviour aborts (no recovery).
set(FORESIGHT_SANITIZE OFF CACHE STRING "Sanitizers for all project targets, e.g. address;undefined (OFF: none)")
if(FORESIGHT_SANITIZE)
  string(REPLACE ";" "," _foresight_san "${FORESIGHT_SANITIZE}")
  set(_foresight_san_flags -fsanitize=${_foresight_san} -fno-omit-frame-pointer)
  if("undefined" IN_LIST FORESIGHT_SANITIZE)
    list(APPEND _foresight_san_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${_foresight_san_flags})
  add_link_options(${_foresight_san_flags})
  message(STATUS "foresight: sanitizers ${_foresight_san}")
endif()

# libFuzzer targets in tests/fuzz (docs/fuzzing.md, deploy/fuzz.sh): clang only.
option(FORESIGHT_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang++)" OFF)
if(FORESIGHT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FORESIGHT_FUZZ needs clang++ (-DCMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Every project target gets libFuzzer's coverage instrumentation and ASan + UBSan; only the
  # fuzz targets link libFuzzer's main (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(CLI11 2.1 REQUIRED)

# The modules in layer order (docs/architecture.md, "Modules in layers"; CTest architecture_layers
# fails when a module links one of a higher layer or includes another module's src/).
add_subdirectory(common)                # 0 base, 1 transport
add_subdirectory(idl)                   # 1 transport
add_subdirectory(actors/simulation)     # 2 simulation
add_subdirectory(actors/environment)    # 3 environment
add_subdirectory(predictor)             # 4 prediction
add_subdirectory(actors/decision)       # 5 decision
add_subdirectory(learner/nets)          # 5 decision
add_subdirectory(learner/learning)      # 6 learning
add_subdirectory(learner/fleet)         # 7 configuration
add_subdirectory(actors/actor)          # 8 applications
add_subdirectory(learner/app)
add_subdirectory(actors/monitor)
add_subdirectory(actors/eval)
add_subdirectory(actors/tools)

if(FORESIGHT_BUILD_TESTS OR FORESIGHT_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FORESIGHT_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
