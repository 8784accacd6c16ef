# Module common/base (layer 0, base; README.md): config readers, command lines, logging, checksums,
# chunks, frame code, random streams, geometry, files, statistics; depends on nothing in the tree.
add_library(foresight_common src/config.cpp src/log.cpp src/rejections.cpp src/atomic_file.cpp src/checksum.cpp src/chunks.cpp src/frame_codec.cpp
                             src/npy.cpp src/stats.cpp)
target_include_directories(foresight_common PUBLIC include)
# CLI11 (header-only) for foresight/common/cli.hpp, the command-line conventions of every program.
target_link_libraries(foresight_common PUBLIC nlohmann_json::nlohmann_json CLI11::CLI11 PRIVATE xxhash)

# Line plots as PNG (plot.hpp): OpenCV stays out of foresight_common and of the header.
add_library(foresight_plot src/plot.cpp)
target_include_directories(foresight_plot PUBLIC include)
target_link_libraries(foresight_plot PRIVATE ${OpenCV_LIBS} foresight_common)
target_include_directories(foresight_plot SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
