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

find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(CLI11 2.1 REQUIRED)

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(actors)
add_subdirectory(predictor)
add_subdirectory(learner)
add_subdirectory(learner/app learner_app)

if(FORESIGHT_BUILD_TESTS OR FORESIGHT_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
